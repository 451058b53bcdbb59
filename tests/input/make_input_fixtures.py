"""Expected values for the input-pipeline tests (tests/input), from the spec's Python model
tests/reference/preprocess_ref.py and NumPy. Writes into the directory given as argv[1]:
  geometry.safetensors + geometry.json   raw frames -> cropped frames, intrinsics layers
  cow_mask.safetensors                   seeded cow masks and their intermediates
  flow.safetensors, flow_*.npy           visflow HSV and np.save reference files
  postprocess.safetensors + .json        segmentation logits -> masks (pipeline.md 8.4)
  names.json                             frame-name filtering and sorting
"""
import json
import math
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "reference"))
import preprocess_ref as ref  # noqa: E402
import safetensors_io as st  # noqa: E402

PRESETS = {  # fx, fy, cx, cy (pipeline.md section 2)
    "tartanair": (320.0, 320.0, 320.0, 240.0),
    "airdos": (772.54834, 772.54834, 320.0, 180.0),
    "sceneflow": (1050.0, 1050.0, 479.5, 269.5),
    "kitti": (707.0912, 707.0912, 601.8873, 183.1104),
    "commaai": (910.0, 910.0, 582.0, 437.0),
    "rs_d435": (384.5080871582031, 384.5080871582031, 316.88897705078125, 240.05723571777344),
}

# name, raw W, raw H, network H, W, preset, kitti
GEOMETRY_CASES = [
    ("tartanair", 640, 480, 448, 640, "tartanair", False),
    ("airdos", 640, 360, 448, 640, "airdos", False),
    ("sceneflow", 960, 540, 448, 640, "sceneflow", False),
    ("kitti00", 1241, 376, 448, 640, "kitti", True),
    ("kitti04", 1226, 370, 448, 640, "kitti", True),
    ("commaai", 1164, 874, 448, 640, "commaai", False),
    ("small", 301, 203, 448, 640, "tartanair", False),
    ("tall", 500, 900, 448, 640, "rs_d435", False),
    ("s320x576", 640, 480, 320, 576, "tartanair", False),
    ("s512x768", 640, 480, 512, 768, "tartanair", False),
    ("s384x704", 640, 360, 384, 704, "airdos", False),
    ("kitti_s320x768", 1242, 375, 320, 768, "kitti", True),
]


FULL_ITEM_CASES = ("tartanair", "kitti04")


def crop_plan(raw_w, raw_h, H, W, kitti):
    """Geometry as plain numbers: sizes after each resize (0 = none) and the crop offset."""
    w, h = raw_w, raw_h
    kitti_resize = [0, 0]
    if kitti and (h, w) != (H, 1226):
        kitti_resize = [1226, H]
        w, h = 1226, H
    crop_resize = [0, 0]
    x1 = y1 = 0
    if (h, w) != (H, W):
        sh, sw = max(1, float(H) / h), max(1, float(W) / w)
        if sh > 1 or sw > 1:
            w2, h2 = int(round(w * sw)), int(round(h * sh))
        else:
            w2, h2 = w, h
        if sh != 1.0 or sw != 1.0:
            crop_resize = [w2, h2]
        w, h = w2, h2
        x1, y1 = int((w - W) / 2), int((h - H) / 2)
    return {"kitti_resize": kitti_resize, "crop_resize": crop_resize, "crop": [x1, y1]}


def geometry_fixtures(out):
    rng = np.random.RandomState(1234)
    tensors, cases = {}, []
    for name, rw, rh, H, W, preset, kitti in GEOMETRY_CASES:
        img1 = rng.randint(0, 256, size=(rh, rw, 3)).astype(np.uint8)
        img2 = rng.randint(0, 256, size=(rh, rw, 3)).astype(np.uint8)
        fx, fy, cx, cy = PRESETS[preset]
        item = ref.load_pair(img1, img2, H, W, fx, fy, cx, cy, kitti=kitti, u8_simd=True)
        # the cropped uint8 frame (before /255) for an exact comparison of the geometry
        s = {"img1": img1}
        if kitti:
            s = ref.resize_data(s, H, 1226, u8_simd=True)
        s = ref.crop_center(s, H, W, u8_simd=True)
        tensors[name + ".raw1"] = img1
        tensors[name + ".cropped1"] = np.ascontiguousarray(s["img1"])
        if name in FULL_ITEM_CASES:  # the float planes are large: two cases suffice
            tensors[name + ".raw2"] = img2
            tensors[name + ".img1"] = item["img1"][0]
            tensors[name + ".img2"] = item["img2"][0]
        tensors[name + ".intrinsic"] = item["intrinsic"][0]
        if name in FULL_ITEM_CASES:
            tensors[name + ".layer_raw"] = ref.make_intrinsics_layer(rw, rh, fx, fy, cx, cy)
        case = {"name": name, "raw": [rw, rh], "size": [H, W], "preset": preset, "kitti": kitti}
        case.update(crop_plan(rw, rh, H, W, kitti))
        cases.append(case)
    st.save_file(tensors, os.path.join(out, "geometry.safetensors"))
    with open(os.path.join(out, "geometry.json"), "w") as f:
        json.dump({"cases": cases}, f, indent=1)


