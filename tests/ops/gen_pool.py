"""pool fixtures: F.max_pool2d / F.avg_pool2d over odd sizes, every geometry option,
SegNet's pool1 and pyramid-pooling kernels, MiDaS's stem max-pool, batch 2, channel-slice
views and NaN/Inf propagation."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

# name, mode, n, c, h, w, kernel, stride, pad, dilation, ceil_mode, count_include_pad, extra
CASES = [
    ("max_k3s2p1_segnet_pool1", "max", 2, 5, 29, 38, (3, 3), (2, 2), (1, 1), (1, 1), False, True, {}),
    ("max_k3s2p1_midas_stem", "max", 1, 13, 28, 36, (3, 3), (2, 2), (1, 1), (1, 1), False, True, {}),
    ("max_k2s2_odd_floor", "max", 1, 3, 7, 9, (2, 2), (2, 2), (0, 0), (1, 1), False, True, {}),
    ("max_k3s2_ceil", "max", 1, 6, 8, 11, (3, 3), (2, 2), (0, 0), (1, 1), True, True, {}),
    ("max_k3s2p1_ceil", "max", 2, 3, 10, 7, (3, 3), (2, 2), (1, 1), (1, 1), True, True, {}),
    ("max_rect_k3x2_s1x2_p1x0", "max", 1, 7, 9, 10, (3, 2), (1, 2), (1, 0), (1, 1), False, True, {}),
    ("max_dilation2", "max", 1, 4, 11, 12, (3, 3), (1, 1), (1, 1), (2, 2), False, True, {}),
    ("max_global", "max", 2, 9, 9, 12, (9, 12), (9, 12), (0, 0), (1, 1), False, True, {}),
    ("avg_pyramid_9x12_k2x3", "avg", 2, 13, 9, 12, (2, 3), (2, 3), (0, 0), (1, 1), False, True, {}),
    ("avg_pyramid_9x12_k4x6", "avg", 2, 13, 9, 12, (4, 6), (4, 6), (0, 0), (1, 1), False, True, {}),
    ("avg_pyramid_9x12_k9x12", "avg", 2, 13, 9, 12, (9, 12), (9, 12), (0, 0), (1, 1), False, True, {}),
    ("avg_pyramid_8x11_k2x2", "avg", 2, 5, 8, 11, (2, 2), (2, 2), (0, 0), (1, 1), False, True, {}),
    ("avg_pyramid_8x11_k4x5", "avg", 2, 5, 8, 11, (4, 5), (4, 5), (0, 0), (1, 1), False, True, {}),
    ("avg_pyramid_8x11_k8x11", "avg", 2, 5, 8, 11, (8, 11), (8, 11), (0, 0), (1, 1), False, True, {}),
    ("avg_k3s1p1_include_pad", "avg", 1, 3, 7, 9, (3, 3), (1, 1), (1, 1), (1, 1), False, True, {}),
    ("avg_k3s1p1_exclude_pad", "avg", 1, 3, 7, 9, (3, 3), (1, 1), (1, 1), (1, 1), False, False, {}),
    ("avg_k3s2p1_ceil_include_pad", "avg", 2, 5, 10, 11, (3, 3), (2, 2), (1, 1), (1, 1), True, True, {}),
    ("avg_k3s2p1_ceil_exclude_pad", "avg", 2, 5, 10, 11, (3, 3), (2, 2), (1, 1), (1, 1), True, False, {}),
    ("avg_k2s2_ceil_odd", "avg", 1, 3, 7, 9, (2, 2), (2, 2), (0, 0), (1, 1), True, True, {}),
    ("avg_rect_k5x3_s2x1_p2x1", "avg", 1, 6, 13, 8, (5, 3), (2, 1), (2, 1), (1, 1), False, False, {}),
    ("max_slices", "max", 2, 5, 9, 11, (3, 3), (2, 2), (1, 1), (1, 1), False, True,
     {"in_before": 3, "in_after": 1, "out_before": 2, "out_after": 2}),
    ("avg_slices", "avg", 2, 3, 9, 12, (2, 3), (2, 3), (0, 0), (1, 1), False, True,
     {"in_before": 1, "in_after": 4, "out_before": 0, "out_after": 3}),
    ("max_nan_inf", "max", 1, 3, 8, 9, (3, 3), (2, 2), (1, 1), (1, 1), False, True, {"poison": True}),
    ("avg_nan_inf", "avg", 1, 3, 8, 9, (3, 3), (2, 2), (1, 1), (1, 1), False, True, {"poison": True}),
]


def generate(root):
    gen = torch.Generator().manual_seed(777)
    writer = CaseWriter(root, "pool")
    for name, mode, n, c, h, w, k, s, p, d, ceil_mode, include_pad, extra in CASES:
        x = torch.randn(n, c, h, w, generator=gen)
        if extra.get("poison"):
            x[0, 0, 1, 1] = float("nan")
            x[0, 0, 5, 5] = float("-inf")
            x[0, 1, h - 1, w - 1] = float("inf")
            x[0, 2, 2:5, 2:5] = float("-inf")  # a window of only -inf
            x[0, 2, 6, 7] = float("nan")
            x[0, 2, 6, 8] = float("inf")
        if mode == "max":
            y = F.max_pool2d(x, k, s, p, d, ceil_mode=ceil_mode)
        else:
            y = F.avg_pool2d(x, k, s, p, ceil_mode=ceil_mode, count_include_pad=include_pad)
        params = {"mode": mode, "kernel": list(k), "stride": list(s), "pad": list(p), "dilation": list(d),
                  "ceil_mode": ceil_mode, "count_include_pad": include_pad,
                  "in_before": extra.get("in_before", 0), "in_after": extra.get("in_after", 0),
                  "out_before": extra.get("out_before", 0), "out_after": extra.get("out_after", 0)}
        writer.add(name, params, {"x": x, "expected": y})
    writer.close()
