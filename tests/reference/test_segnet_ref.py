#!/usr/bin/python3
"""Self-checks of the SegNet forward_VCN reference model (segnet_ref.py) against
/work/shared/spec/segnet.md (sections 1-5, 7, 8).

Run:  OMP_NUM_THREADS=1 /usr/bin/python3 tests/reference/test_segnet_ref.py [-k SUBSTR]
(pytest is not installed for /usr/bin/python3; the file is also pytest-compatible.)
The whole-network checks run at 256x320: the reference's eval-mode correlation loop
needs level-6 maps of at least 4x4 (H, W >= 256), smaller inputs crash it.
"""

import math
import os
import sys
import tempfile
from collections import OrderedDict

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import segnet_ref as sr  # noqa: E402
from selfcheck import run_checks  # noqa: E402

torch.set_num_threads(1)

SMALL_RAW = (208, 264)       # -> 256 x 320 by the 1.2 / ceil64 size rule
SMALL_SEG = (256, 320)
MEAN_L = sr.rigidmask_mean_rows([[0.41, 0.40, 0.38], [0.39, 0.42, 0.37]])
MEAN_R = sr.rigidmask_mean_rows([[0.40, 0.41, 0.39]])   # different row count on purpose

_CACHE = {}


def _net(exp_unc=True):
    key = ("net", exp_unc)
    if key not in _CACHE:
        _CACHE[key] = sr.random_weights(sr.SegNetVCN(exp_unc), 0)
    return _CACHE[key]


def _frames():
    if "frames" not in _CACHE:
        from make_network_fixtures import make_frames
        _CACHE["frames"] = make_frames(SMALL_RAW[0], SMALL_RAW[1], 0)[:2]
    return _CACHE["frames"]


def _small_input():
    if "input" not in _CACHE:
        a, b = _frames()
        _CACHE["input"] = sr.prepare_input(a, b, MEAN_L, MEAN_R)[0]
    return _CACHE["input"]


def _small_forward():
    """(hooked conv MACs, outputs, taps) of one forward_vcn of the sf model at 256x320."""
    if "forward" not in _CACHE:
        taps = sr.Taps()
        macs, out = sr.hook_conv_macs(_net(True), _small_input(), taps)
        _CACHE["forward"] = (macs, out, taps)
    return _CACHE["forward"]


# ---------------------------------------------------------------------------------------
# §7: keys, aliases, parameter counts
# ---------------------------------------------------------------------------------------
def _bn(p, c):
    return OrderedDict([(p + ".weight", (c,)), (p + ".bias", (c,)),
                        (p + ".running_mean", (c,)), (p + ".running_var", (c,)),
                        (p + ".num_batches_tracked", ())])


def _conv(p, ci, co, k, bias=True):
    d = OrderedDict([(p + ".weight", (co, ci, k, k))])
    if bias:
        d[p + ".bias"] = (co,)
    return d


def _cbr(p, ci, co, k):
    return OrderedDict(list(_conv(p + ".cbr_unit.0", ci, co, k, False).items())
                       + list(_bn(p + ".cbr_unit.1", co).items()))


def _cb(p, ci, co, k):
    return OrderedDict(list(_conv(p + ".cb_unit.0", ci, co, k, False).items())
                       + list(_bn(p + ".cb_unit.1", co).items()))


def _rb(p, ci, co, s):
    d = OrderedDict(_cbr(p + ".convbnrelu1", ci, co, 3))
    d.update(_cb(p + ".convbn2", co, co, 3))
    if s != 1 or ci != co:
        d.update(_conv(p + ".downsample.0", ci, co, 1, False))
        d.update(_bn(p + ".downsample.1", co))
    return d


def _vc(p, ci, co):
    d = _conv(p + ".0", ci, co, 3)
    d.update(_bn(p + ".1", co))
    return d


def _pp(p):
    d = OrderedDict()
    for i in range(3):
        d.update(_cbr("%s.path_module_list.%d" % (p, i), 128, 128, 1))
    return d


def _sep(p, c):
    d = OrderedDict([(p + ".conv1.0.weight", (c, c, 1, 3, 3))])
    d.update(_bn(p + ".conv1.1", c))
    d[p + ".conv2.0.weight"] = (c, c, 3, 3, 1)
    d.update(_bn(p + ".conv2.1", c))
    return d


def _bfmodule(p, ci, co, feat):
    """§7.6 bfmodule / bfmodule_feat table."""
    d = OrderedDict(_cbr(p + ".proj", ci, 64, 1))
    for name, a, b in (("res_block3", 64, 64), ("res_block5", 64, 64), ("res_block6", 64, 64),
                       ("res_block7", 64, 128)):
        d.update(_rb("%s.%s.0" % (p, name), a, b, 2))
    d.update(_pp(p + ".pyramid_pooling"))
    for name, a, b in (("upconv6", 128, 64), ("upconv5", 64, 32), ("upconv4", 64, 32),
                       ("upconv3", 64, 32), ("iconv5", 128, 64), ("iconv4", 96, 64),
                       ("iconv3", 96, 64)):
        d.update(_cbr(p + "." + name, a, b, 3))
    if feat:
        d.update(_cbr(p + ".iconv2", 96, 64, 3))
        d.update(_conv(p + ".proj2", 64, co, 3))
    else:
        d.update(_cbr(p + ".iconv2.0", 96, 64, 3))
        d.update(_conv(p + ".iconv2.1", 64, co, 3))
    d.update(_conv(p + ".proj6", 128, co, 3))
    for k in (5, 4, 3):
        d.update(_conv("%s.proj%d" % (p, k), 64, co, 3))
    return d


