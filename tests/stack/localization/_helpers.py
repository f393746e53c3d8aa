"""Synthetic measurement streams for the EKF tests."""

from __future__ import annotations

import numpy as np

from stack.core import Pose3D
from stack.localization import OdometryMeasurement


def pose_odometry(t: float, x: float, y: float, yaw: float, var: float = 0.01) -> OdometryMeasurement:
    """A pose-only odometry message (x, y, yaw) with diagonal variance ``var``."""
    return OdometryMeasurement(t, Pose3D(x, y, 0.0, 0.0, 0.0, yaw), None, pose_cov=np.eye(6) * var)


def twist_odometry(t: float, v: float, omega: float, var: float = 1e-3) -> OdometryMeasurement:
    """A twist-only odometry message (vx, wz)."""
    return OdometryMeasurement(t, None, np.array([v, 0, 0, 0, 0, omega]), twist_cov=np.eye(6) * var)
