"""conv2d fixtures: odd shapes, every geometry option, fused epilogues, NaN/Inf, and the
exact convolutions PWC-Net runs at 448x640."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

# name, n, cin, cout, h, w, (kh, kw), (sh, sw), (ph, pw), (dh, dw), groups, act, bias, residual
SMALL = [
    ("odd_3to5_k3", 1, 3, 5, 7, 9, (3, 3), (1, 1), (1, 1), (1, 1), 1, "none", True, False),
    ("stride2_13to17", 1, 13, 17, 11, 13, (3, 3), (2, 2), (1, 1), (1, 1), 1, "leaky", True, False),
    ("dilation2_6to10", 1, 6, 10, 9, 10, (3, 3), (1, 1), (2, 2), (2, 2), 1, "relu", True, False),
    ("groups2_8to6", 1, 8, 6, 6, 7, (3, 3), (1, 1), (1, 1), (1, 1), 2, "none", True, False),
    ("depthwise_12", 1, 12, 12, 5, 9, (3, 3), (1, 1), (1, 1), (1, 1), 12, "relu", False, False),
    ("pointwise_37to19", 1, 37, 19, 5, 7, (1, 1), (1, 1), (0, 0), (1, 1), 1, "none", True, False),
    ("rect_k5x3_s2x1", 1, 7, 11, 13, 8, (5, 3), (2, 1), (2, 1), (1, 1), 1, "leaky", True, False),
    ("stem_k7_s2", 1, 5, 9, 17, 19, (7, 7), (2, 2), (3, 3), (1, 1), 1, "relu", True, False),
    ("batch2_residual_relu", 2, 9, 9, 6, 5, (3, 3), (1, 1), (1, 1), (1, 1), 1, "relu", True, True),
    # 12 outputs (whole channel quads): the quad-output epilogue with batch, residual and ReLU.
    ("batch2_residual_relu_12", 2, 9, 12, 6, 5, (3, 3), (1, 1), (1, 1), (1, 1), 1, "relu", True, True),
    # Width a multiple of 4, with a residual: Winograd F(4x4)'s 4-wide row stores and residual reads.
    ("residual_leaky_w12", 1, 8, 12, 9, 12, (3, 3), (1, 1), (1, 1), (1, 1), 1, "leaky", True, True),
    ("nobias_leaky", 1, 4, 3, 3, 3, (3, 3), (1, 1), (0, 0), (1, 1), 1, "leaky", False, False),
    ("residual_stride2", 1, 6, 20, 9, 9, (3, 3), (2, 2), (1, 1), (1, 1), 1, "none", True, True),
    ("pad_larger_than_kernel", 1, 2, 3, 4, 4, (3, 3), (1, 1), (3, 3), (1, 1), 1, "none", True, False),
]

# The PWC-Net convolutions at 448x640: pyramid, decoder levels and context network.
PWC = [
    ("pwc_conv1a", 3, 16, 448, 640, 2, 1), ("pwc_conv1aa", 16, 16, 224, 320, 1, 1),
    ("pwc_conv2a", 16, 32, 224, 320, 2, 1), ("pwc_conv2aa", 32, 32, 112, 160, 1, 1),
    ("pwc_conv3a", 32, 64, 112, 160, 2, 1), ("pwc_conv3aa", 64, 64, 56, 80, 1, 1),
    ("pwc_conv4a", 64, 96, 56, 80, 2, 1), ("pwc_conv4aa", 96, 96, 28, 40, 1, 1),
    ("pwc_conv5a", 96, 128, 28, 40, 2, 1), ("pwc_conv5aa", 128, 128, 14, 20, 1, 1),
    ("pwc_conv6aa", 128, 196, 14, 20, 2, 1), ("pwc_conv6a", 196, 196, 7, 10, 1, 1),
    ("pwc_conv6_0", 81, 128, 7, 10, 1, 1), ("pwc_conv6_4", 497, 32, 7, 10, 1, 1),
    ("pwc_conv5_0", 213, 128, 14, 20, 1, 1), ("pwc_conv4_2", 437, 96, 28, 40, 1, 1),
    ("pwc_conv3_3", 501, 64, 56, 80, 1, 1), ("pwc_conv2_0", 117, 128, 112, 160, 1, 1),
    ("pwc_conv2_1", 245, 128, 112, 160, 1, 1), ("pwc_conv2_2", 373, 96, 112, 160, 1, 1),
    ("pwc_conv2_3", 469, 64, 112, 160, 1, 1), ("pwc_conv2_4", 533, 32, 112, 160, 1, 1),
    ("pwc_predict_flow2", 565, 2, 112, 160, 1, 1), ("pwc_dc_conv1", 565, 128, 112, 160, 1, 1),
    ("pwc_dc_conv2", 128, 128, 112, 160, 1, 2), ("pwc_dc_conv3", 128, 128, 112, 160, 1, 4),
    ("pwc_dc_conv4", 128, 96, 112, 160, 1, 8), ("pwc_dc_conv5", 96, 64, 112, 160, 1, 16),
    ("pwc_dc_conv6", 64, 32, 112, 160, 1, 1), ("pwc_dc_conv7", 32, 2, 112, 160, 1, 1),
]


def conv_case(writer, name, n, cin, cout, h, w, k, s, p, d, groups, act, bias, residual, gen,
              poison=False, slice_before=0, slice_after=0):
    x = torch.randn(n, cin, h, w, generator=gen)
    if poison:
        x[0, 0, 1, 1] = float("nan")
        x[0, min(1, cin - 1), h - 1, w - 1] = float("inf")
    fan_in = cin // groups * k[0] * k[1]
    weight = torch.randn(cout, cin // groups, k[0], k[1], generator=gen) / fan_in ** 0.5
    b = torch.randn(cout, generator=gen) * 0.1 if bias else None
    y = F.conv2d(x, weight, b, stride=s, padding=p, dilation=d, groups=groups)
    tensors = {"x": x, "weight": weight}
    if b is not None:
        tensors["bias"] = b
    if residual:
        r = torch.randn(y.shape, generator=gen)
        tensors["residual"] = r
        y = y + r
    if act == "relu":
        y = F.relu(y)
    elif act == "leaky":
        y = F.leaky_relu(y, 0.1)
    tensors["expected"] = y
    params = {"kernel": list(k), "stride": list(s), "pad": list(p), "dilation": list(d), "groups": groups,
              "act": act, "slope": 0.1, "slice_before": slice_before, "slice_after": slice_after}
    writer.add(name, params, tensors)


def generate(root):
    gen = torch.Generator().manual_seed(1234)
    writer = CaseWriter(root, "conv2d")
    for case in SMALL:
        conv_case(writer, *case, gen=gen)
    conv_case(writer, "nan_inf_propagation", 1, 4, 6, 6, 6, (3, 3), (1, 1), (1, 1), (1, 1), 1, "leaky", True,
              False, gen, poison=True)
    conv_case(writer, "into_channel_slice", 1, 5, 7, 8, 9, (3, 3), (1, 1), (1, 1), (1, 1), 1, "leaky", True,
              False, gen, slice_before=3, slice_after=4)
    for name, cin, cout, h, w, stride, dil in PWC:
        conv_case(writer, name, 1, cin, cout, h, w, (3, 3), (stride, stride), (dil, dil), (dil, dil), 1,
                  "none" if name in ("pwc_predict_flow2", "pwc_dc_conv7") else "leaky", True, False, gen)
    writer.close()
