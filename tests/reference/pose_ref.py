"""PyTorch ground-truth model of the VOFlowRes pose network ("flowPoseNet") and the VONet
glue of DytanVO.  Written from /work/shared/spec/pose-voflowres.md.

State-dict keys equal the reference checkpoints (120 tensors); `VONet` holds the matcher
as `flowNet` and the pose network as `flowPoseNet`.

Pose intermediates (names used by `pose_forward_with_intermediates`, all float32):
    flow_in        [B,2,h,w]   the flow handed to the glue (px/20), before masking
    segmask        [B,1,h,w]   the mask (1 = dynamic)
    intrinsic      [B,2,h,w]   intrinsics layer
    flow_masked    [B,2,h,w]   flow with every pixel where segmask > 0 zeroed (in place)
    input          [B,5,h,w]   cat(flow_masked, 1 - segmask, intrinsic)
    firstconv_0/1/2            outputs of firstconv.0 / .1 / .2 (after ReLU), 32 ch
    layer1..layer5             output of each residual stage
    flatten        [B,1536]    NCHW flatten of layer5 (c*6 + y*3 + x)
    trans          [B,3]       voflow_trans head
    rot            [B,3]       voflow_rot head
    raw            [B,6]       cat(trans, rot)
    motion         [B,6]       raw * pose_norm
"""

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from pwc_ref import PWCDCNet
from preprocess_ref import load_pair, make_intrinsics_layer  # noqa: F401  (re-exported)

POSE_NORM = np.array([0.13, 0.13, 0.13, 0.013, 0.013, 0.013], dtype=np.float32)
FLOW_NORM = 20.0


def _conv_relu(cin, cout, k=3, stride=1, pad=1):
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride=stride, padding=pad, bias=True),
                         nn.ReLU(inplace=True))


def _linear_relu(cin, cout):
    return nn.Sequential(nn.Linear(cin, cout), nn.ReLU(inplace=True))


class BasicBlock(nn.Module):
    def __init__(self, inplanes, planes, stride, with_downsample):
        super().__init__()
        self.conv1 = _conv_relu(inplanes, planes, 3, stride, 1)
        self.conv2 = nn.Conv2d(planes, planes, 3, 1, 1, bias=True)  # no activation
        self.downsample = (nn.Conv2d(inplanes, planes, 1, stride=stride, bias=True)
                           if with_downsample else None)

    def forward(self, x):
        y = self.conv2(self.conv1(x))
        s = self.downsample(x) if self.downsample is not None else x
        return F.relu(y + s)


class VOFlowRes(nn.Module):
    # (blocks, width) for layer1..layer5; every first block has stride 2 + 1x1 downsample
    LAYERS = ((3, 64), (4, 128), (6, 128), (7, 256), (3, 256))

    def __init__(self):
        super().__init__()
        self.firstconv = nn.Sequential(_conv_relu(5, 32, 3, 2, 1),
                                       _conv_relu(32, 32, 3, 1, 1),
                                       _conv_relu(32, 32, 3, 1, 1))
        cin = 32
        for i, (n, width) in enumerate(self.LAYERS):
            blocks = [BasicBlock(cin, width, 2, True)]
            blocks += [BasicBlock(width, width, 1, False) for _ in range(n - 1)]
            setattr(self, "layer%d" % (i + 1), nn.Sequential(*blocks))
            cin = width
        fcnum = 256 * 6
        self.voflow_trans = nn.Sequential(_linear_relu(fcnum, 128), _linear_relu(128, 32),
                                          nn.Linear(32, 3))
        self.voflow_rot = nn.Sequential(_linear_relu(fcnum, 128), _linear_relu(128, 32),
                                        nn.Linear(32, 3))

    def forward(self, x, return_intermediates=False):
        inter = {}
        for i in range(3):
            x = self.firstconv[i](x)
            inter["firstconv_%d" % i] = x
        for i in range(1, 6):
            x = getattr(self, "layer%d" % i)(x)
            inter["layer%d" % i] = x
        assert x.shape[2:] == (2, 3), "pose net needs a 2x3 map after layer5, got %s" % (
            tuple(x.shape[2:]),)
        v = x.reshape(x.shape[0], -1)  # NCHW flatten
        t = self.voflow_trans(v)
        r = self.voflow_rot(v)
        out = torch.cat((t, r), dim=1)
        inter.update(flatten=v, trans=t, rot=r, raw=out)
        if return_intermediates:
            return out, inter
        return out


