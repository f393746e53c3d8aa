"""Immutable, timestamped snapshots that stages exchange (frozen dataclasses holding numpy arrays)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import IntEnum
from typing import Literal

import numpy as np

from stack.core.grid import GridGeometry
from stack.core.transforms import Pose3D


class SemanticClass(IntEnum):
    """Ground-truth class of a simulated LiDAR return or camera pixel (for evaluation only)."""

    NONE = 0  # no return / sky
    TERRAIN = 1
    CUBE = 2  # cubes and generic boxes
    WALL = 3
    TRUNK = 4
    CROWN = 5
    ROCK = 6
    GRASS = 7


#: Classes the robot cannot drive through.
SOLID_CLASSES = (SemanticClass.CUBE, SemanticClass.WALL, SemanticClass.TRUNK, SemanticClass.ROCK)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (optical frame: z forward, x right, y down)."""

    width: int = 640
    height: int = 360
    fx: float = 266.16
    fy: float = 266.16
    cx: float = 320.17
    cy: float = 168.50

    def matrix(self) -> np.ndarray:
        """3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class RobotState:
    """Robot pose and velocity at time ``t`` (s).

    ``pose``: base_link in ``frame``; ``v`` forward speed (m/s); ``omega`` yaw rate (rad/s).
    """

    t: float
    pose: Pose3D
    v: float = 0.0
    omega: float = 0.0
    frame: str = "odom"


@dataclass(frozen=True)
class LidarScan:
    """One LiDAR sweep. ``points``: (N, 3) float32, metres, sensor frame; ``labels``: (N,) uint8 SemanticClass
    or None on real data; ``sensor_pose``: the sensor in ``odom`` at ``t`` when known."""

    t: float
    frame: str
    points: np.ndarray
    labels: np.ndarray | None = None
    sensor_pose: Pose3D | None = None


@dataclass(frozen=True)
class CameraFrame:
    """One camera image. ``rgb``: (H, W, 3) uint8; ``depth``: (H, W) float32 metric z-depth (inf = sky) when
    the source knows it (simulation); ``labels``: (H, W) uint8 SemanticClass or None;
    ``sensor_pose``: camera optical frame in ``odom`` at ``t`` when known; ``sparse``: a SLAM's metric
    points projected into this image, when the source has them (mono's external sparse depth)."""

    t: float
    frame: str
    rgb: np.ndarray
    intrinsics: CameraIntrinsics
    depth: np.ndarray | None = None
    labels: np.ndarray | None = None
    sensor_pose: Pose3D | None = None
    sparse: SparseDepthPoints | None = None


@dataclass(frozen=True)
class SparseDepthPoints:
    """Sparse metric depth (SLAM or STCD): ``uv`` (N, 2) float pixel coordinates, ``depth`` (N,) metres."""

    t: float
    uv: np.ndarray
    depth: np.ndarray
    source: str = "stcd"


@dataclass(frozen=True)
class DepthView:
    """What a camera saw: ``depth`` (H, W) metric z-depth (inf = no depth: sky, masked edge, beyond range),
    its ``intrinsics``, ``T_odom_cam`` (4x4, optical frame -> odom) and the image ``rgb`` (H, W, 3) uint8 the
    depth came from, when known (the vegetation classifier reads the colour of the cloud's points)."""

    depth: np.ndarray
    intrinsics: CameraIntrinsics
    T_odom_cam: np.ndarray
    rgb: np.ndarray | None = None


@dataclass(frozen=True)
class PointCloud:
    """A metric point cloud, the common output of both perception paths.

    ``points``: (N, 3) float32 in ``frame`` (normally ``odom``); ``labels`` optional ground-truth classes;
    ``info``: what the perception path reports about the frame (for display and logs); ``depth_view``: the
    camera's depth image behind a monocular cloud (mapping clears the obstacles it looks through), else None;
    ``sensor_origin``: (3,) the LiDAR's position in ``frame`` when the points are its returns (the rays run
    from it to each point), else None.
    """

    t: float
    frame: str
    points: np.ndarray
    source: Literal["lidar", "mono"] = "lidar"
    labels: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    depth_view: DepthView | None = None
    sensor_origin: np.ndarray | None = None

    def with_depth_view(self, view: DepthView | None) -> PointCloud:
        """This cloud carrying ``view``, the depth image behind its points (a copy sharing the points)."""
        return replace(self, depth_view=view)


@dataclass(frozen=True)
class VelocityCommand:
    """A (v, omega) command in base_link; ``reason`` explains a zero command (e.g. ``stale_input``)."""

    t: float
    v: float
    omega: float
    reason: str = ""


#: Nav2 costmap values (uint8).
FREE = 0
INSCRIBED = 253
LETHAL = 254
UNKNOWN = 255


@dataclass(frozen=True)
class Costmap(GridGeometry):
    """A 2D costmap snapshot in Nav2's value convention (0 free, 1-252 graded, 253 inscribed, 254 lethal,
    255 unknown).

    ``data``: (ny, nx) uint8, row i = y index, column j = x index, already unrolled (no circular offset);
    cell (i, j) covers x in [origin_x + j*res, origin_x + (j+1)*res), same for y.
    """

    t: float
    frame: str
    data: np.ndarray
    resolution: float
    origin: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape
