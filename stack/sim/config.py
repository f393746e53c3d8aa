"""Configuration of the built-in simulator: LiDAR, camera, drive and high-grass models.

The robot itself (footprint, heights, wheels, limits) is ``stack.core.RobotModel``, passed to the
simulator. Mounts (documented defaults; base_link = centre of the footprint, x forward, y left, z up):

- LiDAR: at (0, 0, +0.55) in base_link, axes aligned with base_link. The dome spans elevations -60 deg to
  +30 deg (128 channels uniformly, 90 deg in all), so with the default robot the lowest ring meets flat
  ground 0.58 m from the sensor axis: it sees the ground all around the footprint. Column 0 looks along +x;
  azimuth grows counter-clockwise (towards +y).
- Camera: optical centre at (+0.85, 0, +0.30) in base_link (the front edge of the default robot's body),
  looking forward, level (roll = pitch = yaw = 0). Its frame is the optical frame: z forward, x right, y down.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid")


class MountConfig(_Config):
    """A sensor mount on base_link: translation (m) and roll, pitch, yaw (rad, R = Rz Ry Rx)."""

    x: float = Field(0.0, ge=-5.0, le=5.0, description="forward offset from base_link (m)")
    y: float = Field(0.0, ge=-5.0, le=5.0, description="left offset from base_link (m)")
    z: float = Field(0.0, ge=-2.0, le=5.0, description="upward offset from base_link (m)")
    roll: float = Field(0.0, ge=-3.1416, le=3.1416, description="roll about x (rad)")
    pitch: float = Field(0.0, ge=-1.5708, le=1.5708, description="pitch about y (rad, positive = nose down)")
    yaw: float = Field(0.0, ge=-3.1416, le=3.1416, description="yaw about z (rad)")


class LidarConfig(_Config):
    """A rotating multi-channel LiDAR; defaults: the paper's simulated dome (128 x 512, 10 Hz, 0.5-200 m)."""

    channels: int = Field(128, ge=1, le=512, description="number of elevation channels (rows)")
    columns: int = Field(512, ge=1, le=4096, description="azimuth samples per revolution")
    rate_hz: float = Field(10.0, gt=0.0, le=100.0, description="scan rate (Hz)")
    min_elevation_deg: float = Field(-60.0, ge=-90.0, le=90.0, description="lowest channel elevation (deg)")
    max_elevation_deg: float = Field(30.0, ge=-90.0, le=90.0, description="highest channel elevation (deg)")
    min_range: float = Field(0.5, ge=0.0, le=10.0, description="returns closer than this are dropped (m)")
    max_range: float = Field(200.0, gt=0.0, le=1000.0, description="maximum range (m)")
    range_noise_std: float = Field(0.01, ge=0.0, le=1.0, description="Gaussian range noise sigma (m)")
    dropout_prob: float = Field(0.0, ge=0.0, le=1.0, description="probability that a return is lost")
    mount: MountConfig = Field(
        default_factory=lambda: MountConfig(z=0.55), description="sensor pose on base_link"
    )


class CameraConfig(_Config):
    """A pinhole camera (the ZED2i left camera as configured for VINS in the paper)."""

    width: int = Field(640, ge=8, le=4096, description="image width (px)")
    height: int = Field(360, ge=8, le=4096, description="image height (px)")
    fx: float = Field(266.16, gt=0.0, description="focal length x (px)")
    fy: float = Field(266.16, gt=0.0, description="focal length y (px)")
    cx: float = Field(320.17, description="principal point x (px)")
    cy: float = Field(168.50, description="principal point y (px)")
    rate_hz: float = Field(10.0, gt=0.0, le=100.0, description="frame rate (Hz)")
    max_range: float = Field(300.0, gt=0.0, le=5000.0, description="farther surfaces render as sky (m)")
    mount: MountConfig = Field(
        default_factory=lambda: MountConfig(x=0.85, z=0.30),
        description="camera body pose on base_link (x forward); the optical rotation is applied on top",
    )
    sun_direction: tuple[float, float, float] = Field(
        (0.4, 0.3, 0.85), description="direction towards the sun in odom (normalised internally)"
    )
    ambient: float = Field(0.35, ge=0.0, le=1.0, description="ambient share of the lighting")
    sky_rgb: tuple[int, int, int] = Field((150, 190, 235), description="sky colour (RGB 0-255)")
    texture_contrast: float = Field(
        0.45, ge=0.0, le=1.0, description="amplitude of the procedural texture on terrain, rocks and crowns"
    )


class DriveConfig(_Config):
    """How the simulated skid-steer drive follows a command: saturation, a first-order response with
    acceleration limits, and the integration sub-step. The robot's geometry and declared limits are the
    stack's ``RobotModel``; the drive may be weaker than declared (it never exceeds it)."""

    max_v: float = Field(5.0, ge=0.0, le=20.0, description="highest forward speed the drive reaches (m/s)")
    max_v_backwards: float = Field(
        0.5, ge=0.0, le=20.0, description="highest backward speed the drive reaches (m/s)"
    )
    max_omega: float = Field(1.0, ge=0.0, le=10.0, description="highest yaw rate the drive reaches (rad/s)")
    acc_lim_v: float = Field(2.0, gt=0.0, le=50.0, description="linear acceleration of the drive (m/s^2)")
    acc_lim_omega: float = Field(
        2.0, gt=0.0, le=50.0, description="angular acceleration of the drive (rad/s^2)"
    )
    time_constant: float = Field(
        0.15, ge=0.0, le=5.0, description="first-order response time constant towards the command (s)"
    )
    max_substep: float = Field(0.02, gt=0.0, le=1.0, description="integration sub-step (s)")


class GrassConfig(_Config):
    """High grass as a random participating medium: returns occur at a rate per metre travelled inside it."""

    lidar_return_per_m: float = Field(
        1.2, ge=0.0, le=100.0, description="LiDAR returns per metre inside grass (exponential free path)"
    )
    camera_opacity_per_m: float = Field(
        6.0, ge=0.0, le=100.0, description="camera ray termination rate inside grass (per m)"
    )
    bottom_margin: float = Field(
        0.3,
        ge=0.0,
        le=5.0,
        description="grass volumes extend this far below the lowest ground under them (m)",
    )


class SimConfig(_Config):
    """The whole simulator."""

    lidar: LidarConfig = Field(default_factory=LidarConfig, description="LiDAR model and mount")
    camera: CameraConfig = Field(default_factory=CameraConfig, description="camera model and mount")
    drive: DriveConfig = Field(default_factory=DriveConfig, description="response of the simulated drive")
    grass: GrassConfig = Field(default_factory=GrassConfig, description="high-grass sensor model")
    threads: int = Field(2, ge=1, le=64, description="ray-casting threads (Embree runs without the GIL)")
