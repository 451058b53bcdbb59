"""correlation fixtures: the PWC cost volume written straightforwardly (zero pad + shift +
mean over channels), over odd sizes, several displacements, NaN/Inf, views in and out, and
the five PWC-Net levels at 448x640 (output into channels 448..528 of D_l, where the decoder
keeps it: x_l = D_l[448:], and the correlation is x_l's first 81 channels)."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter


def corr_ref(f1, f2, d):
    n, c, h, w = f1.shape
    f2p = F.pad(f2, (d, d, d, d))
    outs = []
    for dy in range(-d, d + 1):
        for dx in range(-d, d + 1):
            shifted = f2p[:, :, d + dy:d + dy + h, d + dx:d + dx + w]
            outs.append((f1 * shifted).mean(1))
    return torch.stack(outs, 1)


# name, n, c, h, w, d, act
SMALL = [
    ("c3_7x9_d4_leaky", 1, 3, 7, 9, 4, "leaky"),
    ("c5_5x6_d2", 1, 5, 5, 6, 2, "none"),
    ("c1_3x3_d4_tiny_map", 1, 1, 3, 3, 4, "leaky"),
    ("c13_9x11_d1_relu", 1, 13, 9, 11, 1, "relu"),
    ("c7_6x5_d0", 1, 7, 6, 5, 0, "none"),
    ("c19_11x13_d4", 1, 19, 11, 13, 4, "leaky"),
    ("c2_1x17_d4_one_row", 1, 2, 1, 17, 4, "none"),
    ("c6_15x1_d3_one_col", 1, 6, 15, 1, 3, "none"),
    ("c37_8x12_d5", 1, 37, 8, 12, 5, "leaky"),
]

PWC = [  # level, C, h, w, channels of D_l
    (6, 196, 7, 10, 529), (5, 128, 14, 20, 661), (4, 96, 28, 40, 629), (3, 64, 56, 80, 597), (2, 32, 112, 160, 565),
]


def corr_case(writer, name, n, c, h, w, d, act, gen, poison=False, slice_before=0, slice_after=0, f_before=0,
              f_after=0):
    f1 = torch.randn(n, c, h, w, generator=gen)
    f2 = torch.randn(n, c, h, w, generator=gen)
    if poison:
        f1[0, 0, 1, 1] = float("nan")
        f1[0, c - 1, h - 1, 0] = float("inf")  # meets f2's zero padding: inf * 0 = NaN
        f2[n - 1, 0, 2, 3] = float("-inf")
        f2[0, c - 1, 0, w - 1] = float("nan")
    y = corr_ref(f1, f2, d)
    if act == "relu":
        y = F.relu(y)
    elif act == "leaky":
        y = F.leaky_relu(y, 0.1)
    params = {"d": d, "act": act, "slope": 0.1, "slice_before": slice_before, "slice_after": slice_after,
              "f_before": f_before, "f_after": f_after}
    writer.add(name, params, {"f1": f1, "f2": f2, "expected": y})


def generate(root):
    gen = torch.Generator().manual_seed(777)
    writer = CaseWriter(root, "correlation")
    for case in SMALL:
        corr_case(writer, *case, gen=gen)
    corr_case(writer, "nan_inf_batch2", 2, 5, 7, 8, 4, "leaky", gen, poison=True)
    corr_case(writer, "batch2_views_in_and_out", 2, 6, 5, 7, 4, "leaky", gen, slice_before=5, slice_after=3,
              f_before=2, f_after=1)
    for level, c, h, w, channels in PWC:
        corr_case(writer, f"pwc_corr{level}_c{c}_{h}x{w}", 1, c, h, w, 4, "leaky", gen, slice_before=448,
                  slice_after=channels - 448 - 81)
    writer.close()
