#!/usr/bin/env python3
"""Foxglove live view of an rgbdvo run: its LCM messages on a Foxglove WebSocket server (foxglove-sdk).

Open ws://127.0.0.1:8765 in the Foxglove app or web app (Open connection, Foxglove WebSocket).

    build/pyenv/bin/python tools/foxglove_bridge.py --groundtruth DIR/groundtruth.txt &   # before the run
    rgbdvo run --source tum:DIR --lcm 'udpm://239.255.76.67:7667?ttl=0'
    build/pyenv/bin/python tools/foxglove_bridge.py --lcm 'file:///tmp/run.lcmlog?mode=r'   # a log, at its speed

Topics (frames odom, base_link, camera as in tools/lcm2mcap.py):

  /tf                  foxglove.FrameTransforms  odom -> base_link (pose_t's body pose) and
                                                 base_link -> camera (info_t's T_body_camera), every frame
  /rgbdvo/pose         foxglove.PoseInFrame      the body pose, frame odom
  /rgbdvo/camera_pose  foxglove.PoseInFrame      the camera pose T_odom_body * T_body_camera, frame odom
  /rgbdvo/trajectory   foxglove.PosesInFrame     every body pose so far (sent every --trajectory-period
                                                 seconds of the stream's stamps and at the end)
  /rgbdvo/groundtruth  foxglove.PosesInFrame     --groundtruth (TUM camera poses) aligned and moved to the
                                                 body frame as tools/live_view.py does, up to the current stamp
  /rgbdvo/keyframes    foxglove.PosesInFrame     the keyframes' body poses
  /rgbdvo/status       JSON                      per frame: odometry_t's seq, status, keyframe flag, keypoint
                                                 counts, times, plus frames/keyframes/failed so far (plottable)
  /rgbdvo/tuning       JSON                      the on-line tuner's events (tuning_event_t), parameters named
  /rgbdvo/log          foxglove.Log              the run's start (info_t), failed frames, tuning events
  /rgbdvo/info         JSON                      info_t, once (sent at a run's start: start the bridge first)

Message log times are the messages' utime (the source's clock). rgbdvo's messages carry no image,
so no current frame is shown. The runtime never waits for the bridge or a viewer: LCM publishes
without acknowledgement, and the server keeps at most --backlog messages per client, dropping
the oldest for a slow one. --wait-client (file:// logs only) replays the log once a client has
subscribed, so that a viewer sees it from the start.
"""
import argparse
import json
import os
import signal
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from lcm2mcap import (BODY_FRAME, CAMERA_FRAME, KIND, ODOM_FRAME, STATUS, compose,  # noqa: E402
                      default_types_dir, decode, import_types, status_msg, tuning_msg)
from live_view import LiveModel, read_tum  # noqa: E402

PROG = "foxglove_bridge.py"

_INT, _NUM, _STR, _BOOL = ({"type": "integer"}, {"type": "number"}, {"type": "string"}, {"type": "boolean"})
_STAMP = {"type": "object", "properties": {"sec": _INT, "nanosec": _INT}}
_HEADER = {"type": "object", "properties": {"stamp": _STAMP, "frame_id": _STR}}
STATUS_SCHEMA = {
    "title": "rgbdvo.FrameStatus", "type": "object",
    "properties": {"header": _HEADER, "seq": _INT, "ref_seq": _INT, "status": _INT, "status_name": _STR,
                   "is_keyframe": _BOOL, "reference_reset": _BOOL, "n_detected": _INT, "n_with_depth": _INT,
                   "n_matched": _INT, "n_loop1": _INT, "n_loop2": _INT, "residual_rms_m": _NUM,
                   "t_total_ms": _NUM, "dropped_frames": _INT, "skipped_frames": _INT, "params_version": _INT,
                   "frames": _INT, "keyframes": _INT, "failed": _INT}}
