"""Project types for recorded sensor data the core snapshots do not cover (depth images, transforms)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from stack.core import CameraIntrinsics, LidarScan


@dataclass(frozen=True)
class DecodedCloud:
    """A PointCloud2 as the stack reads it: ``scan`` (valid points only, float32, sensor frame),
    ``intensity`` (N,) float32 aligned with ``scan.points`` or None when the cloud has no intensity field;
    ``dropped_nonfinite`` / ``dropped_zero``: points removed for a NaN / inf coordinate or for lying
    exactly at the sensor origin (how many drivers mark "no return")."""

    scan: LidarScan
    intensity: np.ndarray | None
    dropped_nonfinite: int = 0
    dropped_zero: int = 0


@dataclass(frozen=True)
class DepthImage:
    """A metric depth image (16UC1 millimetres or 32FC1 metres on the wire).

    ``depth``: (H, W) float32 metres along the optical axis, NaN where the sensor gave no depth (0 or
    non-finite on the wire); ``intrinsics``: the camera's, when a CameraInfo was seen.
    """

    t: float
    frame: str
    depth: np.ndarray
    intrinsics: CameraIntrinsics | None = None


@dataclass(frozen=True)
class StampedTransform:
    """``child`` in ``parent`` at ``t`` (s): ``translation`` (3,) metres, ``rotation`` (4,) quaternion
    x, y, z, w (normalised). ``static``: from tf_static, valid at every time."""

    t: float
    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray
    static: bool = False

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform child -> parent."""
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(self.rotation).as_matrix()
        T[:3, 3] = self.translation
        return T


@dataclass(frozen=True)
class TransformBatch:
    """The transforms of one tf / tf_static message."""

    t: float
    transforms: tuple[StampedTransform, ...]
    static: bool = False
