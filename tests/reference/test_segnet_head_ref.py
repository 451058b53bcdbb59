#!/usr/bin/python3
"""Self-checks of the SegNet.forward reference (segnet_head_ref.py) against
/work/shared/spec/segnet.md §0.1, §1.4, §6, §7.6, §9 and pipeline.md §8-§9.

Run:  OMP_NUM_THREADS=1 /usr/bin/python3 tests/reference/test_segnet_head_ref.py [-k SUBSTR]
Cost maps, depth contrast and pseudo points are compared with naive per-point NumPy
float64 versions written from the §6 tables; the whole forward runs at 256x320 with a
random SegNetVCN and a random MiDaS map.
"""

import math
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import segnet_head_ref as hr  # noqa: E402
import segnet_ref as sr  # noqa: E402
from selfcheck import run_checks  # noqa: E402

torch.set_num_threads(1)

SMALL_RAW = (208, 264)      # -> 256 x 320 SegNet input (§1.2 size rule)
SMALL_SEG = (256, 320)
MEAN_L = sr.rigidmask_mean_rows([[0.41, 0.40, 0.38]])
MEAN_R = sr.rigidmask_mean_rows([[0.40, 0.41, 0.39]])
MOTION = np.float32([0.021, -0.004, 0.0035, 0.0012, -0.0031, 0.0007])  # NED, * pose_norm

_CACHE = {}


def _rng(seed):
    return np.random.RandomState(seed)


def _net():
    if "net" not in _CACHE:
        _CACHE["net"] = sr.random_weights(sr.SegNetVCN(True), 0)
    return _CACHE["net"]


def _close(a, b, rtol, atol, what):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape, (what, a.shape, b.shape)
    err = np.abs(a - b)
    lim = atol + rtol * np.abs(b)
    assert np.all(err <= lim), "%s: max err %.3g (worst at %s)" % (
        what, err.max(), np.unravel_index(np.argmax(err - lim), err.shape))


# ---------------------------------------------------------------------------------------
# primitives: NN_s, lower median
# ---------------------------------------------------------------------------------------
def test_nn_scale_indices():
    m, idx = hr.nn_scale_indices(768, 128 / 576)
    assert m == 170 and np.float32(1.0 / (128 / 576)) == np.float32(4.5)
    assert idx[:6].tolist() == [0, 4, 9, 13, 18, 22] and int(idx[-1]) == 760, idx[:6]
    want = [min(int(math.floor(d * 4.5)), 767) for d in range(170)]
    assert idx.tolist() == want
    m, idx = hr.nn_scale_indices(576, 128 / 576)
    assert m == 128 and int(idx[-1]) == 571  # rows 572..575 never sampled (quirk 12)
    for H in (3136, 6272, 6592, 6848):       # h = 127 there (§6.2): computed, not fixed
        assert hr.nn_scale_indices(H, 128.0 / H)[0] == 127
    g = torch.Generator().manual_seed(3)
    for H, W in ((576, 768), (256, 320), (448, 1472), (704, 1152), (512, 1536), (1088, 1408)):
        x = torch.randn(1, 2, H, W, generator=g)
        s = 128.0 / H
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            want = F.interpolate(x, scale_factor=s, mode="nearest")
        got = hr.nn_scale(x, s)
        assert got.shape == want.shape and torch.equal(got, want), (H, W)
    print("  n=768, s=128/576: m=170, sigma=4.5, columns 0,4,9,13,18,...,760; equals "
          "F.interpolate(nearest, scale_factor) at 6 SegNet sizes; h=127 for H=3136")


