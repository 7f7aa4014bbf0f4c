#!/usr/bin/env python3
"""Live view of an rgbdvo run: a matplotlib window that subscribes to rgbdvo's LCM messages.

    rgbdvo run --source tum:DIR --lcm 'udpm://239.255.76.67:7667?ttl=0' &
    build/pyenv/bin/python tools/live_view.py --groundtruth DIR/groundtruth.txt
    build/pyenv/bin/python tools/live_view.py --lcm 'file:///tmp/run.lcmlog?mode=r' --headless --png view.png

Draws, refreshed every --refresh seconds: the body trajectory as it grows (top view, odom
frame: x forward, y left), the ground truth (a TUM camera trajectory, aligned to the estimate
at their first common stamp, drawn up to the latest estimate's stamp and moved to the body frame with info_t's T_body_camera), keyframes,
failed frames, the keypoint counts per frame (detected, with depth, RANSAC survivors), the
on-line tuner's events (vertical lines, the last one named) and the current status line.
rgbdvo's messages carry no image, so no current frame is shown.

Messages are recognised by their LCM type fingerprint on any channel. The runtime never waits
for the viewer: LCM publishes without acknowledgement, and a slow viewer only loses messages.
--headless (matplotlib's Agg backend, no display) writes the picture to --png at every refresh
and at the end; --dump writes what was drawn as JSON (the headless test reads it).
"""
import argparse
import json
import os
import signal
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from lcm2mcap import KIND, STATUS, compose, decode, default_types_dir, import_types, inverse, wxyz_to_xyzw  # noqa: E402

PROG = "live_view.py"


def read_tum(path):
    """[(stamp_s, (t, q xyzw))] of a TUM trajectory file; a bad line exits with one message."""
    out = []
    try:
        with open(path) as f:
            for n, line in enumerate(f, 1):
                if line.startswith("#") or not line.strip():
                    continue
                v = line.split()
                try:
                    if len(v) != 8:
                        raise ValueError
                    x = [float(a) for a in v]
                except ValueError:
                    sys.exit(f"{PROG}: {path}:{n}: expected 'stamp tx ty tz qx qy qz qw' (TUM trajectory)")
                out.append((x[0], (tuple(x[1:4]), tuple(x[4:8]))))
    except OSError as e:
        sys.exit(f"{PROG}: {path}: cannot read the ground truth ({e.strerror})")
    if not out:
        sys.exit(f"{PROG}: {path}: no poses (expected a TUM trajectory)")
    return sorted(out)


