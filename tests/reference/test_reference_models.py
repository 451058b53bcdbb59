#!/usr/bin/python3
"""Self-checks of the PyTorch reference models against the specification.

Run:  /usr/bin/python3 tests/reference/test_reference_models.py [-k SUBSTR] [--fixture DIR]
(pytest is not installed for /usr/bin/python3; the file is also pytest-compatible.)
--fixture DIR additionally verifies a directory written by make_network_fixtures.py
(reloads the weights from every file format, recomputes everything from the PNGs and
compares with the stored intermediates bit-exactly).
"""

import os
import re
import sys
import time
import zipfile

import numpy as np
import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import pose_ref  # noqa: E402
import preprocess_ref as pp  # noqa: E402
import pwc_ref  # noqa: E402
import safetensors_io as st  # noqa: E402
from selfcheck import run_checks  # noqa: E402

SPEC_DIR = os.environ.get("DYTANVO_SPEC_DIR", "/work/shared/spec")
torch.set_num_threads(1)

_NETS = {}


def _pwc():
    if "pwc" not in _NETS:
        torch.manual_seed(0)
        _NETS["pwc"] = pwc_ref.PWCDCNet().eval()
    return _NETS["pwc"]


def _pose():
    if "pose" not in _NETS:
        torch.manual_seed(0)
        _NETS["pose"] = pose_ref.VOFlowRes().eval()
    return _NETS["pose"]


def _nparams(m):
    return sum(v.numel() for v in m.state_dict().values())


# ---------------------------------------------------------------------------------------
# parameter counts and keys
# ---------------------------------------------------------------------------------------
def test_param_counts():
    pwc, pose = _pwc(), _pose()
    assert _nparams(pwc) == 9374340, _nparams(pwc)
    assert _nparams(pwc) - pwc.deconv2.weight.numel() - pwc.deconv2.bias.numel() == 9374274
    assert _nparams(pose) == 15135430, _nparams(pose)
    assert len(pwc.state_dict()) == 128 and len(pose.state_dict()) == 120
    # spec group sums
    sd = pwc.state_dict()

    def group(pred):
        return sum(v.numel() for k, v in sd.items() if pred(k.split(".")[0]))

    assert group(lambda n: re.fullmatch(r"conv\d(a|aa|b)", n)) == 1665804
    for l, want in ((6, 1044760), (5, 1583584), (4, 1452960), (3, 1322336), (2, 1173630)):
        got = group(lambda n: n.startswith("conv%d_" % l) or n in (
            "predict_flow%d" % l, "deconv%d" % l, "upfeat%d" % l))
        assert got == want, (l, got, want)
    assert group(lambda n: n.startswith("dc_conv")) == 1131266
    psd = pose.state_dict()
    for part, want in (("firstconv", 19968), ("layer1", 205248), ("layer2", 1115264),
                       ("layer3", 1787520), ("layer4", 7999232), ("layer5", 3606272),
                       ("voflow_trans", 200963), ("voflow_rot", 200963)):
        got = sum(v.numel() for k, v in psd.items() if k.split(".")[0] == part)
        assert got == want, (part, got, want)


def test_key_order_and_names():
    assert list(_pwc().state_dict()) == pwc_ref.spec_key_list()
    assert list(_pose().state_dict()) == pose_ref.spec_key_list()
    vo = pose_ref.VONet()
    keys = list(vo.state_dict())
    assert keys == (["flowNet." + k for k in pwc_ref.spec_key_list()]
                    + ["flowPoseNet." + k for k in pose_ref.spec_key_list()])
    for k in ("flowPoseNet.firstconv.0.0.weight", "flowPoseNet.layer4.3.conv2.bias",
              "flowPoseNet.voflow_rot.2.weight", "flowNet.deconv2.weight",
              "flowNet.conv6aa.0.bias", "flowNet.upfeat3.weight"):
        assert k in keys, k


def _expand_braces(tok):
    m = re.search(r"\{([^}]*)\}", tok)
    if not m:
        return [tok]
    body = m.group(1)
    if ".." in body:
        a, b = body.split("..")
        items = [str(i) for i in range(int(a), int(b) + 1)]
    else:
        items = [s.strip() for s in body.split(",")]
    out = []
    for it in items:
        out += _expand_braces(tok[:m.start()] + it + tok[m.end():])
    return out


