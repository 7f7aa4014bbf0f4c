"""import rgbdvo: the bindings against the `rgbdvo` executable and the C++ defaults.

Run by ctest (python/CMakeLists.txt) with PYTHONPATH at the build's python/ folder and
$RGBDVO_BIN the rgbdvo executable of the same build. Real data: $RGBDVO_DATA, else
../shared/data beside the source tree; the tests that need it skip when it is absent.
"""
import os
import pathlib
import re
import subprocess
import threading

import numpy as np
import pytest

import rgbdvo

HERE = pathlib.Path(__file__).resolve().parent
DATA = pathlib.Path(os.environ.get("RGBDVO_DATA") or HERE.parents[2] / "shared" / "data")
FR1_XYZ = DATA / "tum_fr1_xyz"
BIN = os.environ.get("RGBDVO_BIN", str(HERE.parents[1] / "build" / "bin" / "rgbdvo"))

need_fr1_xyz = pytest.mark.skipif(not (FR1_XYZ / "rgb.txt").is_file(), reason=f"no TUM fr1_xyz subset at {FR1_XYZ}")


def tum_lines(path):
    return [l for l in pathlib.Path(path).read_text().splitlines() if l and not l.startswith("#")]


@need_fr1_xyz
def test_fr1_xyz_trajectory_is_rgbdvo_runs_bit_for_bit(tmp_path):
    # rgbdvo run hands keyframe jobs to a second core; Odometry.process here runs them inline.
    out = tmp_path / "run.txt"
    summary = subprocess.run([BIN, "run", "--source", f"tum:{FR1_XYZ}", "--trajectory", str(out), "--log-level", "warn"],
                             check=True, capture_output=True, text=True).stdout
    assert re.search(r"keyframes:\s+[1-9]\d* prepared on the second core", summary), summary
    expected = tum_lines(out)
    src = rgbdvo.tum_source(FR1_XYZ)
    vo = rgbdvo.Odometry(src.camera)
    keyframes = 0
    for frame in src:
        r = vo.process(frame)
        keyframes += r.is_keyframe
    assert len(expected) == len(src) == len(vo.trajectory) == 144
    assert keyframes > 1  # the keyframe path (and its deferred jobs) was exercised
    assert vo.trajectory.tum_lines() == expected
    # The same file, written the way `rgbdvo run` writes it.
    vo.trajectory.write_tum(tmp_path / "py.txt")
    assert (tmp_path / "py.txt").read_bytes() == out.read_bytes()


@need_fr1_xyz
def test_numpy_frames_give_the_source_frames_poses_exactly():
    # rgb as HxWx3 RGB uint8, depth as uint16 and as float32 metres, stamps in seconds.
    src = rgbdvo.tum_source(FR1_XYZ)
    frames = [f for _, f in zip(range(12), src)]
    cam = src.camera
    a, b, c = rgbdvo.Odometry(cam), rgbdvo.Odometry(cam), rgbdvo.Odometry(cam)
    for f in frames:
        rgb, depth = f.rgb, f.depth
        assert rgb.dtype == np.uint8 and rgb.shape == (480, 640, 3)
        assert depth.dtype == np.uint16 and depth.shape == (480, 640)
        ra = a.process(f)
        rb = b.process(rgb, depth, f.stamp, f.depth_stamp)
        rc = c.process(rgb, depth.astype(np.float32) / np.float32(cam.depth_scale), f.stamp, f.depth_stamp)
        assert ra.status == rb.status == rc.status
        assert (ra.detected, ra.with_depth, ra.matched, ra.inliers) == (rb.detected, rb.with_depth, rb.matched, rb.inliers)
        assert np.array_equal(ra.pose, rb.pose)
        assert np.array_equal(ra.pose, rc.pose)
        assert ra.pose.shape == (4, 4) and ra.stamp == f.stamp
    assert a.trajectory.tum_lines() == b.trajectory.tum_lines()
    assert frames[-1].seq == 11 and ra.status == "SUCCESS" and ra.inliers > 50


