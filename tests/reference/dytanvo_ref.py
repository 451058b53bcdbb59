"""PyTorch ground-truth model of DytanVO's per-pair algorithm (`DytanVO.test_batch`,
/work/shared/spec/pipeline.md §7-§9, segnet.md §1.4-§1.5, §6), assembled from the verified
reference modules of this folder:

    preprocess_ref  load_pair (VO input geometry), cow_mask
    pwc_ref         PWCDCNet (matcher, once per pair)
    pose_ref        VOFlowRes (pose, once per pass), assemble_pose_input (masks the flow copy
                    in place), scale_motion (raw * pose_norm)
    segnet_ref      SegNetVCN, load_checkpoint, prepare_input, forward_vcn (once per pair)
    midas_ref       MidasNet (once per pair: it depends on frame t only)
    segnet_head_ref make_disc_aux (segnet_pose: se2SE + camT conjugation), forward_head,
                    postprocess, threshold_schedule, run_midas

Loop (upstream DytanVO.py test_batch, checked against github.com/Geniussh/DytanVO):

    imgL_noaug, imgLR = transform_segnet_input(raw_t, raw_t1)
    flowdc = forward_VCN(imgLR)                          # also at iterations = 1 (unused)
    F = flowNet(img_t, img_t1)
    thr = linspace(seg_thresh, 0.95, iterations - 1)[::-1]
    for k in 0 .. iterations-1:
        f = F.clone(); if k == 0: M = initial mask (cow mask; here: init_mask)
        raw = flowPoseNet(cat(f masked in place by M > 0, 1 - M, intrinsic))
        if k == iterations-1: break
        motion = raw * pose_norm -> P = camT^T se2SE(motion) camT -> [:3, :]
        logits = SegNet(imgLR, [intr_list, imgL_noaug, P], flowdc)
        L = cv2.resize(logits, raw size); P = sigmoid(L); S = P > float32(thr[k])
        M = crop/quarter(S)
    motion_out = raw * pose_norm ; flow_out = f * 20

Usage:
    nets = load_networks(flow_pkl, pose_pkl, seg_pth, midas_pt)
    state = prepare_pair(bgr_t, bgr_t1, nets, fx, fy, cx, cy)     # optional: reuse across N
    out = run_pair(bgr_t, bgr_t1, nets, fx, fy, cx, cy, iterations=2, state=state)

All tensors are float32 on the CPU, batch of one pair; run under torch.no_grad().
"""

import os
import sys
import time
from collections import OrderedDict

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import preprocess_ref as pp  # noqa: E402
import segnet_head_ref as hr  # noqa: E402
import segnet_ref as sr  # noqa: E402
from midas_ref import MidasNet  # noqa: E402
from pose_ref import FLOW_NORM, VOFlowRes, assemble_pose_input, scale_motion  # noqa: E402
from pwc_ref import PWCDCNet  # noqa: E402

VO_HW = (448, 640)          # default VO network input (pipeline §4.5)
SEG_THRESH = 0.7            # --seg-thresh default
MIDAS_PREFIX = "module.midas."


# ---------------------------------------------------------------------------------------
# weights
# ---------------------------------------------------------------------------------------
def load_vo_model(model, path):
    """DytanVO.load_vo_model: keys that the model has, else the same with the first 7
    characters ('module.') stripped; missing keys keep their (random) initial values."""
    pre = torch.load(path, map_location="cpu")
    own = model.state_dict()
    use = {k: v for k, v in pre.items() if k in own}
    if not use:
        use = {k[7:]: v for k, v in pre.items() if k[7:] in own}
    if not use:
        raise ValueError("could not load a VO model from %s" % path)
    own.update(use)
    model.load_state_dict(own)
    return model.eval()