def test_lower_median():
    assert float(hr.lower_median(torch.tensor([4.0, 1.0, 3.0, 2.0]))) == 2.0
    assert float(hr.lower_median(torch.tensor([5.0, 1.0, 3.0]))) == 3.0
    g = torch.Generator().manual_seed(1)
    x = torch.randn(1, 1, 128, 170, generator=g)
    srt = np.sort(x.numpy().ravel())
    assert float(hr.lower_median(x)) == srt[(21760 - 1) // 2] == float(torch.median(x))
    assert srt[10879] < srt[10880]
    print("  even count -> sorted index (N-1)//2 (10879 of 21760); equals torch.median")


# ---------------------------------------------------------------------------------------
# rotations
# ---------------------------------------------------------------------------------------
def _rodrigues_exact(w):
    """Textbook Rodrigues R = I + sin(t) [k]x + (1 - cos t) [k]x^2, float64."""
    w = np.asarray(w, np.float64)
    t = np.linalg.norm(w)
    if t == 0:
        return np.eye(3)
    k = w / t
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(t) * Kx + (1 - math.cos(t)) * (Kx @ Kx)


def _aa2r_kornia_scalar(w):
    """§6.3 AA2R written per element (float64)."""
    w = np.asarray(w, np.float64)
    t2 = float(w @ w)
    if t2 <= 1e-6:
        return np.array([[1, -w[2], w[1]], [w[2], 1, -w[0]], [-w[1], w[0], 1]])
    t = math.sqrt(t2)
    x, y, z = w / (t + 1e-6)
    c, s = math.cos(t), math.sin(t)
    return np.array([[c + x * x * (1 - c), x * y * (1 - c) - z * s, y * s + x * z * (1 - c)],
                     [z * s + x * y * (1 - c), c + y * y * (1 - c), -x * s + y * z * (1 - c)],
                     [-y * s + x * z * (1 - c), x * s + y * z * (1 - c), c + z * z * (1 - c)]])


def test_angle_axis_to_rotation_matrix():
    rng = _rng(5)
    cases = [rng.randn(3) * a for a in (1.0, 0.3, 0.05, 0.01, 3e-3)]
    cases += [np.array([1.2e-3, 0, 0]), np.array([0, 0.9e-3, 0]), np.array([3e-4, -2e-4, 5e-4]),
              np.zeros(3), np.array([0, 0, math.pi - 1e-3])]
    for w in cases:
        got = hr.angle_axis_to_rotation_matrix(torch.from_numpy(w)[None])[0].numpy()
        _close(got, _aa2r_kornia_scalar(w), 1e-15, 1e-15, "AA2R per-element %s" % w)
        t = np.linalg.norm(w)
        if t * t > 1e-6:   # the +1e-6 of kornia: |R - Rodrigues| ~ 1e-6 / theta * theta
            _close(got, _rodrigues_exact(w), 0, 3e-6, "AA2R vs Rodrigues %s" % w)
        else:              # first-order branch: exactly I + [w]x, not cos(theta) diagonal
            assert np.array_equal(np.diag(got), np.ones(3)), w
            _close(got, _rodrigues_exact(w), 0, 1e-6, "AA2R small vs Rodrigues %s" % w)
        f32 = hr.angle_axis_to_rotation_matrix(torch.from_numpy(w.astype(np.float32))[None])
        _close(f32[0].numpy(), got, 0, 2e-7, "AA2R float32 %s" % w)
    # branch switch at theta^2 = 1e-6 (theta = 1 mrad)
    lo = hr.angle_axis_to_rotation_matrix(torch.tensor([[0.999e-3, 0, 0]], dtype=torch.float64))
    hi = hr.angle_axis_to_rotation_matrix(torch.tensor([[1.001e-3, 0, 0]], dtype=torch.float64))
    assert float(lo[0, 1, 1]) == 1.0 and float(hi[0, 1, 1]) < 1.0
    # the non-orthonormality of the +1e-6 (quirk 13): w has norm theta / (theta + 1e-6)
    w = np.array([0.0, 0.0, 0.01])
    R = hr.angle_axis_to_rotation_matrix(torch.from_numpy(w)[None])[0].numpy()
    assert abs(R[2, 2] - (math.cos(0.01) + (0.01 / 0.010001) ** 2 * (1 - math.cos(0.01)))) < 1e-16
    print("  %d vectors: per-element formula exact, Rodrigues within 3e-6 (the +1e-6 quirk), "
          "first-order branch for theta^2 <= 1e-6" % len(cases))


def _random_rotation(rng, angle):
    axis = rng.randn(3)
    return _rodrigues_exact(axis / np.linalg.norm(axis) * angle)


def test_rodrigues_matrix_to_vector():
    import cv2
    rng = _rng(7)
    mats = [_random_rotation(rng, a) for a in (0.5, 1e-2, 1e-4, 1e-7, 2.0, math.pi - 1e-6)]
    mats += [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]),
             _rodrigues_exact([0, math.pi, 0]), _rodrigues_exact(np.array([1, 2, 3.0])
                                                                 / math.sqrt(14) * math.pi)]
    noisy = _random_rotation(rng, 0.3) + 1e-4 * rng.randn(3, 3)   # not orthonormal
    mats += [noisy, np.full((3, 3), 150.0)]
    for R in mats:
        want = cv2.Rodrigues(R)[0][:, 0]
        got = hr.rodrigues_from_matrix(R)
        # acos near +-1 is ill-conditioned: the SVD's last bits (LAPACK here, Jacobi in
        # OpenCV) move theta by ~1e-16 / theta, i.e. 2e-8 relative at 1e-4 rad
        _close(got, want, 1e-7, 1e-11, "Rodrigues %s" % R.tolist())
        assert np.array_equal(hr.rodrigues(R), want)
    for a in (0.5, 2.0, 1e-2):
        R = _random_rotation(rng, a)
        back = hr.angle_axis_to_rotation_matrix(torch.from_numpy(hr.rodrigues(R))[None])[0]
        _close(back.numpy(), R, 0, 3e-6, "AA2R(Rodrigues(R))")
    print("  %d matrices (incl. theta ~ pi branch, out-of-range -> 0, non-orthonormal) "
          "match cv2.Rodrigues (to 1e-7 relative: acos conditioning)" % len(mats))


def test_pose_conjugation():
    m = np.float32([0.3, -0.2, 0.5, 0.02, -0.05, 0.03])
    T = hr.se2SE(m)
    _close(T[:3, :3], _rodrigues_exact(m[3:].astype(np.float64)), 0, 1e-15, "se2SE rotation")
    small = np.float64([1e-4, -2e-4, 3e-4])  # theta <= 1e-3 series branch of SciPy
    _close(hr.rotvec_to_matrix(small), _rodrigues_exact(small), 0, 1e-15, "series branch")
    Ry90 = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]])
    Rx90 = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    assert np.array_equal(hr.CAM_T, Rx90 @ Ry90)        # pipeline §5
    P = hr.segnet_pose(m)
    assert P.shape == (3, 4) and P.dtype == np.float64
    _close(P, (hr.CAM_T.T @ T @ hr.CAM_T)[:3], 0, 0, "camT^T T camT")
    _close(P[:, 3], m[[1, 2, 0]], 0, 0, "t_cam = (ty, tz, tx)")
    _close(hr.rodrigues(P[:, :3]), m[[4, 5, 3]].astype(np.float64), 1e-12, 1e-15,
           "r_cam = (ry, rz, rx)")
    # NED forward motion (x) is camera z; NED right (y) is camera x; NED down (z) camera y
    fwd = hr.segnet_pose([1, 0, 0, 0, 0, 0])
    assert np.array_equal(fwd[:, 3], [0, 0, 1]) and np.array_equal(fwd[:, :3], np.eye(3))
    cam = hr.camera_motion(P)
    t = P[:, 3].astype(np.float32)
    _close(cam.trans[0].numpy(), t / np.linalg.norm(t), 1e-6, 0, "unit translation")
    assert cam.rot.dtype == torch.float32 and cam.rot.shape == (1, 3)
    R = hr.angle_axis_to_rotation_matrix(cam.rot)[0].numpy().astype(np.float64)
    tt = cam.trans[0].numpy().astype(np.float64)
    Tx = np.array([[0, -tt[2], tt[1]], [tt[2], 0, -tt[0]], [-tt[1], tt[0], 0]])
    _close(cam.Ex[0].numpy(), R.T @ Tx, 0, 1e-7, "Ex = R^T [t]x")
    zero = hr.camera_motion(hr.segnet_pose([0, 0, 0, 0.01, 0, 0]))
    assert torch.isnan(zero.trans).all()   # quirk 20
    print("  se2SE (SciPy branches), camT conjugation (t, r permuted to camera axes), "
          "unit t, Ex, NaN for t = 0")


