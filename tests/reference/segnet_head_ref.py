"""PyTorch ground-truth model of the second half of DytanVO's motion-segmentation network
(rigidmask `SegNet.forward`: camera motion from the VO pose, rigidity cost maps, MiDaS
depth contrast, pseudo 3-D points and the fg/bg head) and of DytanVO's mask
post-processing.  Written from /work/shared/spec/segnet.md §0.1, §1.4, §6, §9 and
/work/shared/spec/pipeline.md §7-§9 ("§" alone = segnet.md; "pipeline §" = pipeline.md).

Inference only, batch of one pair, float32 on the CPU except where the spec says float64
(VO pose conversion, Rodrigues).  The learnable modules (fgnetv1..10, fgnet) are those of a
`segnet_ref.SegNetVCN` (same weights / checkpoint); MiDaS is supplied by the caller.

Usage:
    net = sr.random_weights(sr.SegNetVCN(True), 0)
    imgLR, noaug = sr.prepare_input(raw_a, raw_b, mean_L, mean_R)
    flowdc = net.forward_vcn(imgLR)
    disc_aux = make_disc_aux(fx, fy, cx, cy, raw_hw, imgLR.shape[2:], motion6, noaug)
    logits = forward_head(net, imgLR, disc_aux, flowdc, midas_out)   # [H_seg, W_seg]
    mask = postprocess(logits, raw_hw, iteration=0)                  # [1,1,H/4,W/4]
`midas_out` is a MiDaS output ([1,448,Wm] or [1,1,448,Wm]) for midas_input(noaug), or a
callable (e.g. a midas_ref.MidasNet) that forward_head applies to midas_input(noaug).

Per-stage entry points (teacher forcing, §10 items 7-9):
    get_intrinsics(intr)                      -> Kinv, Kinv_n            §6.1
    full_res_inputs(flowdc, seg_hw, intr)     -> hp0o, hp1o, oor, tau    §6.2
    sample_points(hp0o, hp1o, oor, dc_unc, tau_full) -> Samples          §6.2
    segnet_pose(motion6) -> P34 ; camera_motion(P34) -> CameraMotion     §6.3, pipeline §9
    geo_costs(rot, trans, Ex, Kinv, Kinv_n, p0, p1, tau, hw) -> dict     §6.4
    midas_input(imgL_noaug) -> u ; depth_contrast(midas_out, p3dmag, hw) §6.5
    pseudo_points(disp, rot, Kinv, Kinv_n, p0, p1, tau, hw) -> X0n, X1n  §6.6
    fgnet_inputs(maps) ; fgnet_costs(model, inputs) ; fgmask_from_pred2(pred2, hps) ;
    head(model, maps, out_hw)                                            §6.7
    threshold_schedule(seg_thresh, iter_num) ; postprocess(...)          pipeline §8
Primitives: nn_scale_indices / nn_scale (NN_s, §0.1), lower_median, angle_axis_to_rotation_
matrix (AA2R), rodrigues_from_matrix (OpenCV algorithm), skew, essential_matrix
(get_skew_mat), sampson_error, rotvec_to_matrix / se2SE (SciPy 1.5 algorithm).

TAP NAMES (every tensor as computed, batch axis kept; H x W = SegNet input, h x w = the
NN_s grid, 128 x 170 at 576 x 768; N = h*w; maps are reshaped row-major to (1,1,h,w)):
  Kinv, Kinv_n     [1,3,3]    §6.1
  flow_full [1,2,H,W] (4*BL(flow2)), oor_full [1,H,W], tau_full [1,H,W] (exp(-dchange2))
  hp0o, hp1o       [1,2,H,W]  pixel grid / grid + flow, both scaled to raw pixels
  hp0, hp1         [1,N,3]    NN_s samples, homogeneous;  tau [1,1,N];  unc [1,2,h,w]
  pose             [3,4] float64 (disc_aux[2]);  rot [1,3] (Rodrigues, float32);
  trans [1,3] (unit);  R [1,3,3] (AA2R(rot));  Ex [1,3,3] (R^T [t]x)
  K, H01 [1,3,3];  epipole [1,2,1];  mcost00, mcost01, mcost1, mcost2, mcost3, mcost4,
  p3dmag           [1,1,h,w]  §6.4
  midas_in [1,3,448,Wm] (only when MiDaS is a callable);  dispo [1,1,448,Wm] (clamped)
  disp [1,1,h,w];  med_disp, med_p3dmag, med_ratio (0-d);  log_dratio [1,1,h,w]   §6.5
  depth_median, depth_lo, depth_hi (0-d);  depth [1,1,h,w] (clamped);  X0, X1 [1,3,h,w]
  (before normalising);  pts_mean [1,3,1];  pts_std (0-d);  X0n, X1n [1,3,h,w]      §6.6
  costs_in [1,14,h,w]  the ten scaled fgnetv inputs concatenated (1x8 + 3 + 3 channels)
  fg_hps [1,6,h,w];  costs [1,160,h,w];  fgnet.pred2 [1,7,h,w];  fgmask_low [1,1,h,w];
  fgmask [H,W] (returned logits)                                                   §6.7
  postprocess: thr (0-d float32), logits_raw / probs_raw [H_raw,W_raw] float32,
  mask_raw [H_raw,W_raw] float64 0/1, mask_vo [H_vo,W_vo] float64, mask [1,1,H_vo/4,W_vo/4]
"""

