#!/usr/bin/env python3
"""Convert an rgbdvo LCM log into MCAP with ROS 2 message schemas (Foxglove, ros2 bag, evo read it).

    rgbdvo run --source tum:DIR --trajectory est.txt --lcm 'file:///tmp/run.lcmlog?mode=w'
    build/pyenv/bin/python tools/lcm2mcap.py /tmp/run.lcmlog /tmp/run.mcap

Needs the PyPI packages lcm, mcap and mcap-ros2-support (bash tools/dev.sh test puts them into
build/pyenv) and the Python LCM types that the build generates (build/lcm_gen/python, or --types).
Messages are recognised by their LCM type fingerprint, whatever the channel they came on.

Topics (schema encoding ros2msg, message encoding cdr):

  /rgbdvo/odometry  nav_msgs/msg/Odometry       frame odom, child base_link: the body pose of pose_t
                                                (T_local_body); twist in base_link by finite difference of
                                                consecutive poses (zero on the first); pose and twist
                                                covariances propagated from odometry_t's T_ref_cur
                                                covariance when the log carries one (FramePairer.
                                                covariances), else all zeros (ROS's "unknown")
  /rgbdvo/pose      geometry_msgs/msg/PoseStamped   the same body pose, frame odom
  /tf               tf2_msgs/msg/TFMessage      odom -> base_link, one per frame
  /tf_static        tf2_msgs/msg/TFMessage      base_link -> camera (info_t's T_body_camera), once
  /rgbdvo/status    rgbdvo_msgs/msg/FrameStatus per frame: seq, status, keyframe, keypoint counts, times
  /rgbdvo/tuning    rgbdvo_msgs/msg/TuningEvent the on-line tuner's events (tuning_event_t)

Header stamps are the messages' utime (the source's clock); MCAP log times are the same stamps
(--log-time lcm: the LCM log's receive times instead). info_t goes into the metadata record
`rgbdvo_info`. The camera trajectory (what --trajectory writes, T_world_cam) is
T_body_camera^-1 * T_odom_base_link * T_body_camera.
"""
import argparse
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

STATUS = {0: "SUCCESS", 1: "FIRST_FRAME", 2: "INSUFFICIENT_FEATURES", 3: "INSUFFICIENT_MATCHES",
          4: "RANSAC_FAILED", 5: "BAD_FRAME"}
KIND = {0: "STARTED", 1: "NEW_BEST", 2: "FINISHED", 3: "ABORTED"}
THETA_NAMES = ["d_e1_m", "gamma_o1", "d_e2_m", "gamma_o2", "tau_a"]
ODOM_FRAME, BODY_FRAME, CAMERA_FRAME = "odom", "base_link", "camera"

# --- ROS 2 message definitions (the .msg text of the ROS 2 packages, dependencies appended) ---
SEP = "\n" + "=" * 80 + "\n"
_TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"
_HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id"
_POINT = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z"
_VECTOR3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z"
_QUAT = "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1"
_POSE = "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation"
_TWIST = "MSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular"
_TRANSFORM = "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation"
_TF_STAMPED = ("MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
               "geometry_msgs/Transform transform")