# ---------------------------------------------------------------------------------------
# skew / Sampson, intrinsics, sampling grids
# ---------------------------------------------------------------------------------------
def test_skew_and_sampson():
    rng = _rng(11)
    t = rng.randn(3)
    v = rng.randn(3)
    S = hr.skew(torch.from_numpy(t)[None])[0].numpy()
    _close(S @ v, np.cross(t, v), 0, 1e-15, "[t]x v = t x v")
    assert np.array_equal(S, -S.T)
    N = 40
    x1 = np.concatenate([rng.randn(N, 2) * 0.4, np.ones((N, 1))], 1)
    x2 = np.concatenate([rng.randn(N, 2) * 0.4, np.ones((N, 1))], 1)
    rot = rng.randn(3) * 0.1
    Ex = hr.essential_matrix(torch.from_numpy(t)[None], torch.from_numpy(rot)[None])[0].numpy()
    _close(Ex, _aa2r_kornia_scalar(rot).T @ S, 0, 1e-15, "get_skew_mat")
    Fm = Ex.T
    got = hr.sampson_error(torch.from_numpy(x1.T)[None], torch.from_numpy(x2.T)[None],
                           torch.from_numpy(Fm)[None])[0].numpy()
    want = np.empty(N)
    for i in range(N):
        l1 = Fm @ x2[i]
        l2 = Fm.T @ x1[i]
        want[i] = (x1[i] @ l1) ** 2 / (1e-9 + l1[0] ** 2 + l1[1] ** 2 + l2[0] ** 2 + l2[1] ** 2)
    _close(got, want, 1e-12, 1e-300, "Sampson per point")
    # an epipolar-consistent pair (x1 ~ R x2 + t) has zero error
    X2 = np.array([0.3, -0.2, 4.0])
    X1 = _aa2r_kornia_scalar(rot) @ X2 + t
    z = hr.sampson_error(torch.from_numpy(X1 / X1[2])[None, :, None],
                         torch.from_numpy(X2 / X2[2])[None, :, None], torch.from_numpy(Fm)[None])
    assert float(z) < 1e-28, float(z)
    print("  skew = cross product; Ex = R^T [t]x; Sampson = per-point formula (%d points), "
          "0 on an epipolar pair" % N)


def test_intrinsics():
    intr = hr.make_intr_list(320.0, 319.5, 239.5, (480, 640), (576, 768), baseline=0.25)
    assert len(intr) == 13 and all(v.dtype == torch.float32 and v.shape == (1,) for v in intr)
    vals = [float(v) for v in intr]
    assert vals[4:10] == [1, 0, 0, 1, 0, 0] and vals[3] == 0.25 and vals[12] == 320.0
    assert intr[10].item() == np.float32(640 / 768) and intr[11].item() == np.float32(480 / 576)
    Kinv, Kinv_n = hr.get_intrinsics(intr)
    K = np.array([[320.0, 0, 319.5], [0, 320.0, 239.5], [0, 0, 1]])
    _close(Kinv[0].numpy(), np.linalg.inv(K), 1e-7, 1e-9, "Kinv")
    assert Kinv[0, 2].tolist() == [0, 0, 1] and torch.equal(Kinv, Kinv_n)
    other = list(intr)
    other[10], other[11] = torch.tensor([3.0]), torch.tensor([0.5])   # forced to 1 (§6.1)
    assert torch.equal(hr.get_intrinsics(other)[0], Kinv)
    other[12] = torch.tensor([400.0])
    k2, kn2 = hr.get_intrinsics(other)
    assert torch.equal(k2, Kinv) and abs(float(kn2[0, 0, 0]) - 1 / 400) < 1e-9
    aux = hr.make_disc_aux(320.0, 330.0, 319.5, 239.5, (480, 640), (576, 768), MOTION,
                           torch.zeros(1, 576, 768, 3))
    assert len(aux) == 3 and aux[2].shape == (3, 4) and aux[2].dtype == np.float64
    assert [float(v) for v in aux[0]] == [float(v) for v in
                                          hr.make_intr_list(320.0, 319.5, 239.5, (480, 640),
                                                            (576, 768))]
    print("  13-entry list; Kinv = K^-1 with fx for both axes; intr[10], intr[11] do not "
          "enter; Kinv_n from intr[12]; disc_aux")