_NUMS, _STRS = {"type": "array", "items": _NUM}, {"type": "array", "items": _STR}
TUNING_SCHEMA = {
    "title": "rgbdvo.TuningEvent", "type": "object",
    "properties": {"header": _HEADER, "kind": _INT, "kind_name": _STR, "job_id": _INT, "trigger_seq": _INT,
                   "window_first_seq": _INT, "window_last_seq": _INT, "evaluations": _INT, "duration_ms": _NUM,
                   "theta_names": _STRS, "theta_old": _NUMS, "theta_new": _NUMS, "extra_names": _STRS,
                   "extra_old": _NUMS, "extra_new": _NUMS, "fitness_before": _NUM, "fitness_after": _NUM,
                   "params_version": _INT, "message": _STR}}
INFO_SCHEMA = {
    "title": "rgbdvo.Info", "type": "object",
    "properties": {"utime": _INT, "version": _STR, "source": _STR, "params": _STR, "frames": _INT,
                   "body_camera_translation": _NUMS, "body_camera_orientation_wxyz": _NUMS}}


class BridgeModel(LiveModel):
    """live_view's model (pairing, ground-truth alignment, keyframes, counts) that also keeps the
    body orientations, for the pose messages."""

    def __init__(self, groundtruth=None):
        super().__init__(groundtruth)
        self.traj_poses = []  # [(utime, body pose (t, q))], in step with self.traj

    def _add_pose(self, utime, seq, T):
        super()._add_pose(utime, seq, T)
        self.traj_poses.append((utime, T))


