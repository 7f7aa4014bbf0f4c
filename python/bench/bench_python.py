#!/usr/bin/env python3
"""Per-frame time of Odometry.process called from Python on numpy arrays vs the C++ call.

Both run the same frames (the first N of a TUM folder, loaded once) with the same camera and
parameters, a fresh odometry per repetition; the repetitions alternate (Python, C++, Python, ...)
so that load on the machine hits both alike. Prints the median per-frame time of each and the
ratio Python / C++.

    PYTHONPATH=build/python python3 python/bench/bench_python.py [--data DIR] [--frames N] [--reps R]
"""
import argparse
import os
import pathlib
import statistics
import sys
import time

import rgbdvo


def main():
    here = pathlib.Path(__file__).resolve().parent
    default = pathlib.Path(os.environ.get("RGBDVO_DATA") or here.parents[2] / "shared" / "data") / "tum_fr1_xyz"
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default), help="TUM folder (default: %(default)s)")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--params", default="keyframe")
    a = ap.parse_args()
    if not (pathlib.Path(a.data) / "rgb.txt").is_file():
        print(f"bench_python: no TUM folder at {a.data} (--data DIR)", file=sys.stderr)
        return 2
    src = rgbdvo.tum_source(a.data)
    frames = [f for _, f in zip(range(a.frames), src)]
    arrays = [(f.rgb, f.depth, f.stamp, f.depth_stamp) for f in frames]
    cam, params = src.camera, rgbdvo.load_params(a.params)

    py_s, cpp_s = [], []
    for _ in range(a.reps):
        vo = rgbdvo.Odometry(cam, params)
        t0 = time.perf_counter()
        for rgb, depth, stamp, depth_stamp in arrays:
            vo.process(rgb, depth, stamp, depth_stamp)
        py_s.append(time.perf_counter() - t0)
        cpp_s.append(rgbdvo._rgbdvo._cpp_process_seconds(cam, params, frames, 1)[0])
    n = len(frames)
    py_ms, cpp_ms = 1e3 * statistics.median(py_s) / n, 1e3 * statistics.median(cpp_s) / n
    print(f"frames {n} of {a.data}, params {a.params}, {a.reps} repetitions (median)")
    print(f"python  Odometry.process(rgb, depth, stamp) on numpy arrays: {py_ms:.3f} ms/frame")
    print(f"c++     Odometry::process(Frame):                            {cpp_ms:.3f} ms/frame")
    print(f"ratio   {py_ms / cpp_ms:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
