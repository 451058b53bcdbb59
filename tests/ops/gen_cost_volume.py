"""Fixtures of the rigidmask cost-volume ops (segnet.md §3), written from the spec with the
reference's own tensor layout (b, C, u, v, h, w) and PyTorch's Conv3d / trilinear interpolation
on the views of §3.3, then stored displacement-major, (b, u, v, C, h, w), the layout of
runtime/ops/displacement_conv.h:
  correlation4d: §3.2 step 3 (per-channel products, LeakyReLU 0.1, zero outside the map) fused
      with a 1x1x1 projection + bias + activation (butterfly4D step 1);
  displacement_conv: Conv3d (k, k, 1) / stride (s, s, 1) on the (u, v, h*w) view;
  displacement_resize: trilinear (align_corners False) to (U', V', h*w), plus an addend;
  flow_regression: flow_reg of §3.5 (first-maximum argmax, 7x7 window, both entropies);
  l2_normalize: x / (||x|| + 1e-9) over channels.
Sizes include odd planes (no whole texels), planes of whole texels, the VCN's level shapes and
NaN/Inf."""
import math

import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

NAN, INF = float("nan"), float("inf")


def displacement_major(v):
    """(b, C, u, v, h, w) -> (b, u, v, C, h, w), contiguous."""
    return v.permute(0, 2, 3, 1, 4, 5).contiguous()


def correlation_volume(f1, f2, d):
    b, c, h, w = f1.shape
    k = 2 * d + 1
    cost = f1.new_zeros(b, c, k, k, h, w)
    for i in range(k):  # u: the x offset
        dx = i - d
        for j in range(k):  # v: the y offset
            dy = j - d
            y0, y1, x0, x1 = max(0, -dy), min(h, h - dy), max(0, -dx), min(w, w - dx)
            if y0 < y1 and x0 < x1:
                cost[:, :, i, j, y0:y1, x0:x1] = f1[:, :, y0:y1, x0:x1] * f2[:, :, y0 + dy:y1 + dy, x0 + dx:x1 + dx]
    return F.leaky_relu(cost, 0.1)


def activate(x, act):
    return F.relu(x) if act == "relu" else F.leaky_relu(x, 0.1) if act == "leaky" else x


