"""Filter inputs as frozen, timestamped snapshots (what the replay source and the simulated sensors emit)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core import Pose3D


@dataclass(frozen=True)
class ImuMeasurement:
    """An IMU sample in the sensor frame ``frame`` (sensor_msgs/Imu).

    ``orientation``: (4,) quaternion x, y, z, w of the sensor in the world (ENU) or None;
    ``angular_velocity`` (3,) rad/s; ``linear_acceleration`` (3,) m/s^2 including
    gravity (a resting IMU reads +g up);
    covariances (3, 3) each (None = unknown, a default is used).
    """

    t: float
    orientation: np.ndarray | None
    angular_velocity: np.ndarray | None
    linear_acceleration: np.ndarray | None
    orientation_cov: np.ndarray | None = None
    angular_velocity_cov: np.ndarray | None = None
    linear_acceleration_cov: np.ndarray | None = None
    frame: str = "imu_link"


@dataclass(frozen=True)
class OdometryMeasurement:
    """Pose and/or twist (nav_msgs/Odometry): ``pose`` of ``child_frame`` in ``frame``; ``twist`` (6,)
    vx vy vz wx wy wz in ``child_frame``; covariances (6, 6)."""

    t: float
    pose: Pose3D | None
    twist: np.ndarray | None
    pose_cov: np.ndarray | None = None
    twist_cov: np.ndarray | None = None
    frame: str = "odom"
    child_frame: str = "base_link"


@dataclass(frozen=True)
class GnssFix:
    """A GNSS fix (sensor_msgs/NavSatFix): degrees, metres; ``cov`` (3, 3) ENU m^2;
    ``status`` -1 no fix, 0 fix,
    1 SBAS, 2 GBAS."""

    t: float
    latitude: float
    longitude: float
    altitude: float
    cov: np.ndarray | None = None
    status: int = 0
    frame: str = "gps"


Measurement = ImuMeasurement | OdometryMeasurement | GnssFix
