#!/usr/bin/env python3
"""Draws an estimated trajectory against ground truth, what evo users look at: the top view x-y
with the estimate coloured by its ATE [m], the side view x-z with each pose's ATE error as a
segment, x/y/z [m] and roll/pitch/yaw [deg] over time against ground truth, the ATE over time
and the RPE over time. Writes a PNG (and with --series the plotted time series as CSV).

Angles: R_world_cam = Rz(yaw) Ry(pitch) Rx(roll) (ZYX Euler, as evo's rpy plot), in degrees,
unwrapped over time; positions and angles are the aligned estimate's in the ground truth's world.

Standalone:
    python3 tools/plot_trajectory.py GT.txt EST.txt -o OUT.png [--max-dt 0.02] [--delta-frames 1]
  associates EST to GT as evo does (every pose of the shorter trajectory takes the nearest stamp of
  the other, kept when |dt| <= max-dt), aligns EST with the SE(3) Umeyama transform (no scale) and
  computes the RPE over --delta-frames associated poses, E = (G_i^-1 G_j)^-1 (P_i^-1 P_j).

From `rgbdvo eval --plot` (numbers then come from the C++ metrics, not from here):
    plot_trajectory.py --aligned GT_MATCHED.txt EST_ALIGNED.txt --rpe RPE.txt -o OUT.png
  GT_MATCHED and EST_ALIGNED pair line by line; RPE.txt has rows "t_s trans_error_m rot_error_deg".

TUM format: "timestamp tx ty tz qx qy qz qw" (camera to world), '#' comments. Needs numpy and
matplotlib (Agg backend, no display). Exit 0 on success, 2 on usage errors, 1 on bad input.
"""

import argparse
import os
import sys

try:
    import numpy as np
except ImportError:
    sys.exit("plot_trajectory.py: needs numpy and matplotlib (Debian: apt-get install python3-matplotlib), "
             f"not found for {sys.executable}")


class InputError(Exception):
    pass


def read_tum(path):
    """Returns (stamps [n], positions [n,3], quaternions xyzw [n,4])."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    rows = []
    with open(path, encoding="utf-8", errors="replace") as f:
        for lineno, line in enumerate(f, 1):
            s = line.replace(",", " ").strip()
            if not s or s.startswith("#"):
                continue
            parts = s.split()
            try:
                vals = [float(v) for v in parts[:8]]
            except ValueError:
                vals = []
            if len(parts) < 8 or len(vals) != 8 or not all(np.isfinite(vals)):
                raise InputError(f"{path}:{lineno}: expected 'timestamp tx ty tz qx qy qz qw'")
            rows.append(vals)
    if not rows:
        raise InputError(f"{path}: no poses")
    a = np.array(rows)
    q = a[:, 4:8]
    n = np.linalg.norm(q, axis=1)
    if np.any(n < 1e-9):
        raise InputError(f"{path}: a quaternion has zero norm")
    return a[:, 0], a[:, 1:4], q / n[:, None]


def quat_to_rot(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def poses(p, q):
    T = np.tile(np.eye(4), (len(p), 1, 1))
    for i in range(len(p)):
        T[i, :3, :3] = quat_to_rot(q[i])
        T[i, :3, 3] = p[i]
    return T


def associate(t_gt, t_est, max_dt):
    """evo's rule; returns index arrays (gt, est)."""
    est_longer = len(t_est) > len(t_gt)
    short, long_ = (t_gt, t_est) if est_longer else (t_est, t_gt)
    gi, ei = [], []
    for k, t in enumerate(short):
        j = int(np.argmin(np.abs(long_ - t)))
        if abs(long_[j] - t) <= max_dt:
            if est_longer:
                gi.append(k), ei.append(j)
            else:
                gi.append(j), ei.append(k)
    return np.array(gi, dtype=int), np.array(ei, dtype=int)


def umeyama_se3(x, y):
    """R, t minimising |y - (R x + t)|^2 over rows of x (estimate) and y (ground truth)."""
    mx, my = x.mean(axis=0), y.mean(axis=0)
    cov = (y - my).T @ (x - mx) / len(x)
    u, _, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    return r, my - r @ mx


def rot_angle_deg(R):
    c = 0.5 * (np.trace(R) - 1.0)
    s = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return np.degrees(np.arctan2(s, c))


