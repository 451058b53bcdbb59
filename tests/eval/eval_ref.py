#!/usr/bin/python3
"""Independent NumPy implementation of the DytanVO trajectory evaluation, written from
spec/pipeline.md §9-§12 (no SciPy), used to make the expected values of the C++ tests.

Usage: eval_ref.py OUT_DIR
Writes the input trajectories (text files in the formats the C++ readers take) and
OUT_DIR/expected.json with the values the C++ code must reproduce.
"""
import json
import math
import os
import random
import sys

import numpy as np

# --- rotations (SciPy 1.5 behaviour as the spec states it) ---------------------------------


def rotvec_to_quat(r):
    r = np.asarray(r, dtype=np.float64)
    theta = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if theta <= 1e-3:
        s = 0.5 - theta ** 2 / 48 + theta ** 4 / 3840
    else:
        s = math.sin(theta / 2) / theta
    return np.array([s * r[0], s * r[1], s * r[2], math.cos(theta / 2)])


def quat_to_matrix_raw(q):
    x, y, z, w = q
    return np.array([
        [x * x - y * y - z * z + w * w, 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), -x * x + y * y - z * z + w * w, 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), -x * x - y * y + z * z + w * w]])


def quat_to_matrix(q):
    q = np.asarray(q, dtype=np.float64)
    return quat_to_matrix_raw(q / np.sqrt(np.sum(q * q)))


def matrix_to_quat(R):
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    d = [R[0, 0], R[1, 1], R[2, 2], trace]
    choice = int(np.argmax(d))
    q = np.zeros(4)
    if choice == 3:
        q[:] = [R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], 1 + trace]
    else:
        i = choice
        j = (i + 1) % 3
        k = (j + 1) % 3
        q[i] = 1 - trace + 2 * R[i, i]
        q[j] = R[j, i] + R[i, j]
        q[k] = R[k, i] + R[i, k]
        q[3] = R[k, j] - R[j, k]
    return q / np.sqrt(np.sum(q * q))


def quat_to_rotvec(q):
    q = np.array(q, dtype=np.float64)
    if q[3] < 0:
        q = -q
    angle = 2 * math.atan2(math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2), q[3])
    if angle <= 1e-3:
        s = 2 + angle ** 2 / 12 + 7 * angle ** 4 / 2880
    else:
        s = angle / math.sin(angle / 2)
    return s * q[:3]


def motion_to_T(m):
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix_raw(rotvec_to_quat(np.asarray(m[3:6], dtype=np.float64)))
    T[:3, 3] = np.asarray(m[0:3], dtype=np.float64)
    return T


def T_to_motion(T):
    return np.concatenate([T[:3, 3], quat_to_rotvec(matrix_to_quat(T[:3, :3]))])


def pose_to_T(p):
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(p[3:7])
    T[:3, 3] = p[0:3]
    return T


def T_to_pose(T):
    return np.concatenate([T[:3, 3], matrix_to_quat(T[:3, :3])])


# --- trajectory assembly, ground-truth motions, per-frame scale (§10, §11) ------------------


def compose(motions):
    P = np.eye(4)
    poses = [T_to_pose(P)]
    for m in motions:
        P = P @ motion_to_T(m)
        poses.append(T_to_pose(P))
    return np.array(poses)


def gt_motions(poses):
    Ts = [pose_to_T(p) for p in poses]
    return np.array([T_to_motion(np.linalg.inv(Ts[i]) @ Ts[i + 1]) for i in range(len(Ts) - 1)]).astype(np.float32)


def per_frame_scale(gt_m, est_m):
    gt_m = gt_m.astype(np.float32)
    est_m = est_m.astype(np.float32)
    d_gt = np.sqrt(np.sum(gt_m[:, :3] * gt_m[:, :3], axis=1))
    d_est = np.sqrt(np.sum(est_m[:, :3] * est_m[:, :3], axis=1))
    s = (d_gt / d_est).astype(np.float32)
    out = est_m.copy()
    out[:, :3] = est_m[:, :3] * s[:, None]
    return out


# --- evaluation (§12) ------------------------------------------------------------------------


