#!/usr/bin/python3
"""Generate deterministic network fixtures (random weights + synthetic frame pair) for the
C++ port of the DytanVO matcher (PWC-DC) and pose network (VOFlowRes).

    /usr/bin/python3 tests/reference/make_network_fixtures.py --out DIR [--size 448x640]
        [--seed 0] [--init-mask none|box|cow] [--full]

Writes into DIR:
    frames/000000.png, frames/000001.png   raw uint8 frames (BGR data, written as RGB PNG
                                           so that cv2.imread returns the same BGR array)
    flownet.safetensors, posenet.safetensors   bare keys
    vonet.safetensors                      flowNet.* + flowPoseNet.* keys
    flownet.pkl                            torch.save legacy (non-zip) format, bare keys
    posenet.pkl                            torch.save zip format, keys behind "module."
    intermediates_pwc.safetensors          named matcher intermediates (pwc_ref.py doc)
    intermediates_pose.safetensors         named glue + pose intermediates (pose_ref.py doc)
    fixture.json                           sizes, intrinsics, mask, motion, flow summary

Input assembly reads the PNGs back and follows pipeline.md section 4 exactly
(BGR/255, CropCenter, DownscaleFlow of the intrinsics layer, ToTensor).
"""

import argparse
import json
import os
import sys
import time
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import preprocess_ref as pp  # noqa: E402
import safetensors_io as st  # noqa: E402
from pose_ref import POSE_NORM, VONet, pose_forward_with_intermediates  # noqa: E402

FLOW_NORM = 20.0
DEFAULT_RAW = (480, 640)
DEFAULT_INTR = (320.0, 320.0, 320.0, 240.0)


# ---------------------------------------------------------------------------------------
# weights
# ---------------------------------------------------------------------------------------
def init_weights(vonet, seed):
    """Deterministic random weights that keep activations O(1).

    PyTorch's default init (kaiming_uniform a=sqrt(5): weight var = 1/(3 fan_in)) shrinks
    the signal by ~sqrt(1/6) per LeakyReLU layer, so 20+ layers deep the matcher features
    become bias-dominated, and the 23 un-normalised residual blocks of the pose net
    would either vanish or explode.  Instead (all from one torch.Generator(seed)):
      * every conv/deconv/linear weight ~ N(0, gain^2 / fan_in), fan_in = in*kh*kw
        (transposed 4x4/s2 conv: in*4, the taps that reach one output pixel);
        gain = sqrt(2/(1+0.1^2)) before LeakyReLU(0.1), sqrt(2) before ReLU, 1 otherwise;
      * matcher flow predictors (predict_flow*, dc_conv7) and deconv*: gain 0.5, so
        flows are a few tenths in px/20 units (|flow| up to ~0.65, i.e. ~13 input px;
        the warp validity masks then drop 1-12 % of the pixels per level);
      * pose BasicBlock conv2: gain 0.25 (residual branch damped so 23 blocks stay O(1));
      * every bias ~ U(-0.05, 0.05).
    """
    g = torch.Generator().manual_seed(int(seed))
    lrelu_gain = (2.0 / (1 + 0.1 ** 2)) ** 0.5
    with torch.no_grad():
        for name, m in vonet.named_modules():
            if not isinstance(m, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear)):
                continue
            short = name.split(".", 1)[1]
            if isinstance(m, nn.ConvTranspose2d):
                fan_in = m.in_channels * 4
            elif isinstance(m, nn.Conv2d):
                fan_in = m.in_channels * m.kernel_size[0] * m.kernel_size[1]
            else:
                fan_in = m.in_features
            if name.startswith("flowNet."):
                if short.startswith(("predict_flow", "dc_conv7", "deconv")):
                    gain = 0.5
                elif short.startswith("upfeat"):
                    gain = 1.0
                else:
                    gain = lrelu_gain
            else:
                if short.endswith("conv2"):
                    gain = 0.25
                elif short.endswith("downsample") or short.endswith(".2"):
                    gain = 1.0  # shortcut conv / final linear of a head
                else:
                    gain = 2.0 ** 0.5
            m.weight.normal_(0.0, gain / fan_in ** 0.5, generator=g)
            m.bias.uniform_(-0.05, 0.05, generator=g)


