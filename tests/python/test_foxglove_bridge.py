#!/usr/bin/env python3
"""tools/foxglove_bridge.py headless: it reads an rgbdvo run's LCM log (file://, as it would a live
udpm:// stream) and serves it on a Foxglove WebSocket server on a loopback port; a client here
speaks the Foxglove WebSocket protocol (websockets), subscribes to every advertised channel,
decodes the protobuf messages with the advertised schemas and the JSON ones, and checks that the
poses are the run's trajectory, the ground truth lies on it, and the counts and events arrive.

    python test_foxglove_bridge.py --rgbdvo build/bin/rgbdvo --types build/lcm_gen/python [-k NAME]

Exit 77 (ctest: skipped) when the venv lacks lcm, foxglove-sdk, websockets or protobuf, except under CI.
"""
import argparse
import base64
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.join(HERE, "..", "..", "tools")
sys.path.insert(0, TOOLS)
sys.path.insert(0, HERE)
from test_lcm2mcap import assert_pose_close, data_root, need_modules, read_tum  # noqa: E402

ARGS = None
# foxglove-sdk 0.30's server accepts the subprotocol foxglove.sdk.v1 (and .v1.1), the successor of
# foxglove.websocket.v1 with the same messages; it answers HTTP 400 to the old name.
SUBPROTOCOL = "foxglove.sdk.v1"


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def protobuf_class(channel):
    """The message class of an advertised protobuf channel, from its FileDescriptorSet."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    while pending:  # dependencies first, whatever the set's order
        left = []
        for f in pending:
            try:
                pool.Add(f)
            except (TypeError, KeyError):
                left.append(f)
        if len(left) == len(pending):
            raise AssertionError(f"{channel['topic']}: unresolvable schema files {[f.name for f in left]}")
        pending = left
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


class Client:
    """A WebSocket client that subscribes to every channel the server advertises and keeps the
    decoded messages by topic."""

    def __init__(self, url):
        self.url = url
        self.info, self.channels, self.by_topic, self.other = None, {}, {}, []
        self.subprotocol = None

    def receive(self, idle_s, until=None, subscribed=None):
        """Until idle_s without a message after subscribing, until(self) is true, or 120 s;
        subscribed() is called once the subscription is sent."""
        from websockets.sync.client import connect
        with connect(self.url, subprotocols=[SUBPROTOCOL], proxy=None, max_size=None, open_timeout=30) as ws:
            self.subprotocol = ws.subprotocol
            decoders, subs = {}, {}
            t0 = time.monotonic()
            while time.monotonic() - t0 < 120 and not (until and until(self)):
                try:
                    data = ws.recv(timeout=idle_s)
                except TimeoutError:
                    if subs:
                        break  # subscribed, and the stream has gone quiet
                    continue
                if isinstance(data, str):
                    m = json.loads(data)
                    if m["op"] == "serverInfo":
                        self.info = m
                    elif m["op"] == "advertise":
                        new = []
                        for c in m["channels"]:
                            self.channels[c["id"]] = c
                            decoders[c["id"]] = protobuf_class(c) if c["encoding"] == "protobuf" else None
                            subs[len(subs) + 1] = c["id"]
                            new.append({"id": len(subs), "channelId": c["id"]})
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                        if subscribed:
                            subscribed()
                    else:
                        self.other.append(m)
                    continue
                self.on_binary(data, subs, decoders)

    def on_binary(self, data, subs, decoders):
        if data[0] != 0x01:  # message data; time (0x02) and others are not used here
            return
        sub_id, log_time = struct.unpack_from("<IQ", data, 1)
        cid = subs[sub_id]
        payload = data[13:]
        dec = decoders[cid]
        msg = dec.FromString(payload) if dec is not None else json.loads(payload)
        self.by_topic.setdefault(self.channels[cid]["topic"], []).append((log_time, msg))

    def topic(self, name):
        return [m for _t, m in self.by_topic.get(name, [])]


class Session(Client):
    """A bridge process on a log and one client subscribed to all its channels."""

    def __init__(self, log, *extra, speed="0", idle_s=4.0):
        proc = subprocess.Popen(
            [sys.executable, os.path.join(TOOLS, "foxglove_bridge.py"), "--lcm", f"file://{log}?mode=r&speed={speed}",
             "--port", "0", "--wait-client", "60", "--types", ARGS.types, *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = proc.stdout.readline()
        if not line.startswith("serving ws://127.0.0.1:"):
            proc.kill()
            raise AssertionError(f"bridge did not start: {line!r} {proc.stderr.read()}")
        super().__init__(line.split()[1])
        try:
            self.receive(idle_s)
        finally:
            proc.send_signal(signal.SIGTERM)
            out, err = proc.communicate(timeout=60)
            self.stdout, self.stderr = line + out, err


def xyzw(q):
    return (q.x, q.y, q.z, q.w)


def pose_tuple(p):
    return ((p.position.x, p.position.y, p.position.z), xyzw(p.orientation))


def log_messages(log, name):
    import lcm
    import rgbdvo
    cls = getattr(rgbdvo, name)
    return [cls.decode(ev.data) for ev in lcm.EventLog(log, "r") if ev.data[:8] == cls._get_packed_fingerprint()]


def body_from_camera(T_bc, cam):
    from lcm2mcap import compose, inverse
    return compose(compose(T_bc, cam), inverse(T_bc))  # T_lb = T_bc T_wc T_bc^-1


class RunLogBridge(unittest.TestCase):
    """rgbdvo run (synthetic, 40 frames, a non-default T_body_camera) -> LCM file log -> bridge -> client."""

    N = 40

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="rgbdvo_fox_")
        d = cls.tmp.name
        cls.traj, cls.log = os.path.join(d, "traj.txt"), os.path.join(d, "run.lcmlog")
        cfg = os.path.join(d, "run.yaml")
        with open(cfg, "w") as f:
            f.write("T_body_camera:\n  translation: [0.10, -0.05, 0.30]\n  rpy_deg: [-100, 5, -80]\n")
        r = run([ARGS.rgbdvo, "run", "--config", cfg, "--source", "synth:textured", "--frames", str(cls.N),
                 "--trajectory", cls.traj, "--lcm", f"file://{cls.log}?mode=w", "--quiet"])
        if r.returncode != 0:
            raise AssertionError(f"rgbdvo run failed ({r.returncode}): {r.stderr}")
        # The run's own camera trajectory as the ground truth: moved to the body frame it lies on the estimate.
        cls.s = Session(cls.log, "--groundtruth", cls.traj)
        info = log_messages(cls.log, "info_t")[0]
        q = info.body_camera_orientation
        cls.T_bc = (tuple(info.body_camera_translation), (q[1], q[2], q[3], q[0]))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_handshake_and_channels(self):
        s = self.s
        self.assertEqual(s.subprotocol, SUBPROTOCOL)
        self.assertEqual(s.info["name"], "rgbdvo")
        schemas = {c["topic"]: (c["encoding"], c["schemaName"]) for c in s.channels.values()}
        self.assertEqual(schemas, {
            "/tf": ("protobuf", "foxglove.FrameTransforms"), "/rgbdvo/pose": ("protobuf", "foxglove.PoseInFrame"),
            "/rgbdvo/camera_pose": ("protobuf", "foxglove.PoseInFrame"),
            "/rgbdvo/trajectory": ("protobuf", "foxglove.PosesInFrame"),
            "/rgbdvo/groundtruth": ("protobuf", "foxglove.PosesInFrame"),
            "/rgbdvo/keyframes": ("protobuf", "foxglove.PosesInFrame"), "/rgbdvo/log": ("protobuf", "foxglove.Log"),
            "/rgbdvo/status": ("json", "rgbdvo.FrameStatus"), "/rgbdvo/tuning": ("json", "rgbdvo.TuningEvent"),
            "/rgbdvo/info": ("json", "rgbdvo.Info")})
        self.assertIn(f"summary: frames={self.N} ", s.stdout)
        self.assertIn("end=log", s.stdout)

    def test_poses_are_the_runs_trajectory(self):
        want = read_tum(self.traj)
        self.assertEqual(len(want), self.N)
        got = self.s.by_topic["/rgbdvo/pose"]
        cams = self.s.topic("/rgbdvo/camera_pose")
        tfs = self.s.topic("/tf")
        self.assertEqual((len(got), len(cams), len(tfs)), (self.N, self.N, self.N))
        from lcm2mcap import compose
        moved = 0
        for i, ((log_time, m), cam, tf, (t_s, t, q)) in enumerate(zip(got, cams, tfs, want)):
            self.assertEqual(m.frame_id, "odom")
            self.assertAlmostEqual(m.timestamp.seconds + m.timestamp.nanos * 1e-9, t_s, delta=1e-6)
            self.assertAlmostEqual(log_time * 1e-9, t_s, delta=1e-6)
            body = body_from_camera(self.T_bc, (t, q))
            assert_pose_close(self, *pose_tuple(m.pose), *body, f"/rgbdvo/pose frame {i}")
            assert_pose_close(self, *pose_tuple(cam.pose), *compose(self.T_bc, (t, q)), f"/rgbdvo/camera_pose frame {i}")
            (ob, bc) = tf.transforms
            self.assertEqual((ob.parent_frame_id, ob.child_frame_id, bc.parent_frame_id, bc.child_frame_id),
                             ("odom", "base_link", "base_link", "camera"))
            tr = ob.translation
            assert_pose_close(self, (tr.x, tr.y, tr.z), xyzw(ob.rotation), *body, f"/tf frame {i}")
            tr = bc.translation
            assert_pose_close(self, (tr.x, tr.y, tr.z), xyzw(bc.rotation), *self.T_bc, f"/tf camera frame {i}", 1e-9)
            moved += abs(body[0][0]) + abs(body[0][1]) > 0.01
        self.assertGreater(moved, 5)

    def test_trajectory_grows_and_groundtruth_lies_on_it(self):
        trajs = self.s.topic("/rgbdvo/trajectory")
        lengths = [len(m.poses) for m in trajs]
        self.assertEqual(lengths, sorted(lengths))
        self.assertGreater(len(trajs), 2)
        self.assertEqual(lengths[-1], self.N)
        poses = [pose_tuple(p.pose) for p in self.s.topic("/rgbdvo/pose")]
        for i, (a, b) in enumerate(zip(trajs[-1].poses, poses)):
            assert_pose_close(self, *pose_tuple(a), *b, f"/rgbdvo/trajectory pose {i}", 1e-12)
        gt = self.s.topic("/rgbdvo/groundtruth")
        self.assertEqual(len(gt), len(trajs))
        self.assertEqual(len(gt[-1].poses), self.N)
        for i, (a, b) in enumerate(zip(gt[-1].poses, poses)):
            assert_pose_close(self, *pose_tuple(a), *b, f"/rgbdvo/groundtruth pose {i}", 1e-5)

    def test_status_keyframes_and_counts(self):
        odo = log_messages(self.log, "odometry_t")
        st = self.s.topic("/rgbdvo/status")
        self.assertEqual([m["seq"] for m in st], [o.seq for o in odo])
        self.assertEqual([(m["n_detected"], m["n_with_depth"], m["n_loop2"], m["is_keyframe"]) for m in st],
                         [(o.n_detected, o.n_with_depth, o.n_loop2, bool(o.is_keyframe)) for o in odo])
        self.assertEqual(st[-1]["frames"], self.N)
        self.assertEqual(st[-1]["status_name"], "SUCCESS")
        kf = self.s.topic("/rgbdvo/keyframes")
        n_kf = sum(1 for o in odo if o.is_keyframe)
        self.assertGreaterEqual(n_kf, 1)
        self.assertEqual(len(kf), n_kf)
        self.assertEqual(len(kf[-1].poses), n_kf)
        self.assertEqual(st[-1]["keyframes"], n_kf)
        info = self.s.topic("/rgbdvo/info")
        self.assertEqual(len(info), 1)
        self.assertEqual(info[0]["body_camera_translation"], list(self.T_bc[0]))
        logs = self.s.topic("/rgbdvo/log")
        self.assertEqual([m.message.split(":")[0] for m in logs], [f"rgbdvo {info[0]['version']} started"])


    def test_layout_file_is_current_and_names_served_topics(self):
        path = os.path.join(self.tmp.name, "layout.json")
        r = run([sys.executable, os.path.join(TOOLS, "foxglove_bridge.py"), "--write-layout", path])
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(path) as a, open(os.path.join(TOOLS, "foxglove_layout.json")) as b:
            self.assertEqual(a.read(), b.read(), "tools/foxglove_layout.json: rewrite it with --write-layout")
        with open(path) as f:
            text = f.read()
        served = {c["topic"] for c in self.s.channels.values()}
        import re
        named = {m.split(".")[0] for m in re.findall(r'"(/rgbdvo/[a-z_]+(?:\.[a-z_0-9]+)?)"', text)}
        self.assertGreater(len(named), 5)
        self.assertLessEqual(named, served)


class TuningAndFailures(unittest.TestCase):
    """A log written here with a failed frame and a tuning event: both arrive as JSON and Log."""

    def test_tuning_event_and_failed_frame(self):
        import lcm
        from rgbdvo import odometry_t, pose_t, tuning_event_t
        with tempfile.TemporaryDirectory(prefix="rgbdvo_fox_") as d:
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
                    t.theta_old, t.theta_new = [0.0] * 5, [0.5, 1.0, 1.5, 2.0, 2.5]
                    log.write_event(u + 1, "T", t.encode())
            log.close()
            s = Session(path)
        tu = s.topic("/rgbdvo/tuning")
        self.assertEqual(len(tu), 1)
        self.assertEqual((tu[0]["kind_name"], tu[0]["job_id"], tu[0]["message"]), ("FINISHED", 3, "applied"))
        self.assertEqual(tu[0]["theta_new"], [0.5, 1.0, 1.5, 2.0, 2.5])
        self.assertEqual(tu[0]["header"]["stamp"], {"sec": 1, "nanosec": (33_333 * 9 + 1) * 1000})
        logs = [(m.level, m.message) for m in s.topic("/rgbdvo/log")]
        self.assertEqual([m for _l, m in logs], ["tuning FINISHED job 3: applied",
                                                 "frame 13: RANSAC_FAILED (313 keypoints, 250 with depth, 100 survivors)"])
        st = s.topic("/rgbdvo/status")
        self.assertEqual([m["failed"] for m in st], [0] * 13 + [1] * 7)
        self.assertEqual(len(s.topic("/rgbdvo/pose")), 20)
        self.assertEqual(s.topic("/rgbdvo/camera_pose"), [])  # no info_t: no T_body_camera
        self.assertEqual(len(s.topic("/rgbdvo/keyframes")[-1].poses), 4)
        self.assertNotIn("/rgbdvo/groundtruth", [c["topic"] for c in s.channels.values()])


class NeverWaits(unittest.TestCase):
    """No client, or a client that subscribes and never reads: the bridge still takes the whole
    log at once and ends (a slow or absent viewer only loses messages)."""

    def bridge(self, log, *extra):
        return subprocess.Popen([sys.executable, os.path.join(TOOLS, "foxglove_bridge.py"), "--lcm",
                                 f"file://{log}?mode=r&speed=0", "--port", "0", "--exit-at-end", "--types", ARGS.types,
                                 *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def test_absent_and_stalled_clients(self):
        with tempfile.TemporaryDirectory(prefix="rgbdvo_fox_") as d:
            log = os.path.join(d, "run.lcmlog")
            r = run([ARGS.rgbdvo, "run", "--source", "synth:textured", "--frames", "30", "--lcm",
                     f"file://{log}?mode=w", "--trajectory", os.path.join(d, "t.txt"), "--quiet"])
            self.assertEqual(r.returncode, 0, r.stderr)
            n = len(log_messages(log, "odometry_t"))
            p = self.bridge(log)
            out, err = p.communicate(timeout=120)
            self.assertEqual(p.returncode, 0, err)
            self.assertIn(f"summary: frames={n} ", out)
            # A client that subscribes to everything and then reads nothing, with a backlog of 4.
            from websockets.sync.client import connect
            p = self.bridge(log, "--wait-client", "60", "--backlog", "4")
            url = p.stdout.readline().split()[1]
            with connect(url, subprotocols=[SUBPROTOCOL], proxy=None, max_size=None, open_timeout=30) as ws:
                ids = []
                while not ids:
                    m = json.loads(ws.recv(timeout=30))
                    if m["op"] == "advertise":
                        ids = [c["id"] for c in m["channels"]]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": c}
                                                                         for i, c in enumerate(ids)]}))
                out, err = p.communicate(timeout=120)
            self.assertEqual(p.returncode, 0, err)
            self.assertIn(f"summary: frames={n} ", out)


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
"$PY" "$TOOLS/foxglove_bridge.py" --lcm "$URL" --port 0 --types "$TYPES" > bridge.out 2> bridge.err &
b=$!
for i in $(seq 600); do grep -q serving bridge.out && break; sleep 0.1; done
WS=$(head -1 bridge.out | cut -d' ' -f2)
"$PY" "$TEST" --client "$WS" client.json 30 > client.out 2> client.err &
c=$!
# A second client, stopped (SIGSTOP) during the whole run: neither the bridge nor the run waits for it.
"$PY" "$TEST" --client "$WS" stopped.json 100000 > stopped.out 2>&1 &
s=$!
for i in $(seq 600); do grep -q subscribed client.out && grep -q subscribed stopped.out && break; sleep 0.1; done
grep -q subscribed client.out && grep -q subscribed stopped.out  # (set -e) a client that never subscribed fails here
kill -STOP $s
sleep 1
"$RGBDVO" run --source synth:textured --frames 30 --trajectory traj.txt --lcm "$URL" > run.out 2>&1
wait $c
kill -CONT $s; kill -TERM $s; wait $s || true
kill -TERM $b; wait $b
"""


