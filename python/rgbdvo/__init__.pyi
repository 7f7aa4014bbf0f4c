"""Typed stub of rgbdvo (the _rgbdvo extension re-exported by __init__.py)."""
import os
from typing import Iterator, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, os.PathLike]
Pose = npt.NDArray[np.float64]  # 4x4, camera to world

class ConfigError(ValueError): ...
class SourceError(OSError): ...

class Camera:
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    depth_scale: float
    """Raw depth units per metre (TUM: 5000)."""
    distortion: Tuple[float, float, float, float, float]
    rolling_shutter_ms: float
    def __init__(self, fx: float = 525.0, fy: float = 525.0, cx: float = 319.5, cy: float = 239.5, width: int = 640,
                 height: int = 480, depth_scale: float = 5000.0,
                 distortion: Sequence[float] = (0, 0, 0, 0, 0), rolling_shutter_ms: float = 15.0) -> None: ...
    @staticmethod
    def preset(name: str) -> Camera: ...
    @staticmethod
    def presets() -> list[str]: ...
    @staticmethod
    def from_yaml(path: PathLike) -> Camera: ...

class Params:
    """One attribute per row of rgbdvo's parameter table (Params.names()); setting checks the bounds."""
    method_name: str
    """"keyframe" or "paper"; setting it applies that method's defaults."""
    method: float
    d_e1_m: float
    gamma_o1: float
    d_e2_m: float
    gamma_o2: float
    tau_a: float
    seed: float
    def __init__(self) -> None: ...
    @staticmethod
    def names() -> list[str]: ...
    def to_dict(self) -> dict[str, float]: ...
    def validate(self) -> str: ...
    def __getattr__(self, name: str) -> float: ...
    def __setattr__(self, name: str, value: float) -> None: ...

def load_params(name_or_path: PathLike) -> Params:
    """keyframe, manual, op1, op2 or a YAML file, as `rgbdvo run --params`."""
def default_params() -> Params:
    """What `rgbdvo run` uses without --params."""
def config_dir() -> str: ...

class Frame:
    seq: int
    utime: int
    stamp: float
    depth_stamp: Optional[float]
    rgb: npt.NDArray[np.uint8]
    """HxWx3, RGB order (a copy)."""
    depth: npt.NDArray[np.uint16]
    """HxW raw units (a copy)."""
    source_name: str

class Source(Iterator[Frame]):
    camera: Camera
    skipped: int
    def __iter__(self) -> Source: ...
    def __next__(self) -> Frame: ...
    def __len__(self) -> int: ...
    def describe(self) -> str: ...

def open_source(spec: str, camera: str = "", camera_file: Optional[PathLike] = None, seed: int = 0, frames: int = 0) -> Source:
    """"tum:DIR", "synth:NAME" or "openni2:...", as `rgbdvo run --source`."""
def tum_source(path: PathLike, camera: str = "", camera_file: Optional[PathLike] = None) -> Source: ...
def synth_source(scenario: str, frames: int = 0, seed: int = 0) -> Source: ...

class Result:
    pose: Pose
    motion: Pose
    """The current frame into its reference's frame."""
    status: str
    """SUCCESS, FIRST_FRAME, INSUFFICIENT_FEATURES, INSUFFICIENT_MATCHES, RANSAC_FAILED or BAD_FRAME."""
    ok: bool
    reason: str
    seq: int
    stamp: float
    utime: int
    detected: int
    with_depth: int
    matched: int
    inliers: int
    is_keyframe: bool
    ref_seq: int
    residual_rms_m: float
    time_ms: float

class Odometry:
    camera: Camera
    params: Params
    pose: Pose
    trajectory: Trajectory
    def __init__(self, camera: Camera, params: Optional[Params] = None) -> None: ...
    @overload
    def process(self, rgb: npt.NDArray[np.uint8], depth: Union[npt.NDArray[np.uint16], npt.NDArray[np.float32]],
                stamp: float, depth_stamp: Optional[float] = None) -> Result:
        """rgb HxWx3 RGB; depth raw units (uint16) or metres (float32); stamps in seconds. Releases the GIL."""
    @overload
    def process(self, frame: Frame) -> Result: ...
    def reset(self) -> None: ...

class Trajectory:
    stamps: npt.NDArray[np.float64]
    poses: npt.NDArray[np.float64]
    """Nx4x4."""
    def __init__(self) -> None: ...
    @staticmethod
    def read_tum(path: PathLike) -> Trajectory: ...
    def write_tum(self, path: PathLike) -> None: ...
    def tum_lines(self) -> list[str]: ...
    def append(self, stamp: float, pose: npt.ArrayLike) -> None: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> Tuple[float, Pose]: ...

class AteResult:
    rmse_m: float
    mean_m: float
    median_m: float
    min_m: float
    max_m: float
    rot_rmse_deg: float
    matched: int
    errors_m: list[float]
    T_gt_est: Pose

class RpeResult:
    trans_rmse_m: float
    trans_mean_m: float
    trans_max_m: float
    rot_rmse_deg: float
    rot_mean_deg: float
    rot_max_deg: float
    pairs: int

def ate(gt: Union[Trajectory, PathLike], est: Union[Trajectory, PathLike], max_dt: float = 0.02) -> AteResult: ...
def rpe(gt: Union[Trajectory, PathLike], est: Union[Trajectory, PathLike], delta_frames: int = 1,
        delta_seconds: Optional[float] = None, max_dt: float = 0.02) -> RpeResult: ...