import math
from collections import namedtuple

import numpy as np
import torch

import preprocess_ref as pp
import segnet_ref as sr

SAMPLE_ROWS = 128.0       # fscale = 128 / H (§6.2)
MIDAS_H = 448             # MiDaS input height (§6.5)
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
DISP_MIN = 1e-6           # MiDaS output clamp (§6.5 step 3)
AA_EPS = 1e-6             # kornia AA2R: theta + 1e-6, first-order form for theta^2 <= 1e-6
GEO_EPS = 1e-9            # every epsilon of compute_geo_costs / sampson_err (§6.4)
DEPTH_RANGE = 10          # depth clamp [median/10, median*10] (§6.6)
FG_VA_SCALE = 1.0 / 20    # fgnet pred2 scales (§6.7)
FG_RES_SCALE = 1.0 / 200
SEG_THRESH = 0.7          # DytanVO defaults (pipeline §8)
ITER_NUM = 2
THRESH_TOP = 0.95
VO_HW = (448, 640)        # VO network input (pipeline §4.5)
# (fgnet module, input, multiplier or None = used as is), the channel order of `costs` (§6.7)
FGNET_INPUTS = (("fgnetv1", "mcost00+mcost01", 0.01), ("fgnetv2", "mcost1", 2e3),
                ("fgnetv3", "mcost2", None), ("fgnetv4", "mcost3", 30.0),
                ("fgnetv5", "mcost4", None), ("fgnetv6", "unc[0]", 0.2),
                ("fgnetv7", "unc[1]", 0.2), ("fgnetv8", "log_dratio", 3.0),
                ("fgnetv9", "X0n", None), ("fgnetv10", "X1n", None))
HYPOTHESIS_INPUTS = (0, 1, 2, 3, 4, 7)   # FGNET_INPUTS entries that form fg_hps
# camT = Rx90 . Ry90 (pipeline §5): maps camera axes (x right, y down, z fwd) to NED
CAM_T = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)

Samples = namedtuple("Samples", "p0 p1 unc tau hw")          # §6.2 outputs
CameraMotion = namedtuple("CameraMotion", "rot trans R Ex")   # §6.3 outputs


def _tap(taps, name, value):
    """segnet_ref._tap for tensors, numpy arrays and Python numbers."""
    if taps is None:
        return
    if isinstance(value, np.ndarray):
        value = torch.from_numpy(np.array(value))
    elif not isinstance(value, torch.Tensor):
        value = torch.tensor(value)
    sr._tap(taps, name, value)


# ---------------------------------------------------------------------------------------
# primitives
# ---------------------------------------------------------------------------------------
def nn_scale_indices(n, s):
    """NN_s (§0.1) on one axis: m = floor(n*s) in float64, source index
    min(floor(float32(d) * float32(1/s)), n-1) in float32.  Returns (m, LongTensor idx)."""
    m = int(math.floor(float(n) * float(s)))
    sigma = np.float32(1.0 / float(s))
    src = np.floor(np.arange(m, dtype=np.float32) * sigma)
    return m, torch.from_numpy(np.minimum(src.astype(np.int64), n - 1))