def load_networks(flow_path, pose_path, seg_path=None, midas_path=None, exp_unc=None):
    """The four networks DytanVO runs.  Returns a dict:
      flow   PWCDCNet  (flownet .pkl, DytanVO.load_vo_model)
      pose   VOFlowRes (posenet .pkl)
      seg    SegNetVCN (segnet_ref.load_checkpoint: 'module.' stripped, strict=False; the
             variant from the file name unless exp_unc is given), mean_L / mean_R (float64
             3-vectors), seg_missing (keys the file lacked)
      midas  MidasNet with midas_path's plain state dict (as check_depth.py loads it), then
             overridden by any `module.midas.*` tensors of the SegNet file (midas.md §1,
             segnet.md §7.1: strict=False loading would let them win); midas_override = the
             number of such tensors (0 for the fixtures and the released files).
    seg / midas are None when their path is None (iterations = 1 needs neither)."""
    nets = {"flow": load_vo_model(PWCDCNet(), flow_path),
            "pose": load_vo_model(VOFlowRes(), pose_path),
            "seg": None, "mean_L": None, "mean_R": None, "seg_missing": [],
            "midas": None, "midas_override": 0}
    midas_over = OrderedDict()
    if seg_path is not None:
        seg, mean_l, mean_r, missing = sr.load_checkpoint(seg_path, exp_unc)
        nets.update(seg=seg, mean_L=mean_l, mean_R=mean_r, seg_missing=list(missing))
        sd = torch.load(seg_path, map_location="cpu")["state_dict"]
        midas_over = OrderedDict((k[len(MIDAS_PREFIX):], v) for k, v in sd.items()
                                 if k.startswith(MIDAS_PREFIX))
    if midas_path is not None:
        midas = MidasNet().eval()
        midas.load_state_dict(torch.load(midas_path, map_location="cpu"))
        if midas_over:
            own = midas.state_dict()
            for k, v in midas_over.items():
                if k in own and own[k].shape != v.shape:
                    raise ValueError("module.midas.%s: shape %s, MiDaS has %s"
                                     % (k, tuple(v.shape), tuple(own[k].shape)))
            midas.load_state_dict(OrderedDict((k, v) for k, v in midas_over.items() if k in own),
                                  strict=False)
        nets.update(midas=midas.eval(), midas_override=len(midas_over))
    return nets


# ---------------------------------------------------------------------------------------
# per-pair work that does not depend on the iteration count
# ---------------------------------------------------------------------------------------
def prepare_pair(bgr_t, bgr_t1, nets, fx, fy, cx, cy, kitti=False, vo_hw=VO_HW, need_seg=True,
                 taps=None):
    """Everything of test_batch before the refinement loop, for two raw uint8 BGR frames
    (HxWx3, as cv2.imread returns them).  Returns a dict:
      sample   load_pair(): img1, img2 [1,3,H,W], intrinsic [1,2,H/4,W/4]
      flow     matcher output F [1,2,H/4,W/4] (px/20, unmasked)
      raw_hw, seg_hw, vo_hw, kitti, intr (fx, fy, cx, cy)
      imgLR [2,3,Hs,Ws], noaug [1,Hs,Ws,3] (segnet_ref.prepare_input, §7.2)
      flowdc   forward_vcn(imgLR) = (flow2, oor2, dchange2, dc_unc)
      midas    MiDaS output [1,448,Wm] for midas_input(noaug) (computed once; it depends on
               frame t only, segnet.md §6.5 step 3)
      seconds  {"flow", "vcn", "midas"} wall times
    With need_seg=False (or no SegNet loaded) the SegNet / MiDaS parts are skipped."""
    raw_hw = tuple(bgr_t.shape[:2])
    st = {"raw_hw": raw_hw, "vo_hw": tuple(vo_hw), "kitti": bool(kitti),
          "intr": (float(fx), float(fy), float(cx), float(cy)), "seconds": {}}
    with torch.no_grad():
        t0 = time.time()
        st["sample"] = pp.load_pair(bgr_t, bgr_t1, vo_hw[0], vo_hw[1], fx, fy, cx, cy, kitti=kitti)
        s = st["sample"]
        st["flow"] = nets["flow"](torch.cat((s["img1"], s["img2"]), dim=1))
        st["seconds"]["flow"] = time.time() - t0
        if need_seg and nets.get("seg") is not None:
            t0 = time.time()
            imgLR, noaug = sr.prepare_input(bgr_t, bgr_t1, nets["mean_L"], nets["mean_R"])
            st["imgLR"], st["noaug"] = imgLR, noaug
            st["seg_hw"] = tuple(imgLR.shape[2:])
            st["flowdc"] = nets["seg"].forward_vcn(imgLR)
            st["seconds"]["vcn"] = time.time() - t0
            if nets.get("midas") is not None:
                t0 = time.time()
                st["midas"] = hr.run_midas(nets["midas"], noaug, taps)
                st["seconds"]["midas"] = time.time() - t0
    if taps is not None:
        taps["flow"] = st["flow"]
        if "flowdc" in st:
            for name, v in zip(("flow2", "oor2", "dchange2", "dc_unc"), st["flowdc"]):
                taps[name] = v
    return st


