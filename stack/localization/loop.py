"""Settings of the localization stage (``StackConfig.localization``): which pose the planners use.

``kind: truth`` hands the source's pose to the stages unchanged (the simulator's ground truth, today's
behaviour). ``kind: ekf`` runs robot_localization's two-filter pattern in the loop: a continuous ``odom``
filter (wheel odometry + IMU) and a ``map`` filter (+ GNSS), each an :class:`stack.localization.EKF` read
from a YAML file of ``settings/localization/``; the simulator's noisy sensors (``sim_sensors``) feed them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from stack.localization.config import EKFConfig, load_ekf_config

SETTINGS_DIR = Path(__file__).resolve().parents[2] / "settings" / "localization"


class SimNoiseConfig(BaseModel):
    """Noise of the simulator's IMU / wheel odometry / GNSS (``stack.sim.sensors``) while the EKF runs.

    Defaults are the Husky bag's (robot_localization's test1.bag): its fixes carry a 0.81 m^2 horizontal
    variance (sigma 0.9 m), close to the 1 m goal tolerance, which is why the mission manager judges goals
    on the fused estimate and never on a raw fix.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    gnss_sigma: float = Field(0.9, ge=0.0, le=20.0, description="horizontal GNSS noise sigma per axis (m)")
    gnss_sigma_up: float = Field(1.5, ge=0.0, le=50.0, description="vertical GNSS noise sigma (m)")
    gnss_rate: float = Field(2.5, gt=0.0, le=100.0, description="GNSS fix rate (Hz), about the bag's")
    odom_speed_noise: float = Field(0.02, ge=0.0, le=1.0, description="wheel speed noise sigma (m/s)")
    gyro_noise: float = Field(0.005, ge=0.0, le=1.0, description="gyro white noise sigma (rad/s)")
    yaw_noise: float = Field(0.01, ge=0.0, le=1.0, description="IMU yaw white noise sigma (rad)")


class LocalizationConfig(BaseModel):
    """Which pose the stages use, and the in-loop filters' files and health limits."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["truth", "ekf"] = Field(
        "truth", description="truth: the source's pose; ekf: the two-filter EKF on the measurements"
    )
    odom_filter: str = Field(
        "sim_loop_odom",
        description="EKF file of the continuous odom-frame filter (settings/localization name or a path)",
    )
    map_filter: str = Field(
        "sim_loop_map",
        description="EKF file of the map-frame filter with GNSS ('' = none: map -> odom stays identity)",
    )
    rate_hz: float = Field(50.0, ge=1.0, le=500.0, description="localization stage tick rate (Hz)")
    stale_timeout_s: float = Field(
        1.0, gt=0.0, le=60.0, description="no measurement this long -> the filter is stale, the robot stops"
    )
    max_rejections: int = Field(
        10,
        ge=1,
        le=10000,
        description="one sensor's updates rejected in a row by Mahalanobis gating -> diverged, robot stops",
    )
    max_position_sigma_m: float = Field(
        3.0, gt=0.0, le=1000.0, description="map filter's position sigma above this -> diverged, robot stops"
    )
    max_velocity_sigma: float = Field(
        2.0, gt=0.0, le=100.0, description="either filter's forward-speed sigma (m/s) above this -> diverged"
    )
    sim_sensors: SimNoiseConfig = Field(
        default_factory=SimNoiseConfig, description="noise of the simulated IMU / odometry / GNSS"
    )


def resolve_filter(name: str) -> EKFConfig:
    """The EKF config a ``odom_filter`` / ``map_filter`` value names: ``settings/localization/NAME.yaml``
    or a path to a YAML file. ``FileNotFoundError`` names both places looked at."""
    path = Path(name)
    if not path.suffix:
        path = SETTINGS_DIR / f"{name}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"localization filter {name!r}: no file {path}")
    return load_ekf_config(path)