MSGDEFS = {
    "nav_msgs/msg/Odometry": SEP.join([
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist",
        _HEADER, _TIME,
        "MSG: geometry_msgs/PoseWithCovariance\ngeometry_msgs/Pose pose\nfloat64[36] covariance",
        _POSE, _POINT, _QUAT,
        "MSG: geometry_msgs/TwistWithCovariance\ngeometry_msgs/Twist twist\nfloat64[36] covariance",
        _TWIST, _VECTOR3]),
    "geometry_msgs/msg/PoseStamped": SEP.join([
        "std_msgs/Header header\ngeometry_msgs/Pose pose", _HEADER, _TIME, _POSE, _POINT, _QUAT]),
    "tf2_msgs/msg/TFMessage": SEP.join([
        "geometry_msgs/TransformStamped[] transforms", _TF_STAMPED, _HEADER, _TIME, _TRANSFORM, _VECTOR3, _QUAT]),
    "rgbdvo_msgs/msg/FrameStatus": SEP.join([
        "# One processed frame of rgbdvo (odometry_t); status: 0 SUCCESS, 1 FIRST_FRAME,\n"
        "# 2 INSUFFICIENT_FEATURES, 3 INSUFFICIENT_MATCHES, 4 RANSAC_FAILED, 5 BAD_FRAME\n"
        "std_msgs/Header header\nint64 seq\nint64 ref_seq\nint8 status\nstring status_name\nbool is_keyframe\n"
        "bool reference_reset\nint32 n_detected\nint32 n_with_depth\nint32 n_matched\nint32 n_loop1\nint32 n_loop2\n"
        "float64 residual_rms_m\nfloat32 t_total_ms\nint64 dropped_frames\nint64 skipped_frames\nint32 params_version",
        _HEADER, _TIME]),
    "rgbdvo_msgs/msg/TuningEvent": SEP.join([
        "# An event of rgbdvo's on-line tuner (tuning_event_t); kind: 0 STARTED, 1 NEW_BEST, 2 FINISHED,\n"
        "# 3 ABORTED; theta in the order of theta_names\n"
        "std_msgs/Header header\nint8 kind\nstring kind_name\nint64 job_id\nint64 trigger_seq\n"
        "int64 window_first_seq\nint64 window_last_seq\nint32 evaluations\nfloat64 duration_ms\n"
        "string[] theta_names\nfloat64[] theta_old\nfloat64[] theta_new\nstring[] extra_names\nfloat64[] extra_old\n"
        "float64[] extra_new\nfloat64 fitness_before\nfloat64 fitness_after\nint32 params_version\nstring message",
        _HEADER, _TIME]),
}


# --- quaternions (x, y, z, w) and rigid transforms (t, q) ------------------------------------
def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def qconj(q):
    return (-q[0], -q[1], -q[2], q[3])


def qrot(q, v):
    x, y, z, _ = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), qconj(q))
    return (x, y, z)


def compose(a, b):
    """a * b for transforms (t, q)."""
    ta, qa = a
    tb, qb = b
    r = qrot(qa, tb)
    return ((ta[0] + r[0], ta[1] + r[1], ta[2] + r[2]), qmul(qa, qb))


def inverse(a):
    t, q = a
    qi = qconj(q)
    r = qrot(qi, t)
    return ((-r[0], -r[1], -r[2]), qi)


def qlog(q):
    """Rotation vector (axis * angle) of a unit quaternion."""
    x, y, z, w = q
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2 * x, 2 * y, 2 * z)
    a = 2 * math.atan2(s, w)
    return (x / s * a, y / s * a, z / s * a)


def wxyz_to_xyzw(q):
    return (q[1], q[2], q[3], q[0])


# --- 6x6 covariances (lists of rows), tangent [translation; rotation] --------------------------
def rotmat(q):
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def skew(v):
    return [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))] for i in range(len(a))]


def transpose(a):
    return [list(r) for r in zip(*a)]


def block6(a, b, c, d):
    """[[a, b], [c, d]] of 3x3 blocks."""
    return [a[i] + b[i] for i in range(3)] + [c[i] + d[i] for i in range(3)]


ZERO3 = [[0.0] * 3 for _ in range(3)]
EYE3 = [[float(i == j) for j in range(3)] for i in range(3)]
ZERO6 = [[0.0] * 6 for _ in range(6)]


def adjoint(T):
    """Ad_T = [[R, [t]x R], [0, R]]: a left perturbation [rho; phi] in T's child frame seen in its parent."""
    R = rotmat(T[1])
    return block6(R, matmul(skew(T[0]), R), ZERO3, R)