# ---------------------------------------------------------------------------------------
# frames
# ---------------------------------------------------------------------------------------
def _blur_periodic(noise, sigma):
    h, w = noise.shape
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.rfftfreq(w)[None, :]
    tf = np.exp(-2.0 * (np.pi * sigma) ** 2 * (fx ** 2 + fy ** 2))
    return np.fft.irfft2(np.fft.rfft2(noise) * tf, s=(h, w))


def _bilinear(canvas, px, py):
    h, w = canvas.shape[:2]
    x0 = np.floor(px).astype(np.int64)
    y0 = np.floor(py).astype(np.int64)
    ax = (px - x0)[..., None]
    ay = (py - y0)[..., None]
    x0 = np.clip(x0, 0, w - 2)
    y0 = np.clip(y0, 0, h - 2)
    c00 = canvas[y0, x0]
    c01 = canvas[y0, x0 + 1]
    c10 = canvas[y0 + 1, x0]
    c11 = canvas[y0 + 1, x0 + 1]
    return (1 - ay) * ((1 - ax) * c00 + ax * c01) + ay * ((1 - ax) * c10 + ax * c11)


def make_frames(h_raw, w_raw, seed):
    """Smooth random colour texture; frame 2 = frame 1 seen after a small camera motion
    (zoom 1.03 about a point right of centre + translation (+5.5, -3.25) px + 1 degree
    roll), sampled bilinearly from a larger canvas.  Returns two uint8 BGR HxWx3 arrays
    and the applied mapping as a description."""
    rng = np.random.RandomState(seed + 1000)
    m = 48
    H, W = h_raw + 2 * m, w_raw + 2 * m
    def octaves(spec):
        acc = 0.0
        for a, s in spec:
            comp = _blur_periodic(rng.standard_normal((H, W)), s)
            acc = acc + a * comp / comp.std()
        return acc

    base = octaves(((0.35, 1.5), (0.6, 4.0), (1.0, 12.0)))  # shared by the 3 channels
    chans = [base + octaves(((0.2, 2.0), (0.4, 8.0))) for _ in range(3)]
    canvas = np.stack(chans, axis=-1)
    canvas = (canvas - canvas.mean()) / canvas.std()
    canvas = np.clip(128.0 + 45.0 * canvas, 0, 255)

    yy, xx = np.meshgrid(np.arange(h_raw, dtype=np.float64), np.arange(w_raw, dtype=np.float64),
                         indexing="ij")
    f1 = canvas[m:m + h_raw, m:m + w_raw]
    # frame-2 pixel (x, y) shows canvas point: inverse of zoom/rotation/translation
    zoom, ang, tx, ty = 1.03, np.deg2rad(1.0), 5.5, -3.25
    cx0, cy0 = 0.55 * w_raw, 0.5 * h_raw
    dx, dy = xx - cx0 - tx, yy - cy0 - ty
    ca, sa = np.cos(-ang), np.sin(-ang)
    sx = (ca * dx - sa * dy) / zoom + cx0 + m
    sy = (sa * dx + ca * dy) / zoom + cy0 + m
    f2 = _bilinear(canvas, sx, sy)
    to8 = lambda a: np.clip(np.round(a), 0, 255).astype(np.uint8)
    desc = {"zoom": zoom, "roll_deg": 1.0, "translation_px": [tx, ty],
            "zoom_centre_px": [cx0, cy0],
            "note": "frame2(x,y) = frame1(R^-1 (x - c - t)/zoom + c), bilinear on a canvas"}
    return to8(f1), to8(f2), desc


def write_png_bgr(path, bgr):
    Image.fromarray(np.ascontiguousarray(bgr[..., ::-1]), mode="RGB").save(path)


def read_png_bgr(path):
    """Equivalent of cv2.imread(path) (8-bit, 3-channel, BGR) for 8-bit RGB PNGs."""
    rgb = np.array(Image.open(path).convert("RGB"))
    return np.ascontiguousarray(rgb[..., ::-1])