def _initial_mask(init_mask, hw):
    """Pass-1 mask [1,1,h,w] float32: None -> zeros (--init-mask none); a
    numpy.random.RandomState -> the cow mask of pipeline §8.2 drawn from it; otherwise an
    array / tensor of h*w values."""
    h, w = hw
    if init_mask is None:
        return torch.zeros(1, 1, h, w)
    if isinstance(init_mask, np.random.RandomState):
        return torch.from_numpy(pp.cow_mask(h, w, init_mask)[None, None])
    m = torch.as_tensor(np.asarray(init_mask, dtype=np.float32)).reshape(1, 1, h, w)
    return m.clone()


# ---------------------------------------------------------------------------------------
# the refinement loop
# ---------------------------------------------------------------------------------------
def run_pair(bgr_t, bgr_t1, nets, fx, fy, cx, cy, iterations=2, seg_thresh=SEG_THRESH,
             init_mask=None, kitti=False, taps=None, state=None, vo_hw=VO_HW):
    """DytanVO.test_batch for one pair (pipeline §8).  `state` = prepare_pair(...) of the same
    frames / intrinsics / kitti flag (computed here when None); it is not modified, so one
    state serves several iteration counts.

    Returns a dict:
      motions     list of `iterations` float32 (6,) motions (raw * pose_norm), pass 1..N
      motion      motions[-1] (what the pipeline returns)
      thresholds  float32 thresholds used after pass 1..N-1 (threshold_schedule)
      logits      list of N-1 [Hs,Ws] float32 SegNet logits (numpy)
      probs       list of N-1 [H_raw,W_raw] float32 sigmoid(cv2.resize(logits, raw size))
                  (upstream fg_probs, before thresholding)
      binary_raws list of N-1 [H_raw,W_raw] float64 0/1 masks (P > thr)
      binary_raw  binary_raws[-1] (None for N = 1)
      masks       list of N-1 [h,w] float32 quarter-resolution masks; masks[k] is made by
                  segmentation pass k+1 and fed to pose pass k+2
      init_mask   the [h,w] float32 mask of pass 1
      flow_out    [2,h,w] float32: the last pass's flow copy after in-place masking, x20
    taps (a dict) gets, per segmentation pass k = 1..N-1, the
    segnet_head_ref tap names prefixed "seg<k>." and "pose<k>" [3,4] float64."""
    iterations = int(iterations)
    if iterations < 1:
        raise ValueError("iterations must be >= 1, got %d" % iterations)
    if state is None:
        state = prepare_pair(bgr_t, bgr_t1, nets, fx, fy, cx, cy, kitti=kitti, vo_hw=vo_hw,
                             need_seg=iterations > 1)
    if iterations > 1 and ("flowdc" not in state or "midas" not in state):
        raise ValueError("iterations > 1 needs the segmentation network and MiDaS")
    s = state["sample"]
    F_ = state["flow"]
    hw = tuple(F_.shape[2:])
    thresholds = hr.threshold_schedule(seg_thresh, iterations)
    out = {"motions": [], "thresholds": [np.float32(t) for t in thresholds], "logits": [],
           "probs": [], "binary_raws": [], "masks": []}
    M = _initial_mask(init_mask, hw)
    out["init_mask"] = M[0, 0].numpy().copy()
    with torch.no_grad():
        for k in range(iterations):
            f = F_.clone()
            raw = nets["pose"](assemble_pose_input(f, M, s["intrinsic"]))   # masks f in place
            motion = scale_motion(raw)[0].numpy().astype(np.float32)
            out["motions"].append(motion)
            if k == iterations - 1:
                break
            disc_aux = hr.make_disc_aux(fx, fy, cx, cy, state["raw_hw"], state["seg_hw"], motion,
                                        state["noaug"])
            pass_taps = None if taps is None else {}
            logits = hr.forward_head(nets["seg"], state["imgLR"], disc_aux, state["flowdc"],
                                     state["midas"], taps=pass_taps)
            pp_taps = {}
            M = hr.postprocess(logits, state["raw_hw"], iteration=k, vo_hw=state["vo_hw"],
                               seg_thresh=seg_thresh, iter_num=iterations, kitti=state["kitti"],
                               taps=pp_taps)
            out["logits"].append(logits.numpy().copy())
            out["probs"].append(pp_taps["probs_raw"].numpy().astype(np.float32))
            out["binary_raws"].append(pp_taps["mask_raw"].numpy().astype(np.float64))
            out["masks"].append(M[0, 0].numpy().copy())
            if taps is not None:
                taps["pose%d" % (k + 1)] = torch.from_numpy(np.array(disc_aux[2]))
                for name, v in list(pass_taps.items()) + list(pp_taps.items()):
                    taps["seg%d.%s" % (k + 1, name)] = v
    out["motion"] = out["motions"][-1]
    out["binary_raw"] = out["binary_raws"][-1] if out["binary_raws"] else None
    out["flow_out"] = (f[0] * FLOW_NORM).numpy().astype(np.float32)
    return out


