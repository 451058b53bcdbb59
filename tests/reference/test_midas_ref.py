#!/usr/bin/python3
"""Self-checks of the MiDaS v2.1 reference model (midas_ref.py) against
/work/shared/spec/midas.md and torchvision.

Run:  /usr/bin/python3 tests/reference/test_midas_ref.py [-k SUBSTR] [--fixture DIR]
(pytest is not installed for /usr/bin/python3; the file is also pytest-compatible.)
--fixture DIR additionally verifies a directory written by make_midas_fixtures.py
(reloads midas.pt, recomputes every intermediate from input.safetensors and compares
bit-exactly; run with the same thread count as the generator, default 1).
"""

import json
import os
import re
import sys
import time
import zipfile
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import midas_ref as mr  # noqa: E402
import safetensors_io as st  # noqa: E402
from selfcheck import run_checks  # noqa: E402

SPEC_DIR = os.environ.get("DYTANVO_SPEC_DIR", "/work/shared/spec")
torch.set_num_threads(1)

# midas.md section 5
SPEC_PARAMS = OrderedDict([("encoder", 86742336), ("layer_rn", 8847360),
                           ("refinenets", 9441280), ("refinenet4.resConfUnit1", 1180160),
                           ("head", 331969), ("total", 105362945),
                           ("bn_running_floats", 202880), ("bn_counters", 104)])
TV_TOTAL, TV_FC = 88791336, 2049000
# midas.md section 6, GMAC at 448x576 (rounded to the printed digits)
SPEC_GMAC = OrderedDict([("stem+layer1", 7.312), ("layer2", 11.230), ("layer3", 57.043),
                         ("layer4", 8.819), ("encoder", 84.404), ("layer1_rn", 9.513),
                         ("layer2_rn", 4.756), ("layer3_rn", 2.378), ("layer4_rn", 1.189),
                         ("refinenet4", 0.297), ("refinenet3", 2.378), ("refinenet2", 9.513),
                         ("refinenet1", 38.051), ("head.0", 19.03), ("head.2", 9.51),
                         ("head.4", 0.008), ("head", 28.546), ("decoder+head", 96.621),
                         ("total", 181.0)])

_NETS = {}


def _net():
    """MidasNet with random_midas_state(0) (shared by the checks; never modified)."""
    if "midas" not in _NETS:
        _NETS["midas"] = mr.random_midas_state(0)[0]
    return _NETS["midas"]


def _spec_sections():
    path = os.path.join(SPEC_DIR, "midas.md")
    if not os.path.isfile(path):
        return None
    secs, cur = {}, None
    for line in open(path, encoding="utf-8"):
        m = re.match(r"^## (\d+)\.", line)
        if m:
            cur = int(m.group(1))
            secs[cur] = []
        elif cur is not None:
            secs[cur].append(line.rstrip("\n"))
    return secs


def _cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _num(s):
    """'105 362 945' / '**86 742 336** (...)' / '≈ 181.0' -> first number (spaces = groups)."""
    m = re.search(r"(\d[\d ]*(?:\.\d+)?)", s.replace("\u2009", " "))
    return float(m.group(1).replace(" ", "")) if m else None


# ---------------------------------------------------------------------------------------
# (a) keys, shapes, counts
# ---------------------------------------------------------------------------------------
def test_state_dict_keys_and_counts():
    net = _net()
    sd = net.state_dict()
    params = list(net.named_parameters())
    assert len(sd) == 666, len(sd)
    assert len(params) == 354, len(params)
    assert sum(1 for k in sd if mr.is_bn_buffer(k)) == 312
    want = mr.spec_key_shapes()
    assert list(sd) == list(want), set(sd) ^ set(want)
    for k, shp in want.items():
        assert tuple(sd[k].shape) == shp, (k, tuple(sd[k].shape), shp)
        if k.endswith(".num_batches_tracked"):
            assert sd[k].dtype == torch.int64, k
        else:
            assert sd[k].dtype == torch.float32, k
    # parameters are exactly the non-buffer entries, in state-dict order
    assert [n for n, _ in params] == [k for k in sd if not mr.is_bn_buffer(k)]
    br = mr.param_breakdown(sd)
    assert br == SPEC_PARAMS, br
    assert sum(p.numel() for _, p in params) == 105362945
    # no fc, parameter-free indices hold nothing
    for k in sd:
        assert not re.match(r"pretrained\.layer1\.[23]\.|scratch\.output_conv\.[135]\.|.*\bfc\.",
                            k), k
    for r in (1, 2, 3, 4):
        fb = getattr(net.scratch, "refinenet%d" % r)
        assert isinstance(fb.resConfUnit1, mr.ResidualConvUnit)
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            assert m.eps == 1e-5 and not m.training
    print("  666 entries, 354 learnable, 312 BN buffers, %d parameters" % br["total"])