COW_SEEDS = [0, 1, 7, 42, 2024, 123456789, 4294967295]
COW_SIZES = [(112, 160), (80, 144), (128, 192)]


def cow_fixtures(out):
    tensors = {}
    for seed in COW_SEEDS:
        for (h, w) in COW_SIZES:
            key = "s%d_%dx%d" % (seed, h, w)
            rng = np.random.RandomState(seed)
            p = rng.uniform(0.3, 0.6)
            tau = math.sqrt(2.0) * float(torch.erfinv(torch.tensor(2 * p - 1, dtype=torch.float64)))
            sigma = np.exp(rng.uniform(np.log(20), np.log(60)))
            noise = rng.normal(size=(h, w))
            K = int(round(60 * 3) * 2 + 1)
            x = np.arange(-K, K + 1)[None, :].astype(np.float32)
            taps = (np.exp(-0.5 * x ** 2 / sigma ** 2) / (sigma * math.sqrt(2 * math.pi)))[0]
            g = taps.astype(np.float64)

            def band(n):
                idx = np.arange(n)[:, None] - np.arange(n)[None, :] + K
                return g[idx]
            smooth = band(h) @ (noise @ band(w).T)
            thr = tau * smooth.std() + smooth.mean()
            mask = (smooth <= thr).astype(np.float32)
            again = ref.cow_mask(h, w, np.random.RandomState(seed))
            assert np.array_equal(again, mask), "preprocess_ref.cow_mask disagrees"
            tensors[key + ".scalars"] = np.array([p, tau, sigma, thr], np.float64)
            tensors[key + ".noise"] = noise
            tensors[key + ".taps"] = taps.astype(np.float32)
            tensors[key + ".smooth"] = smooth
            tensors[key + ".mask"] = mask
        rng = np.random.RandomState(seed)
        tensors["s%d.samples" % seed] = rng.random_sample(7)
        tensors["s%d.uniforms" % seed] = np.array([rng.uniform(-3.0, 5.0) for _ in range(5)])
        tensors["s%d.normals" % seed] = rng.normal(size=9)
        tensors["s%d.uint32" % seed] = np.random.RandomState(seed).randint(0, 2 ** 32, size=5,
                                                                           dtype=np.uint64).astype(np.int64)
    grid = np.linspace(-0.999, 0.999, 41)
    tensors["erfinv.y"] = grid
    tensors["erfinv.x"] = torch.erfinv(torch.tensor(grid, dtype=torch.float64)).numpy()
    st.save_file(tensors, os.path.join(out, "cow_mask.safetensors"))


def visflow_hsv(flow, maxF=500.0, n=8, hueMax=179, angShift=0.0):
    """Datasets/utils.py visflow up to the uint8 HSV image (cv2.cvtColor is done in C++)."""
    du, dv = flow[:, :, 0], flow[:, :, 1]
    ang = np.arctan2(dv, du)
    mag = np.sqrt(du * du + dv * dv)
    hsv = np.zeros((ang.shape[0], ang.shape[1], 3), dtype=np.float32)
    am = ang < 0
    ang[am] = ang[am] + np.pi * 2
    hsv[:, :, 0] = np.remainder((ang + angShift) / (2 * np.pi), 1)
    hsv[:, :, 1] = mag / maxF * n
    hsv[:, :, 2] = (n - hsv[:, :, 1]) / n
    hsv[:, :, 0] = np.clip(hsv[:, :, 0], 0, 1) * hueMax
    hsv[:, :, 1:3] = np.clip(hsv[:, :, 1:3], 0, 1) * 255
    return hsv.astype(np.uint8)


