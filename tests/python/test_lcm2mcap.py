#!/usr/bin/env python3
"""tools/lcm2mcap.py and tools/mcap_listen.py: an rgbdvo run's LCM log converted to MCAP and read
back with mcap-ros2-support's decoder gives the poses of the run's trajectory file; a log written
here with every message type (a tuning event included) round-trips field by field.

    python test_lcm2mcap.py --rgbdvo build/bin/rgbdvo --types build/lcm_gen/python [-k NAME]

Exit 77 (ctest: skipped) when the venv lacks lcm, mcap or mcap-ros2-support, except under CI.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.join(HERE, "..", "..", "tools")
sys.path.insert(0, TOOLS)

ARGS = None


def need_modules(*names):
    missing = []
    for n in names:
        try:
            __import__(n)
        except ImportError:
            missing.append(n)
    if missing:
        msg = f"missing Python modules {', '.join(missing)} (bash tools/dev.sh test installs them into build/pyenv)"
        if os.environ.get("CI"):
            print("FAIL: " + msg)
            sys.exit(1)
        print("skipped: " + msg)
        sys.exit(77)


def read_tum(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = [float(x) for x in line.split()]
            out.append((v[0], tuple(v[1:4]), tuple(v[4:8])))
    return out


def assert_pose_close(tc, got_t, got_q, want_t, want_q, what, tol=2e-6):
    for a, b in zip(got_t, want_t):
        tc.assertAlmostEqual(a, b, delta=tol, msg=f"{what}: translation {got_t} vs {want_t}")
    s = 1.0 if sum(a * b for a, b in zip(got_q, want_q)) >= 0 else -1.0  # q and -q are one rotation
    for a, b in zip(got_q, want_q):
        tc.assertAlmostEqual(s * a, b, delta=tol, msg=f"{what}: quaternion {got_q} vs {want_q}")


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)


class RunLogToMcap(unittest.TestCase):
    """rgbdvo run -> LCM file log -> lcm2mcap -> read_ros2_messages == the trajectory file."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rgbdvo_mcap_")
        d = cls.tmp.name
        cls.traj = os.path.join(d, "traj.txt")
        cls.log = os.path.join(d, "run.lcmlog")
        cls.mcap = os.path.join(d, "run.mcap")
        # A config whose extrinsic is not the default one, so that a converter ignoring
        # T_body_camera (or applying it the wrong way round) cannot pass.
        cfg = os.path.join(d, "run.yaml")
        with open(cfg, "w") as f:
            f.write("T_body_camera:\n  translation: [0.10, -0.05, 0.30]\n  rpy_deg: [-100, 5, -80]\n")
        r = run([ARGS.rgbdvo, "run", "--config", cfg, "--source", "synth:textured", "--frames", "40",
                 "--trajectory", cls.traj, "--lcm", f"file://{cls.log}?mode=w", "--quiet"])
        if r.returncode != 0:
            raise AssertionError(f"rgbdvo run failed ({r.returncode}): {r.stderr}")
        r = run([sys.executable, os.path.join(TOOLS, "lcm2mcap.py"), cls.log, cls.mcap, "--types", ARGS.types])
        if r.returncode != 0:
            raise AssertionError(f"lcm2mcap.py failed ({r.returncode}): {r.stderr}")
        cls.convert_out = r.stdout
        from mcap_ros2.reader import read_ros2_messages
        cls.by_topic = {}
        for m in read_ros2_messages(cls.mcap):
            cls.by_topic.setdefault(m.channel.topic, []).append(m)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_file_is_ros2_profile_with_ros2msg_schemas(self):
        from mcap.reader import make_reader
        with open(self.mcap, "rb") as f:
            reader = make_reader(f)
            self.assertEqual(reader.get_header().profile, "ros2")
            summary = reader.get_summary()
            schemas = {s.name: s.encoding for s in summary.schemas.values()}
            for name in ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "tf2_msgs/msg/TFMessage"):
                self.assertEqual(schemas.get(name), "ros2msg", name)
            for c in summary.channels.values():
                self.assertEqual(c.message_encoding, "cdr", c.topic)
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
            self.assertIn("rgbdvo_info", meta)
            self.assertIn("synth:textured", meta["rgbdvo_info"]["source"])

    def test_odometry_poses_equal_the_trajectory_file(self):
        traj = read_tum(self.traj)
        odo = self.by_topic.get("/rgbdvo/odometry", [])
        self.assertEqual(len(traj), 40)
        self.assertEqual(len(odo), len(traj))
        static = self.by_topic["/tf_static"]
        self.assertEqual(len(static), 1)
        tf = static[0].ros_msg.transforms[0]
        self.assertEqual((tf.header.frame_id, tf.child_frame_id), ("base_link", "camera"))
        from lcm2mcap import compose, inverse
        tr, r = tf.transform.translation, tf.transform.rotation
        T_bc = ((tr.x, tr.y, tr.z), (r.x, r.y, r.z, r.w))
        assert_pose_close(self, T_bc[0], T_bc[1], (0.10, -0.05, 0.30), T_bc[1], "T_body_camera translation")
        moved = 0
        for i, (m, (t_s, t, q)) in enumerate(zip(odo, traj)):
            msg = m.ros_msg
            self.assertEqual((msg.header.frame_id, msg.child_frame_id), ("odom", "base_link"))
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.assertAlmostEqual(stamp, t_s, delta=1e-6, msg=f"frame {i} stamp")
            self.assertEqual(m.log_time_ns, msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            T_lb = ((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
            cam_t, cam_q = compose(compose(inverse(T_bc), T_lb), T_bc)
            assert_pose_close(self, cam_t, cam_q, t, q, f"frame {i} camera pose")
            self.assertEqual(list(msg.pose.covariance), [0.0] * 36)  # unknown: odometry_t has none
            moved += math.dist(t, (0, 0, 0)) > 0.01
        self.assertGreater(moved, 10, "the run should move the camera")

    def test_pose_and_tf_equal_odometry(self):
        odo = self.by_topic["/rgbdvo/odometry"]
        pose = self.by_topic["/rgbdvo/pose"]
        tf = self.by_topic["/tf"]
        self.assertEqual(len(pose), len(odo))
        self.assertEqual(len(tf), len(odo))
        for a, b, c in zip(odo, pose, tf):
            pa, pb = a.ros_msg.pose.pose, b.ros_msg.pose
            tc = c.ros_msg.transforms[0]
            self.assertEqual((tc.header.frame_id, tc.child_frame_id), ("odom", "base_link"))
            def st(h):
                return (h.stamp.sec, h.stamp.nanosec)
            self.assertEqual(st(a.ros_msg.header), st(b.ros_msg.header))
            self.assertEqual(st(a.ros_msg.header), st(tc.header))
            for k in "xyz":
                self.assertEqual(getattr(pa.position, k), getattr(pb.position, k))
                self.assertEqual(getattr(pa.position, k), getattr(tc.transform.translation, k))
            for k in "xyzw":
                self.assertEqual(getattr(pa.orientation, k), getattr(pb.orientation, k))
                self.assertEqual(getattr(pa.orientation, k), getattr(tc.transform.rotation, k))

    def test_twist_is_the_body_frame_finite_difference(self):
        from lcm2mcap import compose, inverse, qlog
        odo = [m.ros_msg for m in self.by_topic["/rgbdvo/odometry"]]
        for prev, cur in zip(odo, odo[1:]):
            def tq(m):
                p, o = m.pose.pose.position, m.pose.pose.orientation
                return ((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
            dt = (cur.header.stamp.sec - prev.header.stamp.sec) + (cur.header.stamp.nanosec - prev.header.stamp.nanosec) * 1e-9
            d = compose(inverse(tq(prev)), tq(cur))
            tw = cur.twist.twist
            for k, v in zip("xyz", d[0]):
                self.assertAlmostEqual(getattr(tw.linear, k), v / dt, delta=1e-6)
            for k, v in zip("xyz", qlog(d[1])):
                self.assertAlmostEqual(getattr(tw.angular, k), v / dt, delta=1e-6)

    def test_status_carries_seq_and_keyframes(self):
        st = [m.ros_msg for m in self.by_topic["/rgbdvo/status"]]
        self.assertEqual([s.seq for s in st], list(range(40)))
        self.assertEqual(st[0].status_name, "FIRST_FRAME")
        self.assertTrue(st[0].is_keyframe)
        # The keyframe method's first frame is described by a keyframe job, not counted on it.
        self.assertGreater(min(s.n_detected for s in st[1:]), 0)
        self.assertGreater(min(s.n_loop2 for s in st[1:]), 0)

    def test_mcap_listen_prints_and_writes_the_trajectory(self):
        out = os.path.join(self.tmp.name, "back.txt")
        r = run([sys.executable, os.path.join(TOOLS, "mcap_listen.py"), self.mcap, "--tum", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        summary = [line for line in r.stdout.splitlines() if line.startswith("summary:")]
        self.assertEqual(len(summary), 1, r.stdout)
        kv = dict(x.split("=", 1) for x in summary[0].split()[1:])
        self.assertEqual(kv["odometry"], "40")
        self.assertEqual(kv["tf_static"], "1")
        self.assertEqual(kv["first_seq"], "0")
        self.assertEqual(kv["last_seq"], "39")
        for i, (a, b) in enumerate(zip(read_tum(out), read_tum(self.traj))):
            self.assertAlmostEqual(a[0], b[0], delta=1e-6)
            assert_pose_close(self, a[1], a[2], b[1], b[2], f"mcap_listen --tum frame {i}")
        self.assertEqual(len(read_tum(out)), 40)


class WrittenLogRoundTrip(unittest.TestCase):
    """A log written here through the lcm-gen types: every field that reaches the MCAP."""

    def test_tuning_event_status_and_info_round_trip(self):
        import lcm
        from rgbdvo import info_t, odometry_t, pose_t, tuning_event_t
        from mcap_ros2.reader import read_ros2_messages
        with tempfile.TemporaryDirectory(prefix="rgbdvo_mcap_") as d:
            path, out = os.path.join(d, "w.lcmlog"), os.path.join(d, "w.mcap")
            log = lcm.EventLog(path, "w", overwrite=True)
            info = info_t()
            info.version, info.source, info.params, info.frames = "9.9", "test:source", "tau_a=0.001", "conventions"
            info.body_camera_translation = [0.0, 0.0, 0.0]
            info.body_camera_orientation = [1.0, 0.0, 0.0, 0.0]
            log.write_event(1, "SOME_INFO", info.encode())
            log.write_event(2, "OTHER", b"not an rgbdvo message")
            for k in range(3):
                u = 5_000_000 + k * 33_333
                o = odometry_t()
                o.utime, o.seq, o.ref_seq, o.status, o.is_keyframe = u, k, 0, [1, 0, 4][k], k == 0
                o.n_detected, o.n_loop2, o.t_total_ms = 100 + k, 50 + k, 12.5
                p = pose_t()
                p.utime, p.pos, p.orientation = u, [0.1 * k, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
                # odometry before pose on the second frame: pairing by utime, not by order
                for m, ch in ([(o, "ODO"), (p, "POSE")] if k == 1 else [(p, "POSE"), (o, "ODO")]):
                    log.write_event(10 + k, ch, m.encode())
            t = tuning_event_t()
            t.utime, t.kind, t.job_id, t.trigger_seq, t.window_first_seq, t.window_last_seq = 5_050_000, 2, 7, 1, 0, 2
            t.evaluations, t.duration_ms = 42, 123.5
            t.theta_old, t.theta_new = [0.01, 0.5, 0.02, 0.6, 0.001], [0.011, 0.51, 0.021, 0.61, 0.0005]
            t.n_extra, t.extra_names, t.extra_old, t.extra_new = 1, ["msac_threshold"], [1.0], [2.0]
            t.fitness_before, t.fitness_after, t.params_version, t.message = 3.0, 1.5, 2, "applied"
            log.write_event(20, "TUNE", t.encode())
            log.close()
            r = run([sys.executable, os.path.join(TOOLS, "lcm2mcap.py"), path, out, "--types", ARGS.types])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("skipped 1 messages of other types", r.stderr)
            by = {}
            for m in read_ros2_messages(out):
                by.setdefault(m.channel.topic, []).append(m.ros_msg)
            self.assertEqual(len(by["/rgbdvo/odometry"]), 3)
            self.assertEqual([round(m.pose.pose.position.x, 9) for m in by["/rgbdvo/odometry"]], [0.0, 0.1, 0.2])
            st = by["/rgbdvo/status"]
            self.assertEqual([s.status_name for s in st], ["FIRST_FRAME", "SUCCESS", "RANSAC_FAILED"])
            self.assertEqual([s.n_detected for s in st], [100, 101, 102])
            self.assertEqual(st[1].header.stamp.sec, 5)
            self.assertEqual(st[1].header.stamp.nanosec, 33_333_000)
            (ev,) = by["/rgbdvo/tuning"]
            self.assertEqual((ev.kind, ev.kind_name, ev.job_id, ev.evaluations), (2, "FINISHED", 7, 42))
            self.assertEqual(list(ev.theta_new), [0.011, 0.51, 0.021, 0.61, 0.0005])
            self.assertEqual(list(ev.theta_names), ["d_e1_m", "gamma_o1", "d_e2_m", "gamma_o2", "tau_a"])
            self.assertEqual((list(ev.extra_names), list(ev.extra_old), list(ev.extra_new)), (["msac_threshold"], [1.0], [2.0]))
            self.assertEqual((ev.fitness_before, ev.fitness_after, ev.message), (3.0, 1.5, "applied"))

    def test_not_a_log_is_refused_with_one_line(self):
        with tempfile.TemporaryDirectory(prefix="rgbdvo_mcap_") as d:
            junk, out = os.path.join(d, "junk.lcmlog"), os.path.join(d, "j.mcap")
            with open(junk, "wb") as f:
                f.write(os.urandom(4096))
            for log in (junk, os.path.join(d, "absent.lcmlog")):
                r = run([sys.executable, os.path.join(TOOLS, "lcm2mcap.py"), log, out, "--types", ARGS.types])
                self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
                self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
                self.assertNotIn("Traceback", r.stderr)
                self.assertFalse(os.path.exists(out))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--rgbdvo", required=True)
    ap.add_argument("--types", required=True)
    ARGS, rest = ap.parse_known_args()
    need_modules("lcm", "mcap", "mcap_ros2")
    sys.path.insert(0, os.path.abspath(ARGS.types))
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