class Bridge:
    """Turns decoded rgbdvo messages into Foxglove messages on the channels of one context."""

    def __init__(self, fg, model, context, trajectory_period_s):
        self.fg, self.m = fg, model
        self.period_us = int(trajectory_period_s * 1e6)
        self.last_traj_us = None
        self.keyframe_poses = []
        self.sent_traj = 0  # trajectory length at the last /rgbdvo/trajectory
        ch = fg.channels
        self.tf = ch.FrameTransformsChannel("/tf", context=context)
        self.pose = ch.PoseInFrameChannel("/rgbdvo/pose", context=context)
        self.camera_pose = ch.PoseInFrameChannel("/rgbdvo/camera_pose", context=context)
        self.trajectory = ch.PosesInFrameChannel("/rgbdvo/trajectory", context=context)
        self.groundtruth = ch.PosesInFrameChannel("/rgbdvo/groundtruth", context=context) if model.gt else None
        self.keyframes = ch.PosesInFrameChannel("/rgbdvo/keyframes", context=context)
        self.status = fg.Channel("/rgbdvo/status", schema=STATUS_SCHEMA, context=context)
        self.tuning = fg.Channel("/rgbdvo/tuning", schema=TUNING_SCHEMA, context=context)
        self.log = ch.LogChannel("/rgbdvo/log", context=context)
        self.info = fg.Channel("/rgbdvo/info", schema=INFO_SCHEMA, context=context)
        self.sent = {}

    def channels(self):
        return [c for c in (self.tf, self.pose, self.camera_pose, self.trajectory, self.groundtruth, self.keyframes,
                            self.status, self.tuning, self.log, self.info) if c is not None]

    # --- Foxglove messages -------------------------------------------------------------------
    def stamp(self, utime):
        utime = int(utime)
        return self.fg.messages.Timestamp(utime // 1000000, (utime % 1000000) * 1000)

    def fx_pose(self, T):
        M = self.fg.messages
        t, q = T
        return M.Pose(position=M.Vector3(x=t[0], y=t[1], z=t[2]), orientation=M.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))

    def fx_transform(self, utime, parent, child, T):
        M = self.fg.messages
        t, q = T
        return M.FrameTransform(timestamp=self.stamp(utime), parent_frame_id=parent, child_frame_id=child,
                                translation=M.Vector3(x=t[0], y=t[1], z=t[2]),
                                rotation=M.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))

    def poses_msg(self, utime, poses):
        return self.fg.messages.PosesInFrame(timestamp=self.stamp(utime), frame_id=ODOM_FRAME,
                                             poses=[self.fx_pose(T) for T in poses])

    def emit(self, channel, msg, utime):
        channel.log(msg, log_time=int(utime) * 1000)
        self.sent[channel.topic()] = self.sent.get(channel.topic(), 0) + 1

    def note(self, utime, level, text):
        M = self.fg.messages
        self.emit(self.log, M.Log(timestamp=self.stamp(utime), level=getattr(M.LogLevel, level), message=text,
                                  name="rgbdvo"), utime)

    # --- rgbdvo messages ---------------------------------------------------------------------
    def add(self, kind, m):
        n_traj = len(self.m.traj)
        self.m.add(kind, m)
        if kind == "info":
            self.emit(self.info, {"utime": int(m.utime), "version": m.version, "source": m.source, "params": m.params,
                                  "frames": m.frames, "body_camera_translation": list(m.body_camera_translation),
                                  "body_camera_orientation_wxyz": list(m.body_camera_orientation)}, m.utime)
            self.note(m.utime, "Info", f"rgbdvo {m.version} started: source {m.source}")
        elif kind == "odometry":
            o = m
            if len(self.m.traj) > n_traj:
                self.frame(o.utime, self.m.traj_poses[-1][1], o)
            msg = status_msg(o)
            msg.update(frames=len(self.m.traj), keyframes=len(self.m.keyframes), failed=len(self.m.failed))
            self.emit(self.status, msg, o.utime)
            if o.status not in (0, 1):
                self.note(o.utime, "Warning", f"frame {o.seq}: {STATUS.get(o.status, o.status)} "
                          f"({o.n_detected} keypoints, {o.n_with_depth} with depth, {o.n_loop2} survivors)")
        elif kind == "tuning":
            self.emit(self.tuning, tuning_msg(m), m.utime)
            self.note(m.utime, "Info", f"tuning {KIND.get(m.kind, m.kind)} job {m.job_id}: {m.message}")

    def frame(self, utime, T, odo):
        """The messages of one frame with a body pose T (odo: its odometry_t, or None)."""
        tfs = [self.fx_transform(utime, ODOM_FRAME, BODY_FRAME, T)]
        if self.m.T_bc is not None:
            tfs.append(self.fx_transform(utime, BODY_FRAME, CAMERA_FRAME, self.m.T_bc))
        self.emit(self.tf, self.fg.messages.FrameTransforms(transforms=tfs), utime)
        self.emit(self.pose, self.fg.messages.PoseInFrame(timestamp=self.stamp(utime), frame_id=ODOM_FRAME,
                                                          pose=self.fx_pose(T)), utime)
        if self.m.T_bc is not None:
            cam = compose(T, self.m.T_bc)
            self.emit(self.camera_pose, self.fg.messages.PoseInFrame(timestamp=self.stamp(utime), frame_id=ODOM_FRAME,
                                                                     pose=self.fx_pose(cam)), utime)
        if odo is not None and odo.is_keyframe:
            self.keyframe_poses.append(T)
            self.emit(self.keyframes, self.poses_msg(utime, self.keyframe_poses), utime)
        if self.last_traj_us is None or utime - self.last_traj_us >= self.period_us:
            self.send_trajectory(utime)

    def send_trajectory(self, utime):
        self.last_traj_us = utime
        self.sent_traj = len(self.m.traj_poses)
        self.emit(self.trajectory, self.poses_msg(utime, [T for _u, T in self.m.traj_poses]), utime)
        if self.groundtruth is not None and self.m.gt_body:
            self.emit(self.groundtruth, self.poses_msg(utime, [T for _s, T in self.m.gt_poses_drawn()]), utime)

    def finish(self):
        """Poses whose odometry_t never came, and the whole trajectory once more if it grew."""
        n = len(self.m.traj_poses)
        self.m.pending_flush()
        for utime, T in self.m.traj_poses[n:]:
            self.frame(utime, T, None)
        if self.m.traj_poses and self.sent_traj < len(self.m.traj_poses):
            self.send_trajectory(self.m.traj_poses[-1][0])


