"""conv_transpose2d fixtures: odd shapes, every geometry option (kernel, stride, padding,
output_padding), fused epilogues, NaN/Inf, views in and out, and the exact transposed
convolutions PWC-Net runs at 448x640 (deconv/upfeat, written into the level-input slices)."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

# name, n, cin, cout, h, w, (kh, kw), (sh, sw), (ph, pw), (oph, opw), act, bias
SMALL = [
    ("k4s2p1_2to2_odd", 1, 2, 2, 7, 9, (4, 4), (2, 2), (1, 1), (0, 0), "none", True),
    ("k4s2p1_13to3", 1, 13, 3, 5, 6, (4, 4), (2, 2), (1, 1), (0, 0), "none", True),
    ("k4s2p1_7to19_leaky", 1, 7, 19, 6, 5, (4, 4), (2, 2), (1, 1), (0, 0), "leaky", True),
    ("k3s2p1_op1_5to6_relu", 1, 5, 6, 5, 7, (3, 3), (2, 2), (1, 1), (1, 1), "relu", True),
    ("k3s1p1_9to5", 1, 9, 5, 6, 7, (3, 3), (1, 1), (1, 1), (0, 0), "none", True),
    ("k2s2p0_3to1", 1, 3, 1, 4, 5, (2, 2), (2, 2), (0, 0), (0, 0), "none", False),
    ("k1s1p0_37to11", 1, 37, 11, 3, 5, (1, 1), (1, 1), (0, 0), (0, 0), "none", True),
    ("rect_k5x3_s3x2_p2x1_op1x0", 1, 6, 9, 5, 7, (5, 3), (3, 2), (2, 1), (1, 0), "leaky", True),
    ("k3s3p0_4to4", 1, 4, 4, 3, 4, (3, 3), (3, 3), (0, 0), (0, 0), "none", True),
    ("k2s3_gaps_2to3", 1, 2, 3, 4, 4, (2, 2), (3, 3), (0, 0), (2, 1), "none", True),
    ("k4s2p1_1x1_input", 1, 3, 2, 1, 1, (4, 4), (2, 2), (1, 1), (0, 0), "none", True),
    ("k5s2p3_large_pad", 1, 3, 4, 6, 6, (5, 5), (2, 2), (3, 3), (0, 0), "none", True),
    ("batch2_k4s2p1_10to9", 2, 10, 9, 5, 7, (4, 4), (2, 2), (1, 1), (0, 0), "leaky", True),
    ("nobias_k4s2p1_2to2", 1, 2, 2, 3, 3, (4, 4), (2, 2), (1, 1), (0, 0), "none", False),
]

# deconv{l+1} (2 -> 2) and upfeat{l+1} (C(D_{l+1}) -> 2) at 448x640, with the slice of the
# level input x_l they write into: x_l = cat(corr 81, c1l, up 2, uf 2).
PWC = [
    # name, cin, h, w, x_l channels, slice start
    ("pwc_deconv6", 2, 7, 10, 213, 209), ("pwc_upfeat6", 529, 7, 10, 213, 211),
    ("pwc_deconv5", 2, 14, 20, 181, 177), ("pwc_upfeat5", 661, 14, 20, 181, 179),
    ("pwc_deconv4", 2, 28, 40, 149, 145), ("pwc_upfeat4", 629, 28, 40, 149, 147),
    ("pwc_deconv3", 2, 56, 80, 117, 113), ("pwc_upfeat3", 597, 56, 80, 117, 115),
]


def deconv_case(writer, name, n, cin, cout, h, w, k, s, p, op, act, bias, gen, poison=False,
                slice_before=0, slice_after=0, x_before=0, x_after=0):
    x = torch.randn(n, cin, h, w, generator=gen)
    if poison:
        x[0, 0, 1, 1] = float("nan")
        x[0, min(1, cin - 1), h - 1, w - 1] = float("inf")
        x[n - 1, cin - 1, 0, w - 1] = float("-inf")
    fan_in = cin * k[0] * k[1] / (s[0] * s[1])
    weight = torch.randn(cin, cout, k[0], k[1], generator=gen) / fan_in ** 0.5
    b = torch.randn(cout, generator=gen) * 0.1 if bias else None
    y = F.conv_transpose2d(x, weight, b, stride=s, padding=p, output_padding=op)
    if act == "relu":
        y = F.relu(y)
    elif act == "leaky":
        y = F.leaky_relu(y, 0.1)
    tensors = {"x": x, "weight": weight}
    if b is not None:
        tensors["bias"] = b
    tensors["expected"] = y
    params = {"kernel": list(k), "stride": list(s), "pad": list(p), "output_padding": list(op), "act": act,
              "slope": 0.1, "slice_before": slice_before, "slice_after": slice_after, "x_before": x_before,
              "x_after": x_after}
    writer.add(name, params, tensors)


def generate(root):
    gen = torch.Generator().manual_seed(4321)
    writer = CaseWriter(root, "conv_transpose2d")
    for case in SMALL:
        deconv_case(writer, *case, gen=gen)
    deconv_case(writer, "nan_inf_propagation", 2, 4, 3, 5, 6, (4, 4), (2, 2), (1, 1), (0, 0), "leaky", True, gen,
                poison=True)
    deconv_case(writer, "into_channel_slice_from_view", 2, 5, 6, 4, 5, (4, 4), (2, 2), (1, 1), (0, 0), "none", True,
                gen, slice_before=3, slice_after=2, x_before=2, x_after=3)
    for name, cin, h, w, channels, start in PWC:
        deconv_case(writer, name, 1, cin, 2, h, w, (4, 4), (2, 2), (1, 1), (0, 0), "none", True, gen,
                    slice_before=start, slice_after=channels - start - 2)
    writer.close()
