"""PyTorch ground-truth model of the MiDaS v2.1 depth network ("MidasNet", ResNeXt-101
32x8d encoder + RefineNet-style decoder) that SegNet obtains from torch.hub.  Written from
/work/shared/spec/midas.md (notation of segnet.md section 0).

Inference only: eval mode (BatchNorm with running statistics, eps 1e-5), float32.
State-dict keys and order equal the released `midas_v21_384.pt` (666 entries, 354
learnable tensors, 105 362 945 numbers without the BN running statistics):
`pretrained.layer1.{0,1,4.*}`, `pretrained.layer2..4.*` (torchvision Bottleneck names
conv1/bn1/conv2/bn2/conv3/bn3/downsample), then `scratch.layer{1..4}_rn`,
`scratch.refinenet{4,3,2,1}.resConfUnit{1,2}.conv{1,2}`, `scratch.output_conv.{0,2,4}`
(the registration order of upstream MidasNet.__init__).

Usage:
    net = MidasNet().eval()
    random_midas_state(seed, net)           # deterministic random weights (fixtures)
    y = net(u)                              # u [B,3,H,W] normalised image, H, W % 32 == 0
    y, inter = midas_forward_with_intermediates(net, u)

Intermediate names (all float32 tensors, batch kept, NCHW):
    layer_1 .. layer_4      outputs of pretrained.layer1 .. layer4 (strides 4/8/16/32;
                            256/512/1024/2048 channels)
    layer_1_rn .. layer_4_rn  scratch.layerK_rn(layer_K), 256 channels (as computed, i.e.
                            BEFORE the decoder's in-place ReLU would have rectified them)
    rcu_4_2                 refinenet4.resConfUnit2(layer_4_rn) at stride 32 (the output
                            of one RCU: conv2(ReLU(conv1(ReLU(x)))) + ReLU(x))
    path_4 .. path_1        outputs of refinenet4 .. refinenet1 (after the x2 BLac
                            upsampling; strides 16/8/4/2), 256 channels
    head_0                  output_conv.0(path_1), 128 ch, stride 2
    head_1                  after output_conv.1 (Interpolate x2, align_corners False),
                            128 ch, full resolution
    head_2                  after output_conv.2 + output_conv.3 (ReLU), 32 ch
    out                     [B,1,H,W] after output_conv.4 + .5 (ReLU), before the squeeze
The network output is `out` squeezed on the channel axis: [B,H,W].
"""

import math
from collections import OrderedDict

import torch
import torch.nn as nn
import torch.nn.functional as F

FEATURES = 256
BN_EPS = 1e-5
# (stage prefix, blocks, planes, first stride)
STAGES = (("pretrained.layer1.4", 3, 64, 1), ("pretrained.layer2", 4, 128, 2),
          ("pretrained.layer3", 23, 256, 2), ("pretrained.layer4", 3, 512, 2))
GROUPS = 32
BASE_WIDTH = 8


def _width(planes):
    return int(planes * (BASE_WIDTH / 64.0)) * GROUPS  # = 4 * planes