def _spec_rows(fname):
    """(prefix, weight-shape-or-None) from every table row whose first cell is a key."""
    rows = []
    path = os.path.join(SPEC_DIR, fname)
    for line in open(path, encoding="utf-8"):
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        tok = cells[0].strip("`")
        if not re.match(r"^(conv\d|predict_flow|deconv|upfeat|dc_conv|firstconv|layer\d|voflow_)", tok):
            continue
        shape = None
        for c in cells[1:]:
            mm = re.fullmatch(r"`\[([0-9, ]+)\]`", c)
            if mm:
                shape = tuple(int(v) for v in mm.group(1).split(","))
        for p in _expand_braces(tok):
            rows.append((p, shape))
    return rows


def test_keys_against_spec_tables():
    if not os.path.isdir(SPEC_DIR):
        print("  (spec dir not found, skipped)")
        return
    for fname, net in (("matching-pwc.md", _pwc()), ("pose-voflowres.md", _pose())):
        sd = net.state_dict()
        prefixes = sorted({k.rsplit(".", 1)[0] for k in sd})
        rows = _spec_rows(fname)
        spec_prefixes = {p for p, _ in rows}
        assert set(prefixes) == spec_prefixes, (fname, set(prefixes) ^ spec_prefixes)
        for p, shape in rows:
            if shape is not None:
                assert tuple(sd[p + ".weight"].shape) == shape, (p, shape)
            assert (p + ".bias") in sd, p
    # context-network table has no shape column: [out, in, 3, 3]
    pwc = _pwc()
    for k, (cin, cout, d) in enumerate(((565, 128, 1), (128, 128, 2), (128, 128, 4),
                                        (128, 96, 8), (96, 64, 16), (64, 32, 1)), start=1):
        conv = getattr(pwc, "dc_conv%d" % k)[0]
        assert tuple(conv.weight.shape) == (cout, cin, 3, 3)
        assert conv.dilation == (d, d) and conv.padding == (d, d)


# ---------------------------------------------------------------------------------------
# MACs
# ---------------------------------------------------------------------------------------
def test_macs():
    total, per = pwc_ref.conv_macs(_pwc(), 448, 640)
    assert total == 52574342940, total

    def grp(pred):
        return sum(v for k, v in per.items() if pred(k.split(".")[0]))

    assert grp(lambda n: re.fullmatch(r"conv\d(a|aa|b)", n)) == 2 * 1612497600
    for l, want in ((6, 73101420), (5, 443276400), (4, 1626806720), (3, 5922031360),
                    (2, 21022202880)):
        got = grp(lambda n: n.startswith("conv%d_" % l) or n in (
            "predict_flow%d" % l, "deconv%d" % l, "upfeat%d" % l))
        assert got == want, (l, got, want)
    assert grp(lambda n: n.startswith("dc_conv")) == 20261928960
    assert per["dc_conv1.0"] == 11663769600  # "dc_conv1 alone is 11.66 G"
    corr = sum(81 * (448 >> l) * (640 >> l) * pwc_ref.LEVEL_CHANNELS[l] for l in range(2, 7))
    assert corr == 82396440
    for (h, w), g in (((384, 576), 40.56), ((512, 768), 72.10)):
        t, _ = pwc_ref.conv_macs(_pwc(), h, w)
        assert round(t / 1e9, 2) == g, (h, w, t)
    ptotal, pper = pose_ref.conv_macs(_pose(), 112, 160)
    assert ptotal == 937300160, ptotal
    want = {"firstconv": 89026560, "layer1": 229376000, "layer2": 311951360,
            "layer3": 125009920, "layer4": 159907840, "layer5": 21626880,
            "voflow_trans": 200800, "voflow_rot": 200800}
    assert pper == want, pper


# ---------------------------------------------------------------------------------------
# correlation and warp
# ---------------------------------------------------------------------------------------
def _naive_corr(f1, f2, md=4):
    B, C, H, W = f1.shape
    a, b = f1.double().numpy(), f2.double().numpy()
    out = np.zeros((B, (2 * md + 1) ** 2, H, W))
    for n in range(B):
        for c in range(out.shape[1]):
            dx, dy = c % 9 - 4, c // 9 - 4
            for y in range(H):
                for x in range(W):
                    if 0 <= y + dy < H and 0 <= x + dx < W:
                        out[n, c, y, x] = sum(a[n, k, y, x] * b[n, k, y + dy, x + dx]
                                              for k in range(C)) / C
    return out