def rpe_frames(G, P, t, delta):
    rows = []
    for a in range(0, len(G) - delta, delta):
        b = a + delta
        E = np.linalg.inv(np.linalg.inv(G[a]) @ G[b]) @ (np.linalg.inv(P[a]) @ P[b])
        rows.append((t[a], np.linalg.norm(E[:3, 3]), rot_angle_deg(E[:3, :3])))
    return np.array(rows).reshape(-1, 3)


def rpy_deg(R):
    """ZYX Euler angles (roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll), degrees."""
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.degrees(np.unwrap(np.stack([roll, pitch, yaw], axis=-1), axis=0))


def write_series(path, t, gp, ep, g_rpy, e_rpy, ate):
    cols = ["t_s", "gt_x_m", "gt_y_m", "gt_z_m", "est_x_m", "est_y_m", "est_z_m",
            "gt_roll_deg", "gt_pitch_deg", "gt_yaw_deg", "est_roll_deg", "est_pitch_deg", "est_yaw_deg", "ate_m"]
    a = np.column_stack([t, gp, ep, g_rpy, e_rpy, ate])
    try:
        np.savetxt(path, a, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")
    except OSError as e:
        raise InputError(f"{path}: cannot write ({e.strerror})")


def read_rpe(path):
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        a = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as e:
        raise InputError(f"{path}: expected rows 't_s trans_error_m rot_error_deg' ({e})")
    if a.size and a.shape[1] != 3:
        raise InputError(f"{path}: expected 3 columns 't_s trans_error_m rot_error_deg', got {a.shape[1]}")
    return a.reshape(-1, 3)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("gt", help="ground-truth trajectory (TUM format)")
    ap.add_argument("est", help="estimated trajectory (TUM format)")
    ap.add_argument("-o", "--out", required=True, help="output PNG")
    ap.add_argument("--max-dt", type=float, default=0.02, help="association tolerance, seconds (default 0.02)")
    ap.add_argument("--delta-frames", type=int, default=1, help="RPE delta in associated poses (default 1)")
    ap.add_argument("--aligned", action="store_true",
                    help="GT and EST are already matched line by line and EST is aligned (from rgbdvo eval)")
    ap.add_argument("--rpe", help="RPE rows 't_s trans_error_m rot_error_deg' to draw instead of computing them")
    ap.add_argument("--rpe-label", default=None, help="label of the RPE panel")
    ap.add_argument("--title", default=None, help="figure title")
    ap.add_argument("--series", default=None,
                    help="also write the plotted series as CSV: t_s, gt/est x y z [m], gt/est roll pitch yaw [deg], ate_m")
    args = ap.parse_args(argv)
    if args.delta_frames < 1:
        ap.error("--delta-frames must be >= 1")
    if not (args.max_dt >= 0):
        ap.error("--max-dt must be >= 0")

    t_gt, p_gt, q_gt = read_tum(args.gt)
    t_est, p_est, q_est = read_tum(args.est)
    if args.aligned:
        if len(t_gt) != len(t_est):
            raise InputError(f"--aligned: {args.gt} has {len(t_gt)} poses and {args.est} {len(t_est)}, expected the same")
        G, P, t = poses(p_gt, q_gt), poses(p_est, q_est), t_est
    else:
        gi, ei = associate(t_gt, t_est, args.max_dt)
        if len(gi) < 3:
            raise InputError(f"{len(gi)} poses of {args.est} associate with {args.gt} within {args.max_dt} s, expected at least 3")
        R, tr = umeyama_se3(p_est[ei], p_gt[gi])
        A = np.eye(4)
        A[:3, :3], A[:3, 3] = R, tr
        G = poses(p_gt[gi], q_gt[gi])
        P = A @ poses(p_est[ei], q_est[ei])
        t = t_est[ei]
    gp, ep = G[:, :3, 3], P[:, :3, 3]
    ate = np.linalg.norm(ep - gp, axis=1)
    if args.rpe:
        rpe = read_rpe(args.rpe)
        rpe_label = args.rpe_label or "RPE"
    else:
        rpe = rpe_frames(G, P, t, args.delta_frames)
        rpe_label = args.rpe_label or f"RPE over {args.delta_frames} frame(s)"

    try:
        import matplotlib
    except ImportError:
        raise InputError(f"needs matplotlib (Debian: apt-get install python3-matplotlib), not found for {sys.executable}")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    g_rpy, e_rpy = rpy_deg(G[:, :3, :3]), rpy_deg(P[:, :3, :3])
    if args.series:
        write_series(args.series, t, gp, ep, g_rpy, e_rpy, ate)

    t0 = t[0]
    fig, axs = plt.subplots(3, 2, figsize=(13, 14))
    # Top view: the estimate coloured by its ATE, with a colour bar in metres.
    ax = axs[0][0]
    ax.plot(gp[:, 0], gp[:, 1], "-", color="black", lw=1.2, label="ground truth")
    pts = ep[:, [0, 1]].reshape(-1, 1, 2)
    segs = np.concatenate([pts[:-1], pts[1:]], axis=1)
    lc = LineCollection(segs, cmap="jet", linewidths=2.0, label="estimate (aligned), colour = ATE")
    lc.set_array(0.5 * (ate[:-1] + ate[1:]) if len(ate) > 1 else ate)
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, label="ATE [m]")
    ax.plot(gp[0, 0], gp[0, 1], "o", color="black", ms=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_title("top view x-y, estimate coloured by ATE")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax = axs[0][1]
    segs = np.stack([gp[:, [0, 2]], ep[:, [0, 2]]], axis=1)
    ax.add_collection(LineCollection(segs, colors="red", linewidths=0.6, alpha=0.6, label="ATE error"))
    ax.plot(gp[:, 0], gp[:, 2], "-", color="black", lw=1.2, label="ground truth")
    ax.plot(ep[:, 0], ep[:, 2], "-", color="tab:blue", lw=1.2, label="estimate (aligned)")
    ax.plot(gp[0, 0], gp[0, 2], "o", color="black", ms=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("side view x-z")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    # x/y/z and roll/pitch/yaw over time: ground truth solid, estimate dashed, one colour per axis.
    for ax, (g, e, names, unit, what) in zip(axs[1], [(gp, ep, "xyz", "m", "position"),
                                                    (g_rpy, e_rpy, ("roll", "pitch", "yaw"), "deg", "orientation (ZYX Euler)")]):
        for k, (name, c) in enumerate(zip(names, ("tab:red", "tab:green", "tab:blue"))):
            ax.plot(t - t0, g[:, k], "-", color=c, lw=1.2, label=f"{name} ground truth")
            ax.plot(t - t0, e[:, k], "--", color=c, lw=1.0, label=f"{name} estimate")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{what} [{unit}]")
        ax.set_title(f"{what} over time [{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7, ncol=3)
    ax = axs[2][0]
    ax.plot(t - t0, ate, "-", color="red", lw=1)
    rmse = float(np.sqrt(np.mean(ate ** 2)))
    ax.axhline(rmse, color="gray", ls="--", lw=1, label=f"RMSE {rmse:.4f} m")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("ATE [m]")
    ax.set_title(f"ATE per pose ({len(ate)} matched)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax = axs[2][1]
    if len(rpe):
        ax.plot(rpe[:, 0] - t0, rpe[:, 1], "-", color="tab:blue", lw=1, label="translation [m]")
        ax.set_ylabel("RPE translation [m]", color="tab:blue")
        ax2 = ax.twinx()
        ax2.plot(rpe[:, 0] - t0, rpe[:, 2], "-", color="tab:orange", lw=0.8, alpha=0.8, label="rotation [deg]")
        ax2.set_ylabel("RPE rotation [deg]", color="tab:orange")
        tr = float(np.sqrt(np.mean(rpe[:, 1] ** 2)))
        rr = float(np.sqrt(np.mean(rpe[:, 2] ** 2)))
        ax.set_title(f"{rpe_label}: {len(rpe)} pairs, RMSE {tr:.4f} m / {rr:.3f} deg")
    else:
        ax.set_title(f"{rpe_label}: no pairs")
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    fig.suptitle(args.title or f"{os.path.basename(args.est)} vs {os.path.basename(args.gt)}: ATE RMSE {rmse:.4f} m")
    fig.tight_layout()
    try:
        fig.savefig(args.out, dpi=110)
    except OSError as e:
        raise InputError(f"{args.out}: cannot write ({e.strerror})")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except InputError as e:
        print(f"plot_trajectory.py: {e}", file=sys.stderr)
        sys.exit(1)