# ---------------------------------------------------------------------------------------
# encoder
# ---------------------------------------------------------------------------------------
class Bottleneck(nn.Module):
    """torchvision ResNeXt Bottleneck ("v1.5": stride on the grouped 3x3), expansion 4."""

    def __init__(self, cin, planes, stride, with_downsample):
        super().__init__()
        width = _width(planes)
        cout = 4 * planes
        self.conv1 = nn.Conv2d(cin, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width, eps=BN_EPS)
        self.conv2 = nn.Conv2d(width, width, 3, stride=stride, padding=1, groups=GROUPS,
                               bias=False)
        self.bn2 = nn.BatchNorm2d(width, eps=BN_EPS)
        self.conv3 = nn.Conv2d(width, cout, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(cout, eps=BN_EPS)
        self.downsample = (nn.Sequential(nn.Conv2d(cin, cout, 1, stride=stride, bias=False),
                                         nn.BatchNorm2d(cout, eps=BN_EPS))
                           if with_downsample else None)

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = F.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        identity = self.downsample(x) if self.downsample is not None else x
        return F.relu(y + identity)


def _stage(cin, planes, blocks, stride):
    mods = [Bottleneck(cin, planes, stride, True)]
    mods += [Bottleneck(4 * planes, planes, 1, False) for _ in range(blocks - 1)]
    return nn.Sequential(*mods)


def _make_pretrained():
    p = nn.Module()
    p.layer1 = nn.Sequential(
        nn.Conv2d(3, 64, 7, stride=2, padding=3, bias=False),   # .0
        nn.BatchNorm2d(64, eps=BN_EPS),                          # .1
        nn.ReLU(),                                               # .2
        nn.MaxPool2d(3, stride=2, padding=1),                    # .3
        _stage(64, 64, 3, 1))                                    # .4
    p.layer2 = _stage(256, 128, 4, 2)
    p.layer3 = _stage(512, 256, 23, 2)
    p.layer4 = _stage(1024, 512, 3, 2)
    return p


# ---------------------------------------------------------------------------------------
# decoder
# ---------------------------------------------------------------------------------------
class ResidualConvUnit(nn.Module):
    """RCU(x) = conv2(ReLU(conv1(ReLU(x)))) + ReLU(x).

    Upstream applies an *in-place* ReLU to the input tensor, so the skip connection adds
    the rectified input (midas.md quirk 1).  `add_rectified=False` gives the textbook
    `+ x` variant (only used by the self-check to show the two differ)."""

    def __init__(self, features, add_rectified=True):
        super().__init__()
        self.conv1 = nn.Conv2d(features, features, 3, stride=1, padding=1, bias=True)
        self.conv2 = nn.Conv2d(features, features, 3, stride=1, padding=1, bias=True)
        self.add_rectified = add_rectified

    def forward(self, x):
        r = F.relu(x)
        out = self.conv2(F.relu(self.conv1(r)))
        return out + (r if self.add_rectified else x)


def blac_x2(x):
    """BLac(x, x2): bilinear, scale factor 2, align_corners=True."""
    return F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True)


class FeatureFusionBlock(nn.Module):
    """FFB(a[, b]) = BLac(RCU2(a [+ RCU1(b)]), x2)."""

    def __init__(self, features):
        super().__init__()
        self.resConfUnit1 = ResidualConvUnit(features)
        self.resConfUnit2 = ResidualConvUnit(features)

    def forward(self, *xs, return_rcu2=False):
        o = xs[0]
        if len(xs) == 2:
            o = o + self.resConfUnit1(xs[1])
        r2 = self.resConfUnit2(o)
        o = blac_x2(r2)
        return (o, r2) if return_rcu2 else o


class Interpolate(nn.Module):
    """Head upsampling (output_conv.1): bilinear, scale factor 2, align_corners=False."""

    def __init__(self, scale_factor=2, mode="bilinear"):
        super().__init__()
        self.scale_factor = scale_factor
        self.mode = mode

    def forward(self, x):
        return F.interpolate(x, scale_factor=self.scale_factor, mode=self.mode,
                             align_corners=False)


def _make_scratch(features=FEATURES, non_negative=True):
    s = nn.Module()
    for k, cin in enumerate((256, 512, 1024, 2048), start=1):
        setattr(s, "layer%d_rn" % k, nn.Conv2d(cin, features, 3, stride=1, padding=1,
                                                 bias=False))
    for r in (4, 3, 2, 1):  # upstream registration order
        setattr(s, "refinenet%d" % r, FeatureFusionBlock(features))
    s.output_conv = nn.Sequential(
        nn.Conv2d(features, 128, 3, stride=1, padding=1),        # .0
        Interpolate(scale_factor=2, mode="bilinear"),            # .1
        nn.Conv2d(128, 32, 3, stride=1, padding=1),              # .2
        nn.ReLU(),                                               # .3
        nn.Conv2d(32, 1, 1, stride=1, padding=0),                # .4
        nn.ReLU() if non_negative else nn.Identity())            # .5
    return s