def shift0(poses):
    Ts = [pose_to_T(p) for p in poses]
    inv0 = np.linalg.inv(Ts[0])
    return np.array([T_to_pose(inv0 @ T) for T in Ts])


def rescale(gt, est):
    d_gt = np.linalg.norm(np.diff(gt[:, :3], axis=0), axis=1)
    d_est = np.linalg.norm(np.diff(est[:, :3], axis=0), axis=1)
    keep = d_gt > 1e-4
    scale = 1.0 / np.mean(d_est[keep] / d_gt[keep])
    out = est.copy()
    out[:, :3] *= scale
    return out, scale


def ate(gt, est):
    model = gt[:, :3].T
    data = est[:, :3].T
    mm = model.mean(axis=1, keepdims=True)
    dm = data.mean(axis=1, keepdims=True)
    Mz = model - mm
    Dz = data - dm
    W = Mz @ Dz.T
    U, _, Vh = np.linalg.svd(W.T)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vh) < 0:
        S[2, 2] = -1
    rot = U @ S @ Vh
    s = np.sum(Mz * Mz) / np.sum(Dz * (rot @ Mz))
    trans = s * dm - rot @ mm
    err = rot @ model + trans - s * data
    value = math.sqrt(np.sum(err * err) / model.shape[1])
    A = np.eye(4)
    A[:3, :3] = rot
    A[:3, 3:] = trans
    A_inv = np.linalg.inv(A)
    aligned = []
    for p in est:
        T = pose_to_T(p)
        T[:3, 3] *= s
        aligned.append(T_to_pose(A_inv @ T))
    return value, s, np.array(aligned)


def rpe(gt_T, est_T, seed, max_pairs=10000):
    n = len(est_T)
    if n < math.sqrt(max_pairs):
        pairs = [(i, j) for i in range(n) for j in range(n)]
    else:
        rng = random.Random(seed)
        pairs = [(rng.randint(0, n - 1), rng.randint(0, n - 1)) for _ in range(max_pairs)]
    rot, tra = [], []
    for i, j in pairs:
        E = np.linalg.inv(np.linalg.inv(est_T[j]) @ est_T[i]) @ (np.linalg.inv(gt_T[j]) @ gt_T[i])
        tra.append(np.linalg.norm(E[:3, 3]))
        rot.append(math.acos(min(1.0, max(-1.0, (np.trace(E[:3, :3]) - 1) / 2))))
    return float(np.mean(rot)), float(np.mean(tra)), len(pairs)


def kitti_metric(gt_T, est_T, kitti_lengths):
    lengths = [100.0 * k for k in range(1, 9)] if kitti_lengths else [5.0 * k for k in range(1, 9)]
    dist = [0.0]
    for i in range(1, len(gt_T)):
        dist.append(dist[-1] + np.linalg.norm(gt_T[i - 1][:3, 3] - gt_T[i][:3, 3]))
    per_len = {L: ([], []) for L in lengths}
    for f in range(len(gt_T)):
        for L in lengths:
            last = next((i for i in range(f, len(dist)) if dist[i] > dist[f] + L), None)
            if last is None:
                continue
            E = np.linalg.inv(np.linalg.inv(est_T[f]) @ est_T[last]) @ (np.linalg.inv(gt_T[f]) @ gt_T[last])
            r = math.acos(min(1.0, max(-1.0, 0.5 * (np.trace(E[:3, :3]) - 1))))
            per_len[L][0].append(r / L)
            per_len[L][1].append(np.linalg.norm(E[:3, 3]) / L)
    r_means = [np.mean(v[0]) * 180 / math.pi for v in per_len.values() if v[0]]
    t_means = [np.mean(v[1]) for v in per_len.values() if v[1]]
    nan = float("nan")
    return (float(np.mean(r_means)) if r_means else nan, float(np.mean(t_means)) if t_means else nan)