class LiveModel:
    """What the view draws, built from decoded rgbdvo messages (no drawing, no LCM here)."""

    def __init__(self, groundtruth=None, max_gt_dt=0.02):
        self.poses = {}          # utime -> body pose (t, q) of pose_t, until its odometry_t comes
        self.traj = []           # [(utime, seq or -1, x, y, z)] body positions, odom frame
        self.keyframes = []      # [(seq, x, y)]
        self.failed = []         # [(seq, x, y)]
        self.counts = []         # [(seq, n_detected, n_with_depth, n_loop2)]
        self.tuning = []         # [(utime, last seq seen, kind name, job id, message)]
        self.status = None       # the last odometry_t
        self.T_bc = None         # info_t's T_body_camera (t, q xyzw)
        self.gt = groundtruth or []
        self.gt_body = None      # [(stamp_s, body pose (t, q))] from the first matched stamp on, once aligned
        self.max_gt_dt = max_gt_dt
        self.first_cam = None    # (stamp_s, T_world_cam) of the first estimate
        self.n = {"pose": 0, "odometry": 0, "tuning": 0, "info": 0, "foreign": 0, "undecodable": 0}
        self.t_first = None

    def add(self, kind, m):
        if kind is None:
            self.n["foreign"] += 1
            return
        self.n[kind] += 1
        if kind == "info":
            if self.T_bc is None:
                self.T_bc = (tuple(m.body_camera_translation), wxyz_to_xyzw(m.body_camera_orientation))
        elif kind == "pose":
            self.poses[m.utime] = (tuple(m.pos), wxyz_to_xyzw(m.orientation))
        elif kind == "odometry":
            self.status = m
            T = self.poses.pop(m.utime, None)
            self.counts.append((m.seq, m.n_detected, m.n_with_depth, m.n_loop2))
            if T is not None:
                self._add_pose(m.utime, m.seq, T)
                x, y = T[0][0], T[0][1]
                if m.is_keyframe:
                    self.keyframes.append((m.seq, x, y))
                if m.status not in (0, 1):
                    self.failed.append((m.seq, x, y))
        elif kind == "tuning":
            seq = self.status.seq if self.status is not None else -1
            self.tuning.append((m.utime, seq, KIND.get(m.kind, str(m.kind)), m.job_id, m.message))

    def _add_pose(self, utime, seq, T):
        self.traj.append((utime, seq, T[0][0], T[0][1], T[0][2]))
        if self.gt and self.gt_body is None and self.T_bc is not None:
            # Camera pose of the estimate (what --trajectory writes) at its first GT-matched stamp.
            s = utime * 1e-6
            g = min(self.gt, key=lambda e: abs(e[0] - s))
            if abs(g[0] - s) <= self.max_gt_dt:
                cam = compose(compose(inverse(self.T_bc), T), self.T_bc)
                align = compose(cam, inverse(g[1]))
                out = []
                for gs, G in self.gt:
                    if gs >= g[0] - self.max_gt_dt:
                        body = compose(compose(self.T_bc, compose(align, G)), inverse(self.T_bc))
                        out.append((gs, body))
                self.gt_body = out

    def pending_flush(self):
        """Poses whose odometry_t never came are drawn too (a log cut short, a lost message)."""
        for u, T in sorted(self.poses.items()):
            self._add_pose(u, -1, T)
        self.poses.clear()

    def gt_drawn(self):
        """The ground truth's positions up to the latest estimate's stamp: it grows with the estimate."""
        return [T[0] for _s, T in self.gt_poses_drawn()]

    def gt_poses_drawn(self):
        """[(stamp_s, body pose (t, q))] of the ground truth up to the latest estimate's stamp."""
        if not self.gt_body or not self.traj:
            return []
        last = self.traj[-1][0] * 1e-6 + self.max_gt_dt
        return [(s, T) for s, T in self.gt_body if s <= last]

    def status_line(self):
        o = self.status
        if o is None:
            return "waiting for rgbdvo messages"
        line = (f"seq {o.seq} {STATUS.get(o.status, o.status)} | keypoints {o.n_detected} with depth "
                f"{o.n_with_depth} survivors {o.n_loop2} | keyframes {len(self.keyframes)} failed "
                f"{len(self.failed)} | {o.t_total_ms:.1f} ms")
        if self.tuning:
            u, _seq, kind, job, _msg = self.tuning[-1]
            line += f" | tuning {kind} job {job}"
        if self.gt and self.T_bc is None:
            line += " | ground truth needs info_t (sent once at the run's start: start the view first)"
        return line

    def dump(self):
        return {"counts_received": self.n, "trajectory": [list(p) for p in self.traj],
                "keyframes": [k[0] for k in self.keyframes], "failed": [f[0] for f in self.failed],
                "keypoints": [list(c) for c in self.counts],
                "tuning": [{"utime": t[0], "seq": t[1], "kind": t[2], "job_id": t[3], "message": t[4]}
                           for t in self.tuning],
                "groundtruth": [list(p) for p in self.gt_drawn()],
                "status": self.status_line()}