def nn_scale(x, s):
    """F.interpolate(x, scale_factor=s, mode='nearest') on an NCHW tensor (§0.1, quirk 12)."""
    _, iy = nn_scale_indices(x.shape[2], s)
    _, ix = nn_scale_indices(x.shape[3], s)
    return x.index_select(2, iy).index_select(3, ix)


def lower_median(t):
    """torch.median of the whole tensor: the lower middle element, sorted index (N-1)//2
    (quirk 14)."""
    flat = t.reshape(-1)
    return torch.sort(flat).values[(flat.numel() - 1) // 2]


def angle_axis_to_rotation_matrix(aa):
    """AA2R (§6.3, kornia 0.5.3, quirk 13): aa [B,3] -> [B,3,3] in aa's dtype.
    w = aa / (theta + 1e-6); first-order form I + [aa]x where theta^2 <= 1e-6."""
    aa = aa.reshape(-1, 3)
    rx, ry, rz = aa[:, 0], aa[:, 1], aa[:, 2]
    theta2 = rx * rx + ry * ry + rz * rz
    theta = torch.sqrt(theta2)
    wx, wy, wz = (v / (theta + AA_EPS) for v in (rx, ry, rz))
    c, s = torch.cos(theta), torch.sin(theta)
    k = 1.0 - c
    full = torch.stack([c + wx * wx * k, wx * wy * k - wz * s, wy * s + wx * wz * k,
                        wz * s + wx * wy * k, c + wy * wy * k, -wx * s + wy * wz * k,
                        -wy * s + wx * wz * k, wx * s + wy * wz * k, c + wz * wz * k], 1)
    one = torch.ones_like(rx)
    first = torch.stack([one, -rz, ry, rz, one, -rx, -ry, rx, one], 1)
    return torch.where((theta2 > AA_EPS)[:, None], full, first).view(-1, 3, 3)


def rodrigues_from_matrix(R):
    """OpenCV cv::Rodrigues matrix -> rotation vector as §6.3 states it (float64 [3]).
    The SVD orthonormalisation uses NumPy's LAPACK SVD (OpenCV: its own Jacobi SVD), so
    results may differ from cv2 in the last bits."""
    R = np.asarray(R, dtype=np.float64)
    if not np.all(np.isfinite(R)) or np.any(R < -100) or np.any(R >= 100):
        return np.zeros(3)
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt
    r = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sqrt((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) * 0.25)
    c = min(max((R[0, 0] + R[1, 1] + R[2, 2] - 1) * 0.5, -1.0), 1.0)
    theta = math.acos(c)
    if s >= 1e-5:
        vth = 1.0 / (2 * s)   # OpenCV's order: (1/(2s)) * theta
        vth *= theta
        return r * vth
    if c > 0:
        return np.zeros(3)
    sgn = lambda v: -1.0 if v < 0 else 1.0  # noqa: E731
    r = np.array([math.sqrt(max((R[0, 0] + 1) * 0.5, 0.0)),
                  math.sqrt(max((R[1, 1] + 1) * 0.5, 0.0)) * sgn(R[0, 1]),
                  math.sqrt(max((R[2, 2] + 1) * 0.5, 0.0)) * sgn(R[0, 2])])
    if abs(r[0]) < abs(r[1]) and abs(r[0]) < abs(r[2]) and (R[1, 2] > 0) != (r[1] * r[2] > 0):
        r[2] = -r[2]
    theta /= math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    return r * theta


def rodrigues(R):
    """cv2.Rodrigues(R)[0][:, 0] as the reference calls it (§6.3); the spec's algorithm
    (rodrigues_from_matrix) when OpenCV is not importable."""
    try:
        import cv2
    except ImportError:
        return rodrigues_from_matrix(R)
    return cv2.Rodrigues(np.ascontiguousarray(R, dtype=np.float64))[0][:, 0]


def skew(t):
    """[t]x (§6.3) for t [B,3] -> [B,3,3]."""
    z = torch.zeros_like(t[:, 0])
    return torch.stack([z, -t[:, 2], t[:, 1], t[:, 2], z, -t[:, 0], -t[:, 1], t[:, 0], z],
                       1).view(-1, 3, 3)


def essential_matrix(trans, rot):
    """get_skew_mat (§6.3): Ex = AA2R(rot)^T [trans]x (the -R^T t it also forms is dead)."""
    return angle_axis_to_rotation_matrix(rot).transpose(1, 2) @ skew(trans)


def sampson_error(x1h, x2h, Fm):
    """sampson_err (§6.4 mcost1): x1h, x2h [B,3,N], Fm [B,3,3] -> [B,N]."""
    l2 = Fm.transpose(1, 2) @ x1h
    l1 = Fm @ x2h
    alg = (l1 * x1h).sum(1)
    return alg ** 2 / (GEO_EPS + l1[:, 0] ** 2 + l1[:, 1] ** 2 + l2[:, 0] ** 2 + l2[:, 1] ** 2)


# ---------------------------------------------------------------------------------------
# VO motion -> segmentation pose (pipeline §9) and camera motion (§6.3)
# ---------------------------------------------------------------------------------------
def rotvec_to_matrix(r):
    """SciPy 1.5 Rotation.from_rotvec(r).as_matrix() in float64 (pipeline §9.1)."""
    r = np.asarray(r, dtype=np.float64).reshape(3)
    theta = float(np.sqrt(np.sum(r * r)))
    if theta <= 1e-3:
        s = 0.5 - theta ** 2 / 48 + theta ** 4 / 3840
    else:
        s = math.sin(theta / 2) / theta
    x, y, z = s * r
    w = math.cos(theta / 2)
    return np.array([[x * x - y * y - z * z + w * w, 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), -x * x + y * y - z * z + w * w, 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), -x * x - y * y + z * z + w * w]])


