"""softmax fixtures: F.softmax over channels for odd sizes, channel counts 1/3/5/13/81,
batch 2, interleaved groups (softmax over K of a [n, K, 2, h, w] view, as SegNet's
hypothesis fusion), channel-slice views, large magnitudes (stability) and NaN/Inf pixels;
and the softmax-weighted sum of that fusion."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter

NAN, INF = float("nan"), float("inf")

# name, n, c, h, w, interleave, scale, extra
CASES = [
    ("c3_odd", 1, 3, 7, 9, 1, 1.0, {}),
    ("c5_batch2", 2, 5, 6, 11, 1, 3.0, {}),
    ("c13", 1, 13, 5, 7, 1, 1.0, {}),
    ("c81_segnet_window", 2, 81, 9, 12, 1, 5.0, {}),
    ("c1", 1, 1, 4, 5, 1, 1.0, {}),
    ("interleave2_k16", 2, 32, 9, 12, 2, 2.0, {}),
    ("interleave2_k76", 1, 152, 6, 7, 2, 2.0, {}),
    ("interleave3_k5", 1, 15, 5, 6, 3, 1.0, {}),
    ("large_magnitudes", 1, 7, 5, 5, 1, 1e4, {}),
    ("slices", 2, 9, 5, 7, 1, 2.0, {"in_before": 2, "in_after": 1, "out_before": 3, "out_after": 2}),
    ("interleave2_slices", 2, 10, 4, 5, 2, 2.0, {"in_before": 1, "in_after": 3, "out_before": 0, "out_after": 1}),
    ("nan_inf", 2, 6, 4, 5, 1, 1.0, {"poison": True}),
]


def generate(root):
    gen = torch.Generator().manual_seed(31337)
    writer = CaseWriter(root, "softmax")
    for name, n, c, h, w, g, scale, extra in CASES:
        x = torch.randn(n, c, h, w, generator=gen) * scale
        if extra.get("poison"):
            x[0, 2, 0, 0] = NAN          # NaN pixel: all NaN
            x[0, 1, 0, 1] = INF          # +Inf pixel: all NaN (Inf - Inf)
            x[0, :, 0, 2] = -INF         # only -Inf: all NaN
            x[0, 3, 0, 3] = -INF         # one -Inf channel: exactly 0 there
            x[1, 4, 1, 1] = 1e30         # dominates: 1 there, 0 elsewhere
        y = F.softmax(x.view(n, c // g, g, h, w), dim=1).view(n, c, h, w)
        params = {"interleave": g, "in_before": extra.get("in_before", 0), "in_after": extra.get("in_after", 0),
                  "out_before": extra.get("out_before", 0), "out_after": extra.get("out_after", 0)}
        writer.add(name, params, {"x": x, "expected": y})
    writer.close()

    # softmax_weighted_sum: SegNet's hypothesis fusion (segnet.md §3.2 step 9), the flows of K
    # hypotheses weighted by the softmax of their logits, x and y separately.
    writer = CaseWriter(root, "softmax_weighted_sum")
    for name, n, k, h, w, scale in [("k16_9x12", 1, 16, 9, 12, 2.0), ("k76_6x7_batch2", 2, 76, 6, 7, 3.0),
                                    ("k1_3x3", 1, 1, 3, 3, 1.0), ("k48_large_logits", 1, 48, 4, 5, 50.0)]:
        logits = torch.randn(n, 2 * k, h, w, generator=gen) * scale
        values = torch.randn(n, 2 * k, h, w, generator=gen) * 8
        y = (F.softmax(logits.view(n, k, 2, h, w), 1) * values.view(n, k, 2, h, w)).sum(1)
        writer.add(name, {}, {"logits": logits, "values": values, "expected": y})
    writer.close()