class View:
    """The matplotlib figure: top view of the trajectories, keypoints per frame, a status line."""

    def __init__(self, plt):
        self.plt = plt
        self.fig, (self.ax_xy, self.ax_kp) = plt.subplots(1, 2, figsize=(12, 5.5),
                                                          gridspec_kw={"width_ratios": [1.2, 1]})
        self.fig.canvas.manager.set_window_title("rgbdvo live view") if self.fig.canvas.manager else None

    def draw(self, m):
        ax = self.ax_xy
        ax.clear()
        gt = m.gt_drawn()
        if gt:
            ax.plot([p[0] for p in gt], [p[1] for p in gt], "--", color="0.5", lw=1, label="ground truth")
        if m.traj:
            ax.plot([p[2] for p in m.traj], [p[3] for p in m.traj], "-", color="tab:blue", lw=1.5, label="estimate")
            ax.plot([m.traj[-1][2]], [m.traj[-1][3]], "o", color="tab:blue", ms=7)
        if m.keyframes:
            ax.plot([k[1] for k in m.keyframes], [k[2] for k in m.keyframes], "^", color="tab:green", ms=5,
                    ls="none", label=f"keyframes ({len(m.keyframes)})")
        if m.failed:
            ax.plot([f[1] for f in m.failed], [f[2] for f in m.failed], "x", color="tab:red", ms=6,
                    ls="none", label=f"failed ({len(m.failed)})")
        ax.set_xlabel("x (m, odom)")
        ax.set_ylabel("y (m, odom)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"trajectory, {len(m.traj)} frames (top view)")
        if m.traj or gt:
            ax.legend(loc="best", fontsize=8)

        ax = self.ax_kp
        ax.clear()
        if m.counts:
            seq = [c[0] for c in m.counts]
            for i, (name, col) in enumerate((("detected", "tab:blue"), ("with depth", "tab:orange"),
                                             ("survivors", "tab:green")), 1):
                ax.plot(seq, [c[i] for c in m.counts], "-", color=col, lw=1, label=name)
        for t in m.tuning:
            if t[1] >= 0:
                ax.axvline(t[1], color="tab:purple", lw=1.2)
        if m.tuning:
            t = m.tuning[-1]
            ax.text(0.01, 0.98, f"tuning: {len(m.tuning)} events, last {t[2]} job {t[3]}", transform=ax.transAxes,
                    va="top", fontsize=8, color="tab:purple")
        ax.set_xlabel("frame (seq)")
        ax.set_ylabel("keypoints")
        ax.grid(True, alpha=0.3)
        ax.set_title("keypoints per frame")
        if m.counts:
            ax.legend(loc="lower right", fontsize=8)
        self.fig.suptitle(m.status_line(), fontsize=9)

    def save(self, path):
        tmp = path + ".tmp.png"
        self.fig.savefig(tmp, dpi=80)
        os.replace(tmp, path)  # an image viewer reloading the file never sees half of one


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lcm", default="udpm://239.255.76.67:7667?ttl=0",
                    help="LCM URL: udpm://ADDR:PORT?ttl=N, or file://LOG?mode=r (replayed at its speed; &speed=0: at once)")
    ap.add_argument("--groundtruth", help="TUM trajectory of the camera (e.g. a TUM folder's groundtruth.txt)")
    ap.add_argument("--refresh", type=float, default=0.5, help="seconds between redraws (default 0.5)")
    ap.add_argument("--headless", action="store_true", help="no window: draw with Agg into --png")
    ap.add_argument("--png", help="write the picture here at every refresh and at the end")
    ap.add_argument("--dump", help="at the end, write what was drawn as JSON here")
    ap.add_argument("--count", type=int, default=0, help="stop after N odometry messages")
    ap.add_argument("--duration", type=float, default=0, help="stop after S seconds")
    ap.add_argument("--exit-at-end", action="store_true", help="with a window: close it when a replayed log ends")
    ap.add_argument("--types", default=default_types_dir(), help="folder holding the lcm-gen --python package rgbdvo/")
    args = ap.parse_args()
    if args.lcm.startswith("memq://"):
        ap.error("memq:// is in-process only; use udpm://... or file://LOG?mode=r")
    if args.refresh <= 0:
        ap.error(f"--refresh {args.refresh}: expected a positive number of seconds")
    if args.headless and not args.png and not args.dump:
        ap.error("--headless needs --png or --dump (nothing would be shown)")
    try:
        import lcm
        import matplotlib
    except ImportError as e:
        sys.exit(f"{PROG}: {e.name} is missing: pip install 'lcm==1.5.*' matplotlib (bash tools/dev.sh test "
                 "makes build/pyenv with them)")
    if args.headless:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if not args.headless and matplotlib.get_backend().lower() == "agg":
        if not args.png:
            sys.exit(f"{PROG}: no display or GUI backend for a window (matplotlib backend Agg); "
                     "use --headless --png FILE")
        print(f"{PROG}: no GUI backend: drawing into {args.png} only", file=sys.stderr)
        args.headless = True
    if args.lcm.startswith("file://"):
        log = args.lcm[len("file://"):].split("?", 1)[0]
        if "mode=w" not in args.lcm and not os.path.isfile(log):
            sys.exit(f"{PROG}: {log}: no such LCM log (expected file://LOG?mode=r)")
    types = import_types(args.types, PROG)
    model = LiveModel(read_tum(args.groundtruth) if args.groundtruth else None)
    try:
        lc = lcm.LCM(args.lcm)
    except (IOError, OSError, RuntimeError) as e:
        sys.exit(f"{PROG}: {args.lcm}: cannot open the LCM URL ({e})")

    def on_message(_ch, data):
        try:
            kind, m = decode(types, data)
        except ValueError:
            model.n["undecodable"] += 1
            return
        model.add(kind, m)

    # LCM queues 30 messages per subscription by default and drops the rest: about a second of a
    # run, less than a draw can take on a loaded machine. 10000 is minutes of messages.
    lc.subscribe(".*", on_message).set_queue_capacity(10000)
    print(f"listening on {args.lcm}", flush=True)  # scripts may start the run once this is printed
    stop = {"signal": False}

    def on_signal(_signo, _frame):
        stop["signal"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    view = View(plt)
    if not args.headless:
        plt.ion()
        plt.show(block=False)
    t0 = time.monotonic()
    last_draw = 0.0
    snapshots = 0
    ended = False
    while not stop["signal"]:
        # Take every message that is waiting before drawing again: a draw can take longer than a
        # frame period (handle_timeout takes one message per call), and the model is cheap.
        try:
            n = lc.handle_timeout(50)
            while n > 0 and time.monotonic() - last_draw < args.refresh:
                if args.count and model.n["odometry"] >= args.count:
                    break
                n = lc.handle_timeout(0)
        except (IOError, OSError):
            ended = True  # a replayed log (file://...?mode=r) ended
            break
        now = time.monotonic()
        if now - last_draw >= args.refresh:
            view.draw(model)
            if args.png:
                view.save(args.png)
                snapshots += 1
            if not args.headless:
                plt.pause(0.001)
                if not plt.fignum_exists(view.fig.number):
                    break
            last_draw = time.monotonic()  # the next draw comes a refresh after this one ended
        if args.count and model.n["odometry"] >= args.count:
            break
        if args.duration and now - t0 >= args.duration:
            break
    model.pending_flush()
    view.draw(model)
    if args.png:
        view.save(args.png)
        snapshots += 1
    if args.dump:
        d = model.dump()
        d["snapshots"] = snapshots
        d["end"] = "log" if ended else ("signal" if stop["signal"] else "limit")
        with open(args.dump, "w") as f:
            json.dump(d, f)
    print(f"summary: frames={len(model.traj)} keyframes={len(model.keyframes)} failed={len(model.failed)} "
          f"tuning={len(model.tuning)} groundtruth={'aligned' if model.gt_body else 'none'} snapshots={snapshots}",
          flush=True)
    if not args.headless and ended and not args.exit_at_end and plt.fignum_exists(view.fig.number):
        plt.ioff()
        plt.show()  # the log ended: keep the final picture open until the window is closed
    return 0


if __name__ == "__main__":
    sys.exit(main())