def spec_canonical_keys(exp_unc):
    """Canonical key -> shape from the tables of §7.2-§7.6 (independent of the modules)."""
    d = OrderedDict()
    ps = "pspnet."
    for name, a, b in (("convbnrelu1_1", 3, 16), ("convbnrelu1_2", 16, 16),
                       ("convbnrelu1_3", 16, 32)):
        d.update(_cbr(ps + name, a, b, 3))
    for name, a, b in (("res_block3.0", 32, 64), ("res_block5.0", 64, 128),
                       ("res_block6.0", 128, 128), ("res_block7.0", 128, 128)):
        d.update(_rb(ps + name, a, b, 2))
    d.update(_pp(ps + "pyramid_pooling"))
    for name, a, b in (("upconv6.1", 128, 64), ("iconv5", 192, 128), ("upconv5.1", 128, 64),
                       ("iconv4", 192, 128), ("upconv4.1", 128, 64), ("iconv3", 128, 64),
                       ("upconv3.1", 64, 32), ("iconv2", 64, 64)):
        d.update(_cbr(ps + name, a, b, 3))
    for f, ca, cb, full in (("f6", 128, 16, False), ("f5", 128, 16, False),
                            ("f4", 128, 16, False), ("f3", 64, 16, False), ("f2", 64, 12, True)):
        d[f + ".proj.0.conv1.weight"] = (cb, ca, 1, 1, 1)
        d.update(_bn(f + ".proj.0.bn", cb))
        for blk in ("conva1", "conva2", "convb3", "convb2", "convb1"):
            d.update(_sep("%s.%s.conv1" % (f, blk), cb))
            d.update(_sep("%s.%s.conv2" % (f, blk), cb))
        for blk in ("conva1", "conva2"):
            ds = "%s.%s.downsample" % (f, blk)
            if full:
                for c in ("conv1", "conv2"):
                    d["%s.%s.0.weight" % (ds, c)] = (cb, cb, 1, 1, 1)
                    d.update(_bn("%s.%s.1" % (ds, c), cb))
            else:
                d[ds + ".conv1.weight"] = (cb, cb, 1, 1, 1)
                d.update(_bn(ds + ".bn", cb))
    for p, c in (("p6", 16), ("p5", 16), ("p4", 16), ("p3", 16), ("p2", 12)):
        d.update(OrderedDict([(p + ".conv1.weight", (c, c, 1, 3, 3)), (p + ".conv1.bias", (c,)),
                              (p + ".conv2.weight", (c, c, 3, 3, 1)), (p + ".conv2.bias", (c,))]))
    for n, cin, kout in (("6", 192, 32), ("5", 256, 64), ("4", 320, 96), ("3", 320, 128),
                         ("2", 368, 152)):
        seq = [(cin, 128), (128, 128), (128, 128), (128, 96), (96, 64), (64, 32)]
        for k, (a, b) in enumerate(seq, start=1):
            d.update(_vc("dc%s_conv%d" % (n, k), a, b))
            d.update(_vc("dc%s_convo.%d" % (n, k - 1), a, b))
        d.update(_conv("dc%s_conv7" % n, 32, kout, 3))
        d.update(_conv("dc%s_convo.6" % n, 32, 1, 3))
    for name, a in (("f3d2v1", 64), ("f3d2v2", 1), ("f3d2v3", 1), ("f3d2v4", 1),
                    ("f3d2v5", 64), ("f3d2v6", 972), ("dcnetv1", 64), ("dcnetv2", 1),
                    ("dcnetv3", 1), ("dcnetv4", 1), ("dcnetv5", 972), ("dcnetv6", 4)):
        d.update(_vc(name, a, 32))
    d.update(_bfmodule("f3d2", 64, 1, False))
    d.update(_bfmodule("dcnet", 128, 2 if exp_unc else 1, False))
    for k in range(1, 11):
        d.update(_vc("fgnetv%d" % k, 3 if k >= 9 else 1, 16))
    d.update(_bfmodule("fgnet", 160, 7, True))
    return d


def spec_alias(key):
    """The other spellings of a canonical key (§7.1 alias table)."""
    out = []
    for L, n in enumerate("65432"):
        for fam, alias in (("f", "f_modules"), ("p", "p_modules")):
            if key.startswith("%s%s." % (fam, n)):
                out.append("%s.%d.%s" % (alias, L, key.split(".", 1)[1]))
        if key.startswith("dc%s_convo." % n):
            out.append("oor_modules.%d.%s" % (L, key.split(".", 1)[1]))
        elif key.startswith("dc%s_conv" % n):
            head, rest = key.split(".", 1)
            k = int(head[len("dc%s_conv" % n):]) - 1
            out += ["dc%s_conv.%d.%s" % (n, k, rest), "fuse_modules.%d.%d.%s" % (L, k, rest)]
    return out


