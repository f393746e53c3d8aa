"""Localization: a robot_localization-style 15-state EKF, GNSS (navsat) conversion and map -> odom."""

from stack.localization.config import EKFConfig, Mount, NavSatConfig, SensorConfig, load_ekf_config
from stack.localization.ekf import EKF, FilterEvent, FilterState, SensorStatus
from stack.localization.geodesy import LocalTangentPlane, ecef_to_geodetic, geodetic_to_ecef
from stack.localization.measurements import GnssFix, ImuMeasurement, Measurement, OdometryMeasurement
from stack.localization.navsat import NavSatTransform, map_to_odom
from stack.localization.runner import run_filter

__all__ = [
    "EKF",
    "EKFConfig",
    "FilterEvent",
    "FilterState",
    "GnssFix",
    "ImuMeasurement",
    "LocalTangentPlane",
    "Measurement",
    "Mount",
    "NavSatConfig",
    "NavSatTransform",
    "OdometryMeasurement",
    "SensorConfig",
    "SensorStatus",
    "ecef_to_geodetic",
    "geodetic_to_ecef",
    "load_ekf_config",
    "map_to_odom",
    "run_filter",
]
