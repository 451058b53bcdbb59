"""PyTorch ground-truth model of the PWC-DC matcher ("flowNet") of DytanVO.

Written from /work/shared/spec/matching-pwc.md.  State-dict keys are identical to the
reference checkpoints (128 tensors incl. the unused `deconv2`).  Correlation and warp are
pure torch, so the model runs on CPU (the reference is CUDA-only).

Usage:
    net = PWCDCNet().eval()
    flow = net(x)                              # x [B,6,H,W] BGR/255, frame t then t+1
    flow, inter = net(x, return_intermediates=True)

Intermediate names (all float32 tensors, batch kept):
    input            [B,6,H,W]       network input
    c1_l, c2_l       l = 1..6        pyramid features of image 1 / image 2
                                     (output of conv{l}b, resp. conv6b), stride 2^l
    corr_l           l = 6..2        LeakyReLU(0.1)(Corr(c1_l, f2)) with f2 = c2_6 at l=6
                                     and f2 = warp_l otherwise; 81 channels
    up_flow_l        l = 5..2        deconv{l+1}(flow_{l+1})  (on the level-l grid, unscaled)
    up_feat_l        l = 5..2        upfeat{l+1}(dense_{l+1})
    warp_mask_l      l = 5..2        [B,1,h,w] binary validity mask of the warp (same for
                                     every channel)
    warp_l           l = 5..2        Warp(c2_l, up_flow_l * s_l) (already times the mask)
    x_l              l = 5..2        level input cat(corr_l, c1_l, up_flow_l, up_feat_l)
                                     (x_6 is corr_6, not stored twice)
    flow_l           l = 6..3        predict_flow{l}(dense_l)  (units: input px / 20)
    flow_2_pred      predict_flow2(dense_2)
    context          dc_conv7(...dc_conv1(dense_2))
    flow             flow_2_pred + context = final output [B,2,H/4,W/4]
  only with full=True (large):
    dense_l          l = 6..2        D_l, output of the dense block of level l
    dc_conv{k}       k = 1..6        context-network activations
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

MAX_DISP = 4
CORR_CH = (2 * MAX_DISP + 1) ** 2  # 81
LEVEL_CHANNELS = {1: 16, 2: 32, 3: 64, 4: 96, 5: 128, 6: 196}
# warp scale applied to the upsampled flow coming into level l: 20 / 2^l
WARP_SCALE = {5: 0.625, 4: 1.25, 3: 2.5, 2: 5.0}
DENSE_GROWTH = (128, 128, 96, 64, 32)


def _conv_lrelu(cin, cout, stride=1, padding=1, dilation=1):
    # Sequential(Conv2d, LeakyReLU): keys <name>.0.weight / <name>.0.bias
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride=stride, padding=padding, dilation=dilation, bias=True),
        nn.LeakyReLU(0.1))


def _predict(cin):
    return nn.Conv2d(cin, 2, 3, stride=1, padding=1, bias=True)


def _up(cin, cout):
    return nn.ConvTranspose2d(cin, cout, 4, stride=2, padding=1, bias=True)


def correlation(f1, f2, md=MAX_DISP):
    """Cost volume of matching-pwc.md section 4 (before the LeakyReLU).

    out[b, (dy+md)*(2md+1) + (dx+md), y, x] = sum_k f1[b,k,y,x] * f2[b,k,y+dy,x+dx] / C
    with f2 zero outside the map.  dx (column offset) varies fastest.
    """
    B, C, H, W = f1.shape
    assert f2.shape == f1.shape
    f2p = F.pad(f2, (md, md, md, md))  # zero padding
    outs = []
    for dy in range(-md, md + 1):
        for dx in range(-md, md + 1):
            shifted = f2p[:, :, md + dy: md + dy + H, md + dx: md + dx + W]
            outs.append((f1 * shifted).sum(dim=1, keepdim=True))
    out = torch.cat(outs, dim=1)
    return out / float(C)


def warp(x, flo, return_mask=False):
    """Backward warp of matching-pwc.md section 5 (grid_sample align_corners=True,
    zero padding, validity mask = bilinear weight sum of a ones map thresholded at 0.9999)."""
    B, C, H, W = x.shape
    gx = torch.arange(0, W, device=x.device).view(1, 1, 1, W).expand(B, 1, H, W).float()
    gy = torch.arange(0, H, device=x.device).view(1, 1, H, 1).expand(B, 1, H, W).float()
    px = gx + flo[:, 0:1]
    py = gy + flo[:, 1:2]
    nx = 2.0 * px / max(W - 1, 1) - 1.0
    ny = 2.0 * py / max(H - 1, 1) - 1.0
    grid = torch.cat((nx, ny), dim=1).permute(0, 2, 3, 1)
    out = F.grid_sample(x, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    ones = torch.ones_like(x)
    m = F.grid_sample(ones, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    m[m < 0.9999] = 0
    m[m > 0] = 1
    res = out * m
    if return_mask:
        return res, m
    return res


class PWCDCNet(nn.Module):
    """PWC-DC matcher. Attribute names define the state-dict keys (spec section 9)."""

    def __init__(self, md=MAX_DISP, flow_norm=20.0):
        super().__init__()
        assert md == MAX_DISP
        self.flow_norm = flow_norm  # stored, never applied in forward
        # feature pyramid (shared by both images)
        self.conv1a = _conv_lrelu(3, 16, stride=2)
        self.conv1aa = _conv_lrelu(16, 16)
        self.conv1b = _conv_lrelu(16, 16)
        self.conv2a = _conv_lrelu(16, 32, stride=2)
        self.conv2aa = _conv_lrelu(32, 32)
        self.conv2b = _conv_lrelu(32, 32)
        self.conv3a = _conv_lrelu(32, 64, stride=2)
        self.conv3aa = _conv_lrelu(64, 64)
        self.conv3b = _conv_lrelu(64, 64)
        self.conv4a = _conv_lrelu(64, 96, stride=2)
        self.conv4aa = _conv_lrelu(96, 96)
        self.conv4b = _conv_lrelu(96, 96)
        self.conv5a = _conv_lrelu(96, 128, stride=2)
        self.conv5aa = _conv_lrelu(128, 128)
        self.conv5b = _conv_lrelu(128, 128)
        self.conv6aa = _conv_lrelu(128, 196, stride=2)  # level 6: stride-2 conv is "6aa"
        self.conv6a = _conv_lrelu(196, 196)
        self.conv6b = _conv_lrelu(196, 196)
        self.leakyRELU = nn.LeakyReLU(0.1)

        # decoders: level input widths 81, 213, 181, 149, 117
        level_in = {6: CORR_CH}
        for l in (5, 4, 3, 2):
            level_in[l] = CORR_CH + LEVEL_CHANNELS[l] + 4
        self.dense_out = {}
        for l in (6, 5, 4, 3, 2):
            cin = level_in[l]
            for k, g in enumerate(DENSE_GROWTH):
                setattr(self, "conv%d_%d" % (l, k), _conv_lrelu(cin, g))
                cin += g
            self.dense_out[l] = cin
            setattr(self, "predict_flow%d" % l, _predict(cin))
            setattr(self, "deconv%d" % l, _up(2, 2))  # deconv2 exists but is never used
            if l != 2:
                setattr(self, "upfeat%d" % l, _up(cin, 2))
        c = self.dense_out[2]  # 565
        self.dc_conv1 = _conv_lrelu(c, 128, padding=1, dilation=1)
        self.dc_conv2 = _conv_lrelu(128, 128, padding=2, dilation=2)
        self.dc_conv3 = _conv_lrelu(128, 128, padding=4, dilation=4)
        self.dc_conv4 = _conv_lrelu(128, 96, padding=8, dilation=8)
        self.dc_conv5 = _conv_lrelu(96, 64, padding=16, dilation=16)
        self.dc_conv6 = _conv_lrelu(64, 32, padding=1, dilation=1)
        self.dc_conv7 = _predict(32)

    # -- building blocks --------------------------------------------------------------
    def pyramid(self, im):
        feats = {}
        x = im
        for l in range(1, 6):
            x = getattr(self, "conv%da" % l)(x)
            x = getattr(self, "conv%daa" % l)(x)
            x = getattr(self, "conv%db" % l)(x)
            feats[l] = x
        x = self.conv6aa(x)
        x = self.conv6a(x)
        x = self.conv6b(x)
        feats[6] = x
        return feats

    def dense(self, l, x):
        # newest features first: t_{k+1} = cat(conv_k(t_k), t_k)
        for k in range(5):
            x = torch.cat((getattr(self, "conv%d_%d" % (l, k))(x), x), dim=1)
        return x

    def context(self, d2, inter=None):
        x = d2
        for k in range(1, 7):
            x = getattr(self, "dc_conv%d" % k)(x)
            if inter is not None:
                inter["dc_conv%d" % k] = x
        return self.dc_conv7(x)

    # -- forward -----------------------------------------------------------------------
    def forward(self, x, return_intermediates=False, full=False):
        inter = {} if return_intermediates else None

        def keep(name, t):
            if inter is not None:
                inter[name] = t

        keep("input", x)
        im1 = x[:, 0:3]
        im2 = x[:, 3:6]
        f1 = self.pyramid(im1)
        f2 = self.pyramid(im2)
        for l in range(1, 7):
            keep("c1_%d" % l, f1[l])
            keep("c2_%d" % l, f2[l])

        corr = self.leakyRELU(correlation(f1[6], f2[6]))
        keep("corr_6", corr)
        d = self.dense(6, corr)
        if full:
            keep("dense_6", d)
        for l in (5, 4, 3, 2):
            hi = l + 1
            flow_hi = getattr(self, "predict_flow%d" % hi)(d)
            up_flow = getattr(self, "deconv%d" % hi)(flow_hi)
            up_feat = getattr(self, "upfeat%d" % hi)(d)
            w, m = warp(f2[l], up_flow * WARP_SCALE[l], return_mask=True)
            corr = self.leakyRELU(correlation(f1[l], w))
            xl = torch.cat((corr, f1[l], up_flow, up_feat), dim=1)
            keep("flow_%d" % hi, flow_hi)
            keep("up_flow_%d" % l, up_flow)
            keep("up_feat_%d" % l, up_feat)
            keep("warp_mask_%d" % l, m[:, 0:1])
            keep("warp_%d" % l, w)
            keep("corr_%d" % l, corr)
            keep("x_%d" % l, xl)
            d = self.dense(l, xl)
            if full:
                keep("dense_%d" % l, d)
        flow2 = self.predict_flow2(d)
        ctx = self.context(d, inter if full else None)
        out = flow2 + ctx
        keep("flow_2_pred", flow2)
        keep("context", ctx)
        keep("flow", out)
        if return_intermediates:
            return out, inter
        return out


# Keys in the order of the spec tables (pyramid, decoders 6..2, context).
def spec_key_list():
    keys = []
    for l in range(1, 6):
        for s in ("a", "aa", "b"):
            keys += ["conv%d%s.0.weight" % (l, s), "conv%d%s.0.bias" % (l, s)]
    for s in ("aa", "a", "b"):
        keys += ["conv6%s.0.weight" % s, "conv6%s.0.bias" % s]
    for l in (6, 5, 4, 3, 2):
        for k in range(5):
            keys += ["conv%d_%d.0.weight" % (l, k), "conv%d_%d.0.bias" % (l, k)]
        keys += ["predict_flow%d.weight" % l, "predict_flow%d.bias" % l,
                 "deconv%d.weight" % l, "deconv%d.bias" % l]
        if l != 2:
            keys += ["upfeat%d.weight" % l, "upfeat%d.bias" % l]
    for k in range(1, 7):
        keys += ["dc_conv%d.0.weight" % k, "dc_conv%d.0.bias" % k]
    keys += ["dc_conv7.weight", "dc_conv7.bias"]
    return keys


def conv_macs(net, H, W):
    """MACs of all convolutions / transposed convolutions (spec section 10 convention)."""
    total = 0
    per = {}
    hooks = []

    def hook(mod, inp, out):
        nonlocal total
        if isinstance(mod, nn.ConvTranspose2d):
            i = inp[0]
            macs = i.shape[2] * i.shape[3] * mod.in_channels * mod.out_channels * 16
        else:
            k = mod.kernel_size[0] * mod.kernel_size[1]
            macs = out.shape[2] * out.shape[3] * mod.out_channels * mod.in_channels * k
        per[mod._ref_name] = per.get(mod._ref_name, 0) + macs
        total += macs

    for name, mod in net.named_modules():
        if isinstance(mod, (nn.Conv2d, nn.ConvTranspose2d)):
            mod._ref_name = name
            hooks.append(mod.register_forward_hook(hook))
    with torch.no_grad():
        net(torch.zeros(1, 6, H, W))
    for h in hooks:
        h.remove()
    return total, per
