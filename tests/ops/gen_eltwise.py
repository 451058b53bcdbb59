"""eltwise fixtures: every op over odd shapes, channel counts not multiples of 4/8, batch 2,
channel-slice views of inputs and outputs, a 1-channel operand broadcast over channels (and a
1-item operand broadcast over the batch), NaN/Inf/zero special values, wide exp/log ranges,
and the pose network's input assembly (masked flow, 1 - mask, intrinsics) written into
channel slices of one 5-channel tensor."""
import torch

from fixture_io import CaseWriter

NAN, INF = float("nan"), float("inf")


def specials(x, values):
    flat = x.view(-1)
    for i, v in enumerate(values):
        flat[(i * 7 + 3) % flat.numel()] = v
    return x


def reference(op, x, b, p0, p1):
    if op == "copy":
        return x.clone()
    if op == "add":
        return x + b
    if op == "mul":
        return x * b
    if op == "scale_shift":
        return x * p0 + p1
    if op == "clamp":
        return torch.clamp(x, p0, p1)
    if op == "exp":
        return torch.exp(x)
    if op == "log":
        return torch.log(x)
    if op == "one_minus":
        return 1 - x
    if op == "zero_where_mask":
        return torch.where(b > 0, torch.zeros_like(x), x)
    if op == "threshold":
        return (x > p0).float()
    if op == "sigmoid":
        return torch.sigmoid(x)
    if op == "scale_leaky_relu":
        return torch.nn.functional.leaky_relu(x * p0, p1)
    raise ValueError(op)


# name, op, x shape, b shape or None, p0, p1, input kind, extra
CASES = [
    ("copy_odd", "copy", (1, 3, 7, 9), None, 0, 0, "randn", {}),
    ("copy_into_slice", "copy", (2, 2, 5, 7), None, 0, 0, "randn", {"out_before": 3, "out_after": 1}),
    ("copy_from_slice_to_slice", "copy", (2, 5, 3, 11), None, 0, 0, "randn",
     {"in_before": 1, "in_after": 2, "out_before": 4, "out_after": 0}),
    ("add_same", "add", (2, 5, 7, 9), (2, 5, 7, 9), 0, 0, "randn", {}),
    ("add_bcast_channels", "add", (2, 13, 5, 6), (2, 1, 5, 6), 0, 0, "randn", {}),
    ("add_bcast_batch", "add", (2, 3, 4, 5), (1, 3, 4, 5), 0, 0, "randn", {}),
    ("add_slices", "add", (2, 3, 6, 7), (2, 3, 6, 7), 0, 0, "randn",
     {"in_before": 2, "in_after": 1, "b_before": 1, "b_after": 3, "out_before": 2, "out_after": 2}),
    ("add_nan_inf", "add", (1, 3, 5, 5), (1, 3, 5, 5), 0, 0, "special", {"b_special": True}),
    ("mul_same", "mul", (1, 7, 9, 11), (1, 7, 9, 11), 0, 0, "randn", {}),
    ("mul_bcast_channels_slices", "mul", (2, 5, 7, 3), (2, 1, 7, 3), 0, 0, "randn",
     {"in_before": 1, "in_after": 0, "b_before": 2, "b_after": 1, "out_before": 0, "out_after": 3}),
    ("mul_nan_inf", "mul", (1, 3, 5, 5), (1, 1, 5, 5), 0, 0, "special", {"b_special": True}),
    ("scale_shift", "scale_shift", (2, 5, 9, 7), None, 0.13, -2.5, "randn", {}),
    ("scale_shift_nan_inf", "scale_shift", (1, 3, 5, 7), None, -3.0, 0.5, "special", {}),
    ("clamp", "clamp", (2, 3, 9, 10), None, -0.5, 0.75, "randn", {}),
    ("clamp_nan_inf", "clamp", (1, 3, 5, 7), None, -1.0, 2.0, "special", {}),
    ("exp_wide", "exp", (2, 5, 17, 19), None, 0, 0, "uniform90", {}),
    ("exp_small", "exp", (1, 3, 13, 11), None, 0, 0, "randn", {"in_before": 1, "in_after": 1, "out_before": 2}),
    ("exp_nan_inf", "exp", (1, 3, 5, 7), None, 0, 0, "special_exp", {}),
    ("log_wide", "log", (2, 5, 17, 19), None, 0, 0, "logwide", {}),
    ("log_near_one", "log", (1, 3, 9, 13), None, 0, 0, "near_one", {}),
    ("log_nan_inf_zero_negative", "log", (1, 3, 5, 7), None, 0, 0, "special_log", {}),
    ("one_minus_mask", "one_minus", (2, 1, 9, 13), None, 0, 0, "mask", {"out_before": 2, "out_after": 2}),
    ("one_minus_nan_inf", "one_minus", (1, 3, 5, 7), None, 0, 0, "special", {}),
    ("zero_where_mask_flow", "zero_where_mask", (2, 2, 9, 13), (2, 1, 9, 13), 0, 0, "randn",
     {"b_kind": "mask", "out_before": 0, "out_after": 3}),
    ("zero_where_mask_full", "zero_where_mask", (1, 5, 7, 9), (1, 5, 7, 9), 0, 0, "randn", {"b_kind": "mask"}),
    ("zero_where_mask_nan", "zero_where_mask", (1, 3, 5, 7), (1, 1, 5, 7), 0, 0, "special",
     {"b_kind": "mask", "b_special": True}),
    ("threshold", "threshold", (2, 3, 9, 11), None, 0.5, 0, "uniform01", {}),
    ("threshold_nan_inf", "threshold", (1, 3, 5, 7), None, 0.0, 0, "special", {}),
    ("sigmoid_wide", "sigmoid", (2, 5, 11, 13), None, 0, 0, "uniform90", {}),
    ("sigmoid_nan_inf", "sigmoid", (1, 3, 5, 7), None, 0, 0, "special", {}),
    ("scale_leaky_relu_half", "scale_leaky_relu", (2, 13, 9, 12), None, 0.5, 0.1, "randn", {"out_before": 1}),
    ("scale_leaky_relu_nan_inf", "scale_leaky_relu", (1, 3, 5, 7), None, 0.5, 0.1, "special", {}),
]

