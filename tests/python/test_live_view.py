#!/usr/bin/env python3
"""tools/live_view.py headless: it reads an rgbdvo run's LCM log (file://, as it would a live
udpm:// stream) and draws the trajectory, the ground truth in the body frame, keyframes,
keypoint counts and tuning events; its --dump (what it drew) matches the run and the PNG holds
the curves' colours.

    python test_live_view.py --rgbdvo build/bin/rgbdvo --types build/lcm_gen/python [-k NAME]

Exit 77 (ctest: skipped) when the venv lacks lcm or matplotlib, except under CI.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.join(HERE, "..", "..", "tools")
sys.path.insert(0, TOOLS)
sys.path.insert(0, HERE)
from test_lcm2mcap import need_modules, read_tum  # noqa: E402

ARGS = None
BLUE, PURPLE, GREEN = (31, 119, 180), (148, 103, 189), (44, 160, 44)  # tab:blue, tab:purple, tab:green


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def pixels_near(png, rgb, tol=12):
    """How many pixels of the PNG are within tol of the colour rgb."""
    import matplotlib.image
    img = matplotlib.image.imread(png)
    scale = 255.0 if img.dtype.kind == "f" else 1.0
    n = 0
    for row in img:
        for px in row:
            if all(abs(px[i] * scale - rgb[i]) <= tol for i in range(3)):
                n += 1
    return n


def live_view(log, d, *extra):
    png, dump = os.path.join(d, "view.png"), os.path.join(d, "view.json")
    r = run([sys.executable, os.path.join(TOOLS, "live_view.py"), "--lcm", f"file://{log}?mode=r&speed=0",
             "--headless", "--png", png, "--dump", dump, "--types", ARGS.types, *extra])
    return r, png, dump


class RunLogView(unittest.TestCase):
    """rgbdvo run (synthetic, 30 frames, a non-default T_body_camera) -> LCM file log -> live_view."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rgbdvo_live_")
        d = cls.tmp.name
        cls.traj, cls.log = os.path.join(d, "traj.txt"), os.path.join(d, "run.lcmlog")
        cfg = os.path.join(d, "run.yaml")
        with open(cfg, "w") as f:
            f.write("T_body_camera:\n  translation: [0.10, -0.05, 0.30]\n  rpy_deg: [-100, 5, -80]\n")
        r = run([ARGS.rgbdvo, "run", "--config", cfg, "--source", "synth:textured", "--frames", "30",
                 "--trajectory", cls.traj, "--lcm", f"file://{cls.log}?mode=w", "--quiet"])
        if r.returncode != 0:
            raise AssertionError(f"rgbdvo run failed ({r.returncode}): {r.stderr}")
        # The run's own trajectory as the ground truth: drawn in the body frame it must lie on the estimate.
        cls.r, cls.png, dump = live_view(cls.log, d, "--groundtruth", cls.traj)
        if cls.r.returncode != 0:
            raise AssertionError(f"live_view.py failed ({cls.r.returncode}): {cls.r.stderr}")
        with open(dump) as f:
            cls.dump = json.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_trajectory_is_the_runs_body_trajectory(self):
        from lcm2mcap import compose, inverse
        import lcm
        from rgbdvo import info_t
        traj = read_tum(self.traj)
        got = self.dump["trajectory"]
        self.assertEqual(len(got), len(traj))
        self.assertEqual([p[1] for p in got], list(range(len(traj))))
        info = None
        for ev in lcm.EventLog(self.log, "r"):
            if ev.data[:8] == info_t._get_packed_fingerprint():
                info = info_t.decode(ev.data)
        T_bc = (tuple(info.body_camera_translation), (*info.body_camera_orientation[1:], info.body_camera_orientation[0]))
        moved = 0
        for (u, _seq, x, y, z), (t_s, t, q) in zip(got, traj):
            self.assertAlmostEqual(u * 1e-6, t_s, delta=1e-6)
            body = compose(compose(T_bc, (t, q)), inverse(T_bc))[0]  # T_lb = T_bc T_wc T_bc^-1
            for a, b in zip((x, y, z), body):
                self.assertAlmostEqual(a, b, delta=2e-6)
            moved += abs(x) + abs(y) > 0.01
        self.assertGreater(moved, 5)

    def test_groundtruth_is_drawn_on_the_estimate(self):
        gt, est = self.dump["groundtruth"], self.dump["trajectory"]
        self.assertEqual(len(gt), len(est))
        for g, e in zip(gt, est):
            for a, b in zip(g, e[2:]):
                self.assertAlmostEqual(a, b, delta=1e-5)

    def test_counts_keyframes_and_status(self):
        import lcm
        from rgbdvo import odometry_t
        odo = [odometry_t.decode(ev.data) for ev in lcm.EventLog(self.log, "r")
               if ev.data[:8] == odometry_t._get_packed_fingerprint()]
        self.assertEqual(self.dump["keyframes"], [o.seq for o in odo if o.is_keyframe])
        self.assertGreaterEqual(len(self.dump["keyframes"]), 1)
        self.assertEqual(self.dump["keypoints"], [[o.seq, o.n_detected, o.n_with_depth, o.n_loop2] for o in odo])
        self.assertEqual(self.dump["failed"], [o.seq for o in odo if o.status not in (0, 1)])
        self.assertEqual(self.dump["end"], "log")
        self.assertIn(f"seq {odo[-1].seq} SUCCESS", self.dump["status"])
        self.assertIn("summary: frames=30 ", self.r.stdout)

    def test_png_shows_the_curves(self):
        with open(self.png, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertGreater(pixels_near(self.png, BLUE), 200, "estimate / detected keypoints (tab:blue)")
        self.assertGreater(pixels_near(self.png, GREEN), 20, "keyframes / survivors (tab:green)")
        self.assertEqual(pixels_near(self.png, PURPLE), 0, "no tuning event in this run")


# Run only as `unshare -rn bash SCRIPT` (below): udpm stays inside that private network
# namespace, on its loopback with the multicast route; set -e stops it if the route fails.
LIVE_SCRIPT = r"""
set -e
# Fail-safe: only lo exists in the namespace unshare -rn made; anywhere else, stop before any
# route or multicast join.
[ "$(ip -o link show | wc -l)" -eq 1 ] || { echo "not in a private network namespace (interfaces other than lo): refusing udpm" >&2; exit 98; }
ip link set lo up && ip route add 224.0.0.0/4 dev lo
URL='udpm://239.255.76.67:7667?ttl=0'
cd "$D"
"$PY" "$TOOLS/live_view.py" --lcm "$URL" --headless --png view.png --dump view.json --count 30 --duration 120 \
  --types "$TYPES" > view.out 2> view.err &
v=$!
# A second viewer, stopped (SIGSTOP) during the whole run: the run must not wait for it.
"$PY" "$TOOLS/live_view.py" --lcm "$URL" --headless --dump stopped.json --duration 120 --types "$TYPES" > stopped.out 2>&1 &
s=$!
for i in $(seq 600); do grep -q listening view.out && grep -q listening stopped.out && break; sleep 0.1; done
grep -q listening view.out && grep -q listening stopped.out  # (set -e) a viewer that never started fails here
kill -STOP $s
"$RGBDVO" run --source synth:textured --frames 30 --trajectory traj.txt --lcm "$URL" > run.out 2>&1
kill -CONT $s; kill -TERM $s; wait $s || true
wait $v
"""


class LiveUdpmView(unittest.TestCase):
    """During a run over udpm (in a private network namespace): the view gets every frame, and a
    stopped viewer does not slow the run down or make it drop frames."""

    def test_live_run(self):
        import shutil
        if shutil.which("unshare") is None or run(["unshare", "-rn", "sh", "-c",
                                                   "ip link set lo up && ip route add 224.0.0.0/4 dev lo"]).returncode:
            self.skipTest("`unshare -rn` is unavailable here (the file:// tests cover the drawing)")
        with tempfile.TemporaryDirectory(prefix="rgbdvo_live_") as d:
            script = os.path.join(d, "live.sh")
            with open(script, "w") as f:
                f.write(LIVE_SCRIPT)
            env = dict(os.environ, D=d, PY=sys.executable, TOOLS=TOOLS, TYPES=os.path.abspath(ARGS.types),
                       RGBDVO=os.path.abspath(ARGS.rgbdvo),
                       MPLBACKEND="Agg")
            r = subprocess.run(["timeout", "240", "unshare", "-rn", "bash", script], capture_output=True, text=True,
                               env=env)
            def cat(n):
                p = os.path.join(d, n)
                if not os.path.exists(p):
                    return f"({n}: absent)"
                with open(p) as f:
                    return f.read()
            self.assertEqual(r.returncode, 0, r.stderr + cat("run.out") + cat("view.err"))
            out = cat("run.out")
            self.assertIn("30 processed of 30 captured; 0 failed; 0 dropped", out)
            self.assertRegex(out, r"messages published to udpm://\S+ \(0 dropped")
            with open(os.path.join(d, "view.json")) as f:
                dm = json.load(f)
            self.assertEqual([p[1] for p in dm["trajectory"]], list(range(30)))
            self.assertEqual(dm["counts_received"]["info"], 1)
            self.assertEqual(dm["end"], "limit")
            self.assertIn("summary: frames=30 ", cat("view.out"))


class TuningEventsView(unittest.TestCase):
    """A log written here with a tuning event between frames: drawn at the frame it came after."""

    def test_tuning_event_line_and_name(self):
        import lcm
        from rgbdvo import odometry_t, pose_t, tuning_event_t
        with tempfile.TemporaryDirectory(prefix="rgbdvo_live_") as d:
            path = os.path.join(d, "t.lcmlog")
            log = lcm.EventLog(path, "w", overwrite=True)
            for k in range(20):
                u = 1_000_000 + 33_333 * k
                p = pose_t()
                p.utime, p.pos, p.orientation = u, [0.01 * k, 0.002 * k * k, 0.0], [1.0, 0.0, 0.0, 0.0]
                o = odometry_t()
                o.utime, o.seq, o.ref_seq, o.status, o.is_keyframe = u, k, 0, 1 if k == 0 else (4 if k == 13 else 0), k % 5 == 0
                o.n_detected, o.n_with_depth, o.n_loop2 = 300 + k, 250, 100
                log.write_event(u, "P", p.encode())
                log.write_event(u, "O", o.encode())
                if k == 9:
                    t = tuning_event_t()
                    t.utime, t.kind, t.job_id, t.message = u + 1, 2, 3, "applied"
                    t.theta_old, t.theta_new = [0.0] * 5, [0.0] * 5
                    log.write_event(u + 1, "T", t.encode())
            log.close()
            r, png, dump = live_view(path, d)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(dump) as f:
                dm = json.load(f)
            self.assertEqual(dm["tuning"], [{"utime": 1_000_000 + 33_333 * 9 + 1, "seq": 9, "kind": "FINISHED",
                                             "job_id": 3, "message": "applied"}])
            self.assertEqual(dm["keyframes"], [0, 5, 10, 15])
            self.assertEqual(dm["failed"], [13])
            self.assertIn("tuning FINISHED job 3", dm["status"])
            self.assertEqual(dm["groundtruth"], [])
            self.assertGreater(pixels_near(png, PURPLE), 20, "the tuning event's line and label (tab:purple)")

    def test_bad_ground_truth_is_one_line(self):
        with tempfile.TemporaryDirectory(prefix="rgbdvo_live_") as d:
            gt = os.path.join(d, "gt.txt")
            with open(gt, "w") as f:
                f.write("1.0 2.0 3.0\n")
            empty = os.path.join(d, "empty.lcmlog")
            open(empty, "wb").close()
            r, _png, _dump = live_view(empty, d, "--groundtruth", gt)
            self.assertEqual(r.returncode, 1)
            self.assertEqual(r.stderr.strip(), f"live_view.py: {gt}:1: expected 'stamp tx ty tz qx qy qz qw' (TUM trajectory)")
            absent = os.path.join(d, "absent.lcmlog")
            r, _png, _dump = live_view(absent, d)
            self.assertEqual(r.returncode, 1)
            self.assertEqual(r.stderr.strip(), f"live_view.py: {absent}: no such LCM log (expected file://LOG?mode=r)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--rgbdvo", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--data", default="")
    ARGS, rest = ap.parse_known_args()
    need_modules("lcm", "matplotlib")
    sys.path.insert(0, os.path.abspath(ARGS.types))
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
