"""linear fixtures: F.linear (+ ReLU / LeakyReLU) at the pose heads' sizes (1536 -> 128 -> 32
-> 3, input a flattened [n, 256, 2, 3] map), odd sizes, large `in`, no bias, batch 2,
channel-slice input and output views, NaN/Inf."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

# name, n, input shape (c, h, w), out, act, bias, extra
CASES = [
    ("pose_fc1_1536to128_relu", 1, (256, 2, 3), 128, "relu", True, {}),
    ("pose_fc1_batch2", 2, (256, 2, 3), 128, "relu", True, {}),
    ("pose_fc2_128to32_relu", 2, (128, 1, 1), 32, "relu", True, {}),
    ("pose_fc3_32to3", 2, (32, 1, 1), 3, "none", True, {}),
    ("odd_37to19_leaky", 1, (37, 1, 1), 19, "leaky", True, {}),
    ("in1_out5", 2, (1, 1, 1), 5, "none", True, {}),
    ("in5_out1_nobias", 1, (5, 1, 1), 1, "relu", False, {}),
    ("large_in_20007to13", 2, (3, 57, 117), 13, "leaky", True, {}),
    ("in_slice_batch2", 2, (7, 3, 5), 11, "none", True, {"in_before": 2, "in_after": 3}),
    ("out_slice_batch2", 2, (29, 1, 1), 9, "relu", True, {"out_before": 3, "out_after": 2}),
    ("nan_inf", 2, (17, 1, 1), 6, "none", True, {"poison": True}),
    ("inf_in_last_element_in18", 2, (18, 1, 1), 5, "none", True, {"last_inf": True}),
]


def generate(root):
    gen = torch.Generator().manual_seed(99)
    writer = CaseWriter(root, "linear")
    for name, n, (c, h, w), out, act, bias, extra in CASES:
        x = torch.randn(n, c, h, w, generator=gen)
        k = c * h * w
        if extra.get("poison"):
            x[0, 3] = float("nan")
            x[1, 5] = float("inf")
        if extra.get("last_inf"):
            x[0, -1] = float("inf")  # in % 4 != 0: the kernel's zero-padded k must not give 0 * Inf
            x[1, -1] = float("-inf")
        weight = torch.randn(out, k, generator=gen) / k ** 0.5
        b = torch.randn(out, generator=gen) * 0.1 if bias else None
        y = F.linear(x.reshape(n, k), weight, b)
        if extra.get("poison"):
            weight[2, 5] = 0.0  # inf * 0 = NaN in output 2 of item 1
            y = F.linear(x.reshape(n, k), weight, b)
        if act == "relu":
            y = F.relu(y)
        elif act == "leaky":
            y = F.leaky_relu(y, 0.1)
        tensors = {"x": x, "weight": weight}
        if b is not None:
            tensors["bias"] = b
        tensors["expected"] = y.reshape(n, out, 1, 1)
        params = {"act": act, "slope": 0.1, "in_before": extra.get("in_before", 0),
                  "in_after": extra.get("in_after", 0), "out_before": extra.get("out_before", 0),
                  "out_after": extra.get("out_after", 0)}
        writer.add(name, params, tensors)
    writer.close()
