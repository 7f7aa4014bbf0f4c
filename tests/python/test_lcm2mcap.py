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


def read_ros2_messages(path):
    """Every message of an MCAP file, decoded by mcap's reader with mcap-ros2-support's CDR
    decoder (from the schemas in the file), as objects with .channel, .ros_msg, .log_time_ns."""
    from types import SimpleNamespace
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [SimpleNamespace(channel=c, ros_msg=d, log_time_ns=m.log_time)
                for _s, c, m, d in reader.iter_decoded_messages()]


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)


class RunLogToMcap(unittest.TestCase):
    """rgbdvo run -> LCM file log -> lcm2mcap -> mcap reader + mcap_ros2 decoder == the trajectory file."""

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
            # odometry_t's covariance (the first frame has none: all zero, ROS's "unknown").
            cov = list(msg.pose.covariance)
            if i == 0:
                self.assertEqual(cov, [0.0] * 36)
            else:
                self.assertTrue(all(cov[7 * k] > 0 for k in range(6)), f"frame {i} pose variances {cov[::7]}")
                self.assertTrue(all(abs(cov[6 * r + c] - cov[6 * c + r]) <= 1e-12 * max(1.0, abs(cov[6 * r + c]))
                                    for r in range(6) for c in range(6)), f"frame {i} covariance not symmetric")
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


def data_root():
    """$RGBDVO_DATA, else --data (ctest passes ../shared/data beside the source tree, as to the C++ tests)."""
    return os.environ.get("RGBDVO_DATA") or ARGS.data


class TumRunToMcap(unittest.TestCase):
    """The same chain on the shared real frames (fr1_desk_9f), skipped when they are absent."""

    def test_real_frames_poses_and_counts(self):
        folder = os.path.join(data_root(), "tum_fr1_desk_9f")
        if not os.path.isfile(os.path.join(folder, "rgb.txt")):
            self.skipTest(f"no {folder} (set RGBDVO_DATA)")
        from lcm2mcap import compose, inverse
        with tempfile.TemporaryDirectory(prefix="rgbdvo_mcap_") as d:
            traj, log, out = (os.path.join(d, n) for n in ("t.txt", "r.lcmlog", "r.mcap"))
            r = run([ARGS.rgbdvo, "run", "--source", f"tum:{folder}", "--trajectory", traj,
                     "--lcm", f"file://{log}?mode=w", "--quiet"])
            self.assertEqual(r.returncode, 0, r.stderr)
            r = run([sys.executable, os.path.join(TOOLS, "lcm2mcap.py"), log, out, "--types", ARGS.types])
            self.assertEqual(r.returncode, 0, r.stderr)
            by = {}
            for m in read_ros2_messages(out):
                by.setdefault(m.channel.topic, []).append(m.ros_msg)
            want = read_tum(traj)
            self.assertGreater(len(want), 1)
            for topic in ("/rgbdvo/odometry", "/rgbdvo/pose", "/tf", "/rgbdvo/status"):
                self.assertEqual(len(by[topic]), len(want), topic)
            self.assertEqual(len(by["/tf_static"]), 1)
            tf = by["/tf_static"][0].transforms[0].transform
            T_bc = ((tf.translation.x, tf.translation.y, tf.translation.z),
                    (tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w))
            for i, (msg, (t_s, t, q)) in enumerate(zip(by["/rgbdvo/odometry"], want)):
                self.assertAlmostEqual(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, t_s, delta=1e-6)
                p, o = msg.pose.pose.position, msg.pose.pose.orientation
                cam = compose(compose(inverse(T_bc), ((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))), T_bc)
                assert_pose_close(self, cam[0], cam[1], t, q, f"fr1_desk_9f frame {i}")


# --- covariance propagation, checked against numerical Jacobians of the poses it describes ------
def perturb(delta, T):
    """D(delta) * T: rotation exp(phi) about the origin of T's parent, then translation rho."""
    from lcm2mcap import compose
    return compose(((delta[0], delta[1], delta[2]), qexp(delta[3:])), T)


def qexp(phi):
    a = math.sqrt(sum(v * v for v in phi))
    if a < 1e-15:
        return (phi[0] / 2, phi[1] / 2, phi[2] / 2, 1.0)
    s = math.sin(a / 2) / a
    return (phi[0] * s, phi[1] * s, phi[2] * s, math.cos(a / 2))


def ros_error(T_true, T):
    """ROS's pose error: position difference and rotation vector of R_true R^T (parent's axes)."""
    from lcm2mcap import compose, inverse, qlog
    rot = qlog(compose(T_true, inverse(T))[1])
    return [a - b for a, b in zip(T_true[0], T[0])] + list(rot)