@need_fr1_xyz
def test_ate_and_rpe_are_rgbdvo_evals(tmp_path):
    out = tmp_path / "run.txt"
    subprocess.run([BIN, "run", "--source", f"tum:{FR1_XYZ}", "--frames", "30", "--trajectory", str(out), "--log-level", "warn"],
                   check=True, stdout=subprocess.DEVNULL)
    gt = FR1_XYZ / "groundtruth.txt"
    j = subprocess.run([BIN, "eval", "--json", "--gt", str(gt), "--est", str(out)], check=True, capture_output=True, text=True).stdout
    import json
    e = json.loads(j)
    a = rgbdvo.ate(str(gt), str(out))
    r = rgbdvo.rpe(rgbdvo.Trajectory.read_tum(str(gt)), rgbdvo.Trajectory.read_tum(str(out)))
    assert a.matched == e["matched_poses"] == 30
    assert f"{a.rmse_m:.9g}" == f"{e['ate_rmse_m']:.9g}"
    assert f"{r.trans_rmse_m:.9g}" == f"{e['rpe_trans_rmse_m']:.9g}"
    assert r.pairs == e["rpe_pairs"]


def test_synthetic_source_iterates_and_the_odometry_follows_it():
    src = rgbdvo.synth_source("textured", frames=6)
    assert len(src) == 6
    vo = rgbdvo.Odometry(src.camera, rgbdvo.load_params("keyframe"))
    statuses = [vo.process(f).status for f in src]
    assert statuses[0] == "FIRST_FRAME" and statuses[1:] == ["SUCCESS"] * 5
    assert len(vo.trajectory) == 6 and vo.trajectory.poses.shape == (6, 4, 4)
    assert src.skipped == 0


def test_cameras_params_and_bad_input_raise_with_a_message(tmp_path):
    assert "ros_default" in rgbdvo.Camera.presets()
    c = rgbdvo.Camera.preset("tum_fr1")
    assert c.fx == 517.3 and c.width == 640
    y = tmp_path / "cam.yaml"
    y.write_text("preset: tum_fr1\nfx: 500\nfy: 500\n")
    assert rgbdvo.Camera.from_yaml(str(y)).fx == 500
    with pytest.raises(ValueError, match="camera preset 'nope'"):
        rgbdvo.Camera.preset("nope")
    p = rgbdvo.load_params("op2")
    assert p.method_name == "paper"
    d = rgbdvo.default_params()
    assert d.method_name == "keyframe" and d.to_dict() == rgbdvo.load_params("keyframe").to_dict()
    with pytest.raises(ValueError, match="gamma_o1"):
        p.gamma_o1 = 3.0
    with pytest.raises(ValueError, match="parameters"):
        rgbdvo.load_params(str(tmp_path / "missing.yaml"))
    vo = rgbdvo.Odometry(c)
    rgb = np.zeros((480, 640, 3), np.uint8)
    with pytest.raises(TypeError, match="depth: expected a uint16"):
        vo.process(rgb, np.zeros((480, 640), np.int32), 1.0)
    with pytest.raises(ValueError, match="rgb: expected shape HxWx3"):
        vo.process(np.zeros((480, 640), np.uint8), np.zeros((480, 640), np.uint16), 1.0)
    r = vo.process(rgb, np.zeros((240, 320), np.uint16), 1.0)
    assert r.status == "BAD_FRAME" and "depth" in r.reason
    with pytest.raises(OSError, match="tum:"):
        rgbdvo.tum_source(tmp_path / "nothing")


def test_process_releases_the_gil():
    # Two threads, each with its own odometry: while one is inside process() the other runs
    # Python. The counter thread must advance during a process() call.
    src = rgbdvo.synth_source("textured", frames=3)
    frames = list(src)
    vo = rgbdvo.Odometry(src.camera)
    ticks = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1

    t = threading.Thread(target=count)
    t.start()
    try:
        before = ticks[0]
        for f in frames:
            vo.process(f)
        during = ticks[0] - before
    finally:
        stop.set()
        t.join()
    assert during > 1000


def test_the_stub_declares_every_public_name():
    import ast
    stub = ast.parse((HERE.parent / "rgbdvo" / "__init__.pyi").read_text())
    declared = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    declared |= {t.id for n in stub.body if isinstance(n, (ast.AnnAssign, ast.Assign))
                 for t in ([n.target] if isinstance(n, ast.AnnAssign) else n.targets) if isinstance(t, ast.Name)}
    assert set(rgbdvo.__all__) <= declared, set(rgbdvo.__all__) - declared
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    for cls in ("Result", "Camera", "AteResult", "RpeResult", "Frame"):
        stub_attrs = {s.target.id for s in classes[cls].body if isinstance(s, ast.AnnAssign)}
        real = {a for a in dir(getattr(rgbdvo, cls)) if not a.startswith("_")}
        assert stub_attrs <= real, (cls, stub_attrs - real)
        assert {a for a in real if not callable(getattr(getattr(rgbdvo, cls), a, None))} <= stub_attrs | {
            n.name for n in classes[cls].body if isinstance(n, ast.FunctionDef)}, cls