def se2SE(motion):
    """(tx, ty, tz, rx, ry, rz) -> 4x4 float64 [R | t] (pipeline §9.1)."""
    m = np.asarray(motion).reshape(6)
    T = np.eye(4)
    T[:3, :3] = rotvec_to_matrix(m[3:6])
    T[:3, 3] = m[0:3]
    return T


def segnet_pose(motion6):
    """disc_aux[2]: the VO motion (NED, already multiplied by pose_norm; float32 like the
    reference) conjugated into the camera frame, camT^T se2SE(m) camT, top 3x4 rows,
    float64 (pipeline §8, §9.2)."""
    m = np.asarray(motion6, dtype=np.float32).reshape(6)
    return (CAM_T.T @ se2SE(m) @ CAM_T)[:3, :]


def camera_motion(P34, taps=None):
    """§6.3: rot = float32(Rodrigues(P[:, :3])) [1,3], trans = float32(P[:, 3]) / norm [1,3]
    (NaN for a zero translation, quirk 20), R = AA2R(rot), Ex = get_skew_mat."""
    P = np.asarray(P34, dtype=np.float64)
    rot = torch.from_numpy(np.asarray(rodrigues(P[:, :3])).astype(np.float32)).view(1, 3)
    trans = torch.from_numpy(P[:, 3].astype(np.float32)).view(1, 3)
    trans = trans / trans.norm(2, 1)[:, None]
    R = angle_axis_to_rotation_matrix(rot)
    Ex = essential_matrix(trans, rot)
    for name, v in (("pose", P), ("rot", rot), ("trans", trans), ("R", R), ("Ex", Ex)):
        _tap(taps, name, v)
    return CameraMotion(rot, trans, R, Ex)


# ---------------------------------------------------------------------------------------
# intrinsics (§1.4, §6.1)
# ---------------------------------------------------------------------------------------
def make_intr_list(fx, cx, cy, raw_hw, seg_hw, baseline=0.0):
    """The 13 one-element float32 tensors of §1.4 / pipeline §7.1 (fy is never used)."""
    vals = (fx, cx, cy, baseline, 1, 0, 0, 1, 0, 0, raw_hw[1] / seg_hw[1],
            raw_hw[0] / seg_hw[0], fx)
    return [torch.tensor([float(v)], dtype=torch.float32) for v in vals]


def make_disc_aux(fx, fy, cx, cy, raw_hw, seg_hw, motion6, imgL_noaug, baseline=0.0):
    """disc_aux = [intr_list, imgL_noaug, P34] (§1.4); fy is accepted and ignored
    (quirk 10: fx is used for both axes).  motion6 = VO output * pose_norm (NED)."""
    del fy
    return [make_intr_list(fx, cx, cy, tuple(raw_hw), tuple(seg_hw), baseline), imgL_noaug,
            segnet_pose(motion6)]


