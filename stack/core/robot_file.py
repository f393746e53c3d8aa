"""A robot file (``settings/robots/*.yaml``): the body (:class:`RobotModel`) plus its sensors, as a recorded
or live drive of that robot names them: topics, frames, base_link -> sensor extrinsics, the camera's
fallback intrinsics, the measurement topics a localization stage fuses, and when an input counts as stale.

Extrinsics are given either as ``matrix`` (4x4, base_link <- sensor) or as ``xyz`` + ``rpy`` (m, rad,
R = Rz(yaw) Ry(pitch) Rx(roll)). A recording's ``tf_static`` wins over the file when it holds the edge.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from stack.core.robot import RobotModel
from stack.core.transforms import make_transform, rpy_to_matrix
from stack.ros2.config import DdsConfig


class _Part(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Extrinsic(_Part):
    """base_link -> sensor: ``matrix`` (4x4 rows) or ``xyz`` + ``rpy``; not both."""

    xyz: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="sensor origin in base_link (m)")
    rpy: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="sensor roll, pitch, yaw in base_link (rad, R = Rz Ry Rx)"
    )
    matrix: tuple[tuple[float, float, float, float], ...] | None = Field(
        None,
        min_length=4,
        max_length=4,
        description="4x4 homogeneous base_link <- sensor (overrides xyz/rpy)",
    )

    @model_validator(mode="after")
    def _rigid(self) -> Extrinsic:
        if self.matrix is not None:
            M = np.asarray(self.matrix, dtype=float)
            if not np.all(np.isfinite(M)) or not np.allclose(M[3], [0, 0, 0, 1]):
                raise ValueError("matrix: the last row must be 0 0 0 1 and every entry finite")
            R = M[:3, :3]
            if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
                raise ValueError("matrix: the rotation block is not a rotation (orthonormal, det +1)")
            if self.xyz != (0.0, 0.0, 0.0) or self.rpy != (0.0, 0.0, 0.0):
                raise ValueError("give either matrix or xyz + rpy, not both")
        if not all(math.isfinite(v) for v in (*self.xyz, *self.rpy)):
            raise ValueError("xyz and rpy must be finite")
        return self

    def as_matrix(self) -> np.ndarray:
        """4x4 base_link <- sensor."""
        if self.matrix is not None:
            return np.asarray(self.matrix, dtype=float)
        return make_transform(rpy_to_matrix(*self.rpy), self.xyz)


class Intrinsics(_Part):
    """Pinhole intrinsics used when a recording has no CameraInfo for the camera."""

    width: int = Field(..., ge=8, le=16384, description="image width (px)")
    height: int = Field(..., ge=8, le=16384, description="image height (px)")
    fx: float = Field(..., gt=0.0, description="focal length x (px)")
    fy: float = Field(..., gt=0.0, description="focal length y (px)")
    cx: float = Field(..., description="principal point x (px)")
    cy: float = Field(..., description="principal point y (px)")


class LidarSensor(_Part):
    """A LiDAR: its PointCloud2 topic, frame and mount."""

    topic: str = Field(..., min_length=1, description="sensor_msgs/PointCloud2 topic")
    frame: str = Field(..., min_length=1, description="frame id of the clouds")
    extrinsic: Extrinsic = Field(default_factory=Extrinsic, description="base_link -> LiDAR frame")


class CameraSensor(_Part):
    """A camera: image topic (Image or CompressedImage), its CameraInfo topic, optical frame and mount."""

    topic: str = Field(..., min_length=1, description="sensor_msgs/Image or CompressedImage topic")
    info_topic: str | None = Field(None, description="sensor_msgs/CameraInfo topic (None: none recorded)")
    frame: str = Field(..., min_length=1, description="optical frame id (z forward, x right, y down)")
    extrinsic: Extrinsic = Field(default_factory=Extrinsic, description="base_link -> optical frame")
    intrinsics: Intrinsics | None = Field(None, description="fallback when no CameraInfo is recorded")
    depth_topic: str | None = Field(
        None, description="metric depth image (32FC1 m / 16UC1 mm) of the same stamps, attached to the frames"
    )
    labels_topic: str | None = Field(
        None, description="mono8 SemanticClass image of the same stamps (simulation), attached to the frames"
    )
    map_points_topic: str | None = Field(
        None,
        description="PointCloud2 of a visual(-inertial) SLAM's metric map points (mono's external sparse "
        "depth source, ``perception.mono.sparse_source: external``), in any frame the tf tree connects to "
        "the camera's",
    )
    map_points_max_age_s: float = Field(
        1.0,
        gt=0.0,
        le=30.0,
        description="SLAM map points older than this (s) at an image's stamp are not used for that image",
    )


class MeasurementSensor(_Part):
    """An IMU, odometry or GNSS input: topic, frame and mount (the IMU's rotation matters)."""

    topic: str = Field(..., min_length=1, description="sensor_msgs/Imu, nav_msgs/Odometry or NavSatFix topic")
    frame: str = Field(..., min_length=1, description="frame id of its messages")
    extrinsic: Extrinsic = Field(default_factory=Extrinsic, description="base_link -> sensor frame")


class Timeouts(_Part):
    """How old an input may be before the stack treats it as lost (s)."""

    lidar_s: float = Field(0.5, gt=0.0, le=10.0, description="newest scan older than this: stale")
    camera_s: float = Field(0.5, gt=0.0, le=10.0, description="newest frame older than this: stale")
    state_s: float = Field(0.5, gt=0.0, le=10.0, description="newest robot state older than this: stale")
    imu_s: float = Field(0.5, gt=0.0, le=10.0, description="newest IMU sample older than this: stale")
    gnss_s: float = Field(2.0, gt=0.0, le=60.0, description="newest GNSS fix older than this: stale")


class Ros2Interface(_Part):
    """How the stack talks to a live ROS 2 robot (``source.kind: ros2``): the command it publishes, the
    outputs RViz / Foxglove / Nav2 tools watch (Nav2's topic names by default) and the optional goal input."""

    cmd_vel_topic: str = Field("/cmd_vel", min_length=1, description="velocity command topic")
    cmd_vel_stamped: bool = Field(
        False, description="publish geometry_msgs/TwistStamped (frame base_link) instead of Twist"
    )
    cmd_rate_hz: float = Field(
        20.0,
        ge=5.0,
        le=200.0,
        description="cmd_vel is repeated at this fixed rate, zero while stopped; a changed command goes out "
        "at once and the repeats resume from it",
    )
    cmd_timeout_s: float = Field(
        0.15,
        gt=0.0,
        le=1.0,
        description="a command gate output older than this is not repeated: zero is published instead",
    )
    local_costmap_topic: str = Field("/local_costmap/costmap", min_length=1, description="OccupancyGrid")
    global_costmap_topic: str = Field("/global_costmap/costmap", min_length=1, description="OccupancyGrid")
    global_plan_topic: str = Field("/plan", min_length=1, description="nav_msgs/Path of the global plan")
    local_plan_topic: str = Field("/local_plan", min_length=1, description="nav_msgs/Path, the local band")
    goal_topic: str = Field("/offroad_nav/goal", min_length=1, description="PoseStamped of the active goal")
    diagnostics_topic: str = Field("/diagnostics", min_length=1, description="DiagnosticArray of the stages")
    map_rate_hz: float = Field(2.0, gt=0.0, le=20.0, description="most costmap publications per second")
    diagnostics_rate_hz: float = Field(
        1.0, gt=0.0, le=20.0, description="diagnostics publications per second"
    )
    goal_input: bool = Field(
        False, description="accept geometry_msgs/PoseStamped goals (RViz's 2D Goal Pose) on goal_input_topic"
    )
    goal_input_topic: str = Field("/goal_pose", min_length=1, description="goal input topic")
    tf_tolerance_s: float = Field(
        0.1, ge=0.0, le=1.0, description="s a live tf lookup may reach past an edge's newest stamp"
    )


class RobotFile(_Part):
    """A real (or the simulated) robot: body, frames, sensors and their topics."""

    name: str = Field(..., min_length=1, description="platform name, shown in /status")
    robot: RobotModel = Field(default_factory=RobotModel, description="the body: footprint, heights, limits")
    base_frame: str = Field("base_link", min_length=1, description="the body frame")
    odom_frame: str = Field("odom", min_length=1, description="the continuous world frame")
    map_frame: str = Field("map", min_length=1, description="the global (GNSS-anchored) world frame")
    state_topic: str | None = Field(
        None,
        description="nav_msgs/Odometry giving the robot state when replayed (None: the tf odom -> base_link)",
    )
    slam_pose_topic: str | None = Field(
        None, description="geometry_msgs/PoseWithCovarianceStamped of a SLAM system (live ROS 2 source only)"
    )
    lidar: LidarSensor | None = Field(None, description="the LiDAR, if any")
    camera: CameraSensor | None = Field(None, description="the camera, if any")
    imu: MeasurementSensor | None = Field(None, description="the IMU, if any")
    odometry: MeasurementSensor | None = Field(None, description="wheel odometry, if any")
    gnss: MeasurementSensor | None = Field(None, description="the GNSS receiver, if any")
    timeouts: Timeouts = Field(default_factory=Timeouts, description="staleness limits per input")
    dds: DdsConfig = Field(
        default_factory=DdsConfig, description="how a live ROS 2 source joins the robot's DDS network"
    )
    ros2: Ros2Interface = Field(default_factory=Ros2Interface, description="live ROS 2 outputs and inputs")

    def extrinsics(self) -> dict[str, np.ndarray]:
        """Sensor frame -> 4x4 base_link <- sensor, for every sensor the file declares."""
        parts = (self.lidar, self.camera, self.imu, self.odometry, self.gnss)
        return {p.frame: p.extrinsic.as_matrix() for p in parts if p is not None}

    def topics(self) -> list[str]:
        """Every topic the file names (what a replay reads)."""
        out = [self.state_topic] if self.state_topic else []
        for p in (self.lidar, self.imu, self.odometry, self.gnss):
            if p is not None:
                out.append(p.topic)
        if self.camera is not None:
            cam = self.camera
            out += [
                t
                for t in (cam.topic, cam.info_topic, cam.depth_topic, cam.labels_topic, cam.map_points_topic)
                if t
            ]
        return [*dict.fromkeys(out)]


#: The robot files shipped with the stack.
ROBOTS_DIR = Path(__file__).resolve().parents[2] / "settings" / "robots"
#: The simulator's robot (what a simulator recording was made with).
SIM_ROBOT_FILE = ROBOTS_DIR / "sim.yaml"


class RobotFileError(ValueError):
    """A robot file that does not read or validate; the message names the file and the first bad field."""


def load_robot_file(path: str | Path) -> RobotFile:
    """Read and validate a robot file (:class:`RobotFileError` naming the file and field otherwise)."""
    from pydantic import ValidationError

    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as e:
        raise RobotFileError(f"{p}: cannot read the robot file ({e.strerror or e})") from None
    except yaml.YAMLError as e:
        raise RobotFileError(f"{p}: not YAML ({' '.join(str(e).split())})") from None
    if not isinstance(data, dict):
        raise RobotFileError(f"{p}: a robot file is a mapping of its fields")
    try:
        return RobotFile.model_validate(data)
    except ValidationError as err:
        e = err.errors()[0]
        loc = ".".join(str(x) for x in e["loc"]) or "(root)"
        raise RobotFileError(f"{p}: {loc}: {e['msg']} ({err.error_count()} errors)") from None
