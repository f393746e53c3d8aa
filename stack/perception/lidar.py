"""LiDAR path: a sensor-frame scan -> a cleaned metric point cloud in the odom frame."""

from __future__ import annotations

import logging

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from stack.core import LidarScan, PointCloud, Pose3D, RobotModel, invert_transform, transform_points

logger = logging.getLogger(__name__)


class LidarPerceptionConfig(BaseModel):
    """Cropping and filtering of LiDAR returns (range 0.5-200 m by default). The self-filter box is the
    robot's footprint rectangle (+-half_length x +-half_width) from the ground up to ``self_box_z_max``,
    grown by ``self_box_margin`` on every side: returns inside it are the robot's own body."""

    model_config = ConfigDict(extra="forbid")

    min_range: float = Field(0.5, ge=0.0, le=10.0, description="drop returns closer to the sensor (m)")
    max_range: float = Field(200.0, gt=0.0, le=500.0, description="drop returns farther from the sensor (m)")
    min_height: float = Field(
        -5.0, ge=-50.0, le=50.0, description="drop points below this z in base_link (m)"
    )
    max_height: float = Field(5.0, ge=-50.0, le=50.0, description="drop points above this z in base_link (m)")
    self_box_z_max: float = Field(
        0.6,
        ge=-5.0,
        le=5.0,
        description="top of the self-filter box in base_link (m): the body and the sensor head below it; "
        "the box's bottom is the ground under base_link",
    )
    self_box_margin: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="margin added on every side of the self-filter box (m): returns this close to the body "
        "are self-returns (mounting, cables, mud)",
    )
    voxel_size: float | None = Field(
        None, gt=0.0, le=2.0, description="voxel edge for downsampling (one point per voxel); None = off (m)"
    )


def voxel_downsample(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """Indices of one point (the first) per occupied voxel of edge ``voxel_size``. ``points``: (N, 3)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor(points / voxel_size).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


def _screen(pts, min_range, max_range, finite, keep):  # pragma: no cover - compiled
    """Marks the rows of ``pts`` (N, 3) float32 that are finite and those also within the range bounds
    (float32 compares; the norm as numpy's, sqrt((x*x + y*y) + z*z) in float32)."""
    for i in range(pts.shape[0]):
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        ok = np.isfinite(x) and np.isfinite(y) and np.isfinite(z)
        finite[i] = ok
        r = np.sqrt(x * x + y * y + z * z)
        keep[i] = ok and r >= min_range and r <= max_range


def _body_and_height(base, keep, box, heights):  # pragma: no cover - compiled
    """Clears ``keep`` for rows of ``base`` (N, 3) inside the self box (``box``: |x| and |y| limits, z low
    and high) and then for rows outside ``heights`` (z low, high); returns (self, height) drop counts of
    rows kept until then."""
    n_self = 0
    n_height = 0
    for i in range(base.shape[0]):
        if not keep[i]:
            continue
        x, y, z = base[i, 0], base[i, 1], base[i, 2]
        if abs(x) <= box[0] and abs(y) <= box[1] and z >= box[2] and z <= box[3]:
            keep[i] = False
            n_self += 1
        elif not (z >= heights[0] and z <= heights[1]):
            keep[i] = False
            n_height += 1
    return n_self, n_height


_screen = numba.njit(cache=True, nogil=True)(_screen)
_body_and_height = numba.njit(cache=True, nogil=True)(_body_and_height)


class LidarPerception:
    """Transforms a scan to odom and drops invalid, self, out-of-range and out-of-height returns."""

    def __init__(
        self, config: LidarPerceptionConfig | None = None, *, robot: RobotModel | None = None
    ) -> None:
        """``robot``: whose footprint and base height bound the self-filter box (default ``RobotModel()``)."""
        self.config = config or LidarPerceptionConfig()
        self.robot = robot if robot is not None else RobotModel()

    def process(self, scan: LidarScan, T_odom_sensor: np.ndarray, *, robot_pose: Pose3D) -> PointCloud:
        """``scan.points`` (N, 3) sensor frame -> PointCloud (M, 3) float32 in odom, labels carried through.

        ``T_odom_sensor``: 4x4 sensor -> odom; ``robot_pose``: base_link in odom (for the self box and the
        height crop). ``info`` reports the counts dropped at each step.
        """
        cfg = self.config
        pts = np.asarray(scan.points, dtype=np.float32).reshape(-1, 3)
        labels = None if scan.labels is None else np.asarray(scan.labels).reshape(-1)
        info: dict = {"n_in": int(len(pts))}
        if len(pts) == 0:
            info["empty"] = "scan has no points"
            logger.debug("empty LiDAR scan at t=%.3f", scan.t)
            return self._cloud(
                scan.t, np.zeros((0, 3), np.float32), None if labels is None else labels[:0], info
            )

        finite = np.empty(len(pts), np.bool_)
        keep = np.empty(len(pts), np.bool_)
        pts = np.ascontiguousarray(pts)
        _screen(pts, np.float32(cfg.min_range), np.float32(cfg.max_range), finite, keep)
        n_finite = int(np.count_nonzero(finite))
        info["dropped_invalid"] = int(len(pts) - n_finite)
        info["dropped_range"] = int(n_finite - np.count_nonzero(keep))

        T_base_sensor = invert_transform(robot_pose.matrix()) @ np.asarray(T_odom_sensor, dtype=float)
        safe = pts if n_finite == len(pts) else np.where(finite[:, None], pts, np.float32(0.0))
        base = transform_points(T_base_sensor, safe.astype(np.float64))
        m, robot = cfg.self_box_margin, self.robot
        box = np.array(
            [robot.half_length + m, robot.half_width + m, -robot.base_height - m, cfg.self_box_z_max + m]
        )
        n_self, n_height = _body_and_height(base, keep, box, np.array([cfg.min_height, cfg.max_height]))
        info["dropped_self"] = int(n_self)
        info["dropped_height"] = int(n_height)

        idx = np.flatnonzero(keep)
        out = transform_points(robot_pose.matrix(), np.take(base, idx, axis=0)).astype(np.float32)
        if cfg.voxel_size is not None and len(out):
            sel = voxel_downsample(out, cfg.voxel_size)
            info["dropped_voxel"] = int(len(out) - len(sel))
            out, idx = out[sel], idx[sel]
        info["n_out"] = int(len(out))
        if len(out) == 0:
            info["empty"] = "no point survived the filters"
        origin = np.asarray(T_odom_sensor, dtype=np.float64)[:3, 3].copy()
        return self._cloud(scan.t, out, None if labels is None else labels[idx], info, origin)

    @staticmethod
    def _cloud(
        t: float, points: np.ndarray, labels: np.ndarray | None, info: dict, origin: np.ndarray | None = None
    ) -> PointCloud:
        return PointCloud(
            t=t, frame="odom", points=points, source="lidar", labels=labels, info=info, sensor_origin=origin
        )