def _inverse_pinhole(f, cx, cy):
    K = torch.eye(3, dtype=torch.float32)[None].clone()
    K[:, 0, 0], K[:, 1, 1], K[:, 0, 2], K[:, 1, 2] = f, f, cx, cy
    return torch.linalg.inv(K)


def get_intrinsics(intr, taps=None):
    """§6.1 test-time branch: Kinv = inv([[f,0,cx],[0,f,cy],[0,0,1]]) (intr[10], intr[11]
    are read and forced to 1, so they do not enter), times the augmentation matrix built
    from intr[4..9] with Kinv's last row; Kinv_n likewise with f = intr[12]."""
    f, cx, cy = (intr[i].float() for i in range(3))
    Kinv = _inverse_pinhole(f, cx, cy)
    aug = torch.cat(intr[4:10], -1).view(-1, 1).T          # [1,6]
    aug = torch.cat((aug.view(1, 3, 2).permute(0, 2, 1), Kinv[:, 2:3]), 1)
    Kinv = Kinv @ aug
    Kinv_n = _inverse_pinhole(intr[12].float(), cx, cy) if len(intr) > 12 else Kinv
    _tap(taps, "Kinv", Kinv)
    _tap(taps, "Kinv_n", Kinv_n)
    return Kinv, Kinv_n


# ---------------------------------------------------------------------------------------
# full-resolution inputs and the NN_s sampling grid (§6.2)
# ---------------------------------------------------------------------------------------
def full_res_inputs(flowdc, seg_hw, intr, taps=None):
    """Returns (hp0o, hp1o [1,2,H,W] in raw pixels, oor [1,H,W], tau [1,H,W]).
    hp1o = hp0o + flow is formed before the in-place raw scaling of both (quirk 11)."""
    flow2, oor2, dchange2, _ = flowdc
    H, W = int(seg_hw[0]), int(seg_hw[1])
    flow = 4 * sr.bl(flow2, (H, W))
    oor = sr.bl(oor2[:, None], (H, W))[:, 0]
    tau = torch.exp(-dchange2[:, 0])
    hp0o = sr.pixel_grid(1, H, W).clone()
    hp1o = hp0o + flow
    for hp in (hp0o, hp1o):
        hp[:, 0] *= intr[10]
        hp[:, 1] *= intr[11]
    for name, v in (("flow_full", flow), ("oor_full", oor), ("tau_full", tau),
                    ("hp0o", hp0o), ("hp1o", hp1o)):
        _tap(taps, name, v)
    return hp0o, hp1o, oor, tau


def _homogeneous_points(hp):
    """[1,2,h,w] -> [1,N,3]: row-major points with a 1 appended."""
    pts = hp.reshape(hp.shape[0], 2, -1).permute(0, 2, 1)
    return torch.cat((pts, torch.ones_like(pts[:, :, :1])), -1)


def sample_points(hp0o, hp1o, oor, dc_unc, tau_full, taps=None):
    """NN_s at fscale = 128/H (§6.2): Samples(p0, p1 [1,N,3], unc [1,2,h,w], tau [1,1,N],
    hw).  The dead 448/H and 32/H samples are skipped."""
    s = SAMPLE_ROWS / hp0o.shape[2]
    hp0, hp1 = nn_scale(hp0o, s), nn_scale(hp1o, s)
    hw = tuple(hp0.shape[2:])
    p0, p1 = _homogeneous_points(hp0), _homogeneous_points(hp1)
    unc = torch.cat((nn_scale(oor[:, None], s), nn_scale(dc_unc[:, None], s)), 1)
    tau = nn_scale(tau_full[:, None], s).reshape(1, 1, -1)
    for name, v in (("hp0", p0), ("hp1", p1), ("tau", tau), ("unc", unc)):
        _tap(taps, name, v)
    return Samples(p0, p1, unc, tau, hw)


# ---------------------------------------------------------------------------------------
# rigidity cost maps (§6.4)
# ---------------------------------------------------------------------------------------
def _col_norm(v):
    return v.norm(2, 1)[:, None]