def client_main(url, out, n_status):
    """--client URL OUT N: subscribe to everything, print 'subscribed', stop after N status
    messages (or 120 s), write the poses and status seqs received as JSON."""
    c = Client(url)
    c.receive(60, until=lambda c: len(c.topic("/rgbdvo/status")) >= int(n_status),
              subscribed=lambda: print("subscribed", flush=True))
    poses = [[m.timestamp.seconds, m.timestamp.nanos, *pose_tuple(m.pose)[0], *pose_tuple(m.pose)[1]]
             for m in c.topic("/rgbdvo/pose")]
    tf = [m.transforms[1] for m in c.topic("/tf") if len(m.transforms) == 2]
    T_bc = [[tf[0].translation.x, tf[0].translation.y, tf[0].translation.z], list(xyzw(tf[0].rotation))] if tf else None
    with open(out, "w") as f:
        json.dump({"subprotocol": c.subprotocol, "poses": poses, "info": len(c.topic("/rgbdvo/info")), "T_bc": T_bc,
                   "status_seq": [m["seq"] for m in c.topic("/rgbdvo/status")]}, f)
    return 0


class LiveUdpmBridge(unittest.TestCase):
    """During a run over udpm (in a private network namespace): a client of the bridge gets every
    frame's pose, and a stopped client makes neither the run nor the bridge wait."""

    def test_live_run(self):
        import shutil
        if shutil.which("unshare") is None or run(["unshare", "-rn", "sh", "-c",
                                                   "ip link set lo up && ip route add 224.0.0.0/4 dev lo"]).returncode:
            self.skipTest("`unshare -rn` is unavailable here (the file:// tests cover the messages)")
        with tempfile.TemporaryDirectory(prefix="rgbdvo_fox_") as d:
            script = os.path.join(d, "live.sh")
            with open(script, "w") as f:
                f.write(LIVE_SCRIPT)
            env = dict(os.environ, D=d, PY=sys.executable, TOOLS=TOOLS, TYPES=os.path.abspath(ARGS.types),
                       RGBDVO=os.path.abspath(ARGS.rgbdvo), TEST=os.path.abspath(__file__))
            r = subprocess.run(["timeout", "240", "unshare", "-rn", "bash", script], capture_output=True, text=True,
                               env=env)

            def cat(n):
                p = os.path.join(d, n)
                if not os.path.exists(p):
                    return f"({n}: absent)"
                with open(p) as f:
                    return f.read()
            self.assertEqual(r.returncode, 0, r.stderr + cat("run.out") + cat("bridge.err") + cat("client.err"))
            out = cat("run.out")
            self.assertIn("30 processed of 30 captured; 0 failed; 0 dropped", out)
            self.assertRegex(out, r"messages published to udpm://\S+ \(0 dropped")
            with open(os.path.join(d, "client.json")) as f:
                got = json.load(f)
            want = read_tum(os.path.join(d, "traj.txt"))
            self.assertEqual(got["status_seq"], list(range(30)))
            self.assertEqual(got["info"], 1)
            self.assertEqual(len(got["poses"]), 30)
            from lcm2mcap import compose, inverse
            T_bc = tuple(tuple(v) for v in got["T_bc"])  # /tf's base_link -> camera (checked in RunLogBridge)
            for i, (p, (t_s, t, q)) in enumerate(zip(got["poses"], want)):
                self.assertAlmostEqual(p[0] + p[1] * 1e-9, t_s, delta=1e-6)
                cam = compose(compose(inverse(T_bc), (p[2:5], p[5:9])), T_bc)
                assert_pose_close(self, cam[0], cam[1], t, q, f"live frame {i}")
            self.assertIn("summary: frames=30 ", cat("bridge.out"))


