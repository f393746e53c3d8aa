"""Skid-steer kinematics of the simulated robot and its pose on the terrain.

The planar state (x, y, yaw, v, omega) of base_link follows the commanded (v, omega) through velocity
limits, a first-order lag and acceleration limits. Height, roll and pitch come from the terrain under the
four wheels: a least-squares plane through the wheel contact heights, with base_link ``base_height`` above
the contact plane along its normal, so each wheel's contact point lies on that plane.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from stack.core import Pose3D, RobotModel, wrap_angle
from stack.sim.config import DriveConfig
from stack.worlds import World


@dataclass(frozen=True)
class PlanarState:
    """Planar kinematic state: base_link (x, y) in odom (m), yaw (rad), v (m/s), omega (rad/s)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    v: float = 0.0
    omega: float = 0.0


def _approach(value: float, target: float, h: float, tau: float, acc: float) -> float:
    """One sub-step of a first-order lag towards ``target`` with the change clipped to ``acc * h``."""
    alpha = 1.0 if tau <= 0.0 else 1.0 - np.exp(-h / tau)
    return value + float(np.clip((target - value) * alpha, -acc * h, acc * h))


def advance(s: PlanarState, v_cmd: float, omega_cmd: float, h: float, cfg: DriveConfig) -> PlanarState:
    """Integrate one sub-step of length ``h`` (s): limits, response, then an exact arc for the motion."""
    v_target = float(np.clip(v_cmd, -cfg.max_v_backwards, cfg.max_v))
    w_target = float(np.clip(omega_cmd, -cfg.max_omega, cfg.max_omega))
    v = _approach(s.v, v_target, h, cfg.time_constant, cfg.acc_lim_v)
    w = _approach(s.omega, w_target, h, cfg.time_constant, cfg.acc_lim_omega)
    dyaw = w * h
    if abs(dyaw) < 1e-9:
        dx, dy = v * h * np.cos(s.yaw), v * h * np.sin(s.yaw)
    else:
        r = v / w
        dx = r * (np.sin(s.yaw + dyaw) - np.sin(s.yaw))
        dy = -r * (np.cos(s.yaw + dyaw) - np.cos(s.yaw))
    return PlanarState(s.x + float(dx), s.y + float(dy), float(wrap_angle(s.yaw + dyaw)), v, w)


def stopped(s: PlanarState) -> PlanarState:
    """The same pose at rest."""
    return replace(s, v=0.0, omega=0.0)


@dataclass(frozen=True)
class TerrainPose:
    """The robot on the terrain: base_link ``pose`` (odom), wheel contact points (4, 3) and the tilt (rad)."""

    pose: Pose3D
    contacts: np.ndarray
    tilt: float


def terrain_pose(world: World, x: float, y: float, yaw: float, robot: RobotModel) -> TerrainPose:
    """Place base_link at planar (x, y, yaw) on the terrain (two fixed-point passes of the contact plane)."""
    offsets = robot.wheel_offsets
    wheel_x, wheel_y = 0.5 * robot.wheel_base, 0.5 * robot.track_width
    c, s = np.cos(yaw), np.sin(yaw)
    heading = np.array([[c, -s], [s, c]])
    centre = np.array([x, y], dtype=float)  # ground point under base_link along the plane normal
    for _ in range(2):
        xy = centre + offsets @ heading.T
        h = np.asarray(world.ground_height(xy[:, 0], xy[:, 1]), dtype=float)
        # least-squares plane h = a + b*u + c*v in the heading frame (u forward, v left) through the 4 wheels
        # (FL, FR, RL, RR at u = +-wheel_x, v = +-wheel_y): closed form of the normal equations
        a = 0.25 * float(h.sum())
        b = (h[0] + h[1] - h[2] - h[3]) / (4.0 * wheel_x)
        cc = (h[0] - h[1] + h[2] - h[3]) / (4.0 * wheel_y)
        pitch = float(np.arctan(-b))
        roll = float(np.arcsin(cc / np.sqrt(1.0 + b * b + cc * cc)))
        n_body = np.array([np.sin(pitch) * np.cos(roll), -np.sin(roll), np.cos(pitch) * np.cos(roll)])
        n_xy = heading @ n_body[:2]
        centre = np.array([x, y]) - robot.base_height * n_xy
    z = a + robot.base_height * n_body[2]
    pose = Pose3D(float(x), float(y), float(z), roll, pitch, float(yaw))
    R = pose.rotation()
    local = np.c_[offsets, np.full(4, -robot.base_height)]
    contacts = local @ R.T + np.array([x, y, z])
    tilt = float(np.arccos(np.clip(n_body[2], -1.0, 1.0)))
    return TerrainPose(pose, contacts, tilt)