def test_correlation_vs_naive():
    g = torch.Generator().manual_seed(1)
    f1 = torch.randn(2, 5, 6, 11, generator=g)
    f2 = torch.randn(2, 5, 6, 11, generator=g)
    got = pwc_ref.correlation(f1, f2).double().numpy()
    ref = _naive_corr(f1, f2)
    assert got.shape == (2, 81, 6, 11)
    assert np.abs(got - ref).max() < 1e-6, np.abs(got - ref).max()
    # channel <-> displacement: a delta in f2 at (y0+dy, x0+dx) lights channel (dy+4)*9+dx+4
    f1 = torch.zeros(1, 3, 12, 12)
    f1[0, :, 5, 6] = 1.0
    for dx, dy in ((-4, -4), (4, -4), (0, 0), (4, 4), (2, -3)):
        f2 = torch.zeros(1, 3, 12, 12)
        f2[0, :, 5 + dy, 6 + dx] = 2.0
        c = pwc_ref.correlation(f1, f2)
        assert float(c[0, (dy + 4) * 9 + dx + 4, 5, 6]) == 2.0  # (3 * 1 * 2) / 3
        assert float(c.abs().sum()) == 2.0


def _naive_warp(x, flo):
    """grid_sample(align_corners=True, zeros) + mask, written per pixel in float64."""
    B, C, H, W = x.shape
    a = x.double().numpy()
    f = flo.double().numpy()
    out = np.zeros_like(a)
    for n in range(B):
        for y in range(H):
            for xx in range(W):
                # same float32 normalisation round trip as the model
                px = np.float32(np.float32(xx) + np.float32(f[n, 0, y, xx]))
                py = np.float32(np.float32(y) + np.float32(f[n, 1, y, xx]))
                nx = np.float32(np.float32(2.0) * px / np.float32(max(W - 1, 1)) - np.float32(1))
                ny = np.float32(np.float32(2.0) * py / np.float32(max(H - 1, 1)) - np.float32(1))
                ix = (float(nx) + 1) / 2 * (W - 1)
                iy = (float(ny) + 1) / 2 * (H - 1)
                x0, y0 = int(np.floor(ix)), int(np.floor(iy))
                acc = np.zeros(C)
                wsum = 0.0
                for yy, wy in ((y0, y0 + 1 - iy), (y0 + 1, iy - y0)):
                    for xq, wx in ((x0, x0 + 1 - ix), (x0 + 1, ix - x0)):
                        if 0 <= yy < H and 0 <= xq < W:
                            acc += wy * wx * a[n, :, yy, xq]
                            wsum += wy * wx
                m = 1.0 if wsum >= 0.9999 else 0.0
                out[n, :, y, xx] = acc * m
    return out


def test_warp_vs_naive():
    g = torch.Generator().manual_seed(2)
    x = torch.randn(1, 4, 7, 9, generator=g)
    flo = torch.randn(1, 2, 7, 9, generator=g) * 2.5
    flo[0, :, 0, 0] = torch.tensor([8.0, 0.0])      # exactly on the last column: valid
    flo[0, :, 1, 1] = torch.tensor([-1.001, 0.0])    # ix = -0.001 -> weight 0.999 invalid
    flo[0, :, 2, 2] = torch.tensor([-2.00005, 0.0])  # ix = -5e-5 -> weight 0.99995 valid
    got, m = pwc_ref.warp(x, flo, return_mask=True)
    ref = _naive_warp(x, flo)
    assert np.abs(got.double().numpy() - ref).max() < 1e-5
    assert float(m[0, 0, 0, 0]) == 1.0 and float(m[0, 0, 1, 1]) == 0.0
    assert float(m[0, 0, 2, 2]) == 1.0
    assert set(np.unique(m.numpy())) <= {0.0, 1.0}
    assert 0 < float(m.mean()) < 1