class TumRunBridge(unittest.TestCase):
    """The same chain on the shared real frames (fr1_desk_9f) with their ground truth, skipped when absent."""

    def test_real_frames(self):
        folder = os.path.join(data_root(), "tum_fr1_desk_9f")
        if not os.path.isfile(os.path.join(folder, "rgb.txt")):
            self.skipTest(f"no {folder} (set RGBDVO_DATA)")
        with tempfile.TemporaryDirectory(prefix="rgbdvo_fox_") as d:
            traj, log = os.path.join(d, "t.txt"), os.path.join(d, "r.lcmlog")
            r = run([ARGS.rgbdvo, "run", "--source", f"tum:{folder}", "--trajectory", traj,
                     "--lcm", f"file://{log}?mode=w", "--quiet"])
            self.assertEqual(r.returncode, 0, r.stderr)
            s = Session(log, "--groundtruth", os.path.join(folder, "groundtruth.txt"))
            want = read_tum(traj)
            info = log_messages(log, "info_t")[0]
            q = info.body_camera_orientation
            T_bc = (tuple(info.body_camera_translation), (q[1], q[2], q[3], q[0]))
        got = s.topic("/rgbdvo/pose")
        self.assertEqual(len(got), len(want))
        for i, (m, (_t_s, t, q)) in enumerate(zip(got, want)):
            assert_pose_close(self, *pose_tuple(m.pose), *body_from_camera(T_bc, (t, q)), f"fr1_desk_9f frame {i}")
        self.assertIn("groundtruth=aligned", s.stdout)
        gt = s.topic("/rgbdvo/groundtruth")[-1].poses
        self.assertGreater(len(gt), 0)
        # Aligned at the first common stamp: the ground truth starts where the estimate starts.
        first = pose_tuple(gt[0])[0]
        est0 = pose_tuple(got[0].pose)[0]
        self.assertLess(sum((a - b) ** 2 for a, b in zip(first, est0)) ** 0.5, 0.02)


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--client":
        sys.exit(client_main(*sys.argv[2:]))
    ap = argparse.ArgumentParser()
    ap.add_argument("--rgbdvo", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--data", default="")
    ARGS, rest = ap.parse_known_args()
    need_modules("lcm", "foxglove", "websockets", "google.protobuf")
    sys.path.insert(0, os.path.abspath(ARGS.types))
    import test_lcm2mcap
    test_lcm2mcap.ARGS = ARGS  # data_root() reads --data from there
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