def test_state_dict_keys_and_aliases():
    for exp_unc in (True, False):
        net = _net(exp_unc) if exp_unc else sr.SegNetVCN(False)
        sd = net.state_dict()
        want = spec_canonical_keys(exp_unc)
        can = sr.canonical_state(sd)
        assert set(can) == set(want), sorted(set(can) ^ set(want))[:10]
        for k, shp in want.items():
            assert tuple(can[k].shape) == shp, (k, tuple(can[k].shape), shp)
            assert can[k].dtype == (torch.int64 if k.endswith("num_batches_tracked")
                                    else torch.float32), k
        # §7.1: 2328 canonical / 3710 with aliases, of which 394 are det.* (omitted here)
        assert len(can) == 2328 - 394 and len(sd) == 3710 - 394, (len(can), len(sd))
        aliases = [k for k in sd if sr.is_alias_key(k)]
        expected = [a for k in can for a in spec_alias(k)]
        assert set(aliases) == set(expected) and len(aliases) == len(expected) == 3710 - 2328
        for k in can:
            for a in spec_alias(k):
                assert sd[a].data_ptr() == can[k].data_ptr(), (k, a)  # same storage
        assert not any(k.startswith(("det.", "midas.")) or "grid" in k or "flowx" in k
                       or "flowy" in k or ".upconv6.0." in k for k in sd)
    print("  %d canonical entries (= spec 2328 - 394 det), %d with aliases (3710 - 394); "
          "§7.2-7.6 shapes; aliases share storage" % (len(can), len(sd)))


SPEC_PARAMS = OrderedDict([
    ("pspnet", 1763184), ("f6", 49376), ("f5", 49376), ("f4", 49376), ("f3", 48352),
    ("f2", 27864), ("p6", 4640), ("p5", 4640), ("p4", 4640), ("p3", 4640), ("p2", 2616),
    ("dc6_conv", 711392), ("dc6_convo", 702433), ("dc5_conv", 794368), ("dc5_convo", 776161),
    ("dc4_conv", 877344), ("dc4_convo", 849889), ("dc3_conv", 886592), ("dc3_convo", 849889),
    ("dc2_conv", 948824), ("dc2_convo", 905185), ("f3d2", 891845), ("f3d2v2", 384),
    ("f3d2v3", 384), ("dcnetv1", 18528), ("dcnetv2", 384), ("dcnetv3", 384), ("dcnetv4", 384),
    ("fgnet", 918755), ("fgnetv1", 192), ("fgnetv8", 192), ("fgnetv9", 480),
    ("fgnetv10", 480)])
# §7.8 (det removed from the "unused" and "total" rows): sf / kitti
SPEC_TOTALS = {True: dict(dcnet=899402, used=9836515, dead=28840,
                          unused=23302106 - 19524982, total=33167461 - 19524982),
               False: dict(dcnet=895941, used=9835938, dead=25956,
                           unused=23302106 - 19524982, total=33164000 - 19524982)}


def test_param_counts():
    for exp_unc in (True, False):
        br = sr.param_breakdown(sr.SegNetVCN(exp_unc))
        for k, v in SPEC_PARAMS.items():
            assert br[k] == v, (k, br[k], v)
        for k, v in SPEC_TOTALS[exp_unc].items():
            assert br[k] == v, (exp_unc, k, br[k], v)
        unused = sum(br["dc%s_convo" % n] for n in "6543")
        assert unused == 3178372, unused
        assert br["f3d2v1"] + br["f3d2v4"] + br["f3d2v5"] + br["f3d2v6"] == 317472
        assert br["dcnetv5"] + br["dcnetv6"] == 281280
        assert br["bn_running_floats_used"] == 26904 and br["bn_counters_used"] == 267, br
        assert br["used"] + br["dead"] + br["unused"] == br["total"]
    print("  §7.3-7.6 module counts; used 9 836 515 / 9 835 938, dead 28 840 / 25 956, "
          "total w/o det %d / %d; BN floats 26 904" % (SPEC_TOTALS[True]["total"],
                                                       SPEC_TOTALS[False]["total"]))


# ---------------------------------------------------------------------------------------
# §2.1 pyramid pooling
# ---------------------------------------------------------------------------------------
def _bl_matrix(n, m):
    """1-D BL (§0.1) as an m x n matrix (float64)."""
    M = np.zeros((m, n))
    r = np.float32(n) / np.float32(m)
    for d in range(m):
        src = max(float(np.float32(r * np.float32(d + 0.5) - np.float32(0.5))), 0.0)
        i0 = int(src)
        i1 = i0 + 1 if i0 < n - 1 else i0
        lam = src - i0
        M[d, i0] += 1 - lam
        M[d, i1] += lam
    return M