def evaluate(gt, est, kitti_lengths, seed):
    gs = shift0(gt)
    es, scale = rescale(gs, shift0(est))
    gT = [pose_to_T(p) for p in gs]
    eT = [pose_to_T(p) for p in es]
    ate_value, ate_scale, aligned = ate(gt, est)
    rpe_r, rpe_t, pairs = rpe(gT, eT, seed)
    k_r, k_t = kitti_metric(gT, eT, kitti_lengths)
    return {"ate": ate_value, "ate_scale": ate_scale, "scale": scale, "rpe_rot": rpe_r, "rpe_trans": rpe_t,
            "rpe_pairs": pairs, "kitti_r": k_r, "kitti_t": k_t, "seed": seed,
            "est_aligned": aligned.tolist(), "num_frames": len(gt)}


# --- test trajectories -----------------------------------------------------------------------


def yaw_pitch_roll_quat(yaw, pitch, roll):
    """NED body attitude (z-y-x) as (qx, qy, qz, qw)."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return [sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy]


def circle(n):
    poses = []
    for k in range(n):
        a = 2 * math.pi * k / (n - 1) * 1.1
        pos = [6 * math.cos(a), 6 * math.sin(a), 0.3 * math.sin(3 * a)]
        q = yaw_pitch_roll_quat(a + math.pi / 2, 0.05 * math.sin(2 * a), 0.03 * math.cos(a))
        # Unnormalised quaternion on purpose: from_quat normalises.
        poses.append(pos + list(np.array(q) * (1.0 + 0.01 * (k % 3))))
    return np.array(poses)


def figure_eight(n):
    poses = []
    for k in range(n):
        a = 2 * math.pi * k / n
        pos = [10 * math.sin(a), 5 * math.sin(2 * a), 0.5 * math.cos(a)]
        vel = [10 * math.cos(a), 10 * math.cos(2 * a)]
        q = yaw_pitch_roll_quat(math.atan2(vel[1], vel[0]), 0.1 * math.sin(a), 0.0)
        poses.append(pos + q)
    return np.array(poses)


def kitti_camera_path(n):
    """Camera-frame (x right, y down, z forward) 3x4 poses of a car on a winding road."""
    mats = []
    heading = 0.0
    pos = np.zeros(3)
    for k in range(n):
        R_yaw = np.array([[math.cos(heading), 0, math.sin(heading)], [0, 1, 0],
                          [-math.sin(heading), 0, math.cos(heading)]])
        M = np.hstack([R_yaw, pos[:, None]])
        mats.append(M)
        heading += 0.02 * math.sin(k / 25.0)
        pos = pos + R_yaw @ np.array([0.0, 0.01 * math.sin(k / 7.0), 3.0])
    return mats


def kitti_to_ned(M):
    Q = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
    A = np.eye(4)
    A[:3, :] = M
    return T_to_pose(Q @ A @ Q.T)


def noisy_motions(gt_m, rng, scale, t_sigma, r_sigma):
    est = gt_m.astype(np.float64).copy()
    est[:, :3] = est[:, :3] * scale + rng.normal(0, t_sigma, est[:, :3].shape)
    est[:, 3:] = est[:, 3:] + rng.normal(0, r_sigma, est[:, 3:].shape)
    return est.astype(np.float32)


def savetxt(path, rows, prefix_cols=None):
    with open(path, "w") as f:
        for k, row in enumerate(rows):
            cells = [] if prefix_cols is None else [repr(float(prefix_cols[k]))]
            cells += ["%.18e" % float(v) for v in row]
            f.write(" ".join(cells) + "\n")


def pipeline_case(gt, est_m, kitti_lengths, seed):
    gm = gt_motions(gt)
    scaled = per_frame_scale(gm, est_m)
    est = compose(scaled)
    result = evaluate(gt, est, kitti_lengths, seed)
    result["gt_motions"] = gm.astype(np.float64).tolist()
    result["scaled_motions"] = scaled.astype(np.float64).tolist()
    result["est_poses"] = est.tolist()
    return result


def rotation_cases():
    """Matrices that reach every branch of from_matrix, with their quaternions."""
    cases = []
    rotvecs = [[0, 0, 0], [1e-7, -2e-7, 3e-7], [0.3, -0.2, 0.1], [math.pi, 0, 0], [0, math.pi, 0], [0, 0, math.pi],
               [0, 0, -3.0], [3.1, 0.2, -0.1], [-0.1, 3.0, 0.4], [0.2, 0.1, -3.05], [math.pi / 2, 0, 0],
               [0.5, 0.5, 0.5], [1e-3, 0, 0], [1.0000001e-3, 0, 0], [0, 0, math.pi - 1e-6]]
    for r in rotvecs:
        R = quat_to_matrix_raw(rotvec_to_quat(r))
        q = matrix_to_quat(R)
        cases.append({"rotvec": list(map(float, r)), "matrix": R.tolist(), "quat": q.tolist(),
                      "rotvec_back": quat_to_rotvec(q).tolist(), "quat_from_rotvec": rotvec_to_quat(r).tolist()})
    return cases


def python_random_sequences():
    out = []
    for seed, n in [(7, 150), (3, 300), (2 ** 40 + 5, 1000), (0, 2)]:
        rng = random.Random(seed)
        out.append({"seed": seed, "n": n, "draws": [rng.randint(0, n - 1) for _ in range(50)]})
    return out


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    rng = np.random.RandomState(1234)
    expected = {"rotations": rotation_cases(), "python_random": python_random_sequences()}

    # Circle, TartanAir format, 60 poses (RPE over all pairs), short segments.
    gt = circle(60)
    savetxt(os.path.join(out, "circle_gt.txt"), gt)
    est_m = noisy_motions(gt_motions(gt), rng, 0.37, 0.01, 0.004)
    savetxt(os.path.join(out, "circle_est_motions.txt"), est_m)
    expected["circle"] = pipeline_case(gt, est_m, False, 11)

    # Figure eight, TUM format with timestamps and comments, 150 poses (random RPE pairs).
    gt = figure_eight(150)
    times = 1305031102.0 + 0.033 * np.arange(len(gt))
    with open(os.path.join(out, "figure8_gt.tum"), "w") as f:
        f.write("# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n")
        for t, row in zip(times, gt):
            f.write("%.6f %s\n" % (t, " ".join("%.17g" % v for v in row)))
    gt_read = np.array([row for row in gt])  # the text above round-trips exactly (%.17g)
    est_m = noisy_motions(gt_motions(gt_read), rng, 2.5, 0.02, 0.003)
    savetxt(os.path.join(out, "figure8_est_motions.txt"), est_m)
    expected["figure8"] = pipeline_case(gt_read, est_m, False, 7)
    expected["figure8"]["timestamps"] = [float("%.6f" % t) for t in times]

    # KITTI-style 3x4 camera-frame file, 300 poses over ~900 m (100-800 m segments).
    mats = kitti_camera_path(300)
    with open(os.path.join(out, "kitti_gt.txt"), "w") as f:
        for M in mats:
            f.write(" ".join("%.9e" % v for v in M.reshape(-1)) + "\n")
    mats_read = [np.array([float("%.9e" % v) for v in M.reshape(-1)]).reshape(3, 4) for M in mats]
    gt = np.array([kitti_to_ned(M) for M in mats_read])
    est_m = noisy_motions(gt_motions(gt), rng, 0.8, 0.05, 0.001)
    savetxt(os.path.join(out, "kitti_est_motions.txt"), est_m)
    expected["kitti"] = pipeline_case(gt, est_m, True, 3)
    expected["kitti"]["gt_ned_poses"] = gt.tolist()

    # AirDOS: timestamp + TartanAir pose; evaluated directly on an estimate with a global scale.
    gt = circle(40)
    savetxt(os.path.join(out, "airdos_gt.txt"), gt, prefix_cols=np.arange(len(gt)) * 0.1)
    est = compose(noisy_motions(gt_motions(gt), rng, 0.5, 0.003, 0.002))
    savetxt(os.path.join(out, "airdos_est.txt"), est)
    expected["airdos_direct"] = evaluate(gt, est, False, 5)

    with open(os.path.join(out, "expected.json"), "w") as f:
        json.dump(expected, f, indent=1, allow_nan=False)


if __name__ == "__main__":
    main()
