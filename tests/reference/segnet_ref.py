"""PyTorch ground-truth model of the first half of DytanVO's motion-segmentation network
(rigidmask `SegNet.forward_VCN`: pspnet features, coarse-to-fine VCN cost-volume flow,
optical expansion and depth change), written from /work/shared/spec/segnet.md sections
0-5, 7, 8 (notation of section 0; "§" below refers to that file).

Inference only: eval mode (BatchNorm with running statistics, eps 1e-5), float32, CPU.

State dict: the model's own `state_dict()` holds exactly the §7 keys of a released
`segnet-*.pth` (after stripping `module.`) except the detection branch: every used and
unused module (dc6..dc3_convo, f3d2v1/4/5/6, dcnetv5/6, fgnetv1..10, fgnet) plus the
alias spellings of §7.1 (f_modules.i, p_modules.i, dcN_conv.k, fuse_modules.i.k,
oor_modules.i are the same module objects, so aliases share storage).  The `det.` branch
(a DCNv2 DLA-34, §7.7) is omitted: it is never called and needs a compiled extension.
Soft-argmax displacement grids and warp pixel grids are computed, not stored (§1.3, §7.1).
MiDaS is not part of this model (see midas_ref.py).

Usage:
    net = SegNetVCN(exp_unc=True)          # True: segnet-sf (dcnet has 2 outputs)
    random_weights(net, seed=0)            # deterministic weights, non-trivial BN stats
    imgLR, imgL_noaug = prepare_input(bgr_a, bgr_b, mean_L, mean_R)
    flow2, oor2, dchange2, dc_unc = net.forward_vcn(imgLR)
    taps = {}; net.forward_vcn(imgLR, taps)        # every intermediate, see TAP NAMES
    save_checkpoint(net, "x.pth", mean_L, mean_R, iters=0)
    net2, mean_l, mean_r, missing = load_checkpoint("x.pth")   # variant from the name

Per-stage entry points (teacher forcing, §10): net.pspnet(x), net.cost_matching(level,
c1, c2, up_flow, flowh_prev, enth_prev), net.butterfly(level, cost), net.p_filter(level,
feat), flow_reg(cost), net.fuse(level, enth, flowh, c1), net.oor_head(level, enth,
flowh, c1), warp_features(x, flow), correlation_volume(c1n, warp), affine_expansion(flow2),
net.expansion_head(exp2, err2), net.depth_change(c12, dchange2, exp2, err2, out_hw).

TAP NAMES (all tensors as computed; batch axis kept; b = pairs, normally 1):
  pspnet.conv1      [2b,32,H/2,W/2]   stem output (convbnrelu1_3)
  pspnet.pool1      [2b,32,H/4,W/4]   max-pool
  pspnet.rconv3     [2b,64,H/8,W/8]   res_block3
  pspnet.conv4e / conv5e / conv6e     res_block5 / 6 / 7 outputs (128 ch, /16 /32 /64)
  pspnet.conv6      [2b,128,H/64,W/64] pyramid-pooling output (= returned conv6)
  pspnet.conv5 / conv4 / conv3 / conv2  decoder outputs (128/128/64/64 ch, /32 /16 /8 /4)
  per level L = 0..4 (pyramid level 6-L), prefix "L<L>.":
    c1n, c2n        [b,C,h,w]      channel-normalised features of image t / t+1
    up_flow         [b,2,h,w]      2 * BL(flow_{L-1})                    (L > 0)
    warp, warp_mask [b,C,h,w], [b,1,h,w] (float 0/1)  warped c2n, validity (L > 0)
    cost            [b,C,9,9,h,w]  correlation after LReLU (u = x offset first)
    bf.proj         [b,Cb,9,9,h,w] ReLU(projfeat4d(cost))
    bf.out1, bf.out2   conva1 / conva2 outputs (5x5 / 3x3 displacements; h,w halved at L4)
    bf.out2b        convb3(out2);  bf.out1b  convb2(TL(out2b) + out1)
    feat            [b,Cb,9,9,h,w] f_L output (= convb1(...))
    cost_p          [b,Cb,9,9,h,w] p_L output (the soft-argmax scores)
    argmax          [b*Cb,h,w] int64  flat index a*9+b of the winning displacement
    flowhh, enthh   [b*Cb,2,h,w]   flow_reg outputs (flow in level pixels, before + up_flow;
                                   [local, global] entropies)
    flowh, enth     [b,2K,h,w]     all hypotheses (current level first), channel 2k+comp
    va              [b,2K,h,w]     fusion logits (fuse_L output)
    flow            [b,2,h,w]      fused flow
    oor             [b,h,w]        out-of-range logit (only L = 4)
  flow2 [b,2,H/4,W/4], oor2 [b,H/4,W/4]
  exp2, err2        [b,1,H/4,W/4]  optical expansion and fit error (§4)
  f3d2.pred2        [b,1,H/4,W/4]  f3d2 bfmodule output
  dchange2_exp      [b,1,H/4,W/4]  -ln(exp2) + pred2/200 (before the depth-change net)
  dcneto            [b,2|1,H/4,W/4] 0.005 * dcnet output
  dchange2_low      [b,1,H/4,W/4]  dchange2_exp + dcneto[:,0:1]
  dchange2          [b,1,H,W]      BL of dchange2_low (returned)
  dc_unc            [b,H,W]        BL of dcneto[:,1:2] (zeros for the KITTI variant)
Pass a `Taps(only=(...))` instead of a dict to keep only names starting with the given
prefixes (the L4 cost volume alone is 573 MB at 576x768).
"""

import math
from collections import OrderedDict

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

BN_EPS = 1e-5
LRELU_SLOPE = 0.1
MAX_DISP = 4                         # md at every level (§3.1)
NDISP = 2 * MAX_DISP + 1             # 9 displacements per axis
WINDOW = 3                           # truncation half-width of flow_reg (7x7, §3.5)
FEAT_CH = (128, 128, 128, 64, 64)    # c1/c2 channels per level L = 0..4
COST_CH = (16, 16, 16, 16, 12)       # Cb per level
FULL_4D = (False, False, False, False, True)
FUSION_IN = (192, 256, 320, 320, 368)
FUSION_CH = (128, 128, 128, 96, 64, 32)
FUSION_DIL = (1, 2, 4, 8, 16, 1)
LEVEL_NAMES = ("6", "5", "4", "3", "2")  # module suffix of level L (f6 ... f2)
OOR_LEVELS = (4,)                     # out-of-range head evaluated only at L = 4 (§3.2.8)
EXP_SCALE = 1.0 / 200                 # pred2 / dcnet output multiplier (a float32 multiply)


# ---------------------------------------------------------------------------------------
# taps
# ---------------------------------------------------------------------------------------
class Taps(OrderedDict):
    """Intermediate store that keeps only names starting with one of `only` (None = all)."""

    def __init__(self, only=None):
        super().__init__()
        self.only = tuple(only) if only is not None else None

    def wants(self, name):
        return self.only is None or name.startswith(self.only)


def _tap(taps, name, t):
    if taps is None:
        return
    wants = getattr(taps, "wants", None)
    if wants is None or wants(name):
        taps[name] = t.detach()


def bl(x, size):
    """BL (§0.1): bilinear, explicit size, align_corners=False (the deprecated F.upsample)."""
    return F.interpolate(x, size=tuple(int(s) for s in size), mode="bilinear",
                         align_corners=False)