def numeric_cov(f, blocks, eps=1e-6):
    """J diag(blocks) J^T, J the central-difference Jacobian of f (6 outputs) at 0 of its 6*k inputs."""
    n = 6 * len(blocks)
    J = [[0.0] * n for _ in range(6)]
    for j in range(n):
        dp = [0.0] * n
        dm = [0.0] * n
        dp[j], dm[j] = eps, -eps
        a, b = f(dp), f(dm)
        for i in range(6):
            J[i][j] = (a[i] - b[i]) / (2 * eps)
    C = [[0.0] * n for _ in range(n)]
    for k, B in enumerate(blocks):
        for i in range(6):
            for j in range(6):
                C[6 * k + i][6 * k + j] = B[i][j]
    from lcm2mcap import sandwich
    return sandwich(J, C)


def spd(seed):
    """A 6x6 symmetric positive definite matrix with entries ~1e-4."""
    import random
    rnd = random.Random(seed)
    A = [[rnd.uniform(-1, 1) * 1e-2 for _ in range(6)] for _ in range(6)]
    from lcm2mcap import matmul, transpose
    S = matmul(A, transpose(A))
    for i in range(6):
        S[i][i] += 1e-5
    return S


class CovariancePropagation(unittest.TestCase):
    """FramePairer.covariances on odometry_t stand-ins carrying a T_ref_cur covariance."""

    def frames(self):
        from types import SimpleNamespace as NS
        from lcm2mcap import compose
        from rgbdvo import odometry_t
        T0 = ((0.3, -0.2, 0.1), qexp((0.1, -0.2, 0.3)))
        rel = {1: ((0.05, 0.01, -0.02), qexp((0.01, 0.02, -0.03))),   # ref 0
               2: ((0.10, 0.03, -0.03), qexp((0.02, 0.03, -0.05))),   # ref 0, becomes a keyframe
               3: ((0.04, -0.02, 0.01), qexp((-0.02, 0.01, 0.02)))}   # ref 2
        ref = {1: 0, 2: 0, 3: 2}
        C = {k: spd(k) for k in rel}
        T = {0: T0}
        for k in (1, 2, 3):
            T[k] = compose(T[ref[k]], rel[k])
        msgs = []
        for k in range(4):
            q = T[k][1]
            pose = NS(utime=1_000_000 + 100_000 * k, pos=list(T[k][0]), orientation=[q[3], q[0], q[1], q[2]])
            cov = [v for r in C[k] for v in r] if k else [0.0] * 36
            odo = NS(**{f: getattr(odometry_t(), f) for f in odometry_t.__slots__})
            odo.__dict__.update(utime=pose.utime, seq=k, ref_seq=ref.get(k, 0), status=1 if k == 0 else 0,
                                is_keyframe=k in (0, 2), covariance=cov, covariance_valid=k > 0)
            msgs.append((pose, odo))
        return T, rel, ref, C, msgs

    def outputs(self, msgs):
        from lcm2mcap import FramePairer
        fp = FramePairer()
        out = []
        for pose, odo in msgs:
            o = fp.frame_messages(pose.utime, pose, odo)["/rgbdvo/odometry"]
            out.append(([o["pose"]["covariance"][6 * i:6 * i + 6] for i in range(6)],
                        [o["twist"]["covariance"][6 * i:6 * i + 6] for i in range(6)]))
        return out

    def assert_matrix_close(self, got, want, what):
        scale = max(abs(v) for r in want for v in r)
        self.assertGreater(scale, 0, what)
        for i in range(6):
            for j in range(6):
                self.assertAlmostEqual(got[i][j], want[i][j], delta=1e-5 * scale, msg=f"{what} [{i}][{j}]")

    def test_pose_covariance_is_the_linearised_pose_error(self):
        from lcm2mcap import compose
        T, rel, ref, C, msgs = self.frames()
        out = self.outputs(msgs)
        self.assertEqual(out[0][0], [[0.0] * 6] * 6)  # the first frame defines odom
        for k in (1, 2):  # T_k = T0 D(d_k) rel_k
            want = numeric_cov(lambda d, k=k: ros_error(compose(T[0], perturb(d, rel[k])), T[k]), [C[k]])
            self.assert_matrix_close(out[k][0], want, f"pose covariance of frame {k}")
        # Frame 3 hangs from keyframe 2: both relative errors reach it.
        want = numeric_cov(lambda d: ros_error(compose(compose(T[0], perturb(d[:6], rel[2])),
                                                       perturb(d[6:], rel[3])), T[3]), [C[2], C[3]])
        self.assert_matrix_close(out[3][0], want, "pose covariance of frame 3")

    def test_twist_covariance_is_the_linearised_relative_error_over_dt2(self):
        from lcm2mcap import compose, inverse
        T, rel, ref, C, msgs = self.frames()
        out = self.outputs(msgs)
        dt2 = 0.1 ** 2
        self.assertEqual(out[0][1], [[0.0] * 6] * 6)
        d1 = compose(inverse(T[0]), T[1])  # reference = previous frame: C itself (moved to the pose's axes)
        want = numeric_cov(lambda d: ros_error(perturb(d, rel[1]), d1), [C[1]])
        self.assert_matrix_close(out[1][1], [[v / dt2 for v in r] for r in want], "twist covariance of frame 1")
        d2 = compose(inverse(T[1]), T[2])  # frames 1 and 2 share keyframe 0
        want = numeric_cov(lambda d: ros_error(compose(inverse(compose(T[0], perturb(d[:6], rel[1]))),
                                                       compose(T[0], perturb(d[6:], rel[2]))), d2), [C[1], C[2]])
        self.assert_matrix_close(out[2][1], [[v / dt2 for v in r] for r in want], "twist covariance of frame 2")

    def test_invalid_or_absent_covariance_gives_zeros(self):
        T, rel, ref, C, msgs = self.frames()
        for pose, odo in msgs[1:]:
            odo.covariance_valid = False
        out = self.outputs(msgs)
        for k in (1, 2, 3):
            self.assertEqual(out[k], ([[0.0] * 6] * 6, [[0.0] * 6] * 6), f"frame {k}")
        for pose, odo in msgs:
            del odo.covariance, odo.covariance_valid
        out = self.outputs(msgs)
        self.assertEqual(out[2], ([[0.0] * 6] * 6, [[0.0] * 6] * 6))