def test_keys_against_spec_tables():
    secs = _spec_sections()
    if secs is None:
        print("  (spec not found, skipped)")
        return
    sd = _net().state_dict()
    # --- section 4: literal rows, expanded placeholder rows, stage table, totals
    checked, ranges, stages = 0, None, []
    for line in secs[4]:
        if not line.startswith("| `"):
            continue
        cells = _cells(line)
        keys = re.findall(r"`([^`]+)`", cells[0])
        if len(cells) == 7 and re.fullmatch(r"\d+\.\.\d+", cells[1]):
            nblk = int(cells[1].split("..")[1]) + 1
            stages.append((keys[0], nblk) + tuple(int(v) for v in cells[2:]))
            continue
        shapes = re.findall(r"\[([0-9, ]+)\]", cells[1]) if len(cells) > 1 else []
        if not shapes or any(re.search(r"\b(S|B)\.", k) for k in keys):
            continue  # symbolic rows (S.B...) are covered by the stage table
        rr = re.findall(r"([A-Z]) \u2208 (\d+)\.\.(\d+)", cells[0])
        if rr:
            ranges = [(v, int(a), int(b)) for v, a, b in rr]
        full = []
        for k in keys:
            full.append(full[0].rsplit(".", 2)[0] + k if k.startswith(".") else k)
        for k, shp in zip(full, shapes):
            shp = tuple(int(v) for v in shp.split(","))
            cands = [k]
            if re.search(r"(?<=[a-z])[A-Z](?=\.)", k):
                assert ranges, k
                for var, a, b in ranges:
                    cands = [re.sub(r"(?<=[a-z])%s(?=\.)" % var, str(i), c)
                             for c in cands for i in range(a, b + 1)]
            for c in cands:
                assert c in sd, c
                assert tuple(sd[c].shape) == shp, (c, tuple(sd[c].shape), shp)
                checked += 1
    assert checked == 1 + 4 + 32 + 6, checked
    want_stages = [(p, n, planes, 4 * planes, 4 * planes) for p, n, planes, _ in mr.STAGES]
    assert [s[:5] for s in stages] == want_stages, stages
    cin = 64
    for (prefix, n, planes, width, cout, cin0, cin1) in stages:
        assert (cin0, cin1) == (cin, cout), prefix
        for b in range(n):
            p = "%s.%d." % (prefix, b)
            assert tuple(sd[p + "conv1.weight"].shape) == (width, cin0 if b == 0 else cin1, 1, 1)
            assert tuple(sd[p + "conv2.weight"].shape) == (width, width // 32, 3, 3)
            assert tuple(sd[p + "conv3.weight"].shape) == (cout, width, 1, 1)
            assert (p + "downsample.0.weight" in sd) == (b == 0)
        assert "%s.%d.conv1.weight" % (prefix, n) not in sd
        cin = cout
    tot = [l for l in secs[4] if l.startswith("Totals:")]
    m = re.search(r"(\d+) entries, (\d+) learnable", tot[0])
    assert (int(m.group(1)), int(m.group(2))) == (len(sd), 354)
    # --- section 5
    label = {"encoder": "encoder", "`scratch.layer*_rn`": "layer_rn",
             "refinenets": "refinenets", "head": "head", "**total**": "total"}
    br = mr.param_breakdown(sd)
    seen = 0
    for line in secs[5]:
        if not line.startswith("| ") or line.startswith("| part") or line.startswith("|---"):
            continue
        cells = _cells(line)
        key = next((v for k, v in label.items() if cells[0].startswith(k)), None)
        if key is None:
            continue
        assert int(_num(cells[1])) == br[key], (key, cells[1], br[key])
        seen += 1
        if key == "refinenets":
            m = re.search(r"of which `refinenet4\.resConfUnit1` \(unused\) ([\d ]+)", cells[1])
            assert int(m.group(1).replace(" ", "")) == br["refinenet4.resConfUnit1"]
        if key == "encoder":
            nums = [int(v.replace(" ", "")) for v in re.findall(r"\d{1,3}(?: \d{3})+", cells[1])]
            assert nums[:3] == [br["encoder"], TV_TOTAL, TV_FC], nums
    assert seen == 5, seen
    bn = [l for l in secs[5] if l.startswith("BN running statistics")][0]
    nums = [int(v.replace(" ", "")) for v in re.findall(r"\d{1,3}(?: \d{3})+|\d+", bn)]
    assert nums[:2] == [br["bn_running_floats"], br["bn_counters"]], nums
    print("  %d literal key/shape rows, %d stage rows, section-5 table match" % (
        checked, len(stages)))


# ---------------------------------------------------------------------------------------
# (b) encoder == torchvision ResNeXt-101 32x8d
# ---------------------------------------------------------------------------------------
def test_encoder_vs_torchvision():
    import torchvision
    torch.manual_seed(0)
    tv = torchvision.models.resnext101_32x8d(weights=None).eval()
    tsd = tv.state_dict()
    assert sum(v.numel() for k, v in tsd.items() if not mr.is_bn_buffer(k)) == TV_TOTAL
    assert tsd["fc.weight"].numel() + tsd["fc.bias"].numel() == TV_FC
    # non-trivial BN statistics (torchvision's init leaves identity BNs)
    g = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for name, m in tv.named_modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.normal_(0.0, 0.3, generator=g)
                m.running_var.uniform_(0.5, 2.0, generator=g)
                m.weight.uniform_(0.1, 0.3, generator=g) if name.endswith("bn3") else \
                    m.weight.uniform_(0.5, 1.5, generator=g)
                m.bias.normal_(0.0, 0.1, generator=g)
    mapped = OrderedDict()
    for k, v in tv.state_dict().items():
        mk = mr.torchvision_key_to_midas(k)
        if mk is None:
            assert k.startswith("fc."), k
            continue
        mapped[mk] = v
    net = mr.MidasNet().eval()
    nsd = net.state_dict()
    enc_keys = [k for k in nsd if k.startswith("pretrained.")]
    assert list(mapped) == enc_keys, set(mapped) ^ set(enc_keys)
    missing, unexpected = net.load_state_dict(mapped, strict=False)
    assert not unexpected and all(not k.startswith("pretrained.") for k in missing)
    x = torch.randn(1, 3, 64, 96, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        t = tv.maxpool(tv.relu(tv.bn1(tv.conv1(x))))
        ref = []
        for layer in (tv.layer1, tv.layer2, tv.layer3, tv.layer4):
            t = layer(t)
            ref.append(t)
        _, inter = net(x, return_intermediates=True)
    msg = []
    for i, r in enumerate(ref, start=1):
        o = inter["layer_%d" % i]
        assert o.shape == r.shape, (i, o.shape, r.shape)
        rel = float((o - r).abs().max() / r.abs().max())
        assert rel < 1e-4, (i, rel)
        msg.append("layer_%d %s rel %.1e" % (i, tuple(o.shape[1:]), rel))
    print("  " + "; ".join(msg))


# ---------------------------------------------------------------------------------------
# (c) MACs
# ---------------------------------------------------------------------------------------
def _hook_macs(net, h, w):
    per = {"total": 0}
    hooks = []

    def hook(mod, inp, out):
        per["total"] += out.shape[2] * out.shape[3] * mod.weight.numel()

    for m in net.modules():
        if isinstance(m, nn.Conv2d):
            hooks.append(m.register_forward_hook(hook))
    with torch.no_grad():
        net(torch.zeros(1, 3, h, w))
    for hk in hooks:
        hk.remove()
    return per["total"]


def test_macs_448x576():
    net = _net()
    total, per = mr.conv_macs(net, 448, 576)
    for k, want in SPEC_GMAC.items():
        got = per[k] / 1e9
        digits = 1 if k == "total" else (2 if k in ("head.0", "head.2") else 3)
        tol = max(1e-3 * want, 0.5 * 10 ** -digits)
        assert abs(got - want) <= tol, (k, got, want)
    assert abs(total / 1e9 - 181.0) <= 0.181, total
    assert total == per["total"]
    # the analytic walk equals a forward-hook count (small size; refinenet4.resConfUnit1
    # never runs, so it is not counted by either)
    for h, w in ((64, 96), (96, 64)):
        t_an, _ = mr.conv_macs(net, h, w)
        t_hk = _hook_macs(net, h, w)
        assert t_an == t_hk, (h, w, t_an, t_hk)
    # scaling by Wm / 576 (spec section 2)
    t608, _ = mr.conv_macs(net, 448, 608)
    assert abs(t608 / total - 608 / 576) < 1e-3
    # spec section 6: largest activations
    assert 128 * 448 * 576 == 33030144 and 256 * 224 * 288 == 16515072
    sec = _spec_sections()
    if sec is not None:
        rows = [l for l in sec[6] if l.startswith("| **total**")]
        assert rows and abs(_num(_cells(rows[0])[1]) - total / 1e9) < 0.05, rows
    print("  total %.3f GMAC (encoder %.3f, decoder+head %.3f); analytic == hooks" % (
        total / 1e9, per["encoder"] / 1e9, per["decoder+head"] / 1e9))


# ---------------------------------------------------------------------------------------
# (d) in-place ReLU quirk of the RCU; upstream in-place forward
# ---------------------------------------------------------------------------------------
def _upstream_rcu(u, x):
    """ResidualConvUnit.forward of midas/blocks.py with its in-place ReLU."""
    out = F.relu(x, inplace=True)  # rectifies x itself
    out = u.conv1(out)
    out = F.relu(out, inplace=True)
    out = u.conv2(out)
    return out + x


def _upstream_ffb(fb, *xs):
    output = xs[0]
    if len(xs) == 2:
        output += _upstream_rcu(fb.resConfUnit1, xs[1])
    output = _upstream_rcu(fb.resConfUnit2, output)
    return F.interpolate(output, scale_factor=2, mode="bilinear", align_corners=True)


def _upstream_forward(net, x):
    """MidasNet.forward of midas/midas_net.py, with the same in-place tensor mutations."""
    p, s = net.pretrained, net.scratch
    l1 = p.layer1(x)
    l2 = p.layer2(l1)
    l3 = p.layer3(l2)
    l4 = p.layer4(l3)
    r1, r2, r3, r4 = s.layer1_rn(l1), s.layer2_rn(l2), s.layer3_rn(l3), s.layer4_rn(l4)
    p4 = _upstream_ffb(s.refinenet4, r4)
    p3 = _upstream_ffb(s.refinenet3, p4, r3)
    p2 = _upstream_ffb(s.refinenet2, p3, r2)
    p1 = _upstream_ffb(s.refinenet1, p2, r1)
    return torch.squeeze(s.output_conv(p1), dim=1)


def test_rcu_inplace_relu_quirk():
    net = _net()
    u = net.scratch.refinenet4.resConfUnit2
    x = torch.randn(1, 256, 6, 7, generator=torch.Generator().manual_seed(3))
    assert float(x.min()) < 0
    with torch.no_grad():
        y = u(x)
        u.add_rectified = False
        try:
            y_plain = u(x)
        finally:
            u.add_rectified = True
        y_up = _upstream_rcu(u, x.clone())
        manual = u.conv2(F.relu(u.conv1(F.relu(x)))) + F.relu(x)
    assert torch.equal(y, y_up) and torch.equal(y, manual)
    d = (y - y_plain) - (F.relu(x) - x)
    assert float(d.abs().max()) < 1e-5, float(d.abs().max())
    assert float((y - y_plain).abs().max()) > 0.5
    # whole network: rcu_4_2 intermediate = formula on layer_4_rn; the "+ x" variant differs
    xin = torch.randn(1, 3, 64, 96, generator=torch.Generator().manual_seed(4))
    with torch.no_grad():
        out, inter = mr.midas_forward_with_intermediates(net, xin)
        r4 = inter["layer_4_rn"]
        assert float(r4.min()) < 0
        assert torch.equal(inter["rcu_4_2"], u.conv2(F.relu(u.conv1(F.relu(r4)))) + F.relu(r4))
        rcus = [m for m in net.modules() if isinstance(m, mr.ResidualConvUnit)]
        for m in rcus:
            m.add_rectified = False
        try:
            out_plain = net(xin)
        finally:
            for m in rcus:
                m.add_rectified = True
        out_up = _upstream_forward(net, xin.clone())
    assert torch.equal(out, out_up), float((out - out_up).abs().max())
    rel = float((out - out_plain).abs().max() / out.abs().max())
    assert rel > 1e-2, rel
    print("  single RCU: quirk - plain == ReLU(x) - x; network: upstream in-place forward "
          "bit-exact, '+ x' variant differs (max rel %.2f)" % rel)


# ---------------------------------------------------------------------------------------
# interpolation, shapes, random state
# ---------------------------------------------------------------------------------------
def _bl_axis(n, m, align_corners):
    d = np.arange(m, dtype=np.float64)
    if align_corners:
        src = d * ((n - 1) / (m - 1))
    else:
        src = np.maximum((d + 0.5) / 2.0 - 0.5, 0.0)  # scale factor exactly 2
    i0 = np.floor(src).astype(np.int64)
    i1 = np.minimum(i0 + 1, n - 1)
    lam = src - i0
    M = np.zeros((m, n))
    M[np.arange(m), i0] += 1 - lam
    M[np.arange(m), i1] += lam
    return M


def test_interpolations():
    x = torch.randn(1, 3, 5, 7, generator=torch.Generator().manual_seed(5))
    xn = x[0].double().numpy()
    for ac, fn in ((True, mr.blac_x2), (False, mr.Interpolate(2, "bilinear"))):
        y = fn(x)
        assert y.shape == (1, 3, 10, 14)
        My, Mx = _bl_axis(5, 10, ac), _bl_axis(7, 14, ac)
        ref = np.einsum("ij,cjk,lk->cil", My, xn, Mx)
        assert np.abs(y[0].double().numpy() - ref).max() < 1e-5, ac
    # the head really uses align_corners=False and the fusion blocks True
    assert not torch.allclose(mr.blac_x2(x), mr.Interpolate(2)(x))
    print("  BLac x2 (align_corners=True) and head Interpolate x2 (False) match the formulas")


def test_shapes_and_size_rule():
    net = _net()
    x = torch.randn(1, 3, 64, 96, generator=torch.Generator().manual_seed(6))
    y, inter = mr.midas_forward_with_intermediates(net, x)
    assert y.shape == (1, 64, 96)
    want = OrderedDict([
        ("layer_1", (256, 16, 24)), ("layer_2", (512, 8, 12)), ("layer_3", (1024, 4, 6)),
        ("layer_4", (2048, 2, 3)), ("layer_1_rn", (256, 16, 24)), ("layer_2_rn", (256, 8, 12)),
        ("layer_3_rn", (256, 4, 6)), ("layer_4_rn", (256, 2, 3)), ("rcu_4_2", (256, 2, 3)),
        ("path_4", (256, 4, 6)), ("path_3", (256, 8, 12)), ("path_2", (256, 16, 24)),
        ("path_1", (256, 32, 48)), ("head_0", (128, 32, 48)), ("head_1", (128, 64, 96)),
        ("head_2", (32, 64, 96)), ("out", (1, 64, 96))])
    assert list(inter) == list(want)
    for k, shp in want.items():
        assert tuple(inter[k].shape) == (1,) + shp, (k, tuple(inter[k].shape))
        assert inter[k].dtype == torch.float32
    assert torch.equal(inter["out"][:, 0], y)
    assert float(inter["head_2"].min()) >= 0 and float(y.min()) >= 0
    for bad in ((1, 3, 64, 80), (1, 3, 48, 96)):
        try:
            net(torch.zeros(bad))
        except ValueError:
            pass
        else:
            raise AssertionError("size %s accepted" % (bad,))
    print("  64x96 -> [1,64,96]; 17 intermediates with the documented shapes; "
          "non-multiples of 32 rejected")


def test_random_state_magnitudes_128x160():
    net = _net()
    _, sd2 = mr.random_midas_state(0, mr.MidasNet())
    for k, v in net.state_dict().items():
        assert torch.equal(v, sd2[k]), k
    del sd2
    sd = net.state_dict()
    bn = [k[:-len(".running_var")] for k in sd if k.endswith(".running_var")]
    for p in bn:
        assert float(sd[p + ".running_mean"].abs().max()) > 0.05, p
        rv = sd[p + ".running_var"]
        assert 0.5 <= float(rv.min()) and float(rv.max()) <= 2.0, p
    x = torch.randn(1, 3, 128, 160, generator=torch.Generator().manual_seed(7))
    y, inter = mr.midas_forward_with_intermediates(net, x)
    lo, hi = [], []
    for k, v in inter.items():
        assert torch.isfinite(v).all(), k
        am, mx = float(v.abs().mean()), float(v.abs().max())
        assert 1e-2 < am and mx < 1e3, (k, am, mx)
        lo.append(am)
        hi.append(mx)
    pos = float((y > 0).float().mean())
    assert 0.3 < pos < 1.0, pos  # not all zero, and the final ReLU clips some pixels
    print("  deterministic; mean|x| >= %.3f, max|x| <= %.1f over the intermediates; "
          "output %.3f..%.3f, %.1f%% > 0" % (min(lo), max(hi), float(y.min()), float(y.max()),
                                            100 * pos))


# ---------------------------------------------------------------------------------------
# fixture directory
# ---------------------------------------------------------------------------------------
def check_fixture_dir(d):
    fx = json.load(open(os.path.join(d, "fixture.json")))
    H, W = fx["size"]
    path = os.path.join(d, "midas.pt")
    assert zipfile.is_zipfile(path)
    sd = torch.load(path, map_location="cpu")
    want = mr.spec_key_shapes()
    assert list(sd) == list(want)
    for k, shp in want.items():
        assert tuple(sd[k].shape) == shp, k
    assert sd["pretrained.layer1.1.num_batches_tracked"].dtype == torch.int64
    net = mr.MidasNet().eval()
    net.load_state_dict(sd, strict=True)
    if "seed" in fx:
        _, rs = mr.random_midas_state(fx["seed"], mr.MidasNet())
        for k, v in rs.items():
            assert torch.equal(v, sd[k]), k
    assert mr.param_breakdown(sd)["total"] == fx["params"] == 105362945
    x = st.load_torch(os.path.join(d, "input.safetensors"))["input"]
    assert tuple(x.shape) == (1, 3, H, W) and x.dtype == torch.float32
    ref = st.load_torch(os.path.join(d, "intermediates_midas.safetensors"))
    y, inter = mr.midas_forward_with_intermediates(net, x)
    assert list(ref) == list(inter), (list(ref), list(inter))
    for k, v in inter.items():
        assert torch.equal(v, ref[k]), (k, float((v - ref[k]).abs().max()))
    assert abs(float(y.min()) - fx["out_min"]) == 0 and abs(float(y.max()) - fx["out_max"]) == 0
    return fx


def main(argv):
    order = ("test_state_dict_keys_and_counts", "test_keys_against_spec_tables",
             "test_encoder_vs_torchvision", "test_macs_448x576", "test_rcu_inplace_relu_quirk",
             "test_interpolations", "test_shapes_and_size_rule",
             "test_random_state_magnitudes_128x160")
    assert sorted(order) == sorted(n for n in globals() if n.startswith("test_"))
    return run_checks([(n, globals()[n]) for n in order], argv, check_fixture_dir)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