# ---------------------------------------------------------------------------------------
# 2-D blocks (§0 shorthands; attribute names give the §7.2 keys)
# ---------------------------------------------------------------------------------------
def _bn2(c):
    return nn.BatchNorm2d(c, eps=BN_EPS)


def _bn3(c):
    return nn.BatchNorm3d(c, eps=BN_EPS)


class CBR(nn.Module):
    """Conv2d without bias -> BN -> LReLU(0.1); keys cbr_unit.0 / cbr_unit.1."""

    def __init__(self, cin, cout, k, stride=1, padding=None):
        super().__init__()
        pad = k // 2 if padding is None else padding
        self.cbr_unit = nn.Sequential(nn.Conv2d(cin, cout, k, stride, pad, bias=False),
                                      _bn2(cout), nn.LeakyReLU(LRELU_SLOPE))

    def forward(self, x):
        return self.cbr_unit(x)


class CB(nn.Module):
    """Conv2d without bias -> BN; keys cb_unit.0 / cb_unit.1."""

    def __init__(self, cin, cout, k, stride=1, padding=None):
        super().__init__()
        pad = k // 2 if padding is None else padding
        self.cb_unit = nn.Sequential(nn.Conv2d(cin, cout, k, stride, pad, bias=False),
                                     _bn2(cout))

    def forward(self, x):
        return self.cb_unit(x)


class ResidualBlock(nn.Module):
    """RB (§0): LReLU(CB(CBR(x)) + shortcut); 1x1/stride conv + BN shortcut if the shape
    changes.  Registration order convbnrelu1, convbn2, downsample (upstream key order)."""

    def __init__(self, cin, cout, stride):
        super().__init__()
        self.convbnrelu1 = CBR(cin, cout, 3, stride, 1)
        self.convbn2 = CB(cout, cout, 3, 1, 1)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False),
                                            _bn2(cout))

    def forward(self, x):
        out = self.convbn2(self.convbnrelu1(x))
        res = x if self.downsample is None else self.downsample(x)
        return F.leaky_relu(out + res, LRELU_SLOPE)


def res_stage(cin, cout, stride):
    """One residual block wrapped like upstream _make_layer (keys `<name>.0.*`)."""
    return nn.Sequential(ResidualBlock(cin, cout, stride))


def vc(cin, cout, dilation=1):
    """VC (§0): 3x3 conv with bias, padding = dilation -> BN -> LReLU (keys .0 / .1)."""
    return nn.Sequential(nn.Conv2d(cin, cout, 3, 1, dilation, dilation, bias=True),
                         _bn2(cout), nn.LeakyReLU(LRELU_SLOPE))