def geo_costs(rot, trans, Ex, Kinv, Kinv_n, p0, p1, tau, hw, taps=None):
    """compute_geo_costs (§6.4) in the inputs' dtype.  rot, trans [1,3]; Ex, Kinv, Kinv_n
    [1,3,3]; p0, p1 [1,N,3]; tau [1,1,N].  Returns a dict of [1,1,h,w] maps mcost00,
    mcost01, mcost1, mcost2, mcost3, mcost4, p3dmag (mcost10 is dead, not formed)."""
    x0, x1 = p0.transpose(1, 2), p1.transpose(1, 2)          # [1,3,N] columns
    K = torch.linalg.inv(Kinv)
    H01 = K @ angle_axis_to_rotation_matrix(rot) @ Kinv_n
    q = H01 @ x1
    P3 = Kinv @ (q - tau * x0)
    p3dmag = _col_norm(P3)
    P2 = (q / q[:, -1:] - x0)[:, :2]
    n2 = P2 / (GEO_EPS + _col_norm(P2))
    e = K @ trans[:, :, None]
    e2 = e[:, :2] / (GEO_EPS + e[:, -1:])
    dn = (e2 - x0[:, :2]) / (GEO_EPS + _col_norm(e2 - x0[:, :2]))
    r0 = torch.linalg.inv(H01) @ x0
    mcost4 = -(trans[:, :, None] * P3).sum(1, keepdim=True) / (p3dmag + GEO_EPS)
    maps = {
        "mcost00": P2.norm(2, 1),
        "mcost01": (r0 / r0[:, -1:] - x1)[:, :2].norm(2, 1),
        "mcost1": sampson_error(Kinv @ x0, Kinv_n @ x1, Ex.transpose(1, 2)),
        "mcost2": -(trans[:, -1:, None]).sign() * (dn * n2).sum(1, keepdim=True),
        "mcost3": torch.clamp(1 - mcost4.pow(2), 0, 1).sqrt() * p3dmag * mcost4.sign(),
        "mcost4": mcost4,
        "p3dmag": p3dmag,
    }
    maps = {k: v.reshape(1, 1, hw[0], hw[1]) for k, v in maps.items()}
    _tap(taps, "K", K)
    _tap(taps, "H01", H01)
    _tap(taps, "epipole", e2)
    for k, v in maps.items():
        _tap(taps, k, v)
    return maps


# ---------------------------------------------------------------------------------------
# depth contrast (§6.5) and pseudo 3-D points (§6.6)
# ---------------------------------------------------------------------------------------
def midas_width(H, W):
    """Wm = trunc((W*448/H) // 32 * 32) (§6.5 step 2)."""
    return int((W * float(MIDAS_H) / H) // 32 * 32)


def midas_input(imgL_noaug):
    """§6.5 steps 1-2: [1,H,W,3] BGR/255 -> ImageNet-normalised (per channel index, quirk
    15) -> BL to 448 x Wm."""
    x = imgL_noaug.permute(0, 3, 1, 2)
    mean = torch.tensor(IMAGENET_MEAN, dtype=torch.float32).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD, dtype=torch.float32).view(1, 3, 1, 1)
    u = (x - mean) / std
    return sr.bl(u, (MIDAS_H, midas_width(*u.shape[2:])))


def run_midas(midas, imgL_noaug, taps=None):
    """MiDaS(midas_input(imgL_noaug)) for a callable MiDaS (e.g. midas_ref.MidasNet)."""
    u = midas_input(imgL_noaug)
    _tap(taps, "midas_in", u)
    return midas(u)


def depth_contrast(midas_out, p3dmag, hw, taps=None):
    """§6.5 steps 3-6.  midas_out: [1,448,Wm] (MiDaS output) or [1,1,448,Wm].
    Returns (disp [1,1,h,w], log_dratio [1,1,h,w])."""
    dispo = midas_out if midas_out.dim() == 4 else midas_out[None]
    dispo = dispo.clamp(DISP_MIN, math.inf)
    disp = sr.bl(dispo, hw)
    med_disp, med_p3d = lower_median(disp), lower_median(p3dmag)
    med_ratio = med_disp / med_p3d
    log_dratio = torch.log(med_ratio * p3dmag.reshape(disp.shape) / disp)
    for name, v in (("dispo", dispo), ("disp", disp), ("med_disp", med_disp),
                    ("med_p3dmag", med_p3d), ("med_ratio", med_ratio),
                    ("log_dratio", log_dratio)):
        _tap(taps, name, v)
    return disp, log_dratio


