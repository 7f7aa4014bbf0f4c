#!/usr/bin/env python3
"""Example reader of an rgbdvo MCAP file (tools/lcm2mcap.py), in the manner of tools/listen.py.

    build/pyenv/bin/python tools/mcap_listen.py /tmp/run.mcap
    build/pyenv/bin/python tools/mcap_listen.py /tmp/run.mcap --tum /tmp/camera.txt   # TUM trajectory back

Decodes with mcap's reader and mcap-ros2-support's CDR decoder (the schemas come from the file itself, no ROS install
needed). Prints one line per second of message time (latest pose, frame status, keyframes,
latest tuning event) and, at the end, one `summary:` line of key=value pairs. --tum writes the
camera trajectory (T_world_cam, what `rgbdvo run --trajectory` writes) recovered from the body
poses with /tf_static's base_link -> camera transform.
"""
import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from lcm2mcap import compose, inverse  # noqa: E402


def stamp_us(h):
    return h.stamp.sec * 1000000 + h.stamp.nanosec // 1000


def pose_tq(p):
    return ((p.position.x, p.position.y, p.position.z),
            (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mcap", help="MCAP file written by tools/lcm2mcap.py")
    ap.add_argument("--tum", help="write the camera trajectory (TUM format) here")
    ap.add_argument("--quiet", action="store_true", help="only the summary line")
    args = ap.parse_args()
    prog = "mcap_listen.py"
    try:
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        sys.exit(f"{prog}: mcap-ros2-support is missing: pip install mcap mcap-ros2-support (in a venv)")
    if not os.path.isfile(args.mcap):
        sys.exit(f"{prog}: {args.mcap}: not a file (expected an MCAP file)")

    n = {"odometry": 0, "pose": 0, "tf": 0, "tf_static": 0, "status": 0, "tuning": 0}
    keyframes = failed = 0
    first_seq = -1
    odo = status = tuning = None
    T_body_camera = None
    traj = []  # (utime, T_odom_base_link)
    last_print = None
    try:
        f = open(args.mcap, "rb")
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages():
            topic = channel.topic
            if topic == "/rgbdvo/odometry":
                n["odometry"] += 1
                odo = msg
                traj.append((stamp_us(msg.header), pose_tq(msg.pose.pose)))
            elif topic == "/rgbdvo/pose":
                n["pose"] += 1
            elif topic == "/tf":
                n["tf"] += 1
            elif topic == "/tf_static":
                n["tf_static"] += 1
                for t in msg.transforms:
                    if t.header.frame_id == "base_link" and t.child_frame_id == "camera":
                        tr, r = t.transform.translation, t.transform.rotation
                        T_body_camera = ((tr.x, tr.y, tr.z), (r.x, r.y, r.z, r.w))
            elif topic == "/rgbdvo/status":
                n["status"] += 1
                status = msg
                if first_seq < 0:
                    first_seq = msg.seq
                keyframes += bool(msg.is_keyframe)
                failed += msg.status not in (0, 1)
            elif topic == "/rgbdvo/tuning":
                n["tuning"] += 1
                tuning = msg
            if odo is not None and not args.quiet:
                t = stamp_us(odo.header)
                if last_print is None or t - last_print >= 1000000:
                    last_print = t
                    p = odo.pose.pose.position
                    line = f"[{t / 1e6:.3f}] xyz ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) m"
                    if status is not None:
                        line += (f" | seq {status.seq} {status.status_name} survivors {status.n_loop2}"
                                 f" keypoints {status.n_detected} keyframes {keyframes}")
                    line += " | tuning " + (f"{tuning.kind_name} job {tuning.job_id}" if tuning else "none")
                    print(line, flush=True)
    except Exception as e:  # the reader raises several types for a damaged file
        sys.exit(f"{prog}: {args.mcap}: cannot read as MCAP ({type(e).__name__}: {e})")

    if args.tum:
        if T_body_camera is None:
            sys.exit(f"{prog}: {args.mcap}: no base_link -> camera in /tf_static: cannot recover the camera trajectory")
        inv = inverse(T_body_camera)
        with open(args.tum, "w") as f:
            for u, T in traj:
                t, q = compose(compose(inv, T), T_body_camera)
                f.write(f"{u / 1e6:.6f} {t[0]:.9g} {t[1]:.9g} {t[2]:.9g} {q[0]:.9g} {q[1]:.9g} {q[2]:.9g} {q[3]:.9g}\n")
    last = odo.pose.pose.position if odo is not None else None
    print("summary: " + " ".join(f"{k}={v}" for k, v in n.items()) +
          f" keyframes={keyframes} failed={failed} first_seq={first_seq}"
          f" last_seq={status.seq if status is not None else -1}"
          f" last_pos={f'{last.x:.6f},{last.y:.6f},{last.z:.6f}' if last else 'none'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