# ---------------------------------------------------------------------------------------
# shapes / forward
# ---------------------------------------------------------------------------------------
def _check_shapes(H, W):
    pwc, pose = _pwc(), _pose()
    with torch.no_grad():
        x = torch.rand(1, 6, H, W, generator=torch.Generator().manual_seed(3))
        flow, inter = pwc(x, return_intermediates=True)
        assert torch.equal(flow, pwc(x))
        assert flow.shape == (1, 2, H // 4, W // 4)
        for l in range(1, 7):
            for c in ("c1_%d", "c2_%d"):
                assert inter[c % l].shape == (1, pwc_ref.LEVEL_CHANNELS[l],
                                              -(-H // 2 ** l), -(-W // 2 ** l))
        for l in range(2, 7):
            assert inter["corr_%d" % l].shape[1] == 81
            assert float(inter["corr_%d" % l].min()) >= -0.1 * float(
                inter["corr_%d" % l].abs().max()) - 1e-12
        for l, c in ((5, 213), (4, 181), (3, 149), (2, 117)):
            assert inter["x_%d" % l].shape[1] == c
        assert torch.equal(inter["flow_2_pred"] + inter["context"], flow)
        h, w = H // 4, W // 4
        seg = torch.zeros(1, 1, h, w)
        intr = torch.zeros(1, 2, h, w)
        motion, pi = pose_ref.pose_forward_with_intermediates(pose, flow, seg, intr)
        assert pi["input"].shape == (1, 5, h, w)
        assert pi["layer5"].shape == (1, 256, 2, 3) and pi["flatten"].shape == (1, 1536)
        assert motion.shape == (1, 6)


def test_shapes_448x640():
    _check_shapes(448, 640)


def test_shapes_384x576():
    _check_shapes(384, 576)


def test_invalid_sizes():
    pose = _pose()
    with torch.no_grad():
        try:
            pose(torch.zeros(1, 5, 112, 208))  # W = 832: 4 columns after layer5
        except AssertionError:
            pass
        else:
            raise AssertionError("pose net accepted a 832-wide input")
        try:
            _pwc()(torch.zeros(1, 6, 448, 608))  # not a multiple of 64 -> cat fails
        except RuntimeError:
            pass
        else:
            raise AssertionError("matcher accepted width 608")


def test_flatten_order_and_heads():
    pose = _pose()
    with torch.no_grad():
        x = torch.randn(1, 5, 112, 160, generator=torch.Generator().manual_seed(4))
        raw, inter = pose(x, return_intermediates=True)
        t = inter["layer5"]
        v = inter["flatten"]
        c, y, xx = 17, 1, 2
        assert float(v[0, c * 6 + y * 3 + xx]) == float(t[0, c, y, xx])
        trans = pose.voflow_trans[2](F.relu(pose.voflow_trans[1][0](F.relu(pose.voflow_trans[0][0](v)))))
        assert torch.allclose(trans, raw[:, :3], atol=0, rtol=0)
        m = pose_ref.scale_motion(raw)
        assert torch.equal(m, raw * torch.tensor([0.13, 0.13, 0.13, 0.013, 0.013, 0.013]))


def test_glue_masking_inplace():
    g = torch.Generator().manual_seed(5)
    flow = torch.randn(1, 2, 112, 160, generator=g)
    seg = torch.zeros(1, 1, 112, 160)
    seg[0, 0, 10:20, 30:50] = 1.0
    seg[0, 0, 9, 30:50] = 0.25       # fractional border: still masked (> 0)
    seg[0, 0, 20, 30:50] = 0.75
    intr = torch.randn(1, 2, 112, 160, generator=g)
    f = flow.clone()
    x = pose_ref.assemble_pose_input(f, seg, intr)
    assert torch.equal(x[:, 0:2], f)                     # flow was masked in place
    assert float(f[:, :, 9:21, 30:50].abs().max()) == 0.0
    assert torch.equal(f[:, :, 21:], flow[:, :, 21:])
    assert torch.equal(x[:, 2:3], 1 - seg)               # not re-binarised
    assert float(x[0, 2, 9, 35]) == 0.75
    assert torch.equal(x[:, 3:5], intr)
    vo = pose_ref.VONet().eval()
    f2 = flow.clone()
    with torch.no_grad():
        out, pose = vo([None, None, intr, f2, seg], only_pose=True)
        assert out is None and torch.equal(f2, f)
        assert torch.equal(pose, vo.flowPoseNet(x))


# ---------------------------------------------------------------------------------------
# preprocessing
# ---------------------------------------------------------------------------------------
def test_intrinsics_layer_worked_example():
    img = np.zeros((480, 640, 3), np.uint8)
    t = pp.load_pair(img, img, 448, 640, 320.0, 320.0, 320.0, 240.0)
    L = t["intrinsic"][0].numpy()
    assert L.shape == (2, 112, 160) and t["img1"].shape == (1, 3, 448, 640)
    i, j = np.meshgrid(np.arange(112), np.arange(160), indexing="ij")
    assert np.abs(L[0] - (4 * j - 318) / 320).max() < 1e-6
    assert np.abs(L[1] - (4 * i - 222) / 320).max() < 1e-6
    assert np.allclose(L[:, 0, 0], [-0.99375, -0.69375]) and np.allclose(L[:, -1, -1], [0.99375, 0.69375])
    raw = pp.make_intrinsics_layer(640, 480, 320.0, 320.0, 320.0, 240.0)
    assert raw.dtype == np.float32 and raw.shape == (480, 640, 2)
    # x1/4: mean of the central 2x2 of each 4x4 cell (rows 4i+1..4i+2, after crop y1=16)
    cropped = raw[16:464]
    blk = 0.25 * (cropped[1::4, 1::4] + cropped[1::4, 2::4] + cropped[2::4, 1::4] + cropped[2::4, 2::4])
    assert np.abs(blk.transpose(2, 0, 1) - L).max() < 1e-6


def test_image_tensor_bgr_div255():
    rng = np.random.RandomState(0)
    a = rng.randint(0, 256, (480, 640, 3)).astype(np.uint8)
    t = pp.load_pair(a, a, 448, 640, 320.0, 320.0, 320.0, 240.0)["img1"][0]
    ref = a[16:464].astype(np.float32).transpose(2, 0, 1) / np.float32(255.0)
    assert np.array_equal(t.numpy(), ref)


def test_cv_resize_float():
    rng = np.random.RandomState(1)
    a = rng.randn(37, 53, 2).astype(np.float32)
    # upscale, compare to an independent per-pixel implementation of Appendix A
    out = pp.cv_resize_linear(a, (71, 50))
    for (dy, dx) in ((0, 0), (49, 70), (17, 33), (0, 70), (49, 0)):
        fy = np.float32((dy + 0.5) * (37 / 50) - 0.5)
        fx = np.float32((dx + 0.5) * (53 / 71) - 0.5)
        sy, sx = int(np.floor(fy)), int(np.floor(fx))
        ay, ax = np.float32(fy - sy), np.float32(fx - sx)
        if sx < 0:
            sx, ax = 0, np.float32(0)
        if sx >= 52:
            sx, ax = 52, np.float32(0)
        r0, r1 = min(max(sy, 0), 36), min(max(sy + 1, 0), 36)
        h0 = a[r0, sx] * (1 - ax) + a[r0, min(sx + 1, 52)] * ax
        h1 = a[r1, sx] * (1 - ax) + a[r1, min(sx + 1, 52)] * ax
        assert np.allclose(out[dy, dx], h0 * (1 - ay) + h1 * ay, atol=1e-6)


def test_postprocess_mask_fractional():
    raw = np.zeros((480, 640))
    raw[101:203, 50:151] = 1.0
    m = pp.postprocess_raw_mask(raw, 448, 640)
    assert m.shape == (1, 1, 112, 160)
    vals = set(np.unique(m.numpy()).tolist())
    assert vals <= {0.0, 0.25, 0.5, 0.75, 1.0} and 0.5 in vals, vals


def test_cow_mask():
    m = pp.cow_mask(112, 160, np.random.RandomState(0))
    assert m.shape == (112, 160) and set(np.unique(m)) <= {0.0, 1.0}
    assert 0.2 < m.mean() < 0.7


# ---------------------------------------------------------------------------------------
# safetensors
# ---------------------------------------------------------------------------------------
def test_safetensors_roundtrip():
    tensors = {
        "a": torch.arange(12, dtype=torch.float32).reshape(3, 4),
        "b.int64": np.array([-1, 2, 3], dtype=np.int64),
        "c": np.float32(2.5),
        "d": np.array([[1, 2]], dtype=np.uint8),
        "e": torch.ones(2, 1, dtype=torch.float64),
        "f": np.zeros((0, 3), dtype=np.int32),
    }
    data = st.serialize(tensors, {"k": "v"})
    n = int.from_bytes(data[:8], "little")
    assert (8 + n) % 8 == 0
    hdr = data[8:8 + n].decode()
    assert hdr.startswith('{"__metadata__":{"k":"v"}') and hdr.rstrip(" ").endswith("}")
    assert hdr.index('"a"') < hdr.index('"b.int64"') < hdr.index('"c"')
    back, md = st.deserialize(data)
    assert md == {"k": "v"}
    assert list(back) == list(tensors)
    for k, v in tensors.items():
        v = v.numpy() if isinstance(v, torch.Tensor) else np.asarray(v)
        assert back[k].dtype == v.dtype and back[k].shape == v.shape and np.array_equal(back[k], v), k
    # raw data check: float32 little endian, contiguous, first tensor at offset 0
    assert data[8 + n: 8 + n + 8] == np.array([0, 1], "<f4").tobytes()


# ---------------------------------------------------------------------------------------
# fixture directory verification (optional)
# ---------------------------------------------------------------------------------------
def check_fixture_dir(d):
    import json
    import make_network_fixtures as mk
    fx = json.load(open(os.path.join(d, "fixture.json")))
    H, W = fx["network_input_hw"]
    h_raw, w_raw = fx["raw_frame_hw"]
    ki = fx["intrinsics_raw"]
    # every weight file yields the same state dict
    sd_pwc = st.load_torch(os.path.join(d, "flownet.safetensors"))
    sd_pose = st.load_torch(os.path.join(d, "posenet.safetensors"))
    sd_vo = st.load_torch(os.path.join(d, "vonet.safetensors"))
    assert list(sd_pwc) == pwc_ref.spec_key_list() and list(sd_pose) == pose_ref.spec_key_list()
    assert not zipfile.is_zipfile(os.path.join(d, "flownet.pkl"))
    assert zipfile.is_zipfile(os.path.join(d, "posenet.pkl"))
    pk_pwc = torch.load(os.path.join(d, "flownet.pkl"))
    pk_pose = torch.load(os.path.join(d, "posenet.pkl"))
    assert list(pk_pose) == ["module." + k for k in sd_pose]
    for k in sd_pwc:
        assert torch.equal(sd_pwc[k], pk_pwc[k]) and torch.equal(sd_pwc[k], sd_vo["flowNet." + k])
    for k in sd_pose:
        assert torch.equal(sd_pose[k], pk_pose["module." + k])
        assert torch.equal(sd_pose[k], sd_vo["flowPoseNet." + k])
    vo = pose_ref.VONet().eval()
    vo.load_state_dict(sd_vo, strict=True)
    # recompute from the PNGs
    i1 = mk.read_png_bgr(os.path.join(d, "frames", "000000.png"))
    i2 = mk.read_png_bgr(os.path.join(d, "frames", "000001.png"))
    assert i1.shape == (h_raw, w_raw, 3)
    s = pp.load_pair(i1, i2, H, W, ki["fx"], ki["fy"], ki["cx"], ki["cy"])
    ip = st.load_torch(os.path.join(d, "intermediates_pwc.safetensors"))
    iq = st.load_torch(os.path.join(d, "intermediates_pose.safetensors"))
    with torch.no_grad():
        x = torch.cat((s["img1"], s["img2"]), 1)
        flow, inter = vo.flowNet(x, return_intermediates=True, full="dense_2" in ip)
        for k, v in inter.items():
            assert torch.equal(v, ip[k]), k
        assert torch.equal(s["intrinsic"], iq["intrinsic"])
        motion, pi = pose_ref.pose_forward_with_intermediates(vo.flowPoseNet, flow, iq["segmask"],
                                                              s["intrinsic"])
        for k, v in pi.items():
            assert torch.equal(v, iq[k]), k
    assert np.allclose(fx["motion"], motion[0].tolist(), rtol=0, atol=0)
    return fx


def main(argv):
    tests = [(n, f) for n, f in sorted(globals().items()) if n.startswith("test_") and callable(f)]
    return run_checks(tests, argv, check_fixture_dir)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
