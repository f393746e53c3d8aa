"""Filter and sensor configs (pydantic), in robot_localization's vocabulary, loadable from YAML."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator

from stack.core import rpy_to_matrix

#: State order of the 15-state filter (robot_localization's).
STATE_NAMES = (
    "x", "y", "z", "roll", "pitch", "yaw",
    "vx", "vy", "vz", "vroll", "vpitch", "vyaw",
    "ax", "ay", "az",
)  # fmt: skip

#: Default process noise diagonal (robot_localization's ekf template, per second).
DEFAULT_PROCESS_NOISE = [
    0.05,
    0.05,
    0.06,
    0.03,
    0.03,
    0.06,
    0.025,
    0.025,
    0.04,
    0.01,
    0.01,
    0.02,
    0.01,
    0.01,
    0.015,
]


class Mount(BaseModel):
    """Rigid transform base_link -> sensor frame (translation m, roll/pitch/yaw rad, R = Rz Ry Rx)."""

    model_config = ConfigDict(extra="forbid")

    xyz: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="sensor origin in base_link (m)")
    rpy: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="sensor rotation (roll, pitch, yaw) in rad"
    )

    def rotation(self) -> np.ndarray:
        """3x3 rotation base_link <- sensor."""
        return rpy_to_matrix(*self.rpy)


class SensorConfig(BaseModel):
    """One filter input, like robot_localization's ``odom0`` / ``imu0`` parameters."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["imu", "odometry", "pose", "gnss"] = Field("odometry", description="what the input carries")
    topic: str = Field("", description="bag topic fed to this input by the replay source")
    config: list[bool] = Field(
        default_factory=lambda: [False] * 15,
        description="15 booleans: which of x y z roll pitch yaw vx vy vz vroll vpitch vyaw ax ay az to fuse",
    )
    differential: bool = Field(
        False, description="fuse pose inputs as the velocity between consecutive poses"
    )
    relative: bool = Field(False, description="fuse poses relative to the input's first pose")
    timeout: float = Field(
        0.0, ge=0.0, le=3600.0, description="s without data before the input is timed out (0 = off)"
    )
    pose_rejection_threshold: float = Field(
        1e9, gt=0.0, description="Mahalanobis distance (sigmas) above which pose parts are rejected"
    )
    twist_rejection_threshold: float = Field(
        1e9, gt=0.0, description="Mahalanobis distance (sigmas) above which twist parts are rejected"
    )
    accel_rejection_threshold: float = Field(
        1e9, gt=0.0, description="Mahalanobis distance (sigmas) above which acceleration parts are rejected"
    )
    mount: Mount = Field(default_factory=Mount, description="base_link -> sensor frame")
    remove_gravitational_acceleration: bool = Field(True, description="IMU: subtract gravity before fusing")
    gravity: float = Field(9.80665, ge=0.0, le=20.0, description="IMU: gravitational acceleration (m/s^2)")
    min_variance: float = Field(1e-6, ge=0.0, le=1.0, description="floor on each fused variance")

    @field_validator("config")
    @classmethod
    def _fifteen(cls, v: list[bool]) -> list[bool]:
        if len(v) != 15:
            raise ValueError(f"config needs 15 booleans ({' '.join(STATE_NAMES)}), got {len(v)}")
        return v

    def mask(self) -> np.ndarray:
        """(15,) bool."""
        return np.asarray(self.config, dtype=bool)


class NavSatConfig(BaseModel):
    """navsat_transform-style conversion of fixes to the filter's world frame."""

    model_config = ConfigDict(extra="forbid")

    datum: tuple[float, float, float] | None = Field(
        None,
        description="(lat deg, lon deg, alt m) of the world frame's origin (as robot_localization's datum); "
        "None = align the world frame from the first fix and the heading then",
    )
    datum_yaw: float = Field(
        0.0, ge=-np.pi, le=np.pi, description="with a datum: world +x heading (rad from east)"
    )
    yaw_source: Literal["imu", "filter"] = Field(
        "imu",
        description="heading that aligns ENU with the world frame: the last IMU yaw or the filter's yaw",
    )
    magnetic_declination: float = Field(0.0, ge=-np.pi, le=np.pi, description="rad, added to the IMU yaw")
    yaw_offset: float = Field(
        0.0, ge=-np.pi, le=np.pi, description="rad, added to the IMU yaw (IMU 0 != east)"
    )
    zero_altitude: bool = Field(False, description="report fixes at z = 0 in the world frame")
    min_status: int = Field(0, ge=-1, le=2, description="NavSatFix status below which fixes are dropped")


class EKFConfig(BaseModel):
    """The filter: rate, mode, noise, history and its inputs (``sensors`` keyed by name)."""

    model_config = ConfigDict(extra="forbid")

    frequency: float = Field(
        30.0, gt=0.0, le=1000.0, description="output rate (Hz) of the replay/runner loop"
    )
    two_d_mode: bool = Field(False, description="planar mode: z, roll, pitch and their rates held at zero")
    world_frame: str = Field("odom", description="frame of the estimate (odom without GNSS, map with it)")
    process_noise: list[float] = Field(
        default_factory=lambda: list(DEFAULT_PROCESS_NOISE),
        description="15 process noise variances per second",
    )
    initial_covariance: list[float] = Field(
        default_factory=lambda: [1e-9] * 15, description="15 initial state variances"
    )
    smooth_lagged_data: bool = Field(True, description="re-filter from the history when data arrive late")
    history_length: float = Field(1.0, ge=0.0, le=60.0, description="s of history kept for late data")
    sensors: dict[str, SensorConfig] = Field(default_factory=dict, description="inputs by name")
    navsat: NavSatConfig = Field(default_factory=NavSatConfig, description="GNSS conversion settings")

    @field_validator("process_noise", "initial_covariance")
    @classmethod
    def _fifteen(cls, v: list[float]) -> list[float]:
        if len(v) != 15 or min(v) < 0:
            raise ValueError("need 15 non-negative variances")
        return v


def load_ekf_config(path: str | Path) -> EKFConfig:
    """Read an :class:`EKFConfig` from a YAML file (top level or under an ``ekf:`` key)."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    if "ekf" in data and isinstance(data["ekf"], dict):
        data = data["ekf"]
    return EKFConfig.model_validate(data)