def sandwich(A, S):
    return matmul(matmul(A, S), transpose(A))


def madd(a, b):
    return [[x + y for x, y in zip(ra, rb)] for ra, rb in zip(a, b)]


def ros_pose_covariance(S, T):
    """A pose T's left-perturbation covariance S (rotation about the parent's origin) as ROS's
    PoseWithCovariance one: position error of the body's origin and rotation about the parent's
    axes, i.e. [rho - [p]x phi; phi] (first order)."""
    M = block6(EYE3, [[-v for v in r] for r in skew(T[0])], ZERO3, EYE3)
    return sandwich(M, S)


# --- LCM side --------------------------------------------------------------------------------
def default_types_dir():
    d = os.path.join(HERE, "..", "build", "lcm_gen", "python")
    if not os.path.isdir(d) and os.path.isdir(os.path.join(HERE, "..", "python", "rgbdvo")):
        d = os.path.join(HERE, "..", "python")
    return os.environ.get("RGBDVO_LCM_PYTHON_DIR", d)


def import_types(types_dir, prog):
    """The lcm-gen Python types, as a fingerprint -> (name, class) table."""
    sys.path.insert(0, os.path.abspath(types_dir))
    try:
        from rgbdvo import info_t, odometry_t, pose_t, tuning_event_t  # noqa: E402
    except ImportError as e:
        sys.exit(f"{prog}: cannot import the rgbdvo LCM types from {types_dir} ({e}); "
                 "build first (cmake --build build) or pass --types DIR")
    return {c._get_packed_fingerprint(): (n, c) for n, c in
            (("pose", pose_t), ("odometry", odometry_t), ("tuning", tuning_event_t), ("info", info_t))}


def decode(types, data):
    """(kind, message) of an LCM payload, or (None, None) for a type that is not rgbdvo's."""
    entry = types.get(bytes(data[:8]))
    if entry is None:
        return None, None
    return entry[0], entry[1].decode(data)