def test_sampling_grids():
    H, W = 576, 768
    g = torch.Generator().manual_seed(2)
    flow2 = torch.randn(1, 2, H // 4, W // 4, generator=g) * 3
    oor2 = torch.randn(1, H // 4, W // 4, generator=g)
    dch = 0.1 * torch.randn(1, 1, H, W, generator=g)
    unc = torch.randn(1, H, W, generator=g)
    intr = hr.make_intr_list(320.0, 320.0, 240.0, (480, 640), (H, W))
    taps = {}
    hp0o, hp1o, oor, tau = hr.full_res_inputs((flow2, oor2, dch, unc), (H, W), intr, taps)
    smp = hr.sample_points(hp0o, hp1o, oor, unc, tau, taps)
    assert smp.hw == (128, 170) and smp.p0.shape == (1, 21760, 3) and smp.tau.shape == (1, 1, 21760)
    assert smp.unc.shape == (1, 2, 128, 170)
    iy = np.minimum(np.floor(np.arange(128, dtype=np.float32) * np.float32(4.5)), H - 1).astype(int)
    ix = np.minimum(np.floor(np.arange(170, dtype=np.float32) * np.float32(4.5)), W - 1).astype(int)
    sx, sy = np.float32(640 / 768), np.float32(480 / 576)
    flow = taps["flow_full"][0].numpy()
    _close(flow, 4 * sr.bl(flow2, (H, W))[0].numpy(), 0, 0, "flow = 4 BL(flow2)")
    p0 = smp.p0[0].numpy().reshape(128, 170, 3)
    p1 = smp.p1[0].numpy().reshape(128, 170, 3)
    gx, gy = np.meshgrid(ix, iy)
    assert np.array_equal(p0[..., 0], gx.astype(np.float32) * sx)
    assert np.array_equal(p0[..., 1], gy.astype(np.float32) * sy)
    assert np.array_equal(p0[..., 2], np.ones((128, 170), np.float32))
    # hp1 = (grid + flow) scaled once (quirk 11)
    assert np.array_equal(p1[..., 0], (gx.astype(np.float32) + flow[0][gy, gx]) * sx)
    assert np.array_equal(p1[..., 1], (gy.astype(np.float32) + flow[1][gy, gx]) * sy)
    oor_full = sr.bl(oor2[:, None], (H, W))[0, 0].numpy()
    assert np.array_equal(smp.unc[0, 0].numpy(), oor_full[gy, gx])
    assert np.array_equal(smp.unc[0, 1].numpy(), unc[0].numpy()[gy, gx])
    tau_full = torch.exp(-dch[0, 0]).numpy()
    assert np.array_equal(smp.tau[0, 0].numpy(), tau_full[gy, gx].ravel())
    print("  576x768 -> 128x170: rows floor(k*4.5), hp0/hp1 in raw pixels (x*640/768, "
          "y*480/576), unc = [oor, dc_unc], tau = exp(-dchange) samples")


# ---------------------------------------------------------------------------------------
# cost maps, depth contrast, pseudo points against naive per-point versions
# ---------------------------------------------------------------------------------------
def _tiny_geometry(rng, h=5, w=7, dtype=np.float64):
    N = h * w
    f, fn, cx, cy = 300.0, 310.0, 160.0, 120.0
    Kinv = np.linalg.inv(np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]]))
    Kinv_n = np.linalg.inv(np.array([[fn, 0, cx], [0, fn, cy], [0, 0, 1]]))
    gx, gy = np.meshgrid(np.linspace(10, 310, w), np.linspace(8, 230, h))
    p0 = np.stack([gx.ravel(), gy.ravel(), np.ones(N)], 1)
    p1 = p0 + np.concatenate([rng.randn(N, 2) * 6, np.zeros((N, 1))], 1)
    tau = rng.uniform(0.85, 1.15, N)
    rot = rng.randn(3) * 0.03
    t = rng.randn(3)
    t[2] = abs(t[2]) + 0.5
    t /= np.linalg.norm(t)
    T = lambda a: torch.from_numpy(np.asarray(a, dtype=dtype))  # noqa: E731
    Ex = hr.essential_matrix(T(t)[None], T(rot)[None])
    args = (T(rot)[None], T(t)[None], Ex, T(Kinv)[None], T(Kinv_n)[None], T(p0)[None],
            T(p1)[None], T(tau)[None, None])
    return args, (rot, t, Kinv, Kinv_n, p0, p1, tau), (h, w)


def _naive_geo(rot, t, Kinv, Kinv_n, p0, p1, tau):
    """§6.4 table, one point at a time (float64)."""
    R = _aa2r_kornia_scalar(rot)
    Tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    Fm = (R.T @ Tx).T
    K = np.linalg.inv(Kinv)
    H01 = K @ R @ Kinv_n
    Hinv = np.linalg.inv(H01)
    e = K @ t
    e2 = e[:2] / (1e-9 + e[2])
    out = {k: [] for k in ("mcost00", "mcost01", "mcost1", "mcost2", "mcost3", "mcost4",
                           "p3dmag")}
    for a, b, ta in zip(p0, p1, tau):
        q = H01 @ b
        P2 = q[:2] / q[2] - a[:2]
        P3 = Kinv @ (q - ta * a)
        mag3 = math.sqrt(P3 @ P3)
        d = e2 - a[:2]
        dn = d / (1e-9 + math.sqrt(d @ d))
        n2 = P2 / (1e-9 + math.sqrt(P2 @ P2))
        r0 = Hinv @ a
        x1, x2 = Kinv @ a, Kinv_n @ b
        l1, l2 = Fm @ x2, Fm.T @ x1
        m4 = -(t @ P3) / (mag3 + 1e-9)
        out["mcost00"].append(math.sqrt(P2 @ P2))
        out["mcost01"].append(np.linalg.norm(r0[:2] / r0[2] - b[:2]))
        out["mcost1"].append((x1 @ l1) ** 2 / (1e-9 + l1[0] ** 2 + l1[1] ** 2 + l2[0] ** 2
                                               + l2[1] ** 2))
        out["mcost2"].append(-np.sign(t[2]) * (dn @ n2))
        out["mcost4"].append(m4)
        out["mcost3"].append(math.sqrt(min(max(1 - m4 * m4, 0), 1)) * mag3 * np.sign(m4))
        out["p3dmag"].append(mag3)
    return {k: np.array(v) for k, v in out.items()}


def test_geo_costs_naive():
    rng = _rng(21)
    args, raw, hw = _tiny_geometry(rng)
    got = hr.geo_costs(*args, hw)
    want = _naive_geo(*raw)
    assert sorted(got) == sorted(want)
    for k in want:
        assert got[k].shape == (1, 1) + hw, (k, got[k].shape)
        _close(got[k].numpy().ravel(), want[k], 1e-9, 1e-14, k)
    args32, _, _ = _tiny_geometry(_rng(21), dtype=np.float32)
    got32 = hr.geo_costs(*args32, hw)
    for k in want:   # float32 path: same maps to float32 accuracy (scale of each map)
        scale = np.abs(want[k]).max()
        _close(got32[k].numpy().ravel(), want[k], 0, 2e-4 * scale, k + " float32")
    print("  mcost00/01/1/2/3/4 and p3dmag = per-point formulas (float64 1e-9; float32 "
          "within 2e-4 of each map's range) on a %dx%d grid" % hw)