class MidasNet(nn.Module):
    """MidasNet(features=256, non_negative=True) with the resnext101_wsl backbone."""

    def __init__(self, features=FEATURES, non_negative=True):
        super().__init__()
        self.pretrained = _make_pretrained()
        self.scratch = _make_scratch(features, non_negative)

    def forward(self, x, return_intermediates=False):
        H, W = x.shape[2:]
        if H % 32 or W % 32:
            raise ValueError("MiDaS input height and width must be multiples of 32, got %dx%d"
                             % (H, W))
        inter = OrderedDict()
        p, s = self.pretrained, self.scratch
        l1 = p.layer1(x)
        l2 = p.layer2(l1)
        l3 = p.layer3(l2)
        l4 = p.layer4(l3)
        inter.update(layer_1=l1, layer_2=l2, layer_3=l3, layer_4=l4)
        rn = [getattr(s, "layer%d_rn" % k)(t) for k, t in enumerate((l1, l2, l3, l4), 1)]
        for k in range(4):
            inter["layer_%d_rn" % (k + 1)] = rn[k]
        path_4, rcu_4_2 = s.refinenet4(rn[3], return_rcu2=True)
        inter["rcu_4_2"] = rcu_4_2
        path_3 = s.refinenet3(path_4, rn[2])
        path_2 = s.refinenet2(path_3, rn[1])
        path_1 = s.refinenet1(path_2, rn[0])
        inter.update(path_4=path_4, path_3=path_3, path_2=path_2, path_1=path_1)
        oc = s.output_conv
        h0 = oc[0](path_1)
        h1 = oc[1](h0)
        h2 = oc[3](oc[2](h1))
        out = oc[5](oc[4](h2))
        inter.update(head_0=h0, head_1=h1, head_2=h2, out=out)
        y = torch.squeeze(out, dim=1)
        if return_intermediates:
            return y, inter
        return y


def midas_forward_with_intermediates(model, x):
    """Returns (output [B,H,W], OrderedDict name -> float32 tensor) (see module doc)."""
    with torch.no_grad():
        y, inter = model(x, return_intermediates=True)
    inter = OrderedDict((k, v.detach().to(torch.float32).contiguous()) for k, v in inter.items())
    return y, inter


# ---------------------------------------------------------------------------------------
# keys, parameter count, MACs
# ---------------------------------------------------------------------------------------
def _bn(prefix, c):
    return [(prefix + ".weight", (c,)), (prefix + ".bias", (c,)),
            (prefix + ".running_mean", (c,)), (prefix + ".running_var", (c,)),
            (prefix + ".num_batches_tracked", ())]


