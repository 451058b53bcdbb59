#!/usr/bin/python3
"""Generate a deterministic fixture for the C++ port of SegNet's forward_VCN (segnet.md
§2-§5; model in segnet_ref.py): random weights in a rigidmask-format checkpoint, a frame pair,
and the reference's intermediates under the names the C++ network keeps them.

    /usr/bin/python3 tests/reference/make_vcn_fixtures.py --out DIR [--size 256x320]
        [--seed 0] [--variant sf|kitti] [--outputs-only]

Writes into DIR:
    segnet-sf.pth / segnet-kitti.pth  torch.save {'iters', 'state_dict' ('module.' keys with
                                      the alias spellings), 'mean_L', 'mean_R' (a list row
                                      mixed with NumPy float32 rows)}, as released files are
    vcn.safetensors                   "input" [2,3,H,W] and every intermediate below (float32;
                                      cost volumes displacement-major {1,9,9,C,h,w})
    fixture.json                      size, seed, variant, statistics

Frame t+1 is frame t shifted by a few pixels, so the cost volumes peak somewhere. The second
set ("smooth.*") feeds the expansion stage a smooth, locally affine flow: with random weights
the network's own flow is noisy enough that every fit error exceeds 0.1 (expansion 1).
Names: conv6..conv2 (pspnet, both frames); per level l: up_flow<l>, fusion_in<l> =
[enth | flowh | c1], va<l>, flow<l> (flow4 = flow2), near_tie<l> (see near_ties); oor; exp2,
err2, neg_log_exp2, f3d2_pred, dchange2_pre, dcneto, dchange2_quarter, dchange, dc_unc. With
--outputs-only: input, the four outputs, near_tie4 and own_hypotheses4 (fusion_in4's entropies
and flows of level 4's own 12 hypotheses).
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import safetensors_io as st  # noqa: E402
import segnet_ref as sr  # noqa: E402


def make_frames(h, w, seed):
    """[2,3,h,w]: a smooth random image and the same shifted by (dx, dy) = (3, -2)."""
    g = torch.Generator().manual_seed(seed + 1000)
    base = torch.randn(1, 3, h // 8 + 2, w // 8 + 2, generator=g)
    big = F.interpolate(base, size=(h + 16, w + 16), mode="bilinear", align_corners=False)
    big = big + 0.1 * torch.randn(big.shape, generator=g)
    a = big[:, :, 8:8 + h, 8:8 + w]
    b = big[:, :, 8 + 2:8 + 2 + h, 8 - 3:8 - 3 + w]
    return torch.cat([a, b]).contiguous()


def displacement_major(v):
    return v.permute(0, 2, 3, 1, 4, 5).contiguous()


def smooth_flow(h, w):
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    s, r = 1.08, 0.03
    fx = (s - 1) * (xs - w / 2) - r * (ys - h / 2) + 1.5
    fy = r * (xs - w / 2) + (s - 1) * (ys - h / 2) - 0.5
    return torch.stack([fx, fy]).unsqueeze(0)


NEAR_TIE = 1e-5


def near_ties(cost):
    """[1, Cb, h, w], 1 where a hypothesis's two best scores differ by at most NEAR_TIE of the
    level's largest score magnitude: there the device's rounding may move the soft-argmax window."""
    b, cb, k, _, h, w = cost.shape
    top2 = cost.reshape(b, cb, k * k, h, w).topk(2, dim=2).values
    return ((top2[:, :, 0] - top2[:, :, 1]) <= NEAR_TIE * cost.abs().max()).float()


def level_tensors(taps, c1s):
    out = {}
    for l in range(5):
        t = "L%d." % l
        if l > 0:
            out["up_flow%d" % l] = taps[t + "up_flow"]
        out["fusion_in%d" % l] = torch.cat([taps[t + "enth"], taps[t + "flowh"], c1s[l]], 1)
        out["va%d" % l] = taps[t + "va"]
        out["flow%d" % l] = taps[t + "flow"]
        out["near_tie%d" % l] = near_ties(taps[t + "cost_p"])
    return out


def expansion_tensors(model, flow, c12, hw, prefix):
    with torch.no_grad():
        exp2, err2 = sr.affine_expansion(flow)
        taps = sr.Taps()
        pre, pred = model.expansion_head(exp2, err2, taps)
        dchange, dc_unc, dcneto = model.depth_change(c12, pre, exp2, err2, hw, taps)
    return {prefix + "flow4": flow, prefix + "exp2": exp2, prefix + "err2": err2, prefix + "neg_log_exp2": -exp2.log(),
            prefix + "f3d2_pred": pred, prefix + "dchange2_pre": pre, prefix + "dcneto": dcneto,
            prefix + "dchange2_quarter": taps["dchange2_low"], prefix + "dchange": dchange,
            prefix + "dc_unc": dc_unc.unsqueeze(1)}


def stats(t):
    t = t.double()
    return {"shape": list(t.shape), "min": float(t.min()), "max": float(t.max()), "absmean": float(t.abs().mean())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", default="256x320")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", choices=["sf", "kitti"], default="sf")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--outputs-only", action="store_true",
                    help="only the input, the four outputs and fusion_in4 (a default-size run)")
    args = ap.parse_args(argv)
    t0 = time.time()
    torch.set_num_threads(args.threads)
    h, w = (int(v) for v in args.size.lower().split("x"))
    os.makedirs(args.out, exist_ok=True)

    model = sr.random_weights(sr.SegNetVCN(exp_unc=args.variant == "sf"), args.seed)
    rng = np.random.default_rng(args.seed)
    mean_l = sr.rigidmask_mean_rows(rng.uniform(0.3, 0.5, (2, 3)))
    mean_r = sr.rigidmask_mean_rows(rng.uniform(0.3, 0.5, (3, 3)))
    sr.save_checkpoint(model, os.path.join(args.out, "segnet-%s.pth" % args.variant), mean_l, mean_r, iters=1000)

    frames = make_frames(h, w, args.seed)
    (flow2, oor2, dchange2, dc_unc), taps = sr.forward_vcn_with_taps(model, frames)
    feats = [taps["pspnet.conv%d" % n] for n in (6, 5, 4, 3, 2)]
    tensors = {"input": frames}
    for n, f in zip((6, 5, 4, 3, 2), feats):
        tensors["conv%d" % n] = f
    tensors.update(level_tensors(taps, [f[:1] for f in feats]))
    tensors["flow4"] = flow2
    tensors["oor"] = oor2.unsqueeze(1)
    tensors.update({k: v for k, v in expansion_tensors(model, flow2, feats[4][:1], (h, w), "").items() if k != "flow4"})
    tensors["dchange"], tensors["dc_unc"] = dchange2, dc_unc.unsqueeze(1)
    tensors.update(expansion_tensors(model, smooth_flow(h // 4, w // 4), feats[4][:1], (h, w), "smooth."))
    if args.outputs_only:
        k4 = 2 * 76
        own = torch.cat([tensors["fusion_in4"][:, :24], tensors["fusion_in4"][:, k4:k4 + 24]], 1)
        tensors = {k: tensors[k] for k in ("input", "flow4", "oor", "dchange", "dc_unc", "near_tie4")}
        tensors["own_hypotheses4"] = own
    tensors = {k: v.detach().float().contiguous() for k, v in tensors.items()}
    st.save_file(tensors, os.path.join(args.out, "vcn.safetensors"))

    meta = {"size": [h, w], "seed": args.seed, "variant": args.variant, "seconds": round(time.time() - t0, 1),
            "mean_L": list(sr.checkpoint_means({"mean_L": mean_l, "mean_R": mean_r})[0]),
            "mean_R": list(sr.checkpoint_means({"mean_L": mean_l, "mean_R": mean_r})[1]),
            "near_tie_fraction": [float(tensors["near_tie%d" % l].mean()) for l in range(5) if "near_tie%d" % l in tensors],
            "stats": {k: stats(v) for k, v in tensors.items()}}
    with open(os.path.join(args.out, "fixture.json"), "w") as f:
        json.dump(meta, f, indent=1)


if __name__ == "__main__":
    main()
