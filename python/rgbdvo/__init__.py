"""rgbdvo: RGB-D visual odometry on numpy arrays.

    import rgbdvo
    src = rgbdvo.open_source("tum:/data/rgbd_dataset_freiburg1_xyz")
    vo = rgbdvo.Odometry(src.camera, rgbdvo.load_params("keyframe"))
    for frame in src:
        r = vo.process(frame)              # or vo.process(rgb, depth, stamp) with numpy arrays
        print(r.stamp, r.status, r.inliers, r.pose[:3, 3])
    print(rgbdvo.ate("groundtruth.txt", vo.trajectory).rmse_m)

Colour is uint8 HxWx3 in RGB order; depth uint16 HxW in the camera's raw units (depth_scale per
metre, TUM: 5000) or float32 HxW in metres; poses are 4x4 camera-to-world (x right, y down,
z forward). Odometry.process releases the GIL, so several odometries run in parallel threads.
"""
import os

from ._rgbdvo import (  # noqa: F401
    AteResult,
    Camera,
    ConfigError,
    Frame,
    Odometry,
    Params,
    Result,
    RpeResult,
    Source,
    SourceError,
    Trajectory,
    __version__,
    ate,
    config_dir,
    default_params,
    load_params,
    open_source,
    rpe,
)


def tum_source(path, camera="", camera_file=None):
    """The frames of a TUM RGB-D folder (associations.txt or rgb.txt + depth.txt), as an iterator."""
    return open_source("tum:" + os.fspath(path), camera=camera, camera_file=camera_file)


def synth_source(scenario, frames=0, seed=0):
    """The frames of a synthetic scenario (rgbdvo synth --list), rendered on the fly, as an iterator."""
    return open_source("synth:" + scenario, frames=frames, seed=seed)


__all__ = [
    "AteResult", "Camera", "ConfigError", "Frame", "Odometry", "Params", "Result", "RpeResult", "Source",
    "SourceError", "Trajectory", "__version__", "ate", "config_dir", "default_params", "load_params",
    "open_source", "rpe", "synth_source", "tum_source",
]