class Subscribed:
    """ServerListener: notes when clients subscribe (for --wait-client)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.last = None  # monotonic time of the latest subscription
        self.count = 0

    def on_subscribe(self, client, channel):
        with self.lock:
            self.last = time.monotonic()
            self.count += 1

    def on_unsubscribe(self, client, channel):
        return None

    def quiet_since(self):
        with self.lock:
            return None if self.last is None else time.monotonic() - self.last


def layout(fl):
    """The Foxglove layout of tools/foxglove_layout.json (foxglove.layouts as fl): the 3D scene in
    odom, the keypoint counts and frame time over time, the status and the log."""
    poses = fl.BaseRendererPosesTopicSettings
    scene = fl.ThreeDeePanel(title="rgbdvo: trajectory (odom)", config=fl.ThreeDeeConfig(
        follow_tf=ODOM_FRAME, fixed_frame=ODOM_FRAME, follow_mode="follow-none",
        layers={"grid": fl.BaseRendererGridLayerSettings(size=4, divisions=40)},
        topics={"/rgbdvo/trajectory": poses(visible=True, type="line", line_width=0.01, gradient=("#1f77b4", "#1f77b4")),
                "/rgbdvo/groundtruth": poses(visible=True, type="line", line_width=0.006, gradient=("#7f7f7f", "#7f7f7f")),
                "/rgbdvo/keyframes": poses(visible=True, type="axis", axis_scale=0.05),
                "/rgbdvo/camera_pose": fl.BaseRendererPoseTopicSettings(visible=True, type="axis", axis_scale=0.15),
                "/rgbdvo/pose": fl.BaseRendererPoseTopicSettings(visible=False)}))

    def series(field, label):
        return fl.PlotSeries(value=f"/rgbdvo/status.{field}", label=label, enabled=True)

    keypoints = fl.PlotPanel(title="keypoints per frame", config=fl.PlotConfig(
        paths=[series("n_detected", "detected"), series("n_with_depth", "with depth"), series("n_loop2", "survivors")],
        show_legend=True, x_axis_val="timestamp"))
    timing = fl.PlotPanel(title="frame time (ms) and keyframes", config=fl.PlotConfig(
        paths=[series("t_total_ms", "total ms"), series("keyframes", "keyframes"), series("failed", "failed")],
        show_legend=True, x_axis_val="timestamp"))
    status = fl.RawMessagesPanel(title="status", config=fl.RawMessagesConfig(topic_path="/rgbdvo/status"))
    log = fl.LogPanel(title="run, failures, tuning", config=fl.LogConfig(topic_to_render="/rgbdvo/log"))
    right = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(content=keypoints), fl.SplitItem(content=timing), fl.SplitItem(content=status),
        fl.SplitItem(content=log)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=scene), fl.SplitItem(proportion=2, content=right)]))


def write_layout(path):
    import foxglove.layouts
    with open(path, "w") as f:
        f.write(json.dumps(json.loads(layout(foxglove.layouts).to_json()), indent=1) + "\n")
    return 0


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lcm", default="udpm://239.255.76.67:7667?ttl=0",
                    help="LCM URL: udpm://ADDR:PORT?ttl=N, or file://LOG?mode=r (replayed at its speed; &speed=0: at once)")
    ap.add_argument("--host", default="127.0.0.1", help="address the WebSocket server binds to (default 127.0.0.1)")
    ap.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765; 0: any free port, printed)")
    ap.add_argument("--groundtruth", help="TUM trajectory of the camera (e.g. a TUM folder's groundtruth.txt)")
    ap.add_argument("--trajectory-period", type=float, default=0.2,
                    help="seconds of stream time between two /rgbdvo/trajectory messages (default 0.2)")
    ap.add_argument("--backlog", type=int, default=1024,
                    help="messages kept per client; the oldest is dropped for a slow client (default 1024)")
    ap.add_argument("--wait-client", type=float, default=0, metavar="S",
                    help="file:// logs: wait up to S seconds for a client to subscribe before replaying")
    ap.add_argument("--exit-at-end", action="store_true", help="exit when a replayed log ends (default: keep serving)")
    ap.add_argument("--count", type=int, default=0, help="stop after N odometry messages")
    ap.add_argument("--duration", type=float, default=0, help="stop after S seconds")
    ap.add_argument("--types", default=default_types_dir(), help="folder holding the lcm-gen --python package rgbdvo/")
    ap.add_argument("--write-layout", metavar="FILE", help="write the Foxglove layout (tools/foxglove_layout.json) and exit")
    args = ap.parse_args()
    if args.lcm.startswith("memq://"):
        ap.error("memq:// is in-process only; use udpm://... or file://LOG?mode=r")
    if args.trajectory_period < 0:
        ap.error(f"--trajectory-period {args.trajectory_period}: expected seconds >= 0")
    if args.wait_client and not args.lcm.startswith("file://"):
        ap.error("--wait-client is for file:// logs: a live run is not held back for a viewer")
    if not 0 <= args.port <= 65535:
        ap.error(f"--port {args.port}: expected 0..65535")
    return args


def wait_for_client(listener, timeout_s, stop):
    """Until a client subscribed and then 0.5 s passed without a new subscription (a client
    subscribes to its channels in one burst), or timeout_s."""
    t0 = time.monotonic()
    while not stop["signal"] and time.monotonic() - t0 < timeout_s:
        q = listener.quiet_since()
        if q is not None and q >= 0.5:
            return True
        time.sleep(0.05)
    return False


def main():
    args = parse_args()
    try:
        import foxglove
        import foxglove.channels  # noqa: F401
        import foxglove.messages  # noqa: F401
        import lcm
    except ImportError as e:
        sys.exit(f"{PROG}: {e.name} is missing: pip install 'lcm==1.5.*' 'foxglove-sdk==0.30.*' (bash tools/dev.sh "
                 "test makes build/pyenv with them)")
    if args.write_layout:
        return write_layout(args.write_layout)
    if args.lcm.startswith("file://"):
        log = args.lcm[len("file://"):].split("?", 1)[0]
        if "mode=w" not in args.lcm and not os.path.isfile(log):
            sys.exit(f"{PROG}: {log}: no such LCM log (expected file://LOG?mode=r)")
    types = import_types(args.types, PROG)
    model = BridgeModel(read_tum(args.groundtruth) if args.groundtruth else None)
    context = foxglove.Context()
    bridge = Bridge(foxglove, model, context, args.trajectory_period)
    listener = Subscribed()
    try:
        server = foxglove.start_server(name="rgbdvo", host=args.host, port=args.port, context=context,
                                       server_listener=listener, message_backlog_size=args.backlog)
    except Exception as e:  # the SDK raises its own error type for a port in use or a bad address
        sys.exit(f"{PROG}: cannot serve on {args.host}:{args.port} ({e})")
    try:
        lc = lcm.LCM(args.lcm)
    except (IOError, OSError, RuntimeError) as e:
        server.stop()
        sys.exit(f"{PROG}: {args.lcm}: cannot open the LCM URL ({e})")
    counts = {"undecodable": 0}

    def on_message(_ch, data):
        try:
            kind, m = decode(types, data)
        except ValueError:
            counts["undecodable"] += 1
            return
        bridge.add(kind, m)

    # LCM's default queue of 30 messages per subscription is about a second of a run.
    lc.subscribe(".*", on_message).set_queue_capacity(10000)
    stop = {"signal": False}

    def on_signal(_signo, _frame):
        stop["signal"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print(f"serving ws://{args.host}:{server.port} (Foxglove: open connection, Foxglove WebSocket); "
          f"listening on {args.lcm}", flush=True)
    if args.wait_client and not wait_for_client(listener, args.wait_client, stop):
        print(f"{PROG}: no client subscribed within {args.wait_client} s; replaying anyway", file=sys.stderr, flush=True)
    t0 = time.monotonic()
    ended = False
    while not stop["signal"]:
        try:
            lc.handle_timeout(100)
        except (IOError, OSError):
            ended = True  # a replayed log (file://...?mode=r) ended
            break
        if args.count and model.n["odometry"] >= args.count:
            break
        if args.duration and time.monotonic() - t0 >= args.duration:
            break
    bridge.finish()
    print(f"summary: frames={len(model.traj)} keyframes={len(model.keyframes)} failed={len(model.failed)} "
          f"tuning={len(model.tuning)} groundtruth={'aligned' if model.gt_body else 'none'} "
          f"end={'log' if ended else ('signal' if stop['signal'] else 'limit')} "
          "sent " + " ".join(f"{t}={n}" for t, n in sorted(bridge.sent.items())), flush=True)
    while ended and not args.exit_at_end and not stop["signal"]:
        time.sleep(0.2)  # the log ended: keep serving the last messages' state until interrupted
    server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