def stamp(utime):
    utime = int(utime)
    return {"sec": utime // 1000000, "nanosec": (utime % 1000000) * 1000}


def header(utime, frame):
    return {"stamp": stamp(utime), "frame_id": frame}


def body_pose(pose):
    """(t, q xyzw) of a pose_t."""
    return (tuple(pose.pos), wxyz_to_xyzw(pose.orientation))


def info_transform(info):
    return (tuple(info.body_camera_translation), wxyz_to_xyzw(info.body_camera_orientation))


def pose_msg(T):
    t, q = T
    return {"position": {"x": t[0], "y": t[1], "z": t[2]},
            "orientation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}}


def transform_msg(utime, parent, child, T):
    t, q = T
    return {"header": header(utime, parent), "child_frame_id": child,
            "transform": {"translation": {"x": t[0], "y": t[1], "z": t[2]},
                          "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}}}


COVARIANCE_FIELDS = ("covariance", "cov_ref_cur")


def odometry_covariance(odo):
    """The 6x6 covariance of T_ref_cur an odometry_t carries, else None. Expected (the C++ result's
    FrameResult::cov_ref_cur, moved to the body frame like odometry_t's translation/orientation):
    36 values row-major, left perturbation [translation (m); rotation (rad)] in the reference's
    body frame; a `covariance_valid` (or `cov_valid`) flag, when the type has one, says whether
    it is set (else: set when non-zero). Older logs' odometry_t has no such field."""
    if odo is None:
        return None
    c = None
    for name in COVARIANCE_FIELDS:
        c = getattr(odo, name, None)
        if c is not None:
            break
    if c is None or len(c) != 36:
        return None
    valid = getattr(odo, "covariance_valid", getattr(odo, "cov_valid", None))
    if valid is not None and not valid:
        return None
    c = [float(v) for v in c]
    if valid is None and not any(c):
        return None
    return [c[6 * i:6 * i + 6] for i in range(6)]


def status_msg(o):
    return {"header": header(o.utime, BODY_FRAME), "seq": o.seq, "ref_seq": o.ref_seq, "status": o.status,
            "status_name": STATUS.get(o.status, str(o.status)), "is_keyframe": bool(o.is_keyframe),
            "reference_reset": bool(o.reference_reset), "n_detected": o.n_detected,
            "n_with_depth": o.n_with_depth, "n_matched": o.n_matched, "n_loop1": o.n_loop1,
            "n_loop2": o.n_loop2, "residual_rms_m": o.residual_rms_m, "t_total_ms": o.t_total_ms,
            "dropped_frames": o.dropped_frames, "skipped_frames": o.skipped_frames,
            "params_version": o.params_version}


def tuning_msg(t):
    return {"header": header(t.utime, ""), "kind": t.kind, "kind_name": KIND.get(t.kind, str(t.kind)),
            "job_id": t.job_id, "trigger_seq": t.trigger_seq, "window_first_seq": t.window_first_seq,
            "window_last_seq": t.window_last_seq, "evaluations": t.evaluations, "duration_ms": t.duration_ms,
            "theta_names": THETA_NAMES, "theta_old": list(t.theta_old), "theta_new": list(t.theta_new),
            "extra_names": list(t.extra_names), "extra_old": list(t.extra_old), "extra_new": list(t.extra_new),
            "fitness_before": t.fitness_before, "fitness_after": t.fitness_after,
            "params_version": t.params_version, "message": t.message}


class FramePairer:
    """Pairs each frame's pose_t with its odometry_t (same utime; either may come first) and
    turns the pair into the per-frame messages. Keeps the previous pose for the twist."""

    def __init__(self):
        self.poses = {}
        self.odos = {}
        self.prev = None  # (utime, T) of the previous frame's body pose
        # Covariance propagation: seq -> (T_odom_body, pose covariance or None, ref_seq, relative
        # covariance or None) of the previous frame and of every keyframe (the references).
        self.frames = {}
        self.prev_seq = None

    def add(self, kind, m):
        """Returns a list of (utime, pose_t, odometry_t or None) complete frames."""
        if kind == "pose":
            o = self.odos.pop(m.utime, None)
            if o is not None:
                return [(m.utime, m, o)]
            self.poses[m.utime] = m
        elif kind == "odometry":
            p = self.poses.pop(m.utime, None)
            if p is not None:
                return [(m.utime, p, m)]
            self.odos[m.utime] = m
        return []

    def flush(self):
        """Poses whose odometry_t never came (lost or filtered): emitted without status."""
        out = [(u, p, None) for u, p in sorted(self.poses.items())]
        self.poses.clear()
        return out

    def frame_messages(self, utime, pose, odo):
        """{topic: ros message dict} of one frame."""
        T = body_pose(pose)
        linear, angular = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        if self.prev is not None and utime > self.prev[0]:
            dt = (utime - self.prev[0]) * 1e-6
            d = compose(inverse(self.prev[1]), T)  # previous body -> current body
            linear = tuple(v / dt for v in d[0])
            angular = tuple(v / dt for v in qlog(d[1]))
        dt = (utime - self.prev[0]) * 1e-6 if self.prev is not None else 0.0
        prev_T = self.prev[1] if self.prev is not None else None
        self.prev = (utime, T)
        pose_cov, twist_cov = self.covariances(odo, T, prev_T, dt)
        out = {
            "/rgbdvo/odometry": {
                "header": header(utime, ODOM_FRAME), "child_frame_id": BODY_FRAME,
                "pose": {"pose": pose_msg(T), "covariance": flat(pose_cov)},
                "twist": {"twist": {"linear": dict(zip("xyz", linear)), "angular": dict(zip("xyz", angular))},
                          "covariance": flat(twist_cov)}},
            "/rgbdvo/pose": {"header": header(utime, ODOM_FRAME), "pose": pose_msg(T)},
            "/tf": {"transforms": [transform_msg(utime, ODOM_FRAME, BODY_FRAME, T)]},
        }
        if odo is not None:
            out["/rgbdvo/status"] = status_msg(odo)
        return out


    def covariances(self, odo, T, prev_T, dt):
        """(pose, twist) covariances in ROS's conventions, None where unknown (written as zeros).

        Pose (left perturbation in odom, first order): S_cur = S_ref + Ad(T_odom_ref) C Ad^T, C the
        frame's T_ref_cur covariance, S_ref the reference frame's (zero for the first frame: it
        defines odom). Twist (the finite difference d = T_prev^-1 T_cur over dt): the covariance of
        d's left perturbation in prev's frame over dt^2: C when the reference is the previous frame,
        Ad(T_prev_ref) (C + C_prev) Ad^T when both share a keyframe, else from the two pose
        covariances (their correlation ignored)."""
        if odo is None:
            return None, None
        seq, ref = odo.seq, odo.ref_seq
        C = odometry_covariance(odo)
        S = None
        if odo.status == 1:  # FIRST_FRAME: the initial pose, the origin of odom, exact
            S = ZERO6
        elif C is not None and ref in self.frames and self.frames[ref][1] is not None:
            T_ref = self.frames[ref][0]
            S = madd(self.frames[ref][1], sandwich(adjoint(T_ref), C))
        twist = None
        prev = self.frames.get(self.prev_seq) if self.prev_seq is not None else None
        if C is not None and prev is not None and dt > 0:
            if ref == self.prev_seq:
                eta = C
            elif ref == prev[2] and prev[3] is not None and ref in self.frames:
                T_prev_ref = compose(inverse(prev[0]), self.frames[ref][0])
                eta = sandwich(adjoint(T_prev_ref), madd(C, prev[3]))
            elif S is not None and prev[1] is not None:
                eta = sandwich(adjoint(inverse(prev[0])), madd(S, prev[1]))
            else:
                eta = None
            if eta is not None:
                d = compose(inverse(prev_T), T)
                twist = [[v / (dt * dt) for v in r] for r in ros_pose_covariance(eta, d)]
        # Keep the references (keyframes, the first frame) and the previous frame only.
        keep = {self.prev_seq} if self.prev_seq is not None else set()
        for k in [k for k in self.frames if k not in keep and not self.frames[k][4]]:
            del self.frames[k]
        self.frames[seq] = (T, S, ref, C, bool(odo.is_keyframe) or ref == seq)
        self.prev_seq = seq
        return (ros_pose_covariance(S, T) if S is not None else None), twist


def flat(M):
    """A 6x6 covariance as ROS's row-major float64[36]; None (unknown) as zeros, ROS's convention."""
    return [float(v) for r in M for v in r] if M is not None else [0.0] * 36


TOPIC_SCHEMA = {"/rgbdvo/odometry": "nav_msgs/msg/Odometry", "/rgbdvo/pose": "geometry_msgs/msg/PoseStamped",
                "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
                "/rgbdvo/status": "rgbdvo_msgs/msg/FrameStatus", "/rgbdvo/tuning": "rgbdvo_msgs/msg/TuningEvent"}


def convert(log_path, out_path, types, log_time="stamp", prog="lcm2mcap.py"):
    """Returns {topic: messages written}."""
    import lcm
    from mcap_ros2.writer import Writer

    try:
        log = lcm.EventLog(log_path, "r")
    except (IOError, OSError) as e:
        raise SystemExit(f"{prog}: {log_path}: cannot open as an LCM log ({e})")
    counts = {t: 0 for t in TOPIC_SCHEMA}
    skipped = {"foreign": 0, "undecodable": 0}
    with open(out_path, "wb") as f:
        w = Writer(f)
        schemas = {}

        def write(topic, msg, utime, recv_us):
            name = TOPIC_SCHEMA[topic]
            if name not in schemas:
                schemas[name] = w.register_msgdef(name, MSGDEFS[name])
            t_ns = int(utime) * 1000 if log_time == "stamp" else int(recv_us) * 1000
            w.write_message(topic, schemas[name], msg, log_time=t_ns, publish_time=t_ns, sequence=counts[topic])
            counts[topic] += 1

        pairer = FramePairer()
        info = None
        static_done = False
        for ev in log:
            try:
                kind, m = decode(types, ev.data)
            except ValueError:
                skipped["undecodable"] += 1
                continue
            if kind is None:
                skipped["foreign"] += 1
                continue
            if kind == "info":
                if info is None:
                    info = m
                    w.add_metadata("rgbdvo_info", {
                        "version": m.version, "source": m.source, "params": m.params, "frames": m.frames,
                        "channel": ev.channel,
                        "T_body_camera": " ".join(f"{v:.9g}" for v in (*m.body_camera_translation,
                                                                     *m.body_camera_orientation)) + " (t xyz, q wxyz)",
                        "covariance": "from odometry_t's T_ref_cur covariance when present, else zeros (unknown)",
                        "twist": "base_link frame, finite difference of consecutive poses; zero on the first"})
                continue
            if kind == "tuning":
                write("/rgbdvo/tuning", tuning_msg(m), m.utime, ev.timestamp)
                continue
            for utime, pose, odo in pairer.add(kind, m):
                if not static_done and info is not None:
                    write("/tf_static", {"transforms": [transform_msg(utime, BODY_FRAME, CAMERA_FRAME,
                                                                      info_transform(info))]}, utime, ev.timestamp)
                    static_done = True
                for topic, msg in pairer.frame_messages(utime, pose, odo).items():
                    write(topic, msg, utime, ev.timestamp)
        for utime, pose, odo in pairer.flush():
            for topic, msg in pairer.frame_messages(utime, pose, odo).items():
                write(topic, msg, utime, 0 if log_time == "stamp" else utime)
        w.finish()
    log.close()
    if info is None and any(counts.values()):
        print(f"{prog}: warning: {log_path} has no info_t: no /tf_static and no rgbdvo_info metadata", file=sys.stderr)
    if skipped["foreign"] or skipped["undecodable"]:
        print(f"{prog}: skipped {skipped['foreign']} messages of other types, {skipped['undecodable']} undecodable",
              file=sys.stderr)
    return counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("log", help="LCM log file (rgbdvo run --lcm 'file://LOG?mode=w', or lcm-logger)")
    ap.add_argument("out", help="MCAP file to write")
    ap.add_argument("--types", default=default_types_dir(), help="folder holding the lcm-gen --python package rgbdvo/")
    ap.add_argument("--log-time", choices=["stamp", "lcm"], default="stamp",
                    help="MCAP log times: the messages' utime (default) or the LCM log's receive times")
    args = ap.parse_args()
    prog = "lcm2mcap.py"
    if not os.path.isfile(args.log):
        sys.exit(f"{prog}: {args.log}: not a file (expected an LCM log)")
    try:
        import lcm  # noqa: F401
        import mcap_ros2.writer  # noqa: F401
    except ImportError as e:
        sys.exit(f"{prog}: {e.name} is missing: pip install 'lcm==1.5.*' mcap mcap-ros2-support (bash tools/dev.sh test "
                 "makes build/pyenv with them)")
    types = import_types(args.types, prog)
    counts = convert(args.log, args.out, types, args.log_time, prog)
    if not any(counts.values()):
        os.remove(args.out)
        sys.exit(f"{prog}: {args.log}: no rgbdvo messages (expected an LCM log of rgbdvo run --lcm); nothing written")
    print(f"{args.out}: " + " ".join(f"{t}={n}" for t, n in counts.items() if n))
    return 0


if __name__ == "__main__":
    sys.exit(main())
