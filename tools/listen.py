#!/usr/bin/env python3
"""Example Python listener for rgbdvo's LCM channels (the same output as `rgbdvo listen`).

Needs the PyPI LCM bindings and the Python types that the build generates with lcm-gen:

    python3 -m venv build/pyenv && build/pyenv/bin/pip install 'lcm==1.5.*'
    build/pyenv/bin/python tools/listen.py --lcm 'udpm://239.255.76.67:7667?ttl=0'
    build/pyenv/bin/python tools/listen.py --lcm 'file:///tmp/run.lcmlog?mode=r&speed=0'

The wheel carries its own liblcm; it is for Python only (the C++ build links Debian's).
Prints one line per second (latest pose, message rates, sequence gaps, latest tuning event)
and, at the end, one `summary:` line of key=value pairs.
"""
import argparse
import os
import signal
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def import_types(types_dir):
    sys.path.insert(0, types_dir)
    try:
        from rgbdvo import odometry_t, pose_t, tuning_event_t  # noqa: E402
    except ImportError as e:
        sys.exit(f"listen.py: cannot import the rgbdvo LCM types from {types_dir} ({e}); "
                 "build first (cmake --build build) or pass --types DIR")
    return pose_t, odometry_t, tuning_event_t


STATUS = {0: "SUCCESS", 1: "FIRST_FRAME", 2: "INSUFFICIENT_FEATURES", 3: "INSUFFICIENT_MATCHES",
          4: "RANSAC_FAILED", 5: "BAD_FRAME", 6: "REPEATED_FRAME"}
KIND = {0: "STARTED", 1: "NEW_BEST", 2: "FINISHED", 3: "ABORTED"}

# Earlier odometry_t versions: fingerprint, (fixed) size, and the bytes of the fields appended
# since (covariance_valid + covariance[36], then device_utime). Such a message is decoded as the
# current type with those fields zero, as the C++ listener does (lcm/wire_check.cpp).
ODOMETRY_EARLIER = [
    (bytes.fromhex("1b505cace1f67883"), 187, 1 + 36 * 8 + 8),  # before the covariance fields
    (bytes.fromhex("8c9ae8aee275d8c6"), 187 + 1 + 36 * 8, 8),  # before device_utime
]


def decode_odometry(odometry_t, data):
    for fingerprint, size, appended in ODOMETRY_EARLIER:
        if data[:8] == fingerprint and len(data) == size:
            data = odometry_t._get_packed_fingerprint() + data[8:] + bytes(appended)
            break
    return odometry_t.decode(data)


