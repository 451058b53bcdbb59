#!/usr/bin/python3
"""Generate a deterministic fixture for the C++ port of SegNet's segmentation head (segnet.md
§6.7; model in segnet_head_ref.py): SegNet.forward's cost maps and head on random inputs, with
the random weights of make_vcn_fixtures.py (same seed, so its checkpoint holds them).

    /usr/bin/python3 tests/reference/make_head_fixtures.py --out DIR [--size 576x768] [--seed 0]

Writes DIR/head.safetensors: "costs_in" [1,14,h,w] (the head's input), "costs" [1,160,h,w],
"pred2" [1,7,h,w], "fgmask_low" [1,1,h,w], "fgmask" [1,1,H,W]; SegNet.forward's inputs
"in.flow2" [1,2,H/4,W/4], "in.oor2" [1,1,H/4,W/4], "in.dchange" / "in.dc_unc" [1,1,H,W],
"in.midas" [1,1,448,Wm] (the MiDaS output before the clamp); the cost-map taps of
segnet_head_ref.py as "tap.<name>" (hp0, hp1, tau, unc, mcost00 .. mcost4, p3dmag, disp,
log_dratio, depth, X0, X1, X0n, X1n and the 3x3 matrices); the post-processing of
pass 0 of 2 ("post.probs_raw" at the raw size, "post.mask" [1,1,112,160]); and
DIR/fixture.json (with the motion, intrinsics, raw size and the scalar taps). The
forward_VCN outputs are a smooth flow plus noise and random out-of-range / depth-change maps, the
MiDaS map a smooth positive field, the VO motion a small forward step: the cost maps are then
finite and spread, which is all the head's parity needs.
"""
import argparse
import json
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import safetensors_io as st  # noqa: E402
import segnet_head_ref as hr  # noqa: E402
import segnet_ref as sr  # noqa: E402


TAPS = ("Kinv", "Kinv_n", "rot", "trans", "R", "Ex", "K", "H01", "epipole", "hp0", "hp1", "tau", "unc",
        "mcost00", "mcost01", "mcost1", "mcost2", "mcost3", "mcost4", "p3dmag", "disp", "log_dratio", "depth",
        "X0", "X1", "X0n", "X1n")
SCALAR_TAPS = ("med_disp", "med_p3dmag", "med_ratio", "depth_median", "depth_lo", "depth_hi", "pts_std")


def smooth(shape, g, scale):
    base = torch.randn(shape[0], shape[1], shape[2] // 16 + 2, shape[3] // 16 + 2, generator=g)
    return F.interpolate(base, size=shape[2:], mode="bilinear", align_corners=False) * scale


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", default="576x768")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    H, W = (int(v) for v in args.size.lower().split("x"))
    os.makedirs(args.out, exist_ok=True)
    model = sr.random_weights(sr.SegNetVCN(exp_unc=True), args.seed)
    g = torch.Generator().manual_seed(args.seed + 77)
    h4, w4 = H // 4, W // 4
    flowdc = (smooth((1, 2, h4, w4), g, 3.0) + 0.05 * torch.randn(1, 2, h4, w4, generator=g),
              smooth((1, 1, h4, w4), g, 2.0)[:, 0], smooth((1, 1, H, W), g, 0.05), smooth((1, 1, H, W), g, 0.01)[:, 0])
    raw_hw = (int(H / 1.2), int(W / 1.2))
    noaug = torch.rand(1, H, W, 3, generator=g)
    motion = [0.02, -0.01, 0.3, 0.01, -0.02, 0.005]
    intr = {"fx": 320.0, "cx": raw_hw[1] / 2 + 3.5, "cy": raw_hw[0] / 2 - 2.25}
    disc_aux = hr.make_disc_aux(intr["fx"], intr["fx"], intr["cx"], intr["cy"], raw_hw, (H, W), motion, noaug)
    wm = hr.midas_width(H, W)
    midas = (smooth((1, 1, hr.MIDAS_H, wm), g, 1.0).abs() + 0.5)
    midas[0, 0, :3, :5] = -0.25  # a few values below SegNet's clamp (1e-6)
    taps = {}
    imgLR = torch.zeros(2, 3, H, W)
    logits = hr.forward_head(model, imgLR, disc_aux, flowdc, midas, taps)
    tensors = {"costs_in": taps["costs_in"], "costs": taps["costs"], "pred2": taps["fgnet.pred2"],
               "fgmask_low": taps["fgmask_low"], "fgmask": logits.reshape(1, 1, H, W)}
    tensors.update({"in.flow2": flowdc[0], "in.oor2": flowdc[1][:, None], "in.dchange": flowdc[2],
                    "in.dc_unc": flowdc[3][:, None], "in.midas": midas})
    for name in TAPS:
        tensors["tap." + name] = taps[name]
    post = {}
    hr.postprocess(logits, raw_hw, iteration=0, taps=post)
    tensors["post.probs_raw"] = post["probs_raw"]
    tensors["post.mask"] = post["mask"]
    scalars = {k: float(taps[k]) for k in SCALAR_TAPS}
    tensors = {k: v.detach().float().contiguous() for k, v in tensors.items()}
    for k, v in tensors.items():
        if not torch.isfinite(v).all():
            raise SystemExit("head fixture: %s is not finite" % k)
    st.save_file(tensors, os.path.join(args.out, "head.safetensors"))
    meta = {"size": [H, W], "seed": args.seed, "head_hw": list(tensors["costs_in"].shape[2:]),
            "raw_hw": list(raw_hw), "motion": motion, "intrinsics": intr, "threshold": 0.7, "scalars": scalars,
            "stats": {k: {"shape": list(v.shape), "min": float(v.min()), "max": float(v.max()),
                          "absmean": float(v.abs().mean())} for k, v in tensors.items()}}
    with open(os.path.join(args.out, "fixture.json"), "w") as f:
        json.dump(meta, f, indent=1)


if __name__ == "__main__":
    main()