def test_pyramid_pooling():
    assert sr.pyramid_pool_kernels(9, 12) == [(2, 3), (4, 6), (9, 12)]
    assert sr.pyramid_pool_kernels(8, 11) == [(2, 2), (4, 5), (8, 11)]
    pooled = [(9 // a, 12 // b) for a, b in sr.pyramid_pool_kernels(9, 12)]
    assert pooled == [(4, 4), (2, 2), (1, 1)]
    assert [(8 // a, 11 // b) for a, b in sr.pyramid_pool_kernels(8, 11)] == [(4, 5), (2, 2),
                                                                              (1, 1)]
    # numerics against a direct NumPy implementation of §2.1 (float64)
    pp = _net().pspnet.pyramid_pooling
    x = torch.randn(1, 128, 9, 12, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        y = pp(x)[0].double().numpy()
    xn = x[0].double().numpy()
    acc = xn.copy()
    for (kh, kw), path in zip(sr.pyramid_pool_kernels(9, 12), pp.path_module_list):
        ph, pw = 9 // kh, 12 // kw
        # floor-mode average pool: the bottom/right remainders are dropped (§9.8)
        a = xn[:, :ph * kh, :pw * kw].reshape(128, ph, kh, pw, kw).mean((2, 4))
        conv, bn = path.cbr_unit[0], path.cbr_unit[1]
        wt = conv.weight.detach()[:, :, 0, 0].double().numpy()
        a = np.einsum("oc,chw->ohw", wt, a)
        sc = (bn.weight / torch.sqrt(bn.running_var + 1e-5)).detach().double().numpy()
        a = (a - bn.running_mean.double().numpy()[:, None, None]) * sc[:, None, None] + \
            bn.bias.detach().double().numpy()[:, None, None]
        a = np.where(a > 0, a, 0.1 * a)
        up = np.einsum("ij,cjk,lk->cil", _bl_matrix(ph, 9), a, _bl_matrix(pw, 12))
        acc = acc + up / 3.0
    ref = acc / 2.0
    ref = np.where(ref > 0, ref, 0.1 * ref)
    err = np.abs(y - ref).max()
    assert err < 1e-5, err
    print("  §2.1 kernels for 9x12 and 8x11; module = NumPy formula (max err %.1e)" % err)


# ---------------------------------------------------------------------------------------
# §3.2 correlation and warp
# ---------------------------------------------------------------------------------------
def test_correlation_naive():
    g = torch.Generator().manual_seed(2)
    c1 = torch.randn(2, 3, 5, 6, generator=g)
    c2 = torch.randn(2, 3, 5, 6, generator=g)
    got = sr.correlation_volume(c1, c2)
    assert got.shape == (2, 3, 9, 9, 5, 6)
    a, b = c1.numpy(), c2.numpy()
    ref = np.zeros((2, 3, 9, 9, 5, 6), np.float32)
    for i in range(9):
        for j in range(9):
            for y in range(5):
                for x in range(6):
                    ty, tx = y + j - 4, x + i - 4  # i (u) = x offset, j (v) = y offset
                    if 0 <= ty < 5 and 0 <= tx < 6:
                        ref[:, :, i, j, y, x] = a[:, :, y, x] * b[:, :, ty, tx]
    ref = np.where(ref > 0, ref, np.float32(0.1) * ref)
    assert np.array_equal(got.numpy(), ref), np.abs(got.numpy() - ref).max()
    # axis convention: a single bright pixel in image 2 one column right of (2, 2)
    one = torch.ones(1, 1, 5, 6)
    warp = torch.zeros(1, 1, 5, 6)
    warp[0, 0, 2, 3] = 1.0
    cost = sr.correlation_volume(one, warp)[0, 0]
    assert float(cost[5, 4, 2, 2]) == 1.0 and float(cost[4, 5, 2, 2]) == 0.0
    ii, jj, yy, xx = np.meshgrid(*(np.arange(n) for n in cost.shape), indexing="ij")
    hit = (yy + jj - 4 == 2) & (xx + ii - 4 == 3)
    assert np.array_equal(cost.numpy(), hit.astype(np.float32))
    # maps smaller than the search radius (the reference's loop crashes there): zeros
    tiny = sr.correlation_volume(torch.ones(1, 1, 3, 4), torch.ones(1, 1, 3, 4))
    assert float(tiny[0, 0, 8, 8].abs().sum()) == 0 and float(tiny[0, 0, 4, 4].sum()) == 12
    print("  = naive loop of §3.2.3 (bit-exact, LReLU incl.); u = x offset, v = y offset")


def test_warp_mask_quirk():
    g = torch.Generator().manual_seed(3)
    x = torch.randn(1, 4, 5, 7, generator=g)
    out, mask = sr.warp_features(x, torch.zeros(1, 2, 5, 7))
    m = mask[0, 0]
    assert float(m[1:-1, 1:-1].min()) == 1.0
    ring = torch.ones(5, 7, dtype=torch.bool)
    ring[1:-1, 1:-1] = False
    assert float(m[ring].abs().max()) == 0.0 and float(out[0][:, ring].abs().max()) == 0.0
    assert torch.allclose(out[0, :, 1:-1, 1:-1], x[0, :, 1:-1, 1:-1], atol=1e-6)
    # fractional flow: bilinear between the 4 neighbours (align_corners=True pixel grid)
    flow = torch.zeros(1, 2, 5, 7)
    flow[0, 0, 2, 3], flow[0, 1, 2, 3] = 0.25, -0.5
    out, mask = sr.warp_features(x, flow)
    xn = x[0].double()
    want = (0.5 * (0.75 * xn[:, 1, 3] + 0.25 * xn[:, 1, 4])
            + 0.5 * (0.75 * xn[:, 2, 3] + 0.25 * xn[:, 2, 4]))
    assert torch.allclose(out[0, :, 2, 3].double(), want, atol=1e-6)
    # a sample beyond the border is dropped even though grid_sample would blend it in
    flow[0, 0, 2, 3] = 2.6  # x = 5.6 < 6: inside; 3.1 -> x = 6.1: outside
    assert float(sr.warp_features(x, flow)[1][0, 0, 2, 3]) == 1.0
    flow[0, 0, 2, 3] = 3.1
    assert float(sr.warp_features(x, flow)[1][0, 0, 2, 3]) == 0.0
    print("  zero flow zeroes the outer ring (strict |g| < 1); bilinear interior sample")


# ---------------------------------------------------------------------------------------
# §3.5 flow_reg
# ---------------------------------------------------------------------------------------
def _np_flow_reg(s):
    """Direct NumPy (float64) implementation of §3.5 for scores s [u,v,h,w]."""
    u, v, h, w = s.shape
    flow = np.zeros((2, h, w))
    ent = np.zeros((2, h, w))
    idx = np.zeros((h, w), np.int64)

    def entropy(p):
        return float((-p * np.log(np.clip(p, 1e-9, 1.0))).sum())

    for y in range(h):
        for x in range(w):
            sc = s[:, :, y, x].astype(np.float64)
            k = int(np.argmax(sc.reshape(-1)))  # first maximum = lowest flat index
            a0, b0 = divmod(k, v)
            keep = np.zeros((u, v), bool)
            keep[max(0, a0 - 3):a0 + 4, max(0, b0 - 3):b0 + 4] = True
            e = np.where(keep, np.exp(sc - sc[keep].max()), 0.0)
            p = e / e.sum()
            aa, bb = np.meshgrid(np.arange(u) - 4.0, np.arange(v) - 4.0, indexing="ij")
            flow[:, y, x] = (p * aa).sum(), (p * bb).sum()
            pg = np.exp(sc - sc.max())
            pg /= pg.sum()
            ent[:, y, x] = entropy(p) / math.log(49), entropy(pg) / math.log(81)
            idx[y, x] = k
    return flow, ent, idx


def test_flow_reg_numpy():
    g = torch.Generator().manual_seed(4)
    s = 3.0 * torch.randn(3, 9, 9, 4, 5, generator=g)
    s[0, :, :, 0, 0] = torch.round(s[0, :, :, 0, 0])
    s[0, 1, 1, 0, 0] = s[0, 7, 7, 0, 0] = 20.0      # tie: flat 10 beats flat 70
    s[1, :, :, 1, 2] = 0.0
    s[1, 8, 0, 1, 2] = 4.0                            # corner argmax: window 4x4 only
    s[2, :, :, 3, 4] = -torch.arange(81.0).view(9, 9) / 10  # argmax 0, clipped, 16 kept
    flow, ent, idx = sr.flow_reg(s, return_argmax=True)
    assert flow.shape == (3, 2, 4, 5) and ent.shape == (3, 2, 4, 5) and idx.shape == (3, 4, 5)
    worst = 0.0
    for n in range(3):
        rf, re, ri = _np_flow_reg(s[n].numpy())
        assert np.array_equal(idx[n].numpy(), ri), n
        worst = max(worst, np.abs(flow[n].numpy() - rf).max(), np.abs(ent[n].numpy() - re).max())
    assert worst < 2e-6, worst
    assert int(idx[0, 0, 0]) == 10
    # the tie at flat 70 lies outside the window of flat 10: flow is near (-3, -3)
    assert float(flow[0, 0, 0, 0]) < -2.5 and float(flow[0, 1, 0, 0]) < -2.5
    # clipped window at (8, 0): 16 entries, local entropy still normalised by ln 49
    p_in = np.exp(np.array([4.0] + [0.0] * 15))
    p_in /= p_in.sum()
    want_local = float((-p_in * np.log(p_in)).sum() / math.log(49))
    assert abs(float(ent[1, 0, 1, 2]) - want_local) < 1e-6
    print("  = NumPy §3.5 (max err %.1e); tie -> lowest flat index; clipped window, ln 49"
          % worst)


# ---------------------------------------------------------------------------------------
# §4 affine expansion
# ---------------------------------------------------------------------------------------
def _np_affine(flow):
    """Per-pixel float32 NumPy implementation of §4 (zero padding, sequential sums)."""
    f32 = np.float32
    _, h, w = flow.shape
    pref = np.stack(np.meshgrid(np.arange(w, dtype=f32), np.arange(h, dtype=f32)))
    ptar = (pref + flow).astype(f32)
    pad_r = np.pad(pref, ((0, 0), (1, 1), (1, 1)))
    pad_t = np.pad(ptar, ((0, 0), (1, 1), (1, 1)))
    exp = np.zeros((h, w), f32)
    err = np.zeros((h, w), f32)
    for y in range(h):
        for x in range(w):
            P = [pad_r[:, y + ky, x + kx] - pref[:, y, x] for ky in range(3) for kx in range(3)]
            Q = [pad_t[:, y + ky, x + kx] - ptar[:, y, x] for ky in range(3) for kx in range(3)]

            def s(fn):
                acc = f32(fn(0))
                for k in range(1, 9):
                    acc = f32(acc + fn(k))
                return acc
            g00 = s(lambda k: P[k][0] * P[k][0])
            g01 = s(lambda k: P[k][0] * P[k][1])
            g11 = s(lambda k: P[k][1] * P[k][1])
            det = max(f32(g00 * g11 - g01 * g01), f32(1e-10))
            inv = [[g11 / det, -g01 / det], [-g01 / det, g00 / det]]
            m = [[s(lambda k: Q[k][r] * P[k][c]) for c in range(2)] for r in range(2)]
            A = [[f32(m[r][0] * inv[0][c] + m[r][1] * inv[1][c]) for c in range(2)]
                 for r in range(2)]

            def res(k):
                rx = f32(A[0][0] * P[k][0] + A[0][1] * P[k][1]) - Q[k][0]
                ry = f32(A[1][0] * P[k][0] + A[1][1] * P[k][1]) - Q[k][1]
                return np.sqrt(f32(rx * rx + ry * ry))
            e = f32(s(res) / f32(9.0))
            ex = np.sqrt(max(abs(f32(A[0][0] * A[1][1] - A[1][0] * A[0][1])), f32(1e-10)))
            ex = min(max(ex, f32(0.5)), f32(2.0))
            exp[y, x] = f32(1.0) if e > f32(0.1) else ex
            err[y, x] = e
    return exp, err


def test_affine_numpy():
    g = torch.Generator().manual_seed(5)
    h, w = 20, 26
    yy, xx = torch.meshgrid(torch.arange(h, dtype=torch.float32),
                            torch.arange(w, dtype=torch.float32), indexing="ij")
    flow = torch.stack((0.06 * (xx - 12) + 0.02 * (yy - 9), -0.03 * (xx - 12) + 0.05 * (yy - 9)))
    flow = (flow + 0.03 * torch.randn(2, h, w, generator=g))[None]
    flow[:, :, 5:10, 6:14] += torch.randn(1, 2, 5, 8, generator=g)   # a non-affine patch
    exp, err = sr.affine_expansion(flow)
    rexp, rerr = _np_affine(flow[0].numpy())
    e_exp = np.abs(exp[0, 0].numpy() - rexp)
    e_err = np.abs(err[0, 0].numpy() - rerr) / np.maximum(rerr, 1e-3)
    assert e_exp.max() < 1e-6 and e_err.max() < 1e-6, (e_exp.max(), e_err.max())
    exact = float(np.mean(exp[0, 0].numpy() == rexp))
    reset = exp[0, 0] == 1.0
    assert 0.1 < float(reset.float().mean()) < 0.9  # both branches of the Error switch
    # pure zoom: exp = 1 + s at interior pixels, reset at most of the top row / left column
    s = 0.05
    zoom = s * torch.stack((xx - 12.3, yy - 9.7))[None]
    ze, zr = sr.affine_expansion(zoom)
    inner = ze[0, 0, 1:-1, 1:-1]
    assert torch.allclose(inner, torch.full_like(inner, 1 + s), atol=1e-5)
    # the zero-padded border neighbours (points (0,0)) spoil the fit on the outer ring
    ring = torch.cat((ze[0, 0, 0], ze[0, 0, -1], ze[0, 0, :, 0], ze[0, 0, :, -1]))
    assert float((ring - (1 + s)).abs().min()) > 1e-3
    zn_exp, zn_err = _np_affine(zoom[0].numpy())
    assert np.abs(ze[0, 0].numpy() - zn_exp).max() < 1e-6
    assert np.abs(zr[0, 0].numpy() - zn_err).max() < 1e-5
    print("  = per-pixel NumPy float32 fit (%.0f%% bit-exact, max err %.1e); zoom 1.05 "
          "inside, zero-padding border differs" % (100 * exact, e_exp.max()))


# ---------------------------------------------------------------------------------------
# §8 MACs
# ---------------------------------------------------------------------------------------
SPEC_GMAC = OrderedDict([
    ("pspnet", 9.917), ("L0.corr", 0.001), ("L0.fp", 0.207), ("L0.fusion", 0.077),
    ("L1.corr", 0.004), ("L1.fp", 0.830), ("L1.fusion", 0.342),
    ("L2.corr", 0.018), ("L2.fp", 3.320), ("L2.fusion", 1.513),
    ("L3.corr", 0.036), ("L3.fp", 12.705), ("L3.fusion", 6.115),
    ("L4.corr", 0.143), ("L4.fp", 21.955), ("L4.fusion", 26.181), ("L4.oor", 24.979),
    ("expansion", 3.615), ("depth_change", 4.262), ("forward_vcn", 116.2),
    ("segmentation", 3.092), ("dead", 0.046),
    ("L3.f.proj", 0.573), ("L3.f.conva1", 1.637), ("L3.f.conva2", 0.589),
    ("L3.f.convb3", 0.573), ("L3.f.convb2", 1.593), ("L3.f.convb1", 5.160), ("L3.p", 2.580),
    ("L4.f.proj", 1.720), ("L4.f.conva1", 1.692), ("L4.f.conva2", 0.152),
    ("L4.f.convb3", 0.081), ("L4.f.convb2", 0.896), ("L4.f.convb1", 11.610), ("L4.p", 5.805)])
SPEC_GMAC_PER_IMAGE = OrderedDict([("pspnet.stem", 0.81), ("pspnet.res", 0.96),
                                   ("pspnet.decoder", 3.19), ("pspnet.iconv2", 1.02)])


def _digits(v):
    s = ("%r" % v)
    return len(s.split(".")[1]) if "." in s else 0


def test_macs_576x768():
    net = _net()
    per = sr.conv_macs(net, 576, 768)
    for table, scale in ((SPEC_GMAC, 1.0), (SPEC_GMAC_PER_IMAGE, 0.5)):
        for k, want in table.items():
            got = per[k] * scale / 1e9
            tol = max(0.005 * want, 0.5 * 10 ** -_digits(want))
            assert abs(got - want) <= tol, (k, got, want)
    # analytic walk == forward hooks at 256x320 (correlation is no conv; dead not run)
    macs, _, _ = _small_forward()
    small = sr.conv_macs(net, *SMALL_SEG)
    corr = sum(v for k, v in small.items() if k.endswith(".corr"))
    assert macs == small["forward_vcn"] - corr, (macs, small["forward_vcn"] - corr)
    print("  forward_VCN %.2f GMAC, %d table rows within 0.5%%; analytic == hooks at 256x320"
          % (per["forward_vcn"] / 1e9, len(SPEC_GMAC) + len(SPEC_GMAC_PER_IMAGE)))


# ---------------------------------------------------------------------------------------
# whole network, stage API, checkpoint, input
# ---------------------------------------------------------------------------------------
def test_forward_small():
    _, (flow2, oor2, dchange2, dc_unc), taps = _small_forward()
    H, W = SMALL_SEG
    assert flow2.shape == (1, 2, H // 4, W // 4) and oor2.shape == (1, H // 4, W // 4)
    assert dchange2.shape == (1, 1, H, W) and dc_unc.shape == (1, H, W)
    for k, v in taps.items():
        if v.is_floating_point():
            assert torch.isfinite(v).all(), k
    assert float(flow2.std()) > 1.0, float(flow2.std())
    assert float(dc_unc.abs().max()) > 0
    for L in range(5):
        ent = taps["L%d.enthh" % L][:, 0]
        assert 0.2 < float(ent.mean()) < 0.9, (L, float(ent.mean()))  # neither flat nor one-hot
        assert int(torch.unique(taps["L%d.argmax" % L]).numel()) > 10, L
        if L > 0:
            m = float(taps["L%d.warp_mask" % L].mean())
            assert 0.5 < m < 1.0, (L, m)
    # consistency of the taps with the §3.2 / §5 formulas
    h4 = taps["L4.flowhh"].view(1, 12, 2, H // 4, W // 4) + taps["L4.up_flow"][:, None]
    assert torch.equal(taps["L4.flowh"][:, :24], h4.reshape(1, 24, H // 4, W // 4))
    assert torch.equal(taps["L4.flowh"][:, 24:], sr.bl(2 * taps["L3.flowh"], (H // 4, W // 4)))
    assert torch.equal(taps["flow2"], taps["L4.flow"]) and torch.equal(oor2, taps["L4.oor"])
    assert torch.equal(dchange2, sr.bl(taps["dchange2_low"], (H, W)))
    assert taps["L4.bf.out1"].shape[4:] == (H // 8, W // 8)
    assert taps["L4.bf.out2"].shape == (1, 12, 3, 3, H // 16, W // 16)
    assert taps["L3.bf.out2"].shape[4:] == (H // 8, W // 8)  # full=False keeps h, w
    # KITTI variant: single-output dcnet, dc_unc = 0
    kitti = sr.random_weights(sr.SegNetVCN(False), 0)
    with torch.no_grad():
        kout = kitti.forward_vcn(_small_input())
    assert float(kout[3].abs().max()) == 0 and kout[2].shape == (1, 1, H, W)
    assert torch.equal(kout[0], flow2)  # identical weights up to dcnet (same draw order)
    print("  256x320: shapes, finite, |flow2| std %.1f px, local entropies %s, KITTI dc_unc = 0"
          % (float(flow2.std()), " ".join("%.2f" % float(taps["L%d.enthh" % L][:, 0].mean())
                                          for L in range(5))))


def test_teacher_forcing_stages():
    net = _net()
    _, (flow2, oor2, dchange2, dc_unc), taps = _small_forward()
    H, W = SMALL_SEG
    bs = 1
    with torch.no_grad():
        feats = net.pspnet(_small_input())
        assert torch.equal(feats[4], taps["pspnet.conv2"])
        c = feats[4]
        flow, flowh, enth, oor = net.cost_matching(4, c[:bs], c[bs:], taps["L4.up_flow"],
                                                   taps["L3.flowh"], taps["L3.enth"])
        assert torch.equal(flow, taps["L4.flow"]) and torch.equal(oor, oor2)
        fh, eh = sr.flow_reg(taps["L4.cost_p"].reshape(12, 9, 9, H // 4, W // 4))
        assert torch.equal(fh, taps["L4.flowhh"]) and torch.equal(eh, taps["L4.enthh"])
        feat = net.butterfly(2, taps["L2.cost"])
        assert torch.equal(feat, taps["L2.feat"])
        assert torch.equal(net.p_filter(2, feat), taps["L2.cost_p"])
        fl, va = net.fuse(1, taps["L1.enth"], taps["L1.flowh"], feats[1][:bs])
        assert torch.equal(va, taps["L1.va"]) and torch.equal(fl, taps["L1.flow"])
        wp, mk = sr.warp_features(taps["L3.c2n"], taps["L3.up_flow"])
        assert torch.equal(wp, taps["L3.warp"]) and torch.equal(mk, taps["L3.warp_mask"])
        cost = sr.correlation_volume(taps["L0.c1n"], taps["L0.c2n"])
        assert torch.equal(cost, taps["L0.cost"])
        e2, r2 = sr.affine_expansion(flow2)
        assert torch.equal(e2, taps["exp2"]) and torch.equal(r2, taps["err2"])
        dch, pred2 = net.expansion_head(e2, r2)
        assert torch.equal(dch, taps["dchange2_exp"]) and torch.equal(pred2, taps["f3d2.pred2"])
        full, unc, dcneto = net.depth_change(feats[4][:bs], dch, e2, r2, (H, W))
        assert torch.equal(full, dchange2) and torch.equal(unc, dc_unc)
        assert torch.equal(dcneto, taps["dcneto"])
    only = sr.Taps(only=("L4.flow", "exp2"))
    with torch.no_grad():
        net.forward_vcn(_small_input(), only)
    assert sorted(only) == ["L4.flow", "L4.flowh", "L4.flowhh", "exp2"], sorted(only)
    print("  pspnet, cost_matching, flow_reg, butterfly, p_filter, fuse, warp, correlation, "
          "affine, expansion_head, depth_change reproduce the taps bit-exactly")


def test_checkpoint_roundtrip():
    net = _net()
    _, out, _ = _small_forward()
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "segnet-sf.pth")
        sr.save_checkpoint(net, path, MEAN_L, MEAN_R, iters=1234)
        ck = torch.load(path, map_location="cpu")
        assert ck["iters"] == 1234 and set(ck) == {"iters", "state_dict", "mean_L", "mean_R"}
        sd = ck["state_dict"]
        assert len(sd) == 3710 - 394 and all(k.startswith("module.") for k in sd)
        assert sd["module.f6.proj.0.conv1.weight"].data_ptr() == \
            sd["module.f_modules.0.proj.0.conv1.weight"].data_ptr()
        assert sd["module.dc2_conv3.0.weight"].data_ptr() == \
            sd["module.fuse_modules.4.2.0.weight"].data_ptr() == \
            sd["module.dc2_conv.2.0.weight"].data_ptr()
        ml = ck["mean_L"]
        assert isinstance(ml[0], list) and all(isinstance(r, np.ndarray) and r.dtype == np.float32
                                               for r in ml[1:])
        assert len(ck["mean_L"]) == 3 and len(ck["mean_R"]) == 2
        mean_l, mean_r = sr.checkpoint_means(path)
        assert mean_l.dtype == np.float64 and mean_l.shape == (3,)
        want_l = (np.array([0.33, 0.33, 0.33]) + np.float32([0.41, 0.40, 0.38]).astype(np.float64)
                  + np.float32([0.39, 0.42, 0.37]).astype(np.float64)) / 3
        assert np.allclose(mean_l, want_l, rtol=0, atol=1e-15), (mean_l, want_l)
        net2, ml2, mr2, missing = sr.load_checkpoint(path)
        assert not missing and net2.exp_unc and np.array_equal(ml2, mean_l)
        assert np.array_equal(mr2, mean_r)
        with torch.no_grad():
            out2 = net2.forward_vcn(_small_input())
        for a, b in zip(out, out2):
            assert torch.equal(a, b)
        kpath = os.path.join(d, "segnet-kitti.pth")
        sr.save_checkpoint(sr.SegNetVCN(False), kpath, MEAN_L, MEAN_R)
        assert "iters" not in torch.load(kpath)
        assert not sr.load_checkpoint(kpath)[0].exp_unc  # variant chosen by the file name
    print("  torch.save/load: %d 'module.' keys, aliases share storage, mixed mean rows, "
          "float64 means, identical outputs" % len(sd))


def test_prepare_input():
    for (h, w), want in (((480, 640), (576, 768)), ((448, 640), (576, 768)),
                         ((540, 960), (704, 1152)), ((370, 1226), (448, 1472)),
                         ((375, 1242), (512, 1536)), ((376, 1241), (512, 1536)),
                         (SMALL_RAW, SMALL_SEG)):
        assert sr.segnet_input_size(h, w) == want, (h, w, sr.segnet_input_size(h, w))
    a, b = _frames()
    imgLR, noaug = sr.prepare_input(a, b, MEAN_L, MEAN_R)
    H, W = SMALL_SEG
    assert imgLR.shape == (2, 3, H, W) and imgLR.dtype == torch.float32
    assert noaug.shape == (1, H, W, 3) and noaug.dtype == torch.float32
    ra = sr._resize_u8(a, W, H)
    rb = sr._resize_u8(b, W, H)
    ml, mr = np.asarray(MEAN_L).mean(0), np.asarray(MEAN_R).mean(0)
    for c in range(3):  # channel c of the network input = BGR channel 2 - c
        assert np.array_equal(imgLR[0, c].numpy(), (ra[:, :, 2 - c] / 255.0 - ml[c])
                              .astype(np.float32))
        assert np.array_equal(imgLR[1, c].numpy(), (rb[:, :, 2 - c] / 255.0 - mr[c])
                              .astype(np.float32))
    assert np.array_equal(noaug[0].numpy(), (ra / 255.0).astype(np.float32))
    note = "cv2 not importable, OpenCV emulation used"
    import importlib.util
    if importlib.util.find_spec("cv2") is not None:  # then _resize_u8 used OpenCV
        import preprocess_ref
        emu = preprocess_ref.cv_resize_linear(a, (W, H), u8_simd=True)
        assert np.array_equal(emu, ra)
        note = "cv2.resize == the preprocess_ref fallback"
    print("  §1.2 size rule (7 cases); RGB flip, /255 float64, mean rows averaged; " + note)


def test_random_weights():
    a = sr.random_weights(sr.SegNetVCN(True), 7).state_dict()
    b = sr.random_weights(sr.SegNetVCN(True), 7).state_dict()
    c = _net().state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    key = "pspnet.iconv2.cbr_unit.0.weight"
    assert not torch.equal(a[key], c[key])
    can = sr.canonical_state(a)
    rm = torch.cat([v for k, v in can.items() if k.endswith("running_mean")])
    rv = torch.cat([v for k, v in can.items() if k.endswith("running_var")])
    bw = torch.cat([v for k, v in can.items() if k.endswith(".weight") and v.dim() == 1])
    assert 0.08 < float(rm.std()) < 0.12 and 0.5 <= float(rv.min()) and float(rv.max()) <= 1.5
    assert 0.5 <= float(bw.min()) and float(bw.max()) <= 1.5
    for k, v in can.items():
        if k.endswith("weight") and v.dim() >= 4:
            assert float(v.abs().max()) > 0, k
    print("  deterministic per seed; BN mean std %.3f, var in [%.2f, %.2f]"
          % (float(rm.std()), float(rv.min()), float(rv.max())))


def main(argv):
    order = ("test_state_dict_keys_and_aliases", "test_param_counts", "test_pyramid_pooling",
             "test_correlation_naive", "test_warp_mask_quirk", "test_flow_reg_numpy",
             "test_affine_numpy", "test_macs_576x768", "test_forward_small",
             "test_teacher_forcing_stages", "test_checkpoint_roundtrip", "test_prepare_input",
             "test_random_weights")
    assert sorted(order) == sorted(n for n in globals() if n.startswith("test_"))
    return run_checks([(n, globals()[n]) for n in order], argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