class Stats:
    def __init__(self):
        self.n_pose = self.n_odometry = self.n_tuning = 0
        self.decode_errors = 0
        self.first_seq = self.last_seq = None
        self.gaps = self.missing = self.out_of_order = 0
        self.pose = None
        self.odo = None
        self.tuning = None
        self.pose_utimes = set()
        self.unmatched_odometry = 0  # odometry messages with no pose of the same utime (so far)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lcm", default="udpm://239.255.76.67:7667?ttl=0",
                    help="LCM URL: udpm://ADDR:PORT?ttl=N or file://LOG?mode=r[&speed=0]")
    ap.add_argument("--channels", default="RGBDVO_POSE,RGBDVO_ODOMETRY,RGBDVO_TUNING",
                    help="pose,odometry,tuning channel names")
    ap.add_argument("--count", type=int, default=0, help="stop after N odometry messages")
    ap.add_argument("--duration", type=float, default=0, help="stop after S seconds")
    # The source tree's build folder, else an install's share/rgbdvo/python beside share/rgbdvo/tools.
    default_types = os.path.join(HERE, "..", "build", "lcm_gen", "python")
    if not os.path.isdir(default_types) and os.path.isdir(os.path.join(HERE, "..", "python", "rgbdvo")):
        default_types = os.path.join(HERE, "..", "python")
    ap.add_argument("--types", default=os.environ.get("RGBDVO_LCM_PYTHON_DIR", default_types),
                    help="folder holding the lcm-gen --python package rgbdvo/")
    ap.add_argument("--quiet", action="store_true", help="only the summary line")
    args = ap.parse_args()
    if args.lcm.startswith("memq://"):
        ap.error("memq:// is in-process only; use udpm://... or file://LOG?mode=r")
    names = args.channels.split(",")
    if len(names) != 3 or not all(names):
        ap.error(f"--channels '{args.channels}': expected POSE,ODOMETRY,TUNING")

    try:
        import lcm
    except ImportError:
        sys.exit("listen.py: the 'lcm' module is missing: pip install 'lcm==1.5.*' (in a venv)")
    pose_t, odometry_t, tuning_event_t = import_types(os.path.abspath(args.types))

    lc = lcm.LCM(args.lcm)
    st = Stats()

    def on_pose(_ch, data):
        try:
            m = pose_t.decode(data)
        except ValueError:
            st.decode_errors += 1
            return
        st.n_pose += 1
        st.pose = m
        st.pose_utimes.add(m.utime)

    def on_odometry(_ch, data):
        try:
            m = decode_odometry(odometry_t, data)
        except ValueError:
            st.decode_errors += 1
            return
        st.n_odometry += 1
        if st.last_seq is None:
            st.first_seq = m.seq
            st.last_seq = m.seq
        elif m.seq <= st.last_seq:
            st.out_of_order += 1
        else:
            if m.seq > st.last_seq + 1:
                st.gaps += 1
                st.missing += m.seq - st.last_seq - 1
            st.last_seq = m.seq
        if m.utime not in st.pose_utimes:
            st.unmatched_odometry += 1
        st.odo = m

    def on_tuning(_ch, data):
        try:
            m = tuning_event_t.decode(data)
        except ValueError:
            st.decode_errors += 1
            return
        st.n_tuning += 1
        st.tuning = m

    lc.subscribe("^" + names[0] + "$", on_pose)
    lc.subscribe("^" + names[1] + "$", on_odometry)
    lc.subscribe("^" + names[2] + "$", on_tuning)

    stop = {"signal": False}

    def on_signal(_signo, _frame):
        stop["signal"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    if not args.quiet:
        print(f"listening on {args.lcm} ({', '.join(names)})", flush=True)
    t0 = last = time.monotonic()
    prev_pose = prev_odo = 0
    end = "limit"
    while not stop["signal"]:
        try:
            lc.handle_timeout(100)
        except (IOError, OSError):
            end = "log"  # a replayed log (file://...?mode=r) ended
            break
        now = time.monotonic()
        if now - last >= 1.0 and not args.quiet:
            dt = now - last
            line = f"[{now - t0:6.1f} s] pose {(st.n_pose - prev_pose) / dt:.1f}/s"
            if st.pose is not None:
                line += " xyz ({:.3f}, {:.3f}, {:.3f}) m".format(*st.pose.pos)
            line += f" | odometry {(st.n_odometry - prev_odo) / dt:.1f}/s"
            if st.odo is not None:
                o = st.odo
                line += (f" seq {o.seq} {STATUS.get(o.status, o.status)} survivors {o.n_loop2}"
                         f" dropped {o.dropped_frames} skipped {o.skipped_frames} params v{o.params_version}")
                if o.covariance_valid:
                    sigma = (max(0.0, sum(o.covariance[i] for i in (0, 7, 14)) / 3)) ** 0.5
                    line += f" sigma {1e3 * sigma:.2f} mm"
            line += f" | gaps {st.gaps} ({st.missing} missing) | tuning "
            line += (f"{KIND.get(st.tuning.kind, st.tuning.kind)} job {st.tuning.job_id}" if st.tuning else "none")
            print(line, flush=True)
            prev_pose, prev_odo, last = st.n_pose, st.n_odometry, now
        if args.count and st.n_odometry >= args.count:
            break
        if args.duration and now - t0 >= args.duration:
            break
    if stop["signal"]:
        end = "signal"
    print(f"summary: pose={st.n_pose} odometry={st.n_odometry} tuning={st.n_tuning} "
          f"first_seq={-1 if st.first_seq is None else st.first_seq} "
          f"last_seq={-1 if st.last_seq is None else st.last_seq} gaps={st.gaps} missing={st.missing} "
          f"out_of_order={st.out_of_order} decode_errors={st.decode_errors} "
          f"unmatched_odometry={st.unmatched_odometry} "
          f"last_pos={','.join(f'{v:.6f}' for v in st.pose.pos) if st.pose else 'none'} end={end}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