def mask_flow_inplace(flow, segmask):
    """VONet masking: zero both flow channels wherever segmask > 0, IN PLACE on `flow`."""
    m = torch.gt(segmask, 0)
    for i in range(flow.shape[0]):
        sel = torch.cat([m[i]] * 2, dim=0)  # [2,h,w]
        flow[i][sel] = 0
    return flow


def assemble_pose_input(flow, segmask, intrinsic):
    """pose-voflowres.md section 1: masks `flow` in place, returns the 5-channel input."""
    mask_flow_inplace(flow, segmask)
    return torch.cat((flow, 1 - segmask, intrinsic), dim=1)


def scale_motion(raw):
    """raw [B,6] (torch or numpy) -> motion = raw * pose_norm (float32)."""
    if isinstance(raw, torch.Tensor):
        return raw * torch.from_numpy(POSE_NORM).to(raw.device)
    return np.asarray(raw, dtype=np.float32) * POSE_NORM


def pose_forward_with_intermediates(posenet, flow, segmask, intrinsic):
    """Runs the glue + pose net on a CLONE of `flow`; returns (motion, intermediates)."""
    inter = {"flow_in": flow.clone(), "segmask": segmask, "intrinsic": intrinsic}
    f = flow.clone()
    x = assemble_pose_input(f, segmask, intrinsic)
    inter["flow_masked"] = f
    inter["input"] = x
    raw, pi = posenet(x, return_intermediates=True)
    inter.update(pi)
    inter["motion"] = scale_motion(raw)
    return inter["motion"], inter


class VONet(nn.Module):
    """Combined model: keys `flowNet.*` and `flowPoseNet.*`.

    forward(x, only_flow, only_pose) with x = [img_t, img_t1, intrinsic, flow, segmask]:
      only_flow -> (flowNet(cat(img_t, img_t1)), None)
      only_pose -> (None, flowPoseNet(assemble(x[3], x[4], x[2])))  # masks x[3] in place
      both      -> flow = full matcher output (the reference indexes flow_out[0] there, a
                   batch-dim bug that makes that path crash; the pipeline never uses it)
    The returned pose is raw (not multiplied by pose_norm), like the reference.
    """

    def __init__(self):
        super().__init__()
        self.flowNet = PWCDCNet()
        self.flowPoseNet = VOFlowRes()

    def forward(self, x, only_flow=False, only_pose=False):
        flow_out = None
        if not only_pose:
            flow_out = self.flowNet(torch.cat((x[0], x[1]), dim=1))
            if only_flow:
                return flow_out, None
            flow = flow_out
        if len(x) > 3 and x[3] is not None:
            flow = x[3]
        assert len(x) > 4
        pose = self.flowPoseNet(assemble_pose_input(flow, x[4], x[2]))
        return flow_out, pose


def spec_key_list():
    keys = []
    for i in range(3):
        keys += ["firstconv.%d.0.weight" % i, "firstconv.%d.0.bias" % i]
    for li, (n, _) in enumerate(VOFlowRes.LAYERS):
        for b in range(n):
            p = "layer%d.%d." % (li + 1, b)
            keys += [p + "conv1.0.weight", p + "conv1.0.bias", p + "conv2.weight", p + "conv2.bias"]
            if b == 0:
                keys += [p + "downsample.weight", p + "downsample.bias"]
    for head in ("voflow_trans", "voflow_rot"):
        keys += [head + ".0.0.weight", head + ".0.0.bias", head + ".1.0.weight",
                 head + ".1.0.bias", head + ".2.weight", head + ".2.bias"]
    return keys


def conv_macs(net, h, w):
    total = 0
    per = {}
    hooks = []

    def hook(mod, inp, out):
        nonlocal total
        if isinstance(mod, nn.Linear):
            macs = mod.in_features * mod.out_features
        else:
            k = mod.kernel_size[0] * mod.kernel_size[1]
            macs = out.shape[2] * out.shape[3] * mod.out_channels * mod.in_channels * k
        top = mod._ref_name.split(".")[0]
        per[top] = per.get(top, 0) + macs
        total += macs

    for name, mod in net.named_modules():
        if isinstance(mod, (nn.Conv2d, nn.Linear)):
            mod._ref_name = name
            hooks.append(mod.register_forward_hook(hook))
    with torch.no_grad():
        net(torch.zeros(1, 5, h, w))
    for hk in hooks:
        hk.remove()
    return total, per