class CovarianceFieldsInTheLog(unittest.TestCase):
    """An odometry_t that carries `covariance` and `covariance_valid` (types generated here with
    lcm-gen from the repository's .lcm files, the fields added where missing): the converter uses them."""

    def test_log_with_covariance_fields(self):
        import glob
        import importlib
        import shutil
        import lcm
        lcm_gen = shutil.which("lcm-gen")
        if lcm_gen is None:
            self.skipTest("no lcm-gen")
        src = os.path.join(HERE, "..", "..", "lcm", "types")
        with tempfile.TemporaryDirectory(prefix="rgbdvo_mcap_") as d:
            for f in glob.glob(os.path.join(src, "*.lcm")):
                with open(f) as g:
                    text = g.read()
                if os.path.basename(f) == "odometry_t.lcm" and "covariance[36]" not in text:
                    text = text[:text.rindex("}")] + "  boolean covariance_valid;\n  double covariance[36];\n}\n"
                with open(os.path.join(d, os.path.basename(f)), "w") as g:
                    g.write(text)
            types = os.path.join(d, "py")
            r = run([lcm_gen, "--python", "--ppath", types] + sorted(glob.glob(os.path.join(d, "*.lcm"))))
            self.assertEqual(r.returncode, 0, r.stderr)
            # Import the extended types in a child process (this one has the build's rgbdvo loaded).
            path, out = os.path.join(d, "c.lcmlog"), os.path.join(d, "c.mcap")
            C = spd(7)
            writer = f"""
import sys; sys.path.insert(0, {types!r})
import lcm
from rgbdvo import odometry_t, pose_t
log = lcm.EventLog({path!r}, "w", overwrite=True)
C = {C!r}
for k in range(2):
    o = odometry_t(); o.utime = 1000000 + 100000 * k; o.seq = k; o.ref_seq = 0; o.status = [1, 0][k]
    o.is_keyframe = k == 0; o.covariance = [v for r in C for v in r] if k else [0.0] * 36; o.covariance_valid = k == 1
    p = pose_t(); p.utime = o.utime; p.pos = [0.2 * k, 0.1 * k, 0.0]; p.orientation = [1.0, 0.0, 0.0, 0.0]
    log.write_event(k, "POSE", p.encode()); log.write_event(k, "ODO", o.encode())
log.close()
"""
            r = run([sys.executable, "-c", writer])
            self.assertEqual(r.returncode, 0, r.stderr)
            r = run([sys.executable, os.path.join(TOOLS, "lcm2mcap.py"), path, out, "--types", types])
            self.assertEqual(r.returncode, 0, r.stderr)
            odo = [m.ros_msg for m in read_ros2_messages(out) if m.channel.topic == "/rgbdvo/odometry"]
            self.assertEqual(len(odo), 2)
            self.assertEqual(list(odo[0].pose.covariance), [0.0] * 36)
            from lcm2mcap import ros_pose_covariance
            want = [v for r in ros_pose_covariance(C, ((0.2, 0.1, 0.0), (0, 0, 0, 1))) for v in r]
            for a, b in zip(odo[1].pose.covariance, want):
                self.assertAlmostEqual(a, b, delta=1e-12)
            self.assertGreater(min(odo[1].twist.covariance[i * 7] for i in range(6)), 0)


class WrittenLogRoundTrip(unittest.TestCase):
    """A log written here through the lcm-gen types: every field that reaches the MCAP."""

    def test_tuning_event_status_and_info_round_trip(self):
        import lcm
        from rgbdvo import info_t, odometry_t, pose_t, tuning_event_t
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
    ap.add_argument("--data", default="", help="root of the shared real data when RGBDVO_DATA is unset")
    ARGS, rest = ap.parse_known_args()
    need_modules("lcm", "mcap", "mcap_ros2")
    sys.path.insert(0, os.path.abspath(ARGS.types))
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