def pseudo_points(disp, rot, Kinv, Kinv_n, p0, p1, tau, hw, taps=None):
    """§6.6: clamped depth 1/disp, X0 = depth Kinv p0, X1 = R (depth/tau) Kinv_n p1, both
    centred per row over the 2N columns and divided by the unbiased std of all 6N entries.
    Returns (X0n, X1n) [1,3,h,w]."""
    depth = torch.reciprocal(disp).reshape(1, 1, -1)
    med = lower_median(depth)
    lo, hi = med / DEPTH_RANGE, med * DEPTH_RANGE
    depth = depth.clamp(lo, hi)
    X0 = depth * (Kinv @ p0.transpose(1, 2))
    X1 = angle_axis_to_rotation_matrix(rot) @ ((depth / tau) * (Kinv_n @ p1.transpose(1, 2)))
    pts = torch.cat((X0, X1), -1)
    mean = pts.mean(-1, keepdim=True)
    pts = pts - mean
    std = pts.flatten().std()
    pts = pts / std
    n = X0.shape[-1]
    X0n, X1n = (v.reshape(1, 3, hw[0], hw[1]) for v in (pts[:, :, :n], pts[:, :, n:]))
    for name, v in (("depth_median", med), ("depth_lo", lo), ("depth_hi", hi),
                    ("depth", depth.reshape(1, 1, hw[0], hw[1])),
                    ("X0", X0.reshape(1, 3, hw[0], hw[1])),
                    ("X1", X1.reshape(1, 3, hw[0], hw[1])), ("pts_mean", mean),
                    ("pts_std", std), ("X0n", X0n), ("X1n", X1n)):
        _tap(taps, name, v)
    return X0n, X1n


# ---------------------------------------------------------------------------------------
# segmentation head (§6.7)
# ---------------------------------------------------------------------------------------
def fgnet_inputs(maps):
    """The ten fgnetv inputs in FGNET_INPUTS order (scaled) and fg_hps [1,6,h,w].
    maps: mcost00, mcost01, mcost1..4 and log_dratio [1,1,h,w], unc [1,2,h,w], X0n, X1n
    [1,3,h,w]."""
    raw = [maps["mcost00"] + maps["mcost01"], maps["mcost1"], maps["mcost2"], maps["mcost3"],
           maps["mcost4"], maps["unc"][:, :1], maps["unc"][:, 1:], maps["log_dratio"],
           maps["X0n"], maps["X1n"]]
    inputs = [x if gain is None else gain * x for x, (_, _, gain) in zip(raw, FGNET_INPUTS)]
    hps = torch.cat([inputs[i] for i in HYPOTHESIS_INPUTS], 1)
    return inputs, hps


def fgnet_costs(model, inputs):
    """The 160-channel costs tensor: fgnetv<k>(input k), concatenated in order (§6.7)."""
    return torch.cat([getattr(model, name)(x) for (name, _, _), x in zip(FGNET_INPUTS, inputs)],
                     1)


def fgmask_from_pred2(pred2, hps):
    """fgmask = sum_c (pred2[c]/20) * hps[c] + pred2[6]/200 -> [1,1,h,w] (§6.7)."""
    fg_va = FG_VA_SCALE * pred2[:, :-1]
    fg_res = FG_RES_SCALE * pred2[:, -1:]
    return (fg_va * hps).sum(1, keepdim=True) + fg_res


def head(model, maps, out_hw, taps=None):
    """§6.7: fgnetv1..10 -> fgnet (bfmodule_feat(160, 7)) pred2 -> fgmask, BL to out_hw.
    Returns the [H,W] logits."""
    inputs, hps = fgnet_inputs(maps)
    costs = fgnet_costs(model, inputs)
    pred2 = model.fgnet(costs)[0]
    low = fgmask_from_pred2(pred2, hps)
    fgmask = sr.bl(low, out_hw)[0, 0]
    for name, v in (("costs_in", torch.cat(inputs, 1)), ("fg_hps", hps), ("costs", costs),
                    ("fgnet.pred2", pred2), ("fgmask_low", low), ("fgmask", fgmask)):
        _tap(taps, name, v)
    return fgmask


