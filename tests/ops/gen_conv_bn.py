"""conv + BatchNorm (eval) fixtures for the network builder's BatchNorm folding: the shapes the
segmentation network and MiDaS use (CBR without conv bias, VC with bias and dilation, the 1x1
stride-2 projection, a 7x7 stride-2 stem), with non-trivial running statistics. PyTorch runs
the two ops unfolded, as the reference does."""
import torch
import torch.nn as nn

from fixture_io import CaseWriter

# name, cin, cout, k, stride, pad, dilation, conv bias, act, (h, w)
CASES = [
    ("cbr_3x3_no_bias_leaky", 16, 24, 3, 1, 1, 1, False, "leaky", (20, 24)),
    ("vc_3x3_dil2_bias_leaky", 32, 32, 3, 1, 2, 2, True, "leaky", (40, 36)),
    ("cb_1x1_s2_no_bias", 24, 40, 1, 2, 0, 1, False, "none", (17, 19)),
    ("stem_7x7_s2_relu", 3, 64, 7, 2, 3, 1, False, "relu", (32, 40)),
    ("wide_3x3_winograd_relu", 64, 64, 3, 1, 1, 1, False, "relu", (32, 32)),
]


def generate(root):
    gen = torch.Generator().manual_seed(1234)
    writer = CaseWriter(root, "conv_bn")
    for name, cin, cout, k, stride, pad, dil, bias, act, (h, w) in CASES:
        conv = nn.Conv2d(cin, cout, k, stride, pad, dil, bias=bias)
        bn = nn.BatchNorm2d(cout)
        with torch.no_grad():
            conv.weight.copy_(torch.randn(conv.weight.shape, generator=gen) / (cin * k * k) ** 0.5)
            if bias:
                conv.bias.copy_(torch.randn(cout, generator=gen) * 0.1)
            bn.weight.copy_(torch.rand(cout, generator=gen) + 0.5)
            bn.bias.copy_(torch.randn(cout, generator=gen) * 0.2)
            bn.running_mean.copy_(torch.randn(cout, generator=gen) * 0.5)
            bn.running_var.copy_(torch.rand(cout, generator=gen) * 2.8 + 0.2)
        conv.eval()
        bn.eval()
        x = torch.randn(1, cin, h, w, generator=gen)
        with torch.no_grad():
            y = bn(conv(x))
            if act == "relu":
                y = torch.relu(y)
            elif act == "leaky":
                y = torch.nn.functional.leaky_relu(y, 0.1)
        tensors = {"x": x, "conv.weight": conv.weight.detach(), "bn.weight": bn.weight.detach(),
                   "bn.bias": bn.bias.detach(), "bn.running_mean": bn.running_mean,
                   "bn.running_var": bn.running_var, "expected": y}
        if bias:
            tensors["conv.bias"] = conv.bias.detach()
        writer.add(name, {"stride": stride, "pad": pad, "dilation": dil, "act": act, "slope": 0.1}, tensors)
    writer.close()