NPY_SHAPES = [(112, 160, 2), (1, 1, 2), (3, 7), (5,), (2, 3, 4, 5), (1234567890123, 0, 2)]


def flow_fixtures(out):
    rng = np.random.RandomState(99)
    planes = (rng.standard_normal((2, 112, 160)) * 2.0).astype(np.float32)  # network units
    planes[:, 10:20, 10:20] = 0.0
    planes[:, 30, 30:40] = rng.uniform(-100, 100, size=(2, 10)).astype(np.float32)  # saturation
    planes[0, 40, 0:5] = [0.0, -0.0, 1.0, -1.0, 0.0]
    planes[1, 40, 0:5] = [-0.0, 0.0, 0.0, -0.0, 1.0]
    flow = (planes * 20).transpose(1, 2, 0).copy()  # the reference's flownp * flow_norm
    st.save_file({"planes": planes, "flow": flow, "hsv": visflow_hsv(flow.copy())},
                 os.path.join(out, "flow.safetensors"))
    np.save(os.path.join(out, "flow_ref.npy"), flow)
    for i, shape in enumerate(NPY_SHAPES):
        count = int(np.prod(shape))
        a = np.arange(count, dtype=np.float32).reshape(shape) * np.float32(0.5) - 1
        np.save(os.path.join(out, "shape%d.npy" % i), a)
    with open(os.path.join(out, "npy_shapes.json"), "w") as f:
        json.dump([list(s) for s in NPY_SHAPES], f)


# raw W, raw H, segmentation W, H, network H, W, kitti, threshold
POST_CASES = [
    ("tartanair", 640, 480, 768, 576, 448, 640, False, 0.7),
    ("airdos", 640, 360, 768, 448, 448, 640, False, 0.95),
    ("kitti", 1241, 376, 1536, 512, 448, 640, True, 0.825),
]


def postprocess_fixtures(out):
    rng = np.random.RandomState(5)
    tensors, cases = {}, []
    for name, rw, rh, sw, sh, H, W, kitti, thr in POST_CASES:
        # smooth blobs so that the masks have regions and edges
        yy, xx = np.mgrid[0:sh, 0:sw].astype(np.float64)
        logits = np.zeros((sh, sw))
        for _ in range(6):
            cy, cx, r = rng.uniform(0, sh), rng.uniform(0, sw), rng.uniform(20, 120)
            logits += 6 * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * r * r))
        logits = (logits - 2 + rng.standard_normal((sh, sw)) * 0.3).astype(np.float32)
        resized = ref.cv_resize_linear(logits, (rw, rh)).astype(np.float32)
        probs = 1 / (1 + np.exp(-resized))
        binary = np.zeros(resized.shape[:2])
        binary[probs > thr] = 1.0
        tensors[name + ".logits"] = logits
        tensors[name + ".binary"] = binary
        tensors[name + ".mask"] = ref.postprocess_raw_mask(binary, H, W, kitti=kitti)[0, 0]
        cases.append({"name": name, "raw": [rw, rh], "size": [H, W], "kitti": kitti, "threshold": thr})
    st.save_file(tensors, os.path.join(out, "postprocess.safetensors"))
    with open(os.path.join(out, "postprocess.json"), "w") as f:
        json.dump({"cases": cases}, f, indent=1)


FRAME_NAMES = ["b.png", "a.png", "A.png", "10.png", "9.png", "img_001.jpg", "img_001.jpeg",
               "img_001.png", "x.PNG", "y.JPG", "notes.txt", "z.png.bak", "\u00e9t\u00e9.png",
               "_.png", "a b.png", "Z.jpg", "000100.png", "000099.png", "~.jpg", "png", ".jpg"]


def names_fixture(out):
    accepted = [f for f in FRAME_NAMES if f.endswith((".png", ".jpg", ".jpeg"))]
    with open(os.path.join(out, "names.json"), "w", encoding="utf-8") as f:
        json.dump({"names": FRAME_NAMES, "sorted": sorted("DIR/" + f for f in accepted)}, f,
                  ensure_ascii=False)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    geometry_fixtures(out)
    cow_fixtures(out)
    flow_fixtures(out)
    postprocess_fixtures(out)
    names_fixture(out)
    with open(os.path.join(out, "stamp"), "w") as f:
        f.write("ok\n")


if __name__ == "__main__":
    main()