SPECIAL = [NAN, INF, -INF, 0.0, -0.0, 1e30, -1e30, 1.0]


def make(kind, shape, gen):
    if kind == "randn":
        return torch.randn(shape, generator=gen)
    if kind == "uniform90":
        return torch.rand(shape, generator=gen) * 180 - 90
    if kind == "uniform01":
        return torch.rand(shape, generator=gen)
    if kind == "logwide":
        return torch.pow(10.0, torch.rand(shape, generator=gen) * 70 - 35)
    if kind == "near_one":
        return 1 + (torch.rand(shape, generator=gen) - 0.5) * 1e-2
    if kind == "mask":
        m = torch.randint(0, 2, shape, generator=gen).float()
        return specials(m, [0.25, 0.5, 0.75, -0.25, -0.0, 1e-30])
    if kind == "special":
        return specials(torch.randn(shape, generator=gen), SPECIAL)
    if kind == "special_exp":
        return specials(torch.randn(shape, generator=gen) * 10,
                        [NAN, INF, -INF, 0.0, -0.0, 88.72283172607422, 88.72283935546875, 89.0, -87.0, -104.5,
                         -200.0, 1e30, -1e30])
    if kind == "special_log":
        return specials(torch.rand(shape, generator=gen) * 10,
                        [NAN, INF, -INF, 0.0, -0.0, -1.0, -1e-20, 1.0, 1e-37, 3.4e38, 0.5, 2.0])
    raise ValueError(kind)


def generate(root):
    gen = torch.Generator().manual_seed(2024)
    writer = CaseWriter(root, "eltwise")
    for name, op, xs, bs, p0, p1, kind, extra in CASES:
        x = make(kind, xs, gen)
        b = None
        if bs is not None:
            b = make(extra.get("b_kind", "randn"), bs, gen)
            if extra.get("b_special"):
                b = specials(b, [NAN, -INF, INF, 0.0])[:, :, :, :]
                b.view(-1)[1] = NAN
        y = reference(op, x, b, p0, p1)
        tensors = {"x": x}
        if b is not None:
            tensors["b"] = b
        tensors["expected"] = y
        params = {"op": op, "p0": p0, "p1": p1}
        for k in ("in_before", "in_after", "b_before", "b_after", "out_before", "out_after"):
            params[k] = extra.get(k, 0)
        writer.add(name, params, tensors)
    writer.close()

    # The pose network's 5-channel input (pose-voflowres.md section 1), with a fractional mask.
    writer = CaseWriter(root, "eltwise_pose")
    n, h, w = 2, 7, 10
    flow = torch.randn(n, 2, h, w, generator=gen)
    mask = torch.randint(0, 2, (n, 1, h, w), generator=gen).float()
    mask.view(-1)[:6] = torch.tensor([0.25, 0.5, 0.75, 0.0, 1.0, 0.0])
    intr = torch.randn(n, 2, h, w, generator=gen)
    masked = flow.clone()
    for i in range(n):
        masked[i][(mask[i] > 0).expand(2, h, w)] = 0  # flow_input[i][mask] = 0
    expected = torch.cat([masked, 1 - mask, intr], 1)
    writer.add("pose_input_assembly", {}, {"flow": flow, "mask": mask, "intrinsic": intr, "expected": expected})
    writer.close()
