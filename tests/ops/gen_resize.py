"""resize fixtures: F.interpolate (torch 1.13, recompute_scale_factor unset) bilinear with
align_corners False/True and nearest, by size and by scale factor (x2, x4, x0.5, x0.25,
non-integer factors, 576x768 -> 448x640), odd sizes, batch 2, channel-slice views, fused
multiply/add and NaN/Inf propagation."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

# name, n, c, h, w, mode, align_corners, size (oh, ow) or None, scale (sh, sw) or None, extra
CASES = [
    # bilinear, align_corners False, explicit size
    ("bl_size_up2_odd", 1, 3, 7, 9, "bilinear", False, (14, 18), None, {}),
    ("bl_size_down_odd", 1, 5, 7, 9, "bilinear", False, (3, 4), None, {}),
    ("bl_size_noninteger_up", 2, 6, 9, 12, "bilinear", False, (20, 27), None, {}),
    ("bl_size_576x768_to_448x640", 1, 2, 576, 768, "bilinear", False, (448, 640), None, {}),
    ("bl_size_448x640_to_112x160", 1, 3, 448, 640, "bilinear", False, (112, 160), None, {}),
    ("bl_size_segnet_9x12_to_18x24", 2, 13, 9, 12, "bilinear", False, (18, 24), None, {}),
    ("bl_size_from_1x1", 2, 7, 1, 1, "bilinear", False, (9, 12), None, {}),
    ("bl_size_one_axis_identity", 1, 3, 7, 9, "bilinear", False, (7, 20), None, {}),
    ("bl_size_identity", 1, 4, 6, 5, "bilinear", False, (6, 5), None, {}),
    # bilinear, align_corners False, scale factor
    ("bl_scale2", 1, 3, 11, 13, "bilinear", False, None, (2.0, 2.0), {}),
    ("bl_scale4", 1, 2, 7, 10, "bilinear", False, None, (4.0, 4.0), {}),
    ("bl_scale0p5_odd", 2, 5, 13, 17, "bilinear", False, None, (0.5, 0.5), {}),
    ("bl_scale0p37", 1, 3, 23, 29, "bilinear", False, None, (0.37, 0.37), {}),
    ("bl_scale_mixed_1p7x0p6", 1, 9, 10, 15, "bilinear", False, None, (1.7, 0.6), {}),
    ("bl_scale1p01_same_size", 1, 3, 10, 13, "bilinear", False, None, (1.01, 1.01), {}),
    ("bl_midas_head_x2", 1, 12, 28, 36, "bilinear", False, None, (2.0, 2.0), {}),
    # bilinear, align_corners True
    ("blac_scale2_midas", 1, 9, 7, 9, "bilinear", True, None, (2.0, 2.0), {}),
    ("blac_scale2_batch2", 2, 4, 14, 18, "bilinear", True, None, (2.0, 2.0), {}),
    ("blac_size_down", 1, 3, 9, 12, "bilinear", True, (4, 5), None, {}),
    ("blac_size_up_odd", 1, 5, 5, 7, "bilinear", True, (13, 19), None, {}),
    ("blac_size_to_1", 1, 2, 5, 7, "bilinear", True, (1, 3), None, {}),
    # nearest
    ("nn_size_down", 1, 3, 7, 9, "nearest", False, (5, 4), None, {}),
    ("nn_size_up", 2, 5, 10, 13, "nearest", False, (23, 29), None, {}),
    ("nn_scale2", 1, 3, 7, 9, "nearest", False, None, (2.0, 2.0), {}),
    ("nn_scale0p5", 1, 4, 13, 16, "nearest", False, None, (0.5, 0.5), {}),
    ("nn_scale1p7", 1, 2, 5, 6, "nearest", False, None, (1.7, 1.7), {}),
    ("nn_segnet_576x768_by_128over576", 1, 1, 576, 768, "nearest", False, None, (128 / 576, 128 / 576), {}),
    ("nn_scale4", 1, 3, 6, 7, "nearest", False, None, (4.0, 4.0), {}),
    # fused epilogues and views
    ("bl_flow_up2_times2", 1, 2, 9, 12, "bilinear", False, (18, 24), None, {"multiply": 2.0}),
    ("bl_pyramid_pool_accumulate", 2, 6, 2, 3, "bilinear", False, (9, 12), None,
     {"multiply": 1.0 / 3.0, "add": True}),
    ("bl_slices_in_and_out", 2, 5, 9, 11, "bilinear", False, (17, 23), None,
     {"in_before": 2, "in_after": 3, "out_before": 1, "out_after": 4}),
    ("nn_slices_in_and_out", 2, 3, 8, 8, "nearest", False, None, (0.5, 0.5),
     {"in_before": 1, "in_after": 0, "out_before": 0, "out_after": 2}),
    ("blac_slice_out_add", 1, 3, 6, 7, "bilinear", True, None, (2.0, 2.0),
     {"out_before": 3, "out_after": 1, "add": True, "multiply": -0.5}),
    # NaN / Inf
    ("bl_nan_inf", 1, 3, 6, 7, "bilinear", False, (13, 10), None, {"poison": True}),
    ("blac_nan_inf", 1, 3, 6, 7, "bilinear", True, None, (2.0, 2.0), {"poison": True}),
    ("bl_nan_inf_identity_axis", 1, 2, 6, 7, "bilinear", False, (6, 15), None, {"poison": True}),
    ("nn_nan_inf", 1, 3, 6, 7, "nearest", False, (11, 5), None, {"poison": True}),
    # 4-pixel rows (output widths that are multiples of 4, resize.comp's ROWS) with every epilogue
    ("bl_rows_nan_inf_slices_add", 2, 3, 6, 7, "bilinear", False, (10, 12), None,
     {"poison": True, "in_before": 1, "out_before": 1, "out_after": 2, "add": True, "multiply": 0.5}),
    ("nn_rows_nan_inf", 1, 3, 6, 7, "nearest", False, (9, 16), None, {"poison": True}),
    ("blac_rows_batch2", 2, 5, 9, 10, "bilinear", True, None, (2.0, 2.0), {}),
]


def generate(root):
    gen = torch.Generator().manual_seed(4321)
    writer = CaseWriter(root, "resize")
    for name, n, c, h, w, mode, ac, size, scale, extra in CASES:
        x = torch.randn(n, c, h, w, generator=gen)
        if extra.get("poison"):
            x[0, 0, 1, 1] = float("nan")
            x[0, 1 % c, h - 1, w - 2] = float("inf")
            x[0, c - 1, 2, 0] = float("-inf")
        kwargs = {"mode": mode}
        if mode == "bilinear":
            kwargs["align_corners"] = ac
        if size is not None:
            y = F.interpolate(x, size=size, **kwargs)
        else:
            y = F.interpolate(x, scale_factor=scale, **kwargs)
        mul = extra.get("multiply", 1.0)
        if mul != 1.0:
            y = y * mul
        tensors = {"x": x}
        if extra.get("add"):
            a = torch.randn(y.shape, generator=gen)
            tensors["add"] = a
            y = a + y
        tensors["expected"] = y
        params = {"mode": mode, "align_corners": ac,
                  "scale": list(scale) if scale is not None else [0.0, 0.0], "multiply": mul,
                  "in_before": extra.get("in_before", 0), "in_after": extra.get("in_after", 0),
                  "out_before": extra.get("out_before", 0), "out_after": extra.get("out_after", 0)}
        writer.add(name, params, tensors)
    writer.close()