def ambiguous_pixels(probs, threshold, tol=1e-5):
    """Raw pixels whose probability lies within tol of the float32 threshold (a decision
    that float noise may flip)."""
    p = np.asarray(probs, dtype=np.float64)
    return np.abs(p - float(np.float32(threshold))) <= tol


if __name__ == "__main__":
    import argparse
    import cv2
    import json
    ap = argparse.ArgumentParser(description="run the DytanVO reference on one frame pair")
    ap.add_argument("network_fixture")
    ap.add_argument("vcn_fixture")
    ap.add_argument("midas_fixture")
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    meta = json.load(open(os.path.join(a.network_fixture, "fixture.json")))
    k = meta["intrinsics_raw"]
    nets = load_networks(os.path.join(a.network_fixture, "flownet.pkl"),
                         os.path.join(a.network_fixture, "posenet.pkl"),
                         os.path.join(a.vcn_fixture, "segnet-sf.pth"),
                         os.path.join(a.midas_fixture, "midas.pt"))
    fr = [cv2.imread(os.path.join(a.network_fixture, "frames", "%06d.png" % i)) for i in (0, 1)]
    t0 = time.time()
    r = run_pair(fr[0], fr[1], nets, k["fx"], k["fy"], k["cx"], k["cy"], iterations=a.iterations)
    print("motions", np.array(r["motions"]), "seconds %.1f" % (time.time() - t0))
    for p, t in zip(r["probs"], r["thresholds"]):
        print("thr %.3f: %.4f of the pixels above, %d within 1e-5" % (
            t, float((p > t).mean()), int(ambiguous_pixels(p, t).sum())))