def uv_conv(vol, weight, bias, stride, act):
    """Conv3d (k, k, 1) on the (b, C, u, v, h*w) view of a (b, C, u, v, h, w) volume."""
    b, c, u, v, h, w = vol.shape
    k = weight.shape[-1]
    y = F.conv3d(vol.reshape(b, c, u, v, h * w), weight.unsqueeze(-1), bias, stride=(stride, stride, 1),
                 padding=(k // 2, k // 2, 0))
    return activate(y, act).reshape(b, -1, y.shape[2], y.shape[3], h, w)


def correlation4d_case(writer, name, gen, n, c, h, w, d, cout, act="relu", bias=True, poison=False):
    f1 = torch.randn(n, c, h, w, generator=gen)
    f2 = torch.randn(n, c, h, w, generator=gen)
    if poison:
        f1[0, 1, 1, 2] = NAN
        f1[0, 0, 0, 0] = INF  # its products inside the map are +-Inf or NaN; outside they stay 0
        f2[n - 1, c - 1, h - 1, w - 1] = -INF
    weight = torch.randn(cout, c, generator=gen) / math.sqrt(c)
    b = torch.randn(cout, generator=gen) * 0.1 if bias else None
    cost = correlation_volume(f1, f2, d)
    y = uv_conv(cost, weight.view(cout, c, 1, 1), b, 1, act)
    tensors = {"f1": f1, "f2": f2, "weight": weight, "expected": displacement_major(y)}
    if bias:
        tensors["bias"] = b
    writer.add(name, {"d": d, "act": act}, tensors)


def displacement_conv_case(writer, name, gen, n, cin, cout, u, h, w, k, stride, act="relu", bias=True, poison=False):
    vol = torch.randn(n, cin, u, u, h, w, generator=gen)
    if poison:
        vol[0, 0, 4, 4, 1, 1] = NAN
        vol[n - 1, cin - 1, 0, 0, 0, 0] = INF
    weight = torch.randn(cout, cin, k, k, generator=gen) / math.sqrt(cin * k * k)
    b = torch.randn(cout, generator=gen) * 0.1 if bias else None
    y = uv_conv(vol, weight, b, stride, act)
    tensors = {"x": displacement_major(vol), "weight": weight, "expected": displacement_major(y)}
    if bias:
        tensors["bias"] = b
    writer.add(name, {"k": k, "stride": stride, "act": act}, tensors)


def displacement_resize_case(writer, name, gen, n, c, u, ou, h, w, add=True):
    vol = torch.randn(n, c, u, u, h, w, generator=gen)
    y = F.interpolate(vol.reshape(n, c, u, u, h * w), size=(ou, ou, h * w), mode="trilinear", align_corners=False)
    y = y.reshape(n, c, ou, ou, h, w)
    tensors = {"x": displacement_major(vol)}
    if add:
        addend = torch.randn(n, c, ou, ou, h, w, generator=gen)
        y = y + addend
        tensors["add"] = displacement_major(addend)
    tensors["expected"] = displacement_major(y)
    writer.add(name, {}, tensors)


def flow_reg(cost, d, r=3):
    """§3.5 on (R, K, K, h, w) scores: flow (R, 2, h, w) and entropies (R, 2, h, w)."""
    rows, k, _, h, w = cost.shape
    flat = cost.reshape(rows, k * k, h, w)
    best = flat.argmax(1, keepdim=True)  # the first maximum
    a = torch.arange(k).view(1, k, 1, 1, 1).expand(1, k, k, 1, 1).reshape(1, k * k, 1, 1)
    b = torch.arange(k).view(1, 1, k, 1, 1).expand(1, k, k, 1, 1).reshape(1, k * k, 1, 1)
    inside = ((a - best // k).abs() <= r) & ((b - best % k).abs() <= r)
    p = F.softmax(flat.masked_fill(~inside, -INF), 1)
    flow = torch.cat([(p * (a - d)).sum(1, keepdim=True), (p * (b - d)).sum(1, keepdim=True)], 1)
    local = (-p * p.clamp(1e-9, 1 - 1e-9).log()).sum(1, keepdim=True) / math.log((2 * r + 1) ** 2)
    pg = F.softmax(flat, 1)
    glob = (-pg * pg.clamp(1e-9, 1 - 1e-9).log()).sum(1, keepdim=True) / math.log(k * k)
    return flow, torch.cat([local, glob], 1)


def flow_regression_case(writer, name, gen, n, hyps, h, w, scale, base=True, ties=False, before=0, after=0):
    d = 4
    k = 2 * d + 1
    vol = torch.randn(n, hyps, k, k, h, w, generator=gen) * scale
    if ties:  # two equal maxima: the first in flat order (u * 9 + v) wins
        vol[0, 0, 2, 7, 0, 0] = 100.0
        vol[0, 0, 6, 1, 0, 0] = 100.0
        vol[0, 1, 8, 8, 1, 1] = 100.0  # the window clipped at the corner
        vol[0, 1, 0, 0, 1, 1] = 100.0
    flow, ent = flow_reg(vol.reshape(n * hyps, k, k, h, w), d)
    flow = flow.reshape(n, hyps, 2, h, w)
    tensors = {"cost": displacement_major(vol)}
    if base:
        up = torch.randn(n, 2, h, w, generator=gen) * 3
        flow = flow + up.unsqueeze(1)
        tensors["base"] = up
    tensors["flow"] = flow.reshape(n, 2 * hyps, h, w)
    tensors["entropy"] = ent.reshape(n, 2 * hyps, h, w)
    writer.add(name, {"before": before, "after": after}, tensors)


def l2_normalize_case(writer, name, gen, n, c, h, w, zero_pixel=False):
    x = torch.randn(n, c, h, w, generator=gen) * 2
    if zero_pixel:
        x[0, :, 0, 0] = 0
    y = x / (x.norm(dim=1, keepdim=True) + 1e-9)
    writer.add(name, {}, {"x": x, "expected": y})


def generate(root):
    gen = torch.Generator().manual_seed(4040)
    w = CaseWriter(root, "correlation4d")
    correlation4d_case(w, "c5_6x7_d2_cout4", gen, 1, 5, 6, 7, 2, 4)
    correlation4d_case(w, "batch2_c8_5x8_d4_cout16", gen, 2, 8, 5, 8, 4, 16)
    correlation4d_case(w, "c3_3x2_d4_tiny_map_no_bias", gen, 1, 3, 3, 2, 4, 8, act="none", bias=False)
    correlation4d_case(w, "nan_inf_batch2", gen, 2, 6, 5, 6, 3, 8, poison=True)
    correlation4d_case(w, "vcn_level0_c128_9x12_cout16", gen, 1, 128, 9, 12, 4, 16)
    correlation4d_case(w, "vcn_level3_c64_18x24_cout16", gen, 1, 64, 18, 24, 4, 16)
    correlation4d_case(w, "vcn_level4_c64_20x28_cout12", gen, 1, 64, 20, 28, 4, 12)
    w.close()

    w = CaseWriter(root, "displacement_conv")
    displacement_conv_case(w, "k3_s1_c16_u9_5x7", gen, 1, 16, 16, 9, 5, 7, 3, 1)
    displacement_conv_case(w, "k3_s2_c16_u9_to5_4x6", gen, 2, 16, 16, 9, 4, 6, 3, 2)
    displacement_conv_case(w, "k3_s2_c12_u5_to3_3x5", gen, 1, 12, 12, 5, 3, 5, 3, 2)
    displacement_conv_case(w, "k3_s1_c12_u3_8x8_no_act", gen, 1, 12, 12, 3, 8, 8, 3, 1, act="none")
    displacement_conv_case(w, "k1_s2_c12_u9_to5_no_bias", gen, 1, 12, 12, 9, 6, 5, 1, 2, act="none", bias=False)
    displacement_conv_case(w, "k1_s1_c8_to4_u5_leaky", gen, 1, 8, 4, 5, 3, 3, 1, 1, act="leaky")
    displacement_conv_case(w, "nan_inf_k3_s1", gen, 2, 8, 8, 9, 3, 4, 3, 1, poison=True)
    displacement_conv_case(w, "vcn_level1_c16_u9_18x24", gen, 1, 16, 16, 9, 18, 24, 3, 1)
    w.close()

    w = CaseWriter(root, "displacement_resize")
    displacement_resize_case(w, "u3_to5_c16_3x5_add", gen, 1, 16, 3, 5, 3, 5)
    displacement_resize_case(w, "u5_to9_c12_4x4_add_batch2", gen, 2, 12, 5, 9, 4, 4)
    displacement_resize_case(w, "u5_to9_c3_3x3", gen, 1, 3, 5, 9, 3, 3, add=False)
    displacement_resize_case(w, "u3_to7_c4_2x2", gen, 1, 4, 3, 7, 2, 2, add=False)
    w.close()

    w = CaseWriter(root, "flow_regression")
    flow_regression_case(w, "k16_6x7_base", gen, 1, 16, 6, 7, 3.0)
    flow_regression_case(w, "k12_5x4_batch2_no_base", gen, 2, 12, 5, 4, 2.0, base=False)
    flow_regression_case(w, "k4_4x4_ties_and_corners", gen, 1, 4, 4, 4, 1.0, ties=True)
    flow_regression_case(w, "k16_9x12_flat_scores", gen, 1, 16, 9, 12, 0.05)
    flow_regression_case(w, "k16_into_hypotheses_of_32", gen, 1, 16, 5, 6, 4.0, before=0, after=32)
    w.close()

    w = CaseWriter(root, "l2_normalize")
    l2_normalize_case(w, "c64_9x12_batch2", gen, 2, 64, 9, 12)
    l2_normalize_case(w, "c128_5x3_zero_pixel", gen, 1, 128, 5, 3, zero_pixel=True)
    l2_normalize_case(w, "c1_4x4", gen, 1, 1, 4, 4)
    w.close()