def test_geo_costs_rigid_scene():
    """A static scene seen after the camera motion (R, t): X0 = R X1 + t, tau = z0/z1 gives
    Sampson 0, mcost2 = 1, mcost4 = 1, mcost3 = 0, and X1n - X0n constant; points of an
    independently moving object do not."""
    rng = _rng(31)
    h, w = 6, 8
    N = h * w
    K = np.array([[320.0, 0, 160], [0, 320.0, 120], [0, 0, 1]])
    Kinv = np.linalg.inv(K)
    rot = np.array([0.02, -0.03, 0.01])
    t = np.array([0.1, -0.05, 1.0])
    t /= np.linalg.norm(t)
    R = _aa2r_kornia_scalar(rot)
    gx, gy = np.meshgrid(np.linspace(20, 300, w), np.linspace(20, 220, h))
    p0 = np.stack([gx.ravel(), gy.ravel(), np.ones(N)], 1)
    z0 = rng.uniform(4, 10, N)
    X0 = z0[:, None] * (Kinv @ p0.T).T
    X1 = (np.linalg.inv(R) @ (X0 - t).T).T   # AA2R is not exactly orthonormal (quirk 13)
    moving = np.arange(N) % 7 == 3
    X1[moving] += np.array([0.3, -0.2, 0.1])
    p1 = (K @ X1.T).T
    p1 /= p1[:, 2:3]
    tau = z0 / X1[:, 2]
    T = lambda a: torch.from_numpy(np.asarray(a, dtype=np.float64))  # noqa: E731
    Ex = hr.essential_matrix(T(t)[None], T(rot)[None])
    maps = hr.geo_costs(T(rot)[None], T(t)[None], Ex, T(Kinv)[None], T(Kinv)[None], T(p0)[None],
                        T(p1)[None], T(tau)[None, None], (h, w))
    m = {k: v.numpy().ravel() for k, v in maps.items()}
    st = ~moving
    assert np.all(m["mcost1"][st] < 1e-24), m["mcost1"][st].max()
    _close(m["mcost2"][st], np.ones(st.sum()), 0, 1e-9, "rigid mcost2")
    _close(m["p3dmag"][st], 1 / X1[st, 2], 1e-9, 0, "rigid |P3| = |t| / z1")
    # mcost4 = 1 and mcost3 = 0 but for the +1e-9 of the denominator
    m4 = m["p3dmag"][st] / (m["p3dmag"][st] + 1e-9)
    _close(m["mcost4"][st], m4, 0, 1e-12, "rigid mcost4")
    _close(m["mcost3"][st], np.sqrt(1 - m4 * m4) * m["p3dmag"][st], 1e-6, 0, "rigid mcost3")
    assert np.all(np.abs(m["mcost3"][st]) < 3e-5)
    assert np.all(m["mcost1"][moving] > 1e-6) and np.all(np.abs(m["mcost3"][moving]) > 1e-4)
    disp = T(1 / z0).reshape(1, 1, h, w)
    X0n, X1n = hr.pseudo_points(disp, T(rot)[None], T(Kinv)[None], T(Kinv)[None], T(p0)[None],
                                T(p1)[None], T(tau)[None, None], (h, w))
    diff = (X1n - X0n).reshape(3, N).numpy()
    ref = diff[:, np.flatnonzero(st)[0]]
    _close(diff[:, st], np.repeat(ref[:, None], st.sum(), 1), 0, 1e-12, "rigid X1n - X0n")
    assert np.all(np.abs(diff[:, moving] - ref[:, None]).max(0) > 1e-3)
    # ref is -t / std: the direction of the camera translation
    _close(-ref / np.linalg.norm(ref), t, 0, 1e-12, "X1n - X0n direction")
    print("  static points: Sampson < 1e-24, mcost2 = 1, mcost4 = 1 and mcost3 = 0 (up to "
          "the 1e-9 eps), X1n - X0n = -t/std; the %d moving points stand out" % moving.sum())


def _bl_numpy(x, ho, wo):
    """§0.1 BL on a 2-D array (float64)."""
    def axis(n, m):
        r = np.float32(n) / np.float32(m)
        src = np.maximum(r * (np.arange(m) + 0.5) - 0.5, 0)
        i0 = np.floor(src).astype(int)
        i1 = np.where(i0 < n - 1, i0 + 1, i0)
        return i0, i1, src - i0
    y0, y1, ly = axis(x.shape[0], ho)
    x0, x1, lx = axis(x.shape[1], wo)
    top = (1 - lx) * x[y0][:, x0] + lx * x[y0][:, x1]
    bot = (1 - lx) * x[y1][:, x0] + lx * x[y1][:, x1]
    return (1 - ly)[:, None] * top + ly[:, None] * bot