# ---------------------------------------------------------------------------------------
def _stats(t):
    t = t.detach().double()
    return {"mean": float(t.mean()), "std": float(t.std()) if t.numel() > 1 else 0.0,
            "min": float(t.min()), "max": float(t.max()), "absmean": float(t.abs().mean())}


def _f32(d):
    return OrderedDict((k, v.detach().to(torch.float32).contiguous()) for k, v in d.items())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--size", default="448x640", help="network input HxW (default 448x640)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--init-mask", choices=("none", "box", "cow"), default="none",
                    help="segmask fed to the pose net: none = all zero; box = a binary "
                         "raw-resolution rectangle pushed through crop + x1/4 (fractional "
                         "borders); cow = cow mask (pipeline.md 8.2) from RandomState(seed)")
    ap.add_argument("--raw-size", default=None,
                    help="raw frame HxW (default 480x640 if the input fits, else larger)")
    ap.add_argument("--intrinsics", default=None, help="fx,fy,cx,cy at raw resolution")
    ap.add_argument("--full", action="store_true",
                    help="also store dense-block outputs and context activations (large)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--verbose", action="store_true", help="print per-tensor statistics")
    args = ap.parse_args(argv)

    t_start = time.time()
    torch.set_num_threads(args.threads)
    if torch.cuda.is_available():
        torch.backends.cuda.matmul.allow_tf32 = False
        torch.backends.cudnn.allow_tf32 = False
    H, W = (int(v) for v in args.size.lower().split("x"))
    if H % 64 or W % 64 or not (65 <= H // 4 <= 128 and 129 <= W // 4 <= 192):
        raise SystemExit("size %dx%d invalid: H in {320,384,448,512}, W in {576,640,704,768}" % (H, W))
    if args.raw_size:
        h_raw, w_raw = (int(v) for v in args.raw_size.lower().split("x"))
    elif H <= DEFAULT_RAW[0] and W <= DEFAULT_RAW[1]:
        h_raw, w_raw = DEFAULT_RAW
    else:
        h_raw, w_raw = max(DEFAULT_RAW[0], H + 32), max(DEFAULT_RAW[1], W)
    if args.intrinsics:
        fx, fy, cx, cy = (float(v) for v in args.intrinsics.split(","))
    elif (h_raw, w_raw) == DEFAULT_RAW:
        fx, fy, cx, cy = DEFAULT_INTR
    else:
        fx, fy, cx, cy = 320.0, 320.0, w_raw / 2.0, h_raw / 2.0

    out = args.out
    os.makedirs(os.path.join(out, "frames"), exist_ok=True)

    # ---- models ------------------------------------------------------------------------
    torch.manual_seed(args.seed)
    vonet = VONet().eval()
    init_weights(vonet, args.seed)
    pwc, pose = vonet.flowNet, vonet.flowPoseNet

    # ---- frames ------------------------------------------------------------------------
    f1, f2, motion_desc = make_frames(h_raw, w_raw, args.seed)
    p1 = os.path.join(out, "frames", "000000.png")
    p2 = os.path.join(out, "frames", "000001.png")
    write_png_bgr(p1, f1)
    write_png_bgr(p2, f2)
    img1_raw, img2_raw = read_png_bgr(p1), read_png_bgr(p2)
    assert np.array_equal(img1_raw, f1) and np.array_equal(img2_raw, f2)
    sample = pp.load_pair(img1_raw, img2_raw, H, W, fx, fy, cx, cy)
    img1, img2, intrinsic = sample["img1"], sample["img2"], sample["intrinsic"]
    h, w = H // 4, W // 4
    assert intrinsic.shape == (1, 2, h, w)

    # ---- mask --------------------------------------------------------------------------
    if args.init_mask == "none":
        segmask = torch.zeros(1, 1, h, w)
        mask_desc = {"kind": "none", "note": "all zero (nothing masked)"}
    elif args.init_mask == "box":
        raw = np.zeros((h_raw, w_raw), np.float64)
        r0, r1 = int(0.35 * h_raw) + 1, int(0.65 * h_raw) + 2
        c0, c1 = int(0.2 * w_raw) + 3, int(0.45 * w_raw) + 1
        raw[r0:r1, c0:c1] = 1.0
        segmask = pp.postprocess_raw_mask(raw, H, W)
        mask_desc = {"kind": "box", "raw_rows": [r0, r1], "raw_cols": [c0, c1],
                     "note": "binary box at raw resolution (half-open ranges) -> CropCenter "
                             "-> cv resize x0.25 (pipeline.md 8.4); fractional borders"}
    else:
        segmask = torch.from_numpy(pp.cow_mask(h, w, np.random.RandomState(args.seed))[None, None])
        mask_desc = {"kind": "cow", "rng": "numpy.random.RandomState(seed)",
                     "note": "pipeline.md 8.2 with sigma (20,60), prop (0.3,0.6)"}
    mask_desc["fraction_masked"] = float((segmask > 0).float().mean())
    mask_desc["tensor"] = "intermediates_pose.safetensors: segmask"

    # ---- run ---------------------------------------------------------------------------
    t_run = time.time()
    with torch.no_grad():
        x = torch.cat((img1, img2), dim=1)
        flow, inter_pwc = pwc(x, return_intermediates=True, full=args.full)
        # cross-check: the VONet only_flow path gives the same tensor
        flow_vo, _ = vonet([img1, img2], only_flow=True)
        assert torch.equal(flow_vo, flow)
        motion, inter_pose = pose_forward_with_intermediates(pose, flow, segmask, intrinsic)
        # the pipeline returns the masked flow of the last pass, x20
        inter_pose["flow_out_x20"] = inter_pose["flow_masked"] * FLOW_NORM
        # VONet only_pose path on a fresh clone must give the same raw output
        fclone = flow.clone()
        _, raw_vo = vonet([img1, img2, intrinsic, fclone, segmask], only_pose=True)
        assert torch.equal(raw_vo, inter_pose["raw"])
        assert torch.equal(fclone, inter_pose["flow_masked"])  # in-place masking happened
    t_run = time.time() - t_run

    # ---- sanity: activations O(1), flow / motion non-trivial ---------------------------
    for name, t in list(inter_pwc.items()) + list(inter_pose.items()):
        assert torch.isfinite(t).all(), name
        if name not in ("segmask", "warp_mask_5", "warp_mask_4", "warp_mask_3", "warp_mask_2"):
            a = float(t.abs().max())
            assert a < 1e3, "%s exploding (max |x| = %g)" % (name, a)
    assert float(flow.std()) > 1e-2, "flow degenerate"
    assert float(motion.abs().max()) > 1e-4, "motion degenerate"
    if args.verbose:
        for name, t in list(inter_pwc.items()) + list(inter_pose.items()):
            s = _stats(t)
            print("%-16s %-22s mean %+.4f std %.4f min %+.4f max %+.4f" % (
                name, tuple(t.shape), s["mean"], s["std"], s["min"], s["max"]))

    # ---- write -------------------------------------------------------------------------
    meta = {"generator": "tests/reference/make_network_fixtures.py", "seed": str(args.seed),
            "size": "%dx%d" % (H, W), "format": "pt"}
    sd_pwc = OrderedDict((k, v.clone()) for k, v in pwc.state_dict().items())
    sd_pose = OrderedDict((k, v.clone()) for k, v in pose.state_dict().items())
    sd_vo = OrderedDict((k, v.clone()) for k, v in vonet.state_dict().items())
    st.save_file(sd_pwc, os.path.join(out, "flownet.safetensors"), meta)
    st.save_file(sd_pose, os.path.join(out, "posenet.safetensors"), meta)
    st.save_file(sd_vo, os.path.join(out, "vonet.safetensors"), meta)
    with open(os.path.join(out, "flownet.pkl"), "wb") as f:
        torch.save(sd_pwc, f, _use_new_zipfile_serialization=False)
    with open(os.path.join(out, "posenet.pkl"), "wb") as f:
        torch.save(OrderedDict(("module." + k, v) for k, v in sd_pose.items()), f)
    st.save_file(_f32(inter_pwc), os.path.join(out, "intermediates_pwc.safetensors"), meta)
    st.save_file(_f32(inter_pose), os.path.join(out, "intermediates_pose.safetensors"), meta)

    fl = flow[0]
    fixture = OrderedDict()
    fixture["seed"] = args.seed
    fixture["network_input_hw"] = [H, W]
    fixture["flow_grid_hw"] = [h, w]
    fixture["raw_frame_hw"] = [h_raw, w_raw]
    fixture["frames"] = ["frames/000000.png", "frames/000001.png"]
    fixture["frame_format"] = ("8-bit 3-channel PNG; cv2.imread gives BGR; the generator wrote "
                               "the BGR data as RGB PNG, so imread returns it unchanged")
    fixture["synthetic_motion"] = motion_desc
    fixture["intrinsics_raw"] = {"fx": fx, "fy": fy, "cx": cx, "cy": cy}
    y1, x1 = int((max(h_raw, H) - H) / 2), int((max(w_raw, W) - W) / 2)
    fixture["preprocessing"] = {
        "chain": "CropCenter((H,W)) -> DownscaleFlow (intrinsic only, cv resize x0.25 "
                 "INTER_LINEAR) -> ToTensor (BGR/255 for the 3-channel images)",
        "crop_offset_xy": [x1, y1] if (h_raw >= H and w_raw >= W) else "resize first",
        "intrinsic_layer": "ch0=(u-cx+0.5)/fx, ch1=(v-cy+0.5)/fy at raw pixels, then same "
                           "crop, then x0.25 (2x2 mean of rows 4i+1..4i+2, cols 4j+1..4j+2)",
        "intrinsic_corners": {"(0,0)": intrinsic[0, :, 0, 0].tolist(),
                              "(h-1,w-1)": intrinsic[0, :, -1, -1].tolist()},
    }
    fixture["mask"] = mask_desc
    fixture["weights"] = {
        "init": "init_weights() in make_network_fixtures.py (scaled kaiming normal, see doc)",
        "files": {"flownet.safetensors": "bare PWC keys (128)",
                  "posenet.safetensors": "bare VOFlowRes keys (120)",
                  "vonet.safetensors": "flowNet.* + flowPoseNet.* (248)",
                  "flownet.pkl": "torch.save legacy format, bare keys",
                  "posenet.pkl": "torch.save zip format, keys 'module.<key>'"},
    }
    fixture["pose_norm"] = POSE_NORM.tolist()
    fixture["motion_raw"] = inter_pose["raw"][0].tolist()
    fixture["motion"] = motion[0].tolist()
    fixture["motion_meaning"] = "(tx,ty,tz,rx,ry,rz) = raw * pose_norm (random weights!)"
    fixture["flow"] = {
        "tensor": "intermediates_pwc.safetensors: flow (px/20, unmasked); "
                  "intermediates_pose.safetensors: flow_out_x20 (masked, x20, as returned)",
        "shape": list(flow.shape),
        "unit": "network-input pixels / 20",
        "u": _stats(fl[0]), "v": _stats(fl[1]),
        "samples_px20": {"(0,0)": fl[:, 0, 0].tolist(), "(h/2,w/2)": fl[:, h // 2, w // 2].tolist(),
                         "(h-1,w-1)": fl[:, -1, -1].tolist()},
    }
    fixture["intermediates_pwc"] = OrderedDict((k, list(v.shape)) for k, v in inter_pwc.items())
    fixture["intermediates_pose"] = OrderedDict((k, list(v.shape)) for k, v in inter_pose.items())
    fixture["forward_seconds_cpu"] = round(t_run, 3)
    fixture["total_seconds"] = round(time.time() - t_start, 3)
    with open(os.path.join(out, "fixture.json"), "w") as f:
        json.dump(fixture, f, indent=1)
    print("wrote %s in %.1f s (forward %.1f s); motion %s; flow u %.3f+-%.3f v %.3f+-%.3f" % (
        out, time.time() - t_start, t_run, np.array2string(motion[0].numpy(), precision=5),
        fixture["flow"]["u"]["mean"], fixture["flow"]["u"]["std"],
        fixture["flow"]["v"]["mean"], fixture["flow"]["v"]["std"]))


if __name__ == "__main__":
    main()