def pyramid_pool_kernels(h, w, levels=3):
    """§2.1 steps 1-2: pooling kernels (= strides) in path order 0, 1, 2 (finest first)."""
    qs = np.linspace(1, min(h, w) // 2, levels).astype(int)  # trunc of the float linspace
    ks = [(int(h / q), int(w / q)) for q in qs]
    return ks[::-1]


class PyramidPooling(nn.Module):
    """§2.1: x + sum_i (1/3) BL(CBR_1x1(avgpool_i(x))), halved, LReLU."""

    def __init__(self, channels=128, levels=3):
        super().__init__()
        self.levels = levels
        self.path_module_list = nn.ModuleList(
            [CBR(channels, channels, 1, 1, 0) for _ in range(levels)])

    def forward(self, x):
        h, w = x.shape[2:]
        acc = x
        for k, path in zip(pyramid_pool_kernels(h, w, self.levels), self.path_module_list):
            pooled = F.avg_pool2d(x, k, stride=k, padding=0)  # floor mode: remainders dropped
            acc = acc + (1.0 / self.levels) * bl(path(pooled), (h, w))
        return F.leaky_relu(acc / 2.0, LRELU_SLOPE)


def _upconv(cin, cout):
    # element 0 is the never-executed nearest Upsample of §2 / §9.7 (keeps the ".1" keys)
    return nn.Sequential(nn.Upsample(scale_factor=2), CBR(cin, cout, 3))


class PSPNet(nn.Module):
    """Feature extractor of §2 (is_proj = False)."""

    def __init__(self):
        super().__init__()
        self.convbnrelu1_1 = CBR(3, 16, 3, 2, 1)
        self.convbnrelu1_2 = CBR(16, 16, 3, 1, 1)
        self.convbnrelu1_3 = CBR(16, 32, 3, 1, 1)
        self.res_block3 = res_stage(32, 64, 2)
        self.res_block5 = res_stage(64, 128, 2)
        self.res_block6 = res_stage(128, 128, 2)
        self.res_block7 = res_stage(128, 128, 2)
        self.pyramid_pooling = PyramidPooling(128, 3)
        self.upconv6 = _upconv(128, 64)
        self.iconv5 = CBR(192, 128, 3)
        self.upconv5 = _upconv(128, 64)
        self.iconv4 = CBR(192, 128, 3)
        self.upconv4 = _upconv(128, 64)
        self.iconv3 = CBR(128, 64, 3)
        self.upconv3 = _upconv(64, 32)
        self.iconv2 = CBR(64, 64, 3)

    @staticmethod
    def _decode(up, iconv, coarse, skip):
        # concat order [skip, upconv(BL(coarse -> skip size))] (§2)
        return iconv(torch.cat((skip, up[1](bl(coarse, skip.shape[2:]))), 1))

    def forward(self, x, taps=None):
        conv1 = self.convbnrelu1_3(self.convbnrelu1_2(self.convbnrelu1_1(x)))
        pool1 = F.max_pool2d(conv1, 3, 2, 1)
        rconv3 = self.res_block3(pool1)
        conv4e = self.res_block5(rconv3)
        conv5e = self.res_block6(conv4e)
        conv6e = self.res_block7(conv5e)
        conv6 = self.pyramid_pooling(conv6e)
        conv5 = self._decode(self.upconv6, self.iconv5, conv6, conv5e)
        conv4 = self._decode(self.upconv5, self.iconv4, conv5, conv4e)
        conv3 = self._decode(self.upconv4, self.iconv3, conv4, rconv3)
        conv2 = self._decode(self.upconv3, self.iconv2, conv3, pool1)
        for name, t in (("conv1", conv1), ("pool1", pool1), ("rconv3", rconv3),
                        ("conv4e", conv4e), ("conv5e", conv5e), ("conv6e", conv6e),
                        ("conv6", conv6), ("conv5", conv5), ("conv4", conv4),
                        ("conv3", conv3), ("conv2", conv2)):
            _tap(taps, "pspnet." + name, t)
        return conv6, conv5, conv4, conv3, conv2


class BFModule(nn.Module):
    """bfmodule (feat=False) / bfmodule_feat (feat=True) of §4.1.

    forward returns (pred2,) resp. (pred2, conv2); with side_outputs=True the dead
    proj6..proj3 predictions the reference also computes are appended (MAC accounting)."""

    def __init__(self, cin, cout, feat=False):
        super().__init__()
        self.feat = feat
        self.side_outputs = False
        self.proj = CBR(cin, 64, 1, 1, 0)
        self.res_block3 = res_stage(64, 64, 2)
        self.res_block5 = res_stage(64, 64, 2)
        self.res_block6 = res_stage(64, 64, 2)
        self.res_block7 = res_stage(64, 128, 2)
        self.pyramid_pooling = PyramidPooling(128, 3)
        self.upconv6 = CBR(128, 64, 3)
        self.upconv5 = CBR(64, 32, 3)
        self.upconv4 = CBR(64, 32, 3)
        self.upconv3 = CBR(64, 32, 3)
        self.iconv5 = CBR(128, 64, 3)
        self.iconv4 = CBR(96, 64, 3)
        self.iconv3 = CBR(96, 64, 3)
        if feat:
            self.iconv2 = CBR(96, 64, 3)
        else:
            self.iconv2 = nn.Sequential(CBR(96, 64, 3), nn.Conv2d(64, cout, 3, 1, 1))
        self.proj6 = nn.Conv2d(128, cout, 3, 1, 1)
        self.proj5 = nn.Conv2d(64, cout, 3, 1, 1)
        self.proj4 = nn.Conv2d(64, cout, 3, 1, 1)
        self.proj3 = nn.Conv2d(64, cout, 3, 1, 1)
        if feat:
            self.proj2 = nn.Conv2d(64, cout, 3, 1, 1)

    @staticmethod
    def _decode(up, iconv, coarse, skip):
        return iconv(torch.cat((skip, up(bl(coarse, skip.shape[2:]))), 1))

    def forward(self, x):
        proj = self.proj(x)
        r3 = self.res_block3(proj)
        r4 = self.res_block5(r3)
        r5 = self.res_block6(r4)
        r6 = self.pyramid_pooling(self.res_block7(r5))
        i5 = self._decode(self.upconv6, self.iconv5, r6, r5)
        i4 = self._decode(self.upconv5, self.iconv4, i5, r4)
        i3 = self._decode(self.upconv4, self.iconv3, i4, r3)
        top = self._decode(self.upconv3, self.iconv2, i3, proj)
        out = (self.proj2(top), top) if self.feat else (top,)
        if self.side_outputs:  # dead compute of the reference (§4.1, §9.17)
            out = out + (self.proj3(i3), self.proj4(i4), self.proj5(i5), self.proj6(r6))
        return out


# ---------------------------------------------------------------------------------------
# 4-D volumes (§3.3, §3.4): tensors (b, c, u, v, h, w), u = x offset
# ---------------------------------------------------------------------------------------
def _conv3d_of(m):
    return m[0] if isinstance(m, nn.Sequential) else m


class ProjFeat4d(nn.Module):
    """projfeat4d: 1x1x1 Conv3d (stride (s,s,1), no bias) on the UV view, then BN3d."""

    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv3d(cin, cout, 1, (stride, stride, 1), 0, bias=False)
        self.bn = _bn3(cout)

    def forward(self, x):
        b, c, u, v, h, w = x.shape
        y = self.bn(self.conv1(x.reshape(b, c, u, v, h * w)))
        return y.reshape(b, y.shape[1], y.shape[2], y.shape[3], h, w)


class SepConv4d(nn.Module):
    """sepConv4d: conv2 ((k,k,1) on the UV view) runs first -> ReLU -> conv1 ((1,k,k) on
    the HW view, strided only when full); BN after each conv when with_bn, else biases."""

    def __init__(self, c, stride=1, with_bn=True, ksize=3, full=False):
        super().__init__()
        p = ksize // 2
        s_hw = stride if full else 1
        conv1 = nn.Conv3d(c, c, (1, ksize, ksize), (1, s_hw, s_hw), (0, p, p),
                          bias=not with_bn)
        conv2 = nn.Conv3d(c, c, (ksize, ksize, 1), (stride, stride, 1), (p, p, 0),
                          bias=not with_bn)
        self.conv1 = nn.Sequential(conv1, _bn3(c)) if with_bn else conv1
        self.conv2 = nn.Sequential(conv2, _bn3(c)) if with_bn else conv2

    def forward(self, x):
        b, c, u, v, h, w = x.shape
        y = F.relu(self.conv2(x.reshape(b, c, u, v, h * w)))
        u2, v2 = y.shape[2], y.shape[3]
        y = self.conv1(y.reshape(b, c, u2 * v2, h, w))
        return y.reshape(b, c, u2, v2, y.shape[3], y.shape[4])


class SepConv4dBlock(nn.Module):
    """sepConv4dBlock: ReLU(skip + conv2(ReLU(conv1(x)))); strided skip = projfeat4d
    (full=False) or a k=1 sepConv4d (full=True).  Registration: downsample, conv1, conv2."""

    def __init__(self, c, stride, full):
        super().__init__()
        self.downsample = None
        if stride != 1:
            self.downsample = (SepConv4d(c, stride, True, 1, full) if full
                               else ProjFeat4d(c, c, stride))
        self.conv1 = SepConv4d(c, stride, True, 3, full)
        self.conv2 = SepConv4d(c, 1, True, 3, full)

    def forward(self, x):
        out = F.relu(self.conv1(x))
        skip = x if self.downsample is None else self.downsample(x)
        return F.relu(skip + self.conv2(out))


def upsample_4d(x, uv, hw):
    """§3.3 steps 5/6: TL over the UV view (flattened h*w axis kept), then TL over the HW
    view (flattened u*v axis kept); both trilinear, align_corners=False."""
    b, c, u, v, h, w = x.shape
    t = F.interpolate(x.reshape(b, c, u, v, h * w), size=(uv[0], uv[1], h * w),
                      mode="trilinear", align_corners=False)
    t = F.interpolate(t.reshape(b, c, uv[0] * uv[1], h, w), size=(uv[0] * uv[1], hw[0], hw[1]),
                      mode="trilinear", align_corners=False)
    return t.reshape(b, c, uv[0], uv[1], hw[0], hw[1])


class Butterfly4D(nn.Module):
    """butterfly4D(Ca -> Cb, withbn=True, full) of §3.3."""

    def __init__(self, ca, cb, full):
        super().__init__()
        self.proj = nn.Sequential(ProjFeat4d(ca, cb, 1), nn.ReLU())
        self.conva1 = SepConv4dBlock(cb, 2, full)
        self.conva2 = SepConv4dBlock(cb, 2, full)
        self.convb3 = SepConv4dBlock(cb, 1, full)
        self.convb2 = SepConv4dBlock(cb, 1, full)
        self.convb1 = SepConv4dBlock(cb, 1, full)

    def forward(self, cost, taps=None, prefix=""):
        out = self.proj(cost)
        out1 = self.conva1(out)
        out2 = self.conva2(out1)
        out2b = self.convb3(out2)
        out1b = self.convb2(upsample_4d(out2b, out1.shape[2:4], out1.shape[4:6]) + out1)
        res = self.convb1(upsample_4d(out1b, out.shape[2:4], out.shape[4:6]) + out)
        for name, t in (("proj", out), ("out1", out1), ("out2", out2), ("out2b", out2b),
                        ("out1b", out1b)):
            _tap(taps, prefix + "bf." + name, t)
        return res


# ---------------------------------------------------------------------------------------
# matching primitives (§3.2, §3.5)
# ---------------------------------------------------------------------------------------
def normalize_features(c):
    """§3.2 step 1: c / (||c||_2 over channels + 1e-9)."""
    return c / (c.norm(dim=1, keepdim=True) + 1e-9)


def warp_features(x, flow):
    """§3.2 step 2 (WarpModule): grid_sample(align_corners=True, zero padding) at
    (x + flow_x, y + flow_y), times the strict mask |gx| < 1 and |gy| < 1 (§9.2: zero flow
    zeroes the outermost ring).  Returns (warped, mask [b,1,h,w] float)."""
    b, c, h, w = x.shape
    gx = torch.arange(w, dtype=x.dtype).view(1, 1, w) + flow[:, 0]
    gy = torch.arange(h, dtype=x.dtype).view(1, h, 1) + flow[:, 1]
    # same operation order as the reference: 2*v first, then / (n-1), then -1
    nx = 2.0 * gx / max(w - 1, 1) - 1.0
    ny = 2.0 * gy / max(h - 1, 1) - 1.0
    grid = torch.stack((nx, ny), dim=3)
    out = F.grid_sample(x, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    mask = ((nx.abs() < 1) & (ny.abs() < 1)).unsqueeze(1).to(x.dtype)
    return out * mask, mask


def correlation_volume(c1n, warp, md=MAX_DISP):
    """§3.2 step 3: cost[b,c,i,j,y,x] = c1n[b,c,y,x] * warp[b,c,y+j-md,x+i-md] (per channel,
    no sum), 0 where the target pixel is outside the map; then LReLU(0.1).
    Axis i (u) is the x offset, axis j (v) the y offset (§9.1)."""
    b, c, h, w = c1n.shape
    d = 2 * md + 1
    cost = c1n.new_zeros((b, c, d, d, h, w))
    for i in range(d):
        dx = i - md
        x0, x1 = max(0, -dx), min(w, w - dx)
        for j in range(d):
            dy = j - md
            y0, y1 = max(0, -dy), min(h, h - dy)
            if x0 < x1 and y0 < y1:
                cost[:, :, i, j, y0:y1, x0:x1] = (c1n[:, :, y0:y1, x0:x1]
                                                  * warp[:, :, y0 + dy:y1 + dy, x0 + dx:x1 + dx])
    return F.leaky_relu(cost, LRELU_SLOPE)


def displacement_grids(u, v, md=MAX_DISP, dtype=torch.float32):
    """§3.5 buffers: flowx[a,b] = a - md (first axis = x offset), flowy[a,b] = b - md."""
    a = torch.arange(u, dtype=dtype) - md
    b = torch.arange(v, dtype=dtype) - md
    flowx = a.view(1, u, 1, 1, 1).expand(1, u, v, 1, 1)
    flowy = b.view(1, 1, v, 1, 1).expand(1, u, v, 1, 1)
    return flowx, flowy


def _entropy(p):
    # sum over both displacement axes (u first, as the reference) of -p ln clamp(p)
    return (-p * torch.clamp(p, 1e-9, 1 - 1e-9).log()).sum(1).sum(1)


def flow_reg(cost, md=MAX_DISP, wsize=WINDOW, return_argmax=False):
    """§3.5 truncated soft-argmax with entropies (ent=True, fac=1).

    cost [n,u,v,h,w] -> flow [n,2,h,w] (x, y in level pixels), ent [n,2,h,w] (local,
    global).  Argmax over the flattened u*v scores (ties: lowest flat index), window =
    7x7 max-pool dilation of the one-hot (clipped at the borders), softmax of the
    windowed scores (-inf outside).  The NaN fallback of §3.5.4 is omitted (dead for
    finite input)."""
    n, u, v, h, w = cost.shape
    flat = cost.reshape(n, u * v, h, w)
    idx = flat.argmax(1, keepdim=True)
    onehot = torch.zeros_like(flat).scatter_(1, idx, 1.0)
    window = F.max_pool3d(onehot.view(n, 1, u, v, h * w), (2 * wsize + 1, 2 * wsize + 1, 1),
                          stride=1, padding=(wsize, wsize, 0)).view(n, u, v, h, w)
    masked = torch.where(window > 0, cost, torch.full_like(cost, -math.inf))
    p = F.softmax(masked.reshape(n, u * v, h, w), 1).view(n, u, v, h, w)
    flowx, flowy = displacement_grids(u, v, md, cost.dtype)
    out_x = (p * flowx).sum(1).sum(1)
    out_y = (p * flowy).sum(1).sum(1)
    local = _entropy(p) / math.log((2 * wsize + 1) ** 2)  # ln 49 even when clipped (§9.3)
    pg = F.softmax(flat, 1).view(n, u, v, h, w)
    glob = _entropy(pg) / math.log(u * v)
    flow = torch.stack((out_x, out_y), 1)
    ent = torch.stack((local, glob), 1)
    if return_argmax:
        return flow, ent, idx[:, 0]
    return flow, ent


# ---------------------------------------------------------------------------------------
# optical expansion (§4)
# ---------------------------------------------------------------------------------------
def pixel_grid(b, h, w, dtype=torch.float32):
    """pref of §4: channel 0 = column index x, channel 1 = row index y."""
    xs = torch.arange(w, dtype=dtype).view(1, 1, w).expand(b, h, w)
    ys = torch.arange(h, dtype=dtype).view(1, h, 1).expand(b, h, w)
    return torch.stack((xs, ys), 1)


def _neighbour_offsets(p):
    """3x3 neighbourhood (zero padding: an outside neighbour is the point (0,0)) minus the
    centre, [b,2,9,h,w], neighbour k = 3*(dy+1) + (dx+1)."""
    b, _, h, w = p.shape
    nb = F.unfold(p, 3, padding=1).view(b, 2, 9, h, w)
    return nb - p[:, :, None]


def affine_expansion(flow2):
    """§4: per-pixel least-squares 2x2 affine fit of the 3x9 neighbourhood in float32.

    Returns (exp [b,1,h,w], err [b,1,h,w]).  Sums over the 9 neighbours run sequentially
    in k order (deterministic; the reference uses batched matmuls, same maths)."""
    b, _, h, w = flow2.shape
    pref = pixel_grid(b, h, w, flow2.dtype)
    P = _neighbour_offsets(pref)
    Q = _neighbour_offsets(pref + flow2)
    px, py, qx, qy = P[:, 0], P[:, 1], Q[:, 0], Q[:, 1]

    def ksum(t):
        acc = t[:, 0]
        for k in range(1, 9):
            acc = acc + t[:, k]
        return acc

    g00, g01, g11 = ksum(px * px), ksum(px * py), ksum(py * py)
    g10 = g01
    det = g00 * g11 - g10 * g01
    dclamp = torch.clamp(det, min=1e-10)
    i00, i01, i10, i11 = g11 / dclamp, -g01 / dclamp, -g10 / dclamp, g00 / dclamp
    m00, m01 = ksum(qx * px), ksum(qx * py)   # (Q P^T)
    m10, m11 = ksum(qy * px), ksum(qy * py)
    a00, a01 = m00 * i00 + m01 * i10, m00 * i01 + m01 * i11
    a10, a11 = m10 * i00 + m11 * i10, m10 * i01 + m11 * i11
    rx = a00[:, None] * px + a01[:, None] * py - qx
    ry = a10[:, None] * px + a11[:, None] * py - qy
    err = ksum(torch.sqrt(rx * rx + ry * ry)) / 9.0
    exp = torch.sqrt(torch.clamp((a00 * a11 - a10 * a01).abs(), min=1e-10))
    exp = torch.clamp(exp, 0.5, 2.0)
    exp = torch.where(err > 0.1, torch.ones_like(exp), exp)
    return exp[:, None], err[:, None]


# ---------------------------------------------------------------------------------------
# the network
# ---------------------------------------------------------------------------------------
def _fusion_module(cin, cout):
    """dcN_conv / dcN_convo layout of §3.2: six VC with dilations 1,2,4,8,16,1 + Conv."""
    mods, c = [], cin
    for co, d in zip(FUSION_CH, FUSION_DIL):
        mods.append(vc(c, co, d))
        c = co
    mods.append(nn.Conv2d(c, cout, 3, 1, 1, bias=True))
    return mods


class SegNetVCN(nn.Module):
    """rigidmask SegNet minus MiDaS and the detection branch; forward_vcn of §3-§5.

    exp_unc=True: dcnet = bfmodule(128, 2) (segnet-sf); False: bfmodule(128, 1)
    (segnet-kitti, dc_unc = 0).  Attribute order = upstream registration order, so the
    state_dict order matches a released file (minus det / midas / the computed buffers)."""

    def __init__(self, exp_unc=True):
        super().__init__()
        self.exp_unc = exp_unc
        self.pspnet = PSPNet()
        for L, n in enumerate(LEVEL_NAMES):
            setattr(self, "f" + n, Butterfly4D(FEAT_CH[L], COST_CH[L], FULL_4D[L]))
            setattr(self, "p" + n, SepConv4d(COST_CH[L], 1, with_bn=False, full=FULL_4D[L]))
        hyps = np.cumsum(COST_CH)  # K per level: 16, 32, 48, 64, 76
        fusion = []
        for L, n in enumerate(LEVEL_NAMES):
            mods = _fusion_module(FUSION_IN[L], 2 * int(hyps[L]))
            for k, m in enumerate(mods, start=1):
                setattr(self, "dc%s_conv%d" % (n, k), m)
            fusion.append(mods)
        for n, mods in zip(LEVEL_NAMES, fusion):  # alias dcN_conv.k (§7.1)
            setattr(self, "dc%s_conv" % n, nn.Sequential(*mods))
        for L, n in enumerate(LEVEL_NAMES):
            setattr(self, "dc%s_convo" % n, nn.Sequential(*_fusion_module(FUSION_IN[L], 1)))
        # expansion branch (v1, v4, v5, v6 unused, §7.6)
        self.f3d2v1 = vc(64, 32)
        self.f3d2v2 = vc(1, 32)
        self.f3d2v3 = vc(1, 32)
        self.f3d2v4 = vc(1, 32)
        self.f3d2v5 = vc(64, 32)
        self.f3d2v6 = vc(12 * 81, 32)
        self.f3d2 = BFModule(64, 1)
        # depth-change net (v5, v6 unused)
        self.dcnetv1 = vc(64, 32)
        self.dcnetv2 = vc(1, 32)
        self.dcnetv3 = vc(1, 32)
        self.dcnetv4 = vc(1, 32)
        self.dcnetv5 = vc(12 * 81, 32)
        self.dcnetv6 = vc(4, 32)
        self.dcnet = BFModule(128, 2 if exp_unc else 1)
        # segmentation head of forward() (§6.7): present in the files, not run here
        for k in range(1, 9):
            setattr(self, "fgnetv%d" % k, vc(1, 16))
        self.fgnetv9 = vc(3, 16)
        self.fgnetv10 = vc(3, 16)
        self.fgnet = BFModule(160, 7, feat=True)
        # (upstream registers midas and det here; omitted)
        self.f_modules = nn.ModuleList([getattr(self, "f" + n) for n in LEVEL_NAMES])
        self.p_modules = nn.ModuleList([getattr(self, "p" + n) for n in LEVEL_NAMES])
        self.oor_modules = nn.ModuleList([getattr(self, "dc%s_convo" % n) for n in LEVEL_NAMES])
        self.fuse_modules = nn.ModuleList([getattr(self, "dc%s_conv" % n) for n in LEVEL_NAMES])

    # -- stages ------------------------------------------------------------------------
    def butterfly(self, level, cost, taps=None):
        return self.f_modules[level](cost, taps, "L%d." % level)

    def p_filter(self, level, feat):
        return self.p_modules[level](feat)

    def fuse(self, level, enth, flowh, c1):
        """§3.2 step 9: va = fuse_L([enth, flowh, c1]); softmax over K per component."""
        b, _, h, w = flowh.shape
        va = self.fuse_modules[level](torch.cat((enth, flowh, c1), 1))
        wts = F.softmax(va.view(b, -1, 2, h, w), 1)
        flow = (flowh.view(b, -1, 2, h, w) * wts).sum(1)
        return flow, va

    def oor_head(self, level, enth, flowh, c1):
        """§3.2 step 8: out-of-range logit [b,h,w]."""
        return self.oor_modules[level](torch.cat((enth, flowh, c1), 1))[:, 0]

    def cost_matching(self, level, c1, c2, up_flow, flowh_prev, enth_prev, taps=None):
        """§3.2, one level.  Returns (flow, flowh, enth, oor); oor is None unless
        level is in OOR_LEVELS."""
        t = "L%d." % level
        c1n, c2n = normalize_features(c1), normalize_features(c2)
        _tap(taps, t + "c1n", c1n)
        _tap(taps, t + "c2n", c2n)
        if level == 0:
            warp = c2n
        else:
            warp, mask = warp_features(c2n, up_flow)
            _tap(taps, t + "up_flow", up_flow)
            _tap(taps, t + "warp", warp)
            _tap(taps, t + "warp_mask", mask)
        cost = correlation_volume(c1n, warp)
        _tap(taps, t + "cost", cost)
        feat = self.butterfly(level, cost, taps)
        del cost
        _tap(taps, t + "feat", feat)
        cost_p = self.p_filter(level, feat)
        _tap(taps, t + "cost_p", cost_p)
        b, cb, u, v, h, w = cost_p.shape
        flowhh, enthh, idx = flow_reg(cost_p.reshape(b * cb, u, v, h, w), return_argmax=True)
        _tap(taps, t + "argmax", idx)
        _tap(taps, t + "flowhh", flowhh)
        _tap(taps, t + "enthh", enthh)
        hyp = flowhh.view(b, cb, 2, h, w)
        if level > 0:
            hyp = hyp + up_flow[:, None]
        hyp = hyp.reshape(b, cb * 2, h, w)
        ent = enthh.view(b, cb * 2, h, w)
        if level == 0:
            flowh, enth = hyp, ent
        else:  # append the coarser hypotheses: x2 before resizing, entropies unscaled
            flowh = torch.cat((hyp, bl(flowh_prev * 2, (h, w))), 1)
            enth = torch.cat((ent, bl(enth_prev, (h, w))), 1)
        _tap(taps, t + "flowh", flowh)
        _tap(taps, t + "enth", enth)
        oor = None
        if level in OOR_LEVELS:
            oor = self.oor_head(level, enth, flowh, c1)
            _tap(taps, t + "oor", oor)
        flow, va = self.fuse(level, enth, flowh, c1)
        _tap(taps, t + "va", va)
        _tap(taps, t + "flow", flow)
        return flow, flowh, enth, oor

    def expansion_head(self, exp2, err2, taps=None):
        """§4 f3d2 branch: returns (dchange2 = -ln exp2 + pred2/200, pred2)."""
        x = torch.cat((self.f3d2v2(-exp2.log()), self.f3d2v3(err2)), 1)
        pred2 = self.f3d2(x)[0]
        _tap(taps, "f3d2.pred2", pred2)
        return -exp2.log() + EXP_SCALE * pred2, pred2

    def depth_change(self, c12, dchange2, exp2, err2, out_hw, taps=None):
        """§5: returns (dchange2 [b,1,H,W], dc_unc [b,H,W], dcneto [b,Co,h,w])."""
        x = torch.cat((self.dcnetv1(c12), self.dcnetv2(dchange2), self.dcnetv3(-exp2.log()),
                       self.dcnetv4(err2)), 1)
        dcneto = EXP_SCALE * self.dcnet(x)[0]
        low = dchange2 + dcneto[:, 0:1]
        unc = dcneto[:, 1:2] if dcneto.shape[1] > 1 else torch.zeros_like(dcneto)
        _tap(taps, "dcneto", dcneto)
        _tap(taps, "dchange2_low", low)
        return bl(low, out_hw), bl(unc, out_hw)[:, 0], dcneto

    def forward_vcn(self, imgLR, taps=None):
        """§3-§5 for imgLR [2b,3,H,W] (images t first, then t+1; H, W multiples of 64).
        Returns flow2 [b,2,H/4,W/4], oor2 [b,H/4,W/4], dchange2 [b,1,H,W], dc_unc [b,H,W]."""
        H, W = imgLR.shape[2:]
        if H % 64 or W % 64:
            raise ValueError("SegNet input must be a multiple of 64, got %dx%d" % (H, W))
        bs = imgLR.shape[0] // 2
        feats = self.pspnet(imgLR, taps)
        flow = flowh = enth = oor = up_flow = None
        for level in range(5):
            c = feats[level]
            stride = 2 ** (6 - level)
            if level > 0:  # resize first, then x2 (§3.1)
                up_flow = bl(flow, (H // stride, W // stride)) * 2
            flow, flowh, enth, oor = self.cost_matching(level, c[:bs], c[bs:], up_flow,
                                                        flowh, enth, taps)
        _tap(taps, "flow2", flow)
        _tap(taps, "oor2", oor)
        exp2, err2 = affine_expansion(flow)
        _tap(taps, "exp2", exp2)
        _tap(taps, "err2", err2)
        dch, _ = self.expansion_head(exp2, err2, taps)
        _tap(taps, "dchange2_exp", dch)
        dchange2, dc_unc, _ = self.depth_change(feats[4][:bs], dch, exp2, err2, (H, W), taps)
        _tap(taps, "dchange2", dchange2)
        _tap(taps, "dc_unc", dc_unc)
        return flow, oor, dchange2, dc_unc

    def forward(self, imgLR, taps=None):
        return self.forward_vcn(imgLR, taps)


def forward_vcn_with_taps(model, imgLR, only=None):
    """(outputs tuple, Taps) with every intermediate (or only those with a given prefix)."""
    taps = Taps(only)
    with torch.no_grad():
        out = model.forward_vcn(imgLR, taps)
    return out, taps


# ---------------------------------------------------------------------------------------
# keys and parameter counts (§7)
# ---------------------------------------------------------------------------------------
ALIAS_PREFIXES = ("f_modules.", "p_modules.", "oor_modules.", "fuse_modules.") + tuple(
    "dc%s_conv." % n for n in LEVEL_NAMES)


def is_alias_key(key):
    return key.startswith(ALIAS_PREFIXES)


def is_bn_buffer(key):
    return key.endswith((".running_mean", ".running_var", ".num_batches_tracked"))


def canonical_state(state_dict):
    """The state dict without the alias spellings of §7.1."""
    return OrderedDict((k, v) for k, v in state_dict.items() if not is_alias_key(k))


_USED_TOP = ("pspnet.", "f6.", "f5.", "f4.", "f3.", "f2.", "p6.", "p5.", "p4.", "p3.", "p2.",
             "dc2_convo.", "f3d2v2.", "f3d2v3.", "f3d2.", "dcnetv1.", "dcnetv2.", "dcnetv3.",
             "dcnetv4.", "dcnet.", "fgnet.") + tuple(
    "fgnetv%d." % k for k in range(1, 11)) + tuple(
    "dc%s_conv%d." % (n, k) for n in LEVEL_NAMES for k in range(1, 8))
_DEAD = tuple("%s.proj%d." % (m, k) for m in ("f3d2", "dcnet", "fgnet") for k in (3, 4, 5, 6))


def key_role(key):
    """'used', 'dead' (bfmodule proj3-6) or 'unused' for a canonical key (§7.8)."""
    if key.startswith(_DEAD):
        return "dead"
    return "used" if key.startswith(_USED_TOP) else "unused"


def _nparam(sd, pred):
    return sum(v.numel() for k, v in sd.items() if not is_bn_buffer(k) and pred(k))


def param_breakdown(model):
    """Learnable-parameter counts of §7.3-§7.8 (canonical spellings)."""
    sd = canonical_state(model.state_dict())
    per = OrderedDict()
    per["pspnet"] = _nparam(sd, lambda k: k.startswith("pspnet."))
    for n in LEVEL_NAMES:
        per["f" + n] = _nparam(sd, lambda k, n=n: k.startswith("f%s." % n))
    for n in LEVEL_NAMES:
        per["p" + n] = _nparam(sd, lambda k, n=n: k.startswith("p%s." % n))
    for n in LEVEL_NAMES:
        per["dc%s_conv" % n] = _nparam(sd, lambda k, n=n: k.startswith("dc%s_conv" % n)
                                       and not k.startswith("dc%s_convo" % n))
        per["dc%s_convo" % n] = _nparam(sd, lambda k, n=n: k.startswith("dc%s_convo." % n))
    for name in ("f3d2v1", "f3d2v2", "f3d2v3", "f3d2v4", "f3d2v5", "f3d2v6", "f3d2",
                 "dcnetv1", "dcnetv2", "dcnetv3", "dcnetv4", "dcnetv5", "dcnetv6", "dcnet") + \
            tuple("fgnetv%d" % k for k in range(1, 11)) + ("fgnet",):
        per[name] = _nparam(sd, lambda k, name=name: k.startswith(name + "."))
    for role in ("used", "dead", "unused"):
        per[role] = _nparam(sd, lambda k, role=role: key_role(k) == role)
    per["total"] = _nparam(sd, lambda k: True)
    per["bn_running_floats_used"] = sum(
        v.numel() for k, v in sd.items()
        if k.endswith((".running_mean", ".running_var")) and key_role(k) == "used")
    per["bn_counters_used"] = sum(
        1 for k in sd if k.endswith(".num_batches_tracked") and key_role(k) == "used")
    return per


# ---------------------------------------------------------------------------------------
# deterministic random weights
# ---------------------------------------------------------------------------------------
LRELU_GAIN = math.sqrt(2.0 / (1 + LRELU_SLOPE ** 2))
P_SCORE_GAIN = 0.5
LOGIT_GAIN = 0.25


def _conv_gain(name, m):
    """Gain of N(0, gain^2/fan_in) per conv role (why: keep activations O(1) end to end)."""
    leaf = name.rsplit(".", 1)[-1]
    if isinstance(m, nn.Conv3d):
        if name.endswith("proj.0.conv1"):
            # the correlation entries are products of unit-norm features, ~1/C each: a
            # gain of ~C lifts the projected volume to O(1) (else BN offsets dominate and
            # the soft-argmax scores become flat over the displacements)
            return 1.5 * m.in_channels
        if name.split(".")[0] in ("p6", "p5", "p4", "p3", "p2") and leaf == "conv1":
            return P_SCORE_GAIN  # soft-argmax scores: peaked but not one-hot softmaxes
        if ".downsample." in name:
            return 1.0  # strided shortcut, BN without activation follows
        return math.sqrt(2.0)
    if ".cb_unit." in name or ".downsample." in name:
        return 1.0  # residual branch end / shortcut, no activation follows
    if name.endswith(("conv7", "convo.6")):
        return LOGIT_GAIN  # fusion / OOR logits: soft mixing of the hypotheses
    if name.endswith("iconv2.1") or leaf in ("proj2", "proj3", "proj4", "proj5", "proj6"):
        return 1.0  # final linear predictions
    return LRELU_GAIN


def random_weights(model, seed=0):
    """Fill `model` deterministically from one torch.Generator(seed), modules visited in
    named_modules() order (each shared module once, under its canonical name):
      * conv weights ~ N(0, gain^2 / fan_in) (gains in _conv_gain), conv biases ~ N(0, 0.05^2);
      * BatchNorm: running_mean ~ N(0, 0.1^2), running_var ~ U(0.5, 1.5),
        weight ~ U(0.5, 1.5), bias ~ N(0, 0.1^2); num_batches_tracked = 0.
    Returns the model in eval mode."""
    g = torch.Generator().manual_seed(int(seed))
    with torch.no_grad():
        for name, m in model.named_modules():
            if isinstance(m, (nn.Conv2d, nn.Conv3d)):
                fan_in = m.weight[0].numel()
                m.weight.normal_(0.0, _conv_gain(name, m) / math.sqrt(fan_in), generator=g)
                if m.bias is not None:
                    m.bias.normal_(0.0, 0.05, generator=g)
            elif isinstance(m, (nn.BatchNorm2d, nn.BatchNorm3d)):
                m.running_mean.normal_(0.0, 0.1, generator=g)
                m.running_var.uniform_(0.5, 1.5, generator=g)
                m.weight.uniform_(0.5, 1.5, generator=g)
                m.bias.normal_(0.0, 0.1, generator=g)
                m.num_batches_tracked.zero_()
    return model.eval()


# ---------------------------------------------------------------------------------------
# checkpoint (§7.1) and input preparation (§1.2-§1.4)
# ---------------------------------------------------------------------------------------
def rigidmask_mean_rows(rows):
    """mean_L / mean_R as the rigidmask trainer leaves them: the initial Python list row
    [0.33, 0.33, 0.33] followed by NumPy float32 rows."""
    return [[0.33, 0.33, 0.33]] + [np.asarray(r, dtype=np.float32).reshape(3) for r in rows]


def save_checkpoint(model, path, mean_L, mean_R, iters=None):
    """torch.save {'iters', 'state_dict' ('module.' + every key incl. aliases, sharing
    storage as state_dict() gives), 'mean_L', 'mean_R'}; the mean lists are stored as
    given (see rigidmask_mean_rows)."""
    sd = OrderedDict(("module." + k, v) for k, v in model.state_dict().items())
    obj = {"state_dict": sd, "mean_L": mean_L, "mean_R": mean_R}
    if iters is not None:
        obj = {"iters": iters, **obj}
    torch.save(obj, path)


def checkpoint_means(path_or_obj):
    """DytanVO's float64 3-vectors np.asarray(mean_L).mean(0), np.asarray(mean_R).mean(0)."""
    ck = path_or_obj if isinstance(path_or_obj, dict) else torch.load(path_or_obj,
                                                                       map_location="cpu")
    return np.asarray(ck["mean_L"]).mean(0), np.asarray(ck["mean_R"]).mean(0)


def exp_unc_from_name(path):
    """§1.1 / §9.16: the variant is chosen by the file name."""
    return "kitti" not in str(path)


def load_checkpoint(path, exp_unc=None):
    """Build a SegNetVCN for `path` (variant from the name unless given), load the
    'module.'-stripped keys (det./midas. and unknown keys ignored, like strict=False).
    Returns (model, mean_L vector, mean_R vector, missing keys)."""
    ck = torch.load(path, map_location="cpu")
    model = SegNetVCN(exp_unc_from_name(path) if exp_unc is None else exp_unc)
    sd = ck["state_dict"]
    stripped = OrderedDict((k[7:] if k.startswith("module.") else k, v) for k, v in sd.items())
    own = model.state_dict()
    usable = OrderedDict((k, v) for k, v in stripped.items() if k in own)
    missing, _ = model.load_state_dict(usable, strict=False)
    mean_l, mean_r = checkpoint_means(ck)
    return model.eval(), mean_l, mean_r, missing


def segnet_input_size(h_raw, w_raw, testres=1.2):
    """§1.2 size rule, with DytanVO's float arithmetic: ceil64(1.2 * H_raw) etc."""
    def ceil64(n):
        v = n * testres
        r = int(v // 64 * 64)
        return r + 64 if r < v else r
    return ceil64(h_raw), ceil64(w_raw)


def _resize_u8(img, w, h):
    try:
        import cv2
        return cv2.resize(img, (w, h))  # INTER_LINEAR
    except ImportError:
        import preprocess_ref  # OpenCV-exact emulation (x86 SIMD vertical pass)
        return preprocess_ref.cv_resize_linear(img, (w, h), u8_simd=True)


def prepare_input(raw_a, raw_b, mean_L, mean_R, size=None):
    """§1.4 transform_segnet_input for two uint8 BGR frames [H_raw,W_raw,3].

    mean_L / mean_R: the checkpoint lists (rows averaged here in float64) or 3-vectors.
    Returns (imgLR [2,3,H,W] float32 RGB minus mean, imgL_noaug [1,H,W,3] float32 BGR/255)."""
    h, w = segnet_input_size(raw_a.shape[0], raw_a.shape[1]) if size is None else size
    a, b = _resize_u8(raw_a, w, h), _resize_u8(raw_b, w, h)
    noaug = torch.from_numpy((a / 255.0).astype(np.float32))[None]

    def net_image(img, mean):
        m = np.asarray(mean, dtype=np.float64)
        m = m.mean(0) if m.ndim == 2 else m
        x = img[:, :, ::-1] / 255.0 - m[None, None, :]   # RGB, float64
        return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)).astype(np.float32))

    return torch.stack((net_image(a, mean_L), net_image(b, mean_R))), noaug


# ---------------------------------------------------------------------------------------
# multiply-accumulates (§8): analytic walk over the module shapes
# ---------------------------------------------------------------------------------------
def _out_len(n, k, s, p, d):
    return (n + 2 * p - d * (k - 1) - 1) // s + 1


class MacTally:
    """Adds Cout * Cin/groups * kernel volume * output positions per conv into parts."""

    def __init__(self):
        self.per = OrderedDict()

    def add(self, parts, value):
        for part in (parts,) if isinstance(parts, str) else parts:
            self.per[part] = self.per.get(part, 0) + value

    def conv(self, parts, conv, spatial, batch=1):
        out = tuple(_out_len(n, k, s, p, d) for n, k, s, p, d in zip(
            spatial, conv.kernel_size, conv.stride, conv.padding, conv.dilation))
        self.add(parts, conv.weight.numel() * int(np.prod(out)) * batch)
        return out


def _mac_pp(t, parts, pp, hw, n):
    for k, path in zip(pyramid_pool_kernels(*hw), pp.path_module_list):
        pooled = (hw[0] // k[0], hw[1] // k[1])
        t.conv(parts, path.cbr_unit[0], pooled, n)


def _mac_rb(t, parts, stage, hw, n):
    rb = stage[0]
    out = t.conv(parts, rb.convbnrelu1.cbr_unit[0], hw, n)
    t.conv(parts, rb.convbn2.cb_unit[0], out, n)
    if rb.downsample is not None:
        t.conv(parts, rb.downsample[0], hw, n)
    return out


def _mac_pspnet(t, m, hw, n):
    stem, res, dec = ("pspnet", "pspnet.stem"), ("pspnet", "pspnet.res"), ("pspnet",
                                                                           "pspnet.decoder")
    s = t.conv(stem, m.convbnrelu1_1.cbr_unit[0], hw, n)
    s = t.conv(stem, m.convbnrelu1_2.cbr_unit[0], s, n)
    s = t.conv(stem, m.convbnrelu1_3.cbr_unit[0], s, n)
    p1 = (_out_len(s[0], 3, 2, 1, 1), _out_len(s[1], 3, 2, 1, 1))
    r3 = _mac_rb(t, res, m.res_block3, p1, n)
    r4 = _mac_rb(t, res, m.res_block5, r3, n)
    r5 = _mac_rb(t, res, m.res_block6, r4, n)
    r6 = _mac_rb(t, res, m.res_block7, r5, n)
    _mac_pp(t, res, m.pyramid_pooling, r6, n)
    for up, iconv, skip in ((m.upconv6, m.iconv5, r5), (m.upconv5, m.iconv4, r4),
                            (m.upconv4, m.iconv3, r3), (m.upconv3, m.iconv2, p1)):
        t.conv(dec, up[1].cbr_unit[0], skip, n)
        t.conv(dec + (("pspnet.iconv2",) if iconv is m.iconv2 else ()), iconv.cbr_unit[0],
               skip, n)
    return [r6, r5, r4, r3, p1]


def _mac_bf(t, parts, m, hw, dead_part=None):
    proj = t.conv(parts, m.proj.cbr_unit[0], hw)
    r3 = _mac_rb(t, parts, m.res_block3, proj, 1)
    r4 = _mac_rb(t, parts, m.res_block5, r3, 1)
    r5 = _mac_rb(t, parts, m.res_block6, r4, 1)
    r6 = _mac_rb(t, parts, m.res_block7, r5, 1)
    _mac_pp(t, parts, m.pyramid_pooling, r6, 1)
    for up, iconv, skip in ((m.upconv6, m.iconv5, r5), (m.upconv5, m.iconv4, r4),
                            (m.upconv4, m.iconv3, r3), (m.upconv3, m.iconv2, proj)):
        t.conv(parts, up.cbr_unit[0], skip)
        if m.feat or iconv is not m.iconv2:
            t.conv(parts, iconv.cbr_unit[0], skip)
        else:
            t.conv(parts, iconv[0].cbr_unit[0], skip)
            t.conv(parts, iconv[1], skip)
    if m.feat:
        t.conv(parts, m.proj2, proj)
    if dead_part is not None:
        for conv, s in ((m.proj6, r6), (m.proj5, r5), (m.proj4, r4), (m.proj3, r3)):
            t.conv(dead_part, conv, s)


def _mac_sep(t, parts, s, uvhw):
    u, v, h, w = uvhw
    u2, v2, _ = t.conv(parts, _conv3d_of(s.conv2), (u, v, h * w))
    _, h2, w2 = t.conv(parts, _conv3d_of(s.conv1), (u2 * v2, h, w))
    return u2, v2, h2, w2


def _mac_block(t, parts, blk, uvhw):
    out = _mac_sep(t, parts, blk.conv1, uvhw)
    if isinstance(blk.downsample, ProjFeat4d):
        t.conv(parts, blk.downsample.conv1, (uvhw[0], uvhw[1], uvhw[2] * uvhw[3]))
    elif blk.downsample is not None:
        _mac_sep(t, parts, blk.downsample, uvhw)
    _mac_sep(t, parts, blk.conv2, out)
    return out


def _mac_level(t, model, level, hw):
    lv = "L%d" % level
    c = FEAT_CH[level]
    t.add(("forward_vcn", lv + ".corr"), c * NDISP * NDISP * hw[0] * hw[1])
    fp = ("forward_vcn", lv + ".fp")
    f = model.f_modules[level]
    t.conv(fp + (lv + ".f.proj",), f.proj[0].conv1, (NDISP, NDISP, hw[0] * hw[1]))
    s0 = (NDISP, NDISP) + tuple(hw)
    s1 = _mac_block(t, fp + (lv + ".f.conva1",), f.conva1, s0)
    s2 = _mac_block(t, fp + (lv + ".f.conva2",), f.conva2, s1)
    _mac_block(t, fp + (lv + ".f.convb3",), f.convb3, s2)
    _mac_block(t, fp + (lv + ".f.convb2",), f.convb2, s1)
    _mac_block(t, fp + (lv + ".f.convb1",), f.convb1, s0)
    _mac_sep(t, fp + (lv + ".p",), model.p_modules[level], s0)
    for m in model.fuse_modules[level]:
        t.conv(("forward_vcn", lv + ".fusion"), m[0] if isinstance(m, nn.Sequential) else m, hw)
    if level in OOR_LEVELS:
        for m in model.oor_modules[level]:
            t.conv(("forward_vcn", lv + ".oor"), m[0] if isinstance(m, nn.Sequential) else m, hw)


def conv_macs(model, H, W, head_hw=(128, 170)):
    """Analytic MACs (§8 convention) of forward_vcn for a [2,3,H,W] input, plus the
    segmentation head of forward() at head_hw and the dead bfmodule side outputs.
    Returns OrderedDict part -> MACs with parts: pspnet (both images), pspnet.stem /
    .res / .decoder / .iconv2 (both images; halve for one), L<l>.corr / .fp / .fusion,
    L<l>.f.proj / .f.conva1 / ... / .p, L4.oor, expansion, depth_change, forward_vcn,
    segmentation, dead."""
    t = MacTally()
    sizes = _mac_pspnet(t, model.pspnet, (H, W), 2)
    t.add("forward_vcn", t.per["pspnet"])
    for level in range(5):
        _mac_level(t, model, level, sizes[level])
    hw = sizes[4]
    for m in (model.f3d2v2, model.f3d2v3):
        t.conv(("forward_vcn", "expansion"), m[0], hw)
    _mac_bf(t, ("forward_vcn", "expansion"), model.f3d2, hw, "dead")
    for m in (model.dcnetv1, model.dcnetv2, model.dcnetv3, model.dcnetv4):
        t.conv(("forward_vcn", "depth_change"), m[0], hw)
    _mac_bf(t, ("forward_vcn", "depth_change"), model.dcnet, hw, "dead")
    for k in range(1, 11):
        t.conv("segmentation", getattr(model, "fgnetv%d" % k)[0], head_hw)
    _mac_bf(t, "segmentation", model.fgnet, head_hw, "dead")
    return t.per


def hook_conv_macs(model, imgLR, taps=None):
    """Conv MACs counted by forward hooks during a real forward_vcn (dead side outputs are
    not run, the correlation is not a conv): must equal conv_macs' forward_vcn minus the
    correlation parts.  Returns (MACs, forward_vcn outputs)."""
    total = [0]
    hooks = []

    def hook(mod, inp, out):
        total[0] += mod.weight.numel() * out.shape[0] * int(np.prod(out.shape[2:]))

    for m in model.modules():
        if isinstance(m, (nn.Conv2d, nn.Conv3d)):
            hooks.append(m.register_forward_hook(hook))
    try:
        with torch.no_grad():
            out = model.forward_vcn(imgLR, taps)
    finally:
        for h in hooks:
            h.remove()
    return total[0], out