def test_depth_contrast_naive():
    rng = _rng(41)
    h, w = 6, 8
    dispo = rng.uniform(0.05, 2.0, (448, 96)).astype(np.float32)
    dispo[:40, :20] = 0.0          # exact zeros of MiDaS' final ReLU: clamped to 1e-6
    p3 = rng.uniform(0.01, 0.3, (1, 1, h, w)).astype(np.float32)
    taps = {}
    disp, ld = hr.depth_contrast(torch.from_numpy(dispo)[None], torch.from_numpy(p3), (h, w),
                                 taps)
    assert float(taps["dispo"].min()) == np.float32(1e-6) and taps["dispo"].shape == (1, 1, 448, 96)
    want_disp = _bl_numpy(np.maximum(dispo.astype(np.float64), np.float32(1e-6)), h, w)
    _close(disp[0, 0].numpy(), want_disp, 1e-6, 1e-9, "disp")
    d = disp.numpy().astype(np.float64).ravel()
    p = p3.astype(np.float64).ravel()
    ratio = np.sort(d)[(d.size - 1) // 2] / np.sort(p)[(p.size - 1) // 2]
    _close(float(taps["med_ratio"]), ratio, 1e-6, 0, "med_ratio")
    _close(ld.numpy().ravel(), np.log(ratio * p / d), 0, 1e-6, "log_dratio")
    assert ld.shape == (1, 1, h, w)
    print("  clamp at 1e-6, BL to h x w, lower medians, log(med_ratio p3dmag / disp)")


def test_pseudo_points_naive():
    rng = _rng(51)
    args, raw, hw = _tiny_geometry(rng)
    rot, t, Kinv, Kinv_n, p0, p1, tau = raw
    N = hw[0] * hw[1]
    disp = rng.uniform(0.1, 0.4, N)
    disp[3], disp[17] = 1e-4, 50.0      # outside [m/10, 10 m]: clamped
    taps = {}
    X0n, X1n = hr.pseudo_points(torch.from_numpy(disp).reshape(1, 1, *hw), args[0], args[3],
                                args[4], args[5], args[6], args[7], hw, taps)
    depth = 1 / disp
    med = np.sort(depth)[(N - 1) // 2]
    assert np.sum((depth < med / 10) | (depth > med * 10)) == 2
    depth = np.clip(depth, med / 10, med * 10)
    R = _aa2r_kornia_scalar(rot)
    X0 = np.array([depth[i] * (Kinv @ p0[i]) for i in range(N)]).T
    X1 = np.array([R @ ((depth[i] / tau[i]) * (Kinv_n @ p1[i])) for i in range(N)]).T
    Y = np.concatenate([X0, X1], 1)
    Y = Y - Y.mean(1, keepdims=True)
    Y = Y / math.sqrt(np.sum(Y * Y) / (6 * N - 1))    # unbiased std over all 6N entries
    _close(X0n.reshape(3, N).numpy(), Y[:, :N], 1e-12, 1e-12, "X0n")
    _close(X1n.reshape(3, N).numpy(), Y[:, N:], 1e-12, 1e-12, "X1n")
    _close([float(taps["depth_lo"]), float(taps["depth_hi"])], [med / 10, med * 10], 1e-15, 0,
           "depth bounds")
    print("  depth = clamp(1/disp, med/10, 10 med) (2 points clamped), X0/X1 (rotation "
          "removed), row-centred, unbiased std over 6N")


# ---------------------------------------------------------------------------------------
# the head
# ---------------------------------------------------------------------------------------
def _const_maps(hw):
    c = lambda v, ch=1: torch.full((1, ch) + hw, float(v))  # noqa: E731
    unc = torch.cat([c(7), c(8)], 1)
    return dict(mcost00=c(1), mcost01=c(2), mcost1=c(3), mcost2=c(4), mcost3=c(5), mcost4=c(6),
                unc=unc, log_dratio=c(9), X0n=torch.cat([c(10), c(11), c(12)], 1),
                X1n=torch.cat([c(13), c(14), c(15)], 1))


def test_costs_channel_order():
    net = _net()
    fg = sr.param_breakdown(net)
    assert fg["fgnet"] == 918755, fg["fgnet"]
    assert sum(p.numel() for p in net.fgnet.parameters()) == 918755
    assert [fg["fgnetv%d" % k] for k in range(1, 11)] == [192] * 8 + [480] * 2
    assert net.fgnet.feat and net.fgnet.proj2.out_channels == 7
    hw = (32, 48)   # the smallest grid whose 1/16 map (2x3) still pyramid-pools
    taps = {}
    with torch.no_grad():
        out = hr.head(net, _const_maps(hw), (64, 96), taps)
    f32 = np.float32
    want_in = [f32(0.01) * f32(3), f32(2000) * f32(3), 4, f32(30) * f32(5), 6, f32(0.2) * f32(7),
               f32(0.2) * f32(8), f32(3) * f32(9), 10, 11, 12, 13, 14, 15]
    got_in = taps["costs_in"][0, :, 0, 0].tolist()
    assert np.array_equal(np.float32(got_in), np.float32(want_in)), got_in
    hps = taps["fg_hps"][0, :, 0, 0].tolist()
    assert np.array_equal(np.float32(hps), np.float32([want_in[i] for i in (0, 1, 2, 3, 4, 7)]))
    costs = taps["costs"]
    assert costs.shape == (1, 160) + hw
    chans = [1] * 8 + [3, 3]
    start = 0
    with torch.no_grad():
        for k in range(10):
            x = taps["costs_in"][:, start:start + chans[k]]
            start += chans[k]
            y = getattr(net, "fgnetv%d" % (k + 1))(x)
            assert torch.equal(costs[:, 16 * k:16 * k + 16], y), k
        pred2 = net.fgnet(costs)[0]
    assert torch.equal(pred2, taps["fgnet.pred2"]) and pred2.shape == (1, 7) + hw
    low = sum(f32(0.05) * pred2[:, c] * taps["fg_hps"][:, c] for c in range(6))
    _close(taps["fgmask_low"][:, 0].numpy(), (low + f32(0.005) * pred2[:, 6]).numpy(), 1e-6,
           1e-6, "fgmask = sum fg_va fg_hps + fg_res")
    assert out.shape == (64, 96) and torch.equal(out, sr.bl(taps["fgmask_low"], (64, 96))[0, 0])
    print("  fgnet 918 755 params, fgnetv 8x192 + 2x480; 160 channels = fgnetv1..10 of "
          "[0.01(m00+m01), 2e3 m1, m2, 30 m3, m4, 0.2 oor, 0.2 unc, 3 ldr, X0n, X1n]")


def test_head_576x768_grid():
    net = _net()
    g = torch.Generator().manual_seed(8)
    hw = (128, 170)
    r = lambda ch=1, s=1.0: s * torch.randn((1, ch) + hw, generator=g)  # noqa: E731
    maps = dict(mcost00=r().abs() * 5, mcost01=r().abs() * 5, mcost1=r().abs() * 1e-4,
                mcost2=r().clamp(-1, 1), mcost3=r(s=0.02), mcost4=r().clamp(-1, 1),
                unc=r(2), log_dratio=r(s=0.3), X0n=r(3), X1n=r(3))
    taps = {}
    with torch.no_grad():
        out = hr.head(net, maps, (576, 768), taps)
    assert taps["costs"].shape == (1, 160, 128, 170)
    assert taps["fgnet.pred2"].shape == (1, 7, 128, 170)
    assert taps["fgmask_low"].shape == (1, 1, 128, 170) and out.shape == (576, 768)
    assert torch.isfinite(out).all() and float(out.std()) > 0
    print("  fgnet at 128x170 (64x85 ... 8x11 inside), fgmask 128x170 -> 576x768 finite")


# ---------------------------------------------------------------------------------------
# whole forward at 256x320
# ---------------------------------------------------------------------------------------
def _small_forward():
    if "forward" not in _CACHE:
        from make_network_fixtures import make_frames
        a, b = make_frames(SMALL_RAW[0], SMALL_RAW[1], 0)[:2]
        imgLR, noaug = sr.prepare_input(a, b, MEAN_L, MEAN_R)
        net = _net()
        with torch.no_grad():
            flowdc = net.forward_vcn(imgLR)
        fx = 0.8 * SMALL_RAW[1]
        aux = hr.make_disc_aux(fx, fx, SMALL_RAW[1] / 2 - 0.5, SMALL_RAW[0] / 2 - 0.5, SMALL_RAW,
                               SMALL_SEG, MOTION, noaug)
        g = torch.Generator().manual_seed(4)
        wm = hr.midas_width(*SMALL_SEG)
        midas = torch.relu(torch.rand(1, 1, 448, wm, generator=g) * 2 - 0.1)  # some zeros
        taps = {}
        logits = hr.forward_head(net, imgLR, aux, flowdc, midas, taps)
        _CACHE["forward"] = (imgLR, aux, flowdc, midas, logits, taps)
    return _CACHE["forward"]


def test_forward_head_small():
    imgLR, aux, flowdc, midas, logits, taps = _small_forward()
    h, w = 128, 160
    N = h * w
    assert hr.midas_width(*SMALL_SEG) == 544 and hr.midas_width(576, 768) == 576
    shapes = {"hp0": (1, N, 3), "hp1": (1, N, 3), "tau": (1, 1, N), "unc": (1, 2, h, w),
              "Kinv": (1, 3, 3), "rot": (1, 3), "trans": (1, 3), "Ex": (1, 3, 3),
              "dispo": (1, 1, 448, 544), "disp": (1, 1, h, w), "X0n": (1, 3, h, w),
              "X1n": (1, 3, h, w), "costs": (1, 160, h, w), "fgnet.pred2": (1, 7, h, w),
              "fgmask_low": (1, 1, h, w), "fgmask": SMALL_SEG}
    for k in ("mcost00", "mcost01", "mcost1", "mcost2", "mcost3", "mcost4", "p3dmag",
              "log_dratio"):
        shapes[k] = (1, 1, h, w)
    for k, s in shapes.items():
        assert tuple(taps[k].shape) == s, (k, tuple(taps[k].shape), s)
    for k, v in taps.items():
        if v.is_floating_point():
            assert torch.isfinite(v).all(), k
    assert logits.shape == SMALL_SEG and logits.dtype == torch.float32
    assert torch.equal(logits, taps["fgmask"])
    assert abs(float(taps["X0n"].std()) - 1) < 0.5 and float(taps["pts_std"]) > 0
    mask = hr.postprocess(logits, SMALL_RAW, 0, vo_hw=(192, 256))
    assert mask.shape == (1, 1, 48, 64) and mask.dtype == torch.float32
    # a callable MiDaS gets midas_input(imgL_noaug) and returns [1,448,Wm]
    seen = {}

    def fake_midas(u):
        seen["u"] = u
        return midas[0]

    t2 = {}
    again = hr.forward_head(_net(), imgLR, aux, flowdc, fake_midas, t2)
    assert torch.equal(again, logits) and torch.equal(seen["u"], hr.midas_input(aux[1]))
    assert seen["u"].shape == (1, 3, 448, 544) and torch.equal(t2["midas_in"], seen["u"])
    print("  256x320 random model: forward_vcn -> forward_head logits %s finite, %d taps, "
          "mask %s; callable MiDaS path identical" % (tuple(logits.shape), len(taps),
                                                       tuple(mask.shape)))


def test_teacher_forcing_stages():
    imgLR, aux, flowdc, midas, logits, taps = _small_forward()
    net = _net()
    intr, noaug, P = aux
    with torch.no_grad():
        Kinv, Kinv_n = hr.get_intrinsics(intr)
        assert torch.equal(Kinv, taps["Kinv"]) and torch.equal(Kinv_n, taps["Kinv_n"])
        cam = hr.camera_motion(taps["pose"].numpy())
        assert torch.equal(cam.rot, taps["rot"]) and torch.equal(cam.Ex, taps["Ex"])
        smp = hr.sample_points(taps["hp0o"], taps["hp1o"], taps["oor_full"], flowdc[3],
                               taps["tau_full"])
        assert torch.equal(smp.p1, taps["hp1"]) and torch.equal(smp.unc, taps["unc"])
        maps = hr.geo_costs(taps["rot"], taps["trans"], taps["Ex"], taps["Kinv"],
                            taps["Kinv_n"], taps["hp0"], taps["hp1"], taps["tau"], (128, 160))
        for k, v in maps.items():
            assert torch.equal(v, taps[k]), k
        disp, ld = hr.depth_contrast(taps["dispo"], taps["p3dmag"], (128, 160))
        assert torch.equal(disp, taps["disp"]) and torch.equal(ld, taps["log_dratio"])
        X0n, X1n = hr.pseudo_points(taps["disp"], taps["rot"], taps["Kinv"], taps["Kinv_n"],
                                    taps["hp0"], taps["hp1"], taps["tau"], (128, 160))
        assert torch.equal(X0n, taps["X0n"]) and torch.equal(X1n, taps["X1n"])
        hm = {k: taps[k] for k in ("mcost00", "mcost01", "mcost1", "mcost2", "mcost3",
                                   "mcost4", "unc", "log_dratio", "X0n", "X1n")}
        inputs, hps = hr.fgnet_inputs(hm)
        costs = hr.fgnet_costs(net, inputs)
        assert torch.equal(costs, taps["costs"])
        low = hr.fgmask_from_pred2(taps["fgnet.pred2"], taps["fg_hps"])
        assert torch.equal(low, taps["fgmask_low"])
        assert torch.equal(hr.head(net, hm, SMALL_SEG), logits)
    print("  intrinsics, camera motion, sampling, geo costs, depth contrast, pseudo points, "
          "costs, fgmask reproduce the taps bit-exactly from tapped inputs")


# ---------------------------------------------------------------------------------------
# post-processing (pipeline §8)
# ---------------------------------------------------------------------------------------
def test_postprocess_480x640():
    import cv2
    for n, want in ((1, []), (2, [0.7]), (3, [0.95, 0.7]), (4, [0.95, 0.825, 0.7]),
                    (6, [0.95, 0.8875, 0.825, 0.7625, 0.7])):
        got = hr.threshold_schedule(0.7, n)
        assert len(got) == n - 1 and np.allclose(got, want, rtol=0, atol=1e-15), (n, got)
    assert hr.threshold_schedule()[0] == 0.7
    raw_hw = (480, 640)
    assert sr.segnet_input_size(*raw_hw) == (576, 768)
    g = torch.Generator().manual_seed(6)
    base = sr.bl(torch.randn(1, 1, 18, 24, generator=g) * 3, (576, 768))[0, 0]
    base[100:300, 200:420] += 8.0
    base[0:40, :] = -200.0       # sigmoid underflow region (exp overflow -> P = 0)
    for iter_num, it, thr in ((2, 0, 0.7), (3, 0, 0.95), (3, 1, 0.7)):
        taps = {}
        mask = hr.postprocess(base, raw_hw, it, iter_num=iter_num, taps=taps)
        assert float(taps["thr"]) == np.float32(thr)
        assert taps["logits_raw"].shape == raw_hw and taps["probs_raw"].dtype == torch.float32
        assert taps["mask_vo"].shape == (448, 640) and mask.shape == (1, 1, 112, 160)
        assert mask.dtype == torch.float32
        L = cv2.resize(base.numpy(), (640, 480), interpolation=cv2.INTER_LINEAR)
        assert np.array_equal(taps["logits_raw"].numpy(), L)
        S = (1 / (1 + np.exp(-L.astype(np.float64))) > thr).astype(np.float64)
        assert np.array_equal(taps["mask_raw"].numpy(), S) or \
            np.sum(taps["mask_raw"].numpy() != S) < 5   # float32 vs float64 sigmoid at thr
        S = taps["mask_raw"].numpy()
        crop = S[16:464]                               # CropCenter: y1 = (480-448)/2
        want = crop.reshape(112, 4, 160, 4)[:, 1:3, :, 1:3].mean((1, 3))
        assert np.array_equal(mask[0, 0].numpy(), want.astype(np.float32))
        assert np.array_equal(cv2.resize(crop, (0, 0), fx=0.25, fy=0.25,
                                         interpolation=cv2.INTER_LINEAR), want)
        assert set(np.unique(mask.numpy())) <= {0.0, 0.25, 0.5, 0.75, 1.0}
        assert 0 < float(mask.mean()) < 1
    emu = hr.pp.cv_resize_linear(base.numpy(), (640, 480))
    assert np.abs(emu - L).max() <= 1e-5 * np.abs(L).max()
    try:
        hr.postprocess(base, raw_hw, 1, iter_num=2)
        raise AssertionError("no segmentation after the last pass")
    except ValueError:
        pass
    # strict float32 comparison: logits whose float32 sigmoid is exactly float32(0.7) stay 0
    # (raw size = SegNet size, so cv2.resize copies the logits unchanged)
    x = np.float32(np.log(0.7 / 0.3))
    cand = [np.float32(c) for c in x + np.arange(-64, 65, dtype=np.float32) * np.spacing(x)]
    sig = lambda v: np.float32(1) / (np.float32(1) + np.exp(-v))  # noqa: E731
    at = [c for c in cand if sig(c) == np.float32(0.7)]
    above = [c for c in cand if sig(c) > np.float32(0.7)]
    assert at and above
    edge = torch.full((576, 768), -5.0)
    edge[:, :384] = float(at[0])
    edge[:, 384:] = float(min(above))
    taps = {}
    hr.postprocess(edge, (576, 768), 0, vo_hw=(576, 768), taps=taps)
    assert taps["mask_raw"][:, :384].sum() == 0 and taps["mask_raw"][:, 384:].min() == 1
    kitti = hr.postprocess(torch.zeros(512, 1536), (376, 1241), 0, kitti=True)
    assert kitti.shape == (1, 1, 112, 160)
    print("  schedules for iter_num 1..4, 6; 576x768 -> 480x640 -> crop 448x640 (y1=16) -> "
          "112x160 = 2x2 means; cv2 == emulation for the crop/downscale; KITTI shape")


def main(argv):
    order = ("test_nn_scale_indices", "test_lower_median", "test_angle_axis_to_rotation_matrix",
             "test_rodrigues_matrix_to_vector", "test_pose_conjugation", "test_skew_and_sampson",
             "test_intrinsics", "test_sampling_grids", "test_geo_costs_naive",
             "test_geo_costs_rigid_scene", "test_depth_contrast_naive", "test_pseudo_points_naive",
             "test_costs_channel_order", "test_head_576x768_grid", "test_forward_head_small",
             "test_teacher_forcing_stages", "test_postprocess_480x640")
    assert sorted(order) == sorted(n for n in globals() if n.startswith("test_"))
    return run_checks([(n, globals()[n]) for n in order], argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