def spec_key_shapes():
    """OrderedDict key -> shape built from the tables of midas.md section 4 (independent
    of the module code), in upstream registration order."""
    ks = [("pretrained.layer1.0.weight", (64, 3, 7, 7))] + _bn("pretrained.layer1.1", 64)
    cin = 64
    for prefix, blocks, planes, _stride in STAGES:
        width, cout = 4 * planes, 4 * planes
        for b in range(blocks):
            c_in = cin if b == 0 else cout
            p = "%s.%d." % (prefix, b)
            ks += [(p + "conv1.weight", (width, c_in, 1, 1))] + _bn(p + "bn1", width)
            ks += [(p + "conv2.weight", (width, width // 32, 3, 3))] + _bn(p + "bn2", width)
            ks += [(p + "conv3.weight", (cout, width, 1, 1))] + _bn(p + "bn3", cout)
            if b == 0:
                ks += [(p + "downsample.0.weight", (cout, c_in, 1, 1))]
                ks += _bn(p + "downsample.1", cout)
        cin = cout
    for k, c in enumerate((256, 512, 1024, 2048), start=1):
        ks.append(("scratch.layer%d_rn.weight" % k, (256, c, 3, 3)))
    for r in (4, 3, 2, 1):
        for u in (1, 2):
            for c in (1, 2):
                p = "scratch.refinenet%d.resConfUnit%d.conv%d." % (r, u, c)
                ks += [(p + "weight", (256, 256, 3, 3)), (p + "bias", (256,))]
    for i, (co, ci, k) in ((0, (128, 256, 3)), (2, (32, 128, 3)), (4, (1, 32, 1))):
        ks += [("scratch.output_conv.%d.weight" % i, (co, ci, k, k)),
               ("scratch.output_conv.%d.bias" % i, (co,))]
    return OrderedDict(ks)


def is_bn_buffer(key):
    return key.endswith((".running_mean", ".running_var", ".num_batches_tracked"))


def param_breakdown(state_dict):
    """Numbers of learnable values per part of midas.md section 5."""
    def n(pred):
        return sum(v.numel() for k, v in state_dict.items() if not is_bn_buffer(k) and pred(k))

    return OrderedDict([
        ("encoder", n(lambda k: k.startswith("pretrained."))),
        ("layer_rn", n(lambda k: "_rn." in k)),
        ("refinenets", n(lambda k: ".refinenet" in k)),
        ("refinenet4.resConfUnit1", n(lambda k: ".refinenet4.resConfUnit1." in k)),
        ("head", n(lambda k: ".output_conv." in k)),
        ("total", n(lambda k: True)),
        ("bn_running_floats", sum(v.numel() for k, v in state_dict.items()
                                  if k.endswith((".running_mean", ".running_var")))),
        ("bn_counters", sum(1 for k in state_dict if k.endswith(".num_batches_tracked"))),
    ])


def _conv_out(n, conv):
    k, s, p, d = conv.kernel_size[0], conv.stride[0], conv.padding[0], conv.dilation[0]
    return (n + 2 * p - d * (k - 1) - 1) // s + 1


def conv_macs(model, H, W):
    """Multiply-adds of every convolution for a [1,3,H,W] input, computed analytically from
    the module shapes (no forward pass).  MACs of a conv = Ho * Wo * weight.numel() (the
    weight holds Cout * Cin/groups * kh * kw).  Returns (total, OrderedDict part -> MACs)
    with the parts of midas.md section 6 plus per-head-conv entries."""
    per = OrderedDict()

    def add(part, conv, h, w):
        ho, wo = _conv_out(h, conv), _conv_out(w, conv)
        per[part] = per.get(part, 0) + ho * wo * conv.weight.numel()
        return ho, wo

    p, s = model.pretrained, model.scratch
    h, w = add("stem+layer1", p.layer1[0], H, W)
    mp = p.layer1[3]
    h = (h + 2 * mp.padding - mp.kernel_size) // mp.stride + 1
    w = (w + 2 * mp.padding - mp.kernel_size) // mp.stride + 1
    sizes = {}
    for name, stage in (("stem+layer1", p.layer1[4]), ("layer2", p.layer2),
                        ("layer3", p.layer3), ("layer4", p.layer4)):
        for blk in stage:
            add(name, blk.conv1, h, w)
            ho, wo = add(name, blk.conv2, h, w)
            add(name, blk.conv3, ho, wo)
            if blk.downsample is not None:
                add(name, blk.downsample[0], h, w)
            h, w = ho, wo
        sizes[name] = (h, w)
    per["encoder"] = sum(per[k] for k in ("stem+layer1", "layer2", "layer3", "layer4"))
    order = ("stem+layer1", "layer2", "layer3", "layer4")
    for k in range(1, 5):
        add("layer%d_rn" % k, getattr(s, "layer%d_rn" % k), *sizes[order[k - 1]])
    # fusion block r works at the resolution of layer_r (refinenet4 only runs RCU2)
    for r in (4, 3, 2, 1):
        fb = getattr(s, "refinenet%d" % r)
        hr, wr = sizes[order[r - 1]]
        units = (fb.resConfUnit2,) if r == 4 else (fb.resConfUnit1, fb.resConfUnit2)
        for u in units:
            add("refinenet%d" % r, u.conv1, hr, wr)
            add("refinenet%d" % r, u.conv2, hr, wr)
    h, w = sizes["stem+layer1"]
    h, w = 2 * h, 2 * w  # path_1
    oc = s.output_conv
    add("head.0", oc[0], h, w)
    h, w = 2 * h, 2 * w  # Interpolate x2
    h, w = add("head.2", oc[2], h, w)
    add("head.4", oc[4], h, w)
    per["head"] = per["head.0"] + per["head.2"] + per["head.4"]
    dec = [k for k in per if k.endswith("_rn") or k.startswith("refinenet")] + ["head"]
    per["decoder+head"] = sum(per[k] for k in dec)
    total = per["encoder"] + per["decoder+head"]
    per["total"] = total
    return total, per


def torchvision_key_to_midas(key):
    """torchvision resnext101_32x8d key -> pretrained.* key (None for fc.*)."""
    head, rest = key.split(".", 1)
    if head == "conv1":
        return "pretrained.layer1.0." + rest
    if head == "bn1":
        return "pretrained.layer1.1." + rest
    if head == "layer1":
        return "pretrained.layer1.4." + rest
    if head in ("layer2", "layer3", "layer4"):
        return "pretrained." + key
    return None


# ---------------------------------------------------------------------------------------
# deterministic random weights
# ---------------------------------------------------------------------------------------
def random_midas_state(seed, model=None, probe_hw=(64, 96), positive_target=0.75):
    """Fill `model` (a new MidasNet if None) with deterministic random weights that keep
    activations O(1) through the 33 bottlenecks and the decoder; returns (model,
    state_dict).  Everything comes from one torch.Generator(seed), modules visited in
    named_modules() order:
      * conv weights ~ N(0, gain^2 / fan_in), fan_in = Cin/groups * kh * kw; gain sqrt(2)
        for every encoder conv (each is followed by BN), sqrt(2) for RCU conv1 and
        output_conv.2 (followed by ReLU), 0.5 for RCU conv2 (damped residual branch) and
        for layerK_rn, 1 for output_conv.0 and output_conv.4;
      * conv biases ~ U(-0.05, 0.05) (output_conv.4.bias: see below);
      * BatchNorm (non-trivial statistics): per layer a spread s ~ U(0.1, 0.5), then
        running_mean ~ N(0, s^2), running_var ~ U(0.5, 2), beta ~ N(0, 0.1^2),
        gamma ~ U(0.5, 1.5) -- except the last BN of each bottleneck (bn3),
        gamma ~ U(0.1, 0.3), so the residual stream grows slowly over 23 blocks;
      * num_batches_tracked stays 0 (as in a freshly built torchvision model).
    The pre-ReLU output has a seed-dependent offset of either sign (a random projection
    of 32 non-negative channels), so a fixed last bias could leave the output all zero.
    With probe_hw set (default), output_conv.4.bias is calibrated on a probe input
    randn(1, 3, *probe_hw) drawn next from the same generator: bias = -q rounded to a
    multiple of 1/1024, q = the (1 - positive_target) quantile of the bias-free output,
    so about `positive_target` of the pixels of a randn input are > 0 and the rest are
    exact zeros of the final ReLU (midas.md quirk 6).  The rounding makes the bias
    insensitive to the probe's float rounding (thread count, BLAS).
    """
    if model is None:
        model = MidasNet()
    g = torch.Generator().manual_seed(int(seed))
    r2 = math.sqrt(2.0)
    with torch.no_grad():
        for name, m in model.named_modules():
            if isinstance(m, nn.Conv2d):
                fan_in = m.weight[0].numel()
                if name.startswith("pretrained."):
                    gain = r2
                elif name.endswith("_rn"):
                    gain = 0.5
                elif name.endswith(".conv1"):
                    gain = r2
                elif name.endswith(".conv2"):
                    gain = 0.5
                elif name == "scratch.output_conv.2":
                    gain = r2
                else:  # output_conv.0 / .4
                    gain = 1.0
                m.weight.normal_(0.0, gain / math.sqrt(fan_in), generator=g)
                if m.bias is not None:
                    m.bias.uniform_(-0.05, 0.05, generator=g)
            elif isinstance(m, nn.BatchNorm2d):
                spread = float(torch.empty(()).uniform_(0.1, 0.5, generator=g))
                m.running_mean.normal_(0.0, spread, generator=g)
                m.running_var.uniform_(0.5, 2.0, generator=g)
                if name.endswith(".bn3"):
                    m.weight.uniform_(0.1, 0.3, generator=g)
                else:
                    m.weight.uniform_(0.5, 1.5, generator=g)
                m.bias.normal_(0.0, 0.1, generator=g)
                m.num_batches_tracked.zero_()
        model.eval()
        if probe_hw is not None:
            # calibrate the last bias on a probe input drawn from the same generator
            oc = model.scratch.output_conv
            probe = torch.randn((1, 3) + tuple(probe_hw), generator=g)
            _, inter = model(probe, return_intermediates=True)
            pre = F.conv2d(inter["head_2"], oc[4].weight)
            q = float(torch.quantile(pre.flatten().double(), 1.0 - positive_target))
            oc[4].bias.fill_(round(-q * 1024.0) / 1024.0)
    return model, model.state_dict()
