"""The built-in simulator: a world's scene, the robot on its terrain, a LiDAR and a camera.

Deterministic for a seed: all randomness (range noise, dropout, grass returns) comes from one
``np.random.Generator`` seeded at construction / reset, and nothing depends on wall-clock time.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from stack.core import CameraFrame, LidarScan, Pose2D, RobotModel, RobotState, make_transform, rpy_to_matrix
from stack.core.transforms import rotation_vector
from stack.sim.camera import R_BODY_OPTICAL, CameraModel
from stack.sim.collision import ColliderSet, Collision
from stack.sim.config import MountConfig, SimConfig
from stack.sim.lidar import LidarModel
from stack.sim.robot import PlanarState, TerrainPose, advance, stopped, terrain_pose
from stack.sim.scene import Scene
from stack.worlds import World

logger = logging.getLogger(__name__)

GRAVITY = 9.81


@dataclass(frozen=True)
class ImuTruth:
    """Ground-truth inertial quantities at ``t``: ``linear_acceleration`` (3,) specific force in base_link
    (m/s^2, +9.81 on z at rest on flat ground), ``angular_velocity`` (3,) in base_link (rad/s),
    ``velocity`` (3,) of base_link in odom (m/s)."""

    t: float
    linear_acceleration: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, GRAVITY]))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))


def mount_matrix(m: MountConfig) -> np.ndarray:
    """4x4 base_link -> sensor body transform of a mount."""
    return make_transform(rpy_to_matrix(m.roll, m.pitch, m.yaw), (m.x, m.y, m.z))


def _check_drive(config: SimConfig, robot: RobotModel) -> None:
    d = config.drive
    pairs = (
        ("max_v", d.max_v, "max_vel_forward", robot.max_vel_forward),
        ("max_v_backwards", d.max_v_backwards, "max_vel_backward", robot.max_vel_backward),
        ("max_omega", d.max_omega, "max_yaw_rate", robot.max_yaw_rate),
        ("acc_lim_v", d.acc_lim_v, "max_acc_linear", robot.max_acc_linear),
        ("acc_lim_omega", d.acc_lim_omega, "max_acc_angular", robot.max_acc_angular),
    )
    for name, value, limit, bound in pairs:
        if value > bound:
            raise ValueError(f"sim drive.{name} = {value} exceeds the robot's {limit} = {bound}")


class Simulator:
    """Steps the robot in ``world`` and renders its sensors; see the module contracts in ARCHITECTURE.md."""

    def __init__(
        self, world: World, config: SimConfig | None = None, *, seed: int = 0, robot: RobotModel | None = None
    ) -> None:
        """``robot``: the simulated robot's geometry (default ``RobotModel()``); its drive must not exceed
        the robot's declared limits (``ValueError``)."""
        self.world = world
        self.config = config or SimConfig()
        self.robot = robot if robot is not None else RobotModel()
        _check_drive(self.config, self.robot)
        self.scene = Scene(world, self.config.grass, threads=self.config.threads)
        self.colliders = ColliderSet(world)
        self._lidar = LidarModel(self.config.lidar, self.config.grass)
        self._camera = CameraModel(self.config.camera, self.config.grass, self.scene)
        #: base_link -> LiDAR frame and base_link -> camera optical frame (4x4).
        self.T_base_lidar = mount_matrix(self.config.lidar.mount)
        T_cam = mount_matrix(self.config.camera.mount)
        self.T_base_camera = T_cam @ make_transform(R_BODY_OPTICAL, (0.0, 0.0, 0.0))
        self.seed = seed
        self.reset(seed=seed)

    # ------------------------------------------------------------------ state
    def reset(self, start: Pose2D | None = None, seed: int | None = None) -> RobotState:
        """Put the robot at rest at ``start`` (default: the world's start) at t = 0 and reseed the random
        generator with ``seed`` (default: the current seed, so an episode replays identically)."""
        if seed is not None:
            self.seed = seed
        self.rng = np.random.default_rng(self.seed)
        s = self.world.spec.start
        start = start or Pose2D(s.x, s.y, s.yaw)
        self.t = 0.0
        self.collision: Collision | None = None
        self.slope_impassable = False
        self._planar = PlanarState(start.x, start.y, start.yaw)
        self._terrain = terrain_pose(self.world, start.x, start.y, start.yaw, self.robot)
        self._imu = ImuTruth(t=0.0, linear_acceleration=self._terrain.pose.rotation().T @ [0.0, 0.0, GRAVITY])
        self._velocity = np.zeros(3)
        return self.state

    @property
    def state(self) -> RobotState:
        """Ground-truth base_link pose (odom), forward speed and yaw rate."""
        return RobotState(t=self.t, pose=self._terrain.pose, v=self._planar.v, omega=self._planar.omega)

    @property
    def wheel_contacts(self) -> np.ndarray:
        """Wheel contact points (4, 3) in odom: front-left, front-right, rear-left, rear-right."""
        return self._terrain.contacts

    def imu_truth(self) -> ImuTruth:
        """Ground-truth IMU-like quantities of the last step."""
        return self._imu

    # ------------------------------------------------------------------ motion
    def _blocked(self, nxt: PlanarState, tp: TerrainPose) -> str | None:
        # the footprint's bounding rectangle +-half_length x +-half_width against the colliders
        robot = self.robot
        ground = float(np.min(tp.contacts[:, 2]))
        return self.colliders.first_overlap(
            nxt.x,
            nxt.y,
            nxt.yaw,
            (robot.half_length, robot.half_width),
            (ground + 0.02, ground + robot.body_height),
        )

    def step(self, v_cmd: float, omega_cmd: float, dt: float) -> RobotState:
        """Advance ``dt`` seconds under the (v, omega) command. After a collision the robot stays stopped;
        a pose steeper than ``robot.max_slope_deg`` is refused (the robot stops, ``slope_impassable``)."""
        if dt <= 0.0:
            return self.state
        cfg = self.config.drive
        prev_pose = self._terrain.pose
        n_sub = max(1, int(np.ceil(dt / cfg.max_substep - 1e-9)))
        h = dt / n_sub
        max_tilt = np.deg2rad(self.robot.max_slope_deg)
        t0 = self.t
        for k in range(n_sub):
            if self.collision is not None:
                self._planar = stopped(self._planar)
                break
            nxt = advance(self._planar, v_cmd, omega_cmd, h, cfg)
            tp = terrain_pose(self.world, nxt.x, nxt.y, nxt.yaw, self.robot)
            if tp.tilt > max_tilt:
                self.slope_impassable = True
                self._planar = stopped(self._planar)
                continue
            hit = self._blocked(nxt, tp)
            if hit is not None:
                self.collision = Collision(hit, t0 + (k + 1) * h, (nxt.x, nxt.y))
                logger.info("collision with %s at t=%.2f s", hit, self.collision.t)
                self._planar = stopped(self._planar)
                break
            self.slope_impassable = False
            self._planar, self._terrain = nxt, tp
        self.t = t0 + dt
        self._update_imu(prev_pose.matrix(), dt)
        return self.state

    def _update_imu(self, T_prev: np.ndarray, dt: float) -> None:
        T = self._terrain.pose.matrix()
        velocity = (T[:3, 3] - T_prev[:3, 3]) / dt
        accel = (velocity - self._velocity) / dt
        R = T[:3, :3]
        omega = rotation_vector(T_prev[:3, :3].T @ R) / dt
        self._velocity = velocity
        specific = R.T @ (accel + np.array([0.0, 0.0, GRAVITY]))
        self._imu = ImuTruth(
            t=self.t, linear_acceleration=specific, angular_velocity=omega, velocity=velocity
        )

    # ------------------------------------------------------------------ sensors
    @property
    def T_odom_base(self) -> np.ndarray:
        """4x4 base_link -> odom of the current pose."""
        return self._terrain.pose.matrix()

    def lidar_scan(self) -> LidarScan:
        """A LiDAR sweep at the current pose: points (N, 3) float32 in the sensor frame, labels (N,) uint8."""
        return self._lidar.scan(self.scene, self.T_odom_base @ self.T_base_lidar, self.t, self.rng)

    def camera_frame(self) -> CameraFrame:
        """A camera image at the current pose (``sensor_pose`` = optical frame in odom)."""
        return self._camera.render(self.scene, self.T_odom_base @ self.T_base_camera, self.t, self.rng)