def forward_head(model, imgLR, disc_aux, flowdc, midas_disp, taps=None):
    """SegNet.forward(imgLR, disc_aux, flowdc) (§6) given forward_vcn's outputs `flowdc`
    and a MiDaS output for midas_input(disc_aux[1]) (tensor [1,448,Wm] / [1,1,448,Wm], or
    a callable MiDaS).  Returns the [H_seg, W_seg] fg logits."""
    intr, noaug, P34 = disc_aux
    H, W = imgLR.shape[2:]
    with torch.no_grad():
        Kinv, Kinv_n = get_intrinsics(intr, taps)
        hp0o, hp1o, oor, tau_full = full_res_inputs(flowdc, (H, W), intr, taps)
        smp = sample_points(hp0o, hp1o, oor, flowdc[3], tau_full, taps)
        cam = camera_motion(P34, taps)
        maps = geo_costs(cam.rot, cam.trans, cam.Ex, Kinv, Kinv_n, smp.p0, smp.p1, smp.tau,
                         smp.hw, taps)
        if callable(midas_disp):
            midas_disp = run_midas(midas_disp, noaug, taps)
        disp, log_dratio = depth_contrast(midas_disp, maps["p3dmag"], smp.hw, taps)
        X0n, X1n = pseudo_points(disp, cam.rot, Kinv, Kinv_n, smp.p0, smp.p1, smp.tau, smp.hw,
                                 taps)
        maps = dict(maps, unc=smp.unc, log_dratio=log_dratio, X0n=X0n, X1n=X1n)
        return head(model, maps, (H, W), taps)


# ---------------------------------------------------------------------------------------
# DytanVO post-processing (pipeline §8.1, §8.4)
# ---------------------------------------------------------------------------------------
def threshold_schedule(seg_thresh=SEG_THRESH, iter_num=ITER_NUM):
    """reverse(linspace(seg_thresh, 0.95, iter_num - 1)) in float64; entry k binarises the
    mask computed after pose pass k (pipeline §8.1)."""
    return np.linspace(seg_thresh, THRESH_TOP, iter_num - 1)[::-1]


def _resize_float(img, dsize):
    """cv2.resize(img, dsize, INTER_LINEAR) (float data); the Appendix-A emulation of
    preprocess_ref when OpenCV is not importable."""
    try:
        import cv2
    except ImportError:
        return pp.cv_resize_linear(img, dsize)
    return cv2.resize(img, dsize, interpolation=cv2.INTER_LINEAR)


def logits_to_raw(fgmask, raw_hw):
    """cv2.resize of the [H_seg,W_seg] logits to the raw size, float32 (pipeline §8.4)."""
    L = np.ascontiguousarray(fgmask.detach().cpu().numpy(), dtype=np.float32)
    return _resize_float(L, (int(raw_hw[1]), int(raw_hw[0]))).astype(np.float32)


def postprocess(fgmask, raw_hw, iteration=0, vo_hw=VO_HW, seg_thresh=SEG_THRESH,
                iter_num=ITER_NUM, kitti=False, taps=None):
    """pipeline §8.4 after refinement pass `iteration` (< iter_num - 1): logits -> raw size
    -> sigmoid (float32) -> P > float32(thr) as a float64 0/1 mask -> (KITTI: ResizeData
    to (H, 1226)) -> CropCenter(vo_hw) -> x1/4 bilinear -> float32 [1,1,H/4,W/4]."""
    if not 0 <= iteration < iter_num - 1:
        raise ValueError("no segmentation after pass %d of %d" % (iteration, iter_num))
    thr = np.float32(threshold_schedule(seg_thresh, iter_num)[iteration])
    L = logits_to_raw(fgmask, raw_hw)
    with np.errstate(over="ignore"):
        P = 1 / (1 + np.exp(-L))                     # float32; exp overflow -> P = 0
    S = np.zeros(L.shape[:2])
    S[P > thr] = 1.0
    sample = {"segmask": S}
    if kitti:
        sample = pp.resize_data(sample, vo_hw[0], 1226)
    vo = pp.crop_center(sample, vo_hw[0], vo_hw[1])["segmask"]
    quarter = pp.cv_resize_linear(vo, None, fx=0.25, fy=0.25)
    mask = torch.from_numpy(quarter.astype(np.float32)[None, None])
    for name, v in (("thr", thr), ("logits_raw", L), ("probs_raw", P), ("mask_raw", S),
                    ("mask_vo", np.ascontiguousarray(vo)), ("mask", mask)):
        _tap(taps, name, v)
    return mask
