"""The 15-state kinematic model: world-frame pose, body-frame velocities and accelerations
(robot_localization's).

State ``x`` (15,): x y z (m, world), roll pitch yaw (rad, R = Rz Ry Rx), vx vy vz (m/s, body),
vroll vpitch vyaw (rad/s, body), ax ay az (m/s^2, body, gravity removed). Scalar ``math`` on purpose:
these run ~10^5 times per replayed minute and numpy's per-call overhead dominates 3x3 work.
"""

from __future__ import annotations

import math

import numpy as np

POS = slice(0, 3)
ORI = slice(3, 6)
LIN_VEL = slice(6, 9)
ANG_VEL = slice(9, 12)
ACC = slice(12, 15)
#: State indices held at zero in 2D mode.
TWO_D_INDICES = np.array([2, 3, 4, 8, 9, 10, 14])
ANGLE_INDICES = np.array([3, 4, 5])


def rotation_and_derivatives(roll: float, pitch: float, yaw: float) -> tuple[np.ndarray, ...]:
    """R = Rz(yaw) Ry(pitch) Rx(roll) and its partial derivatives dR/droll, dR/dpitch, dR/dyaw."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    R = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    dr = np.array(
        [
            [0.0, cy * sp * cr + sy * sr, -cy * sp * sr + sy * cr],
            [0.0, sy * sp * cr - cy * sr, -sy * sp * sr - cy * cr],
            [0.0, cp * cr, -cp * sr],
        ]
    )
    dp = np.array(
        [
            [-cy * sp, cy * cp * sr, cy * cp * cr],
            [-sy * sp, sy * cp * sr, sy * cp * cr],
            [-cp, -sp * sr, -sp * cr],
        ]
    )
    dy = np.array(
        [
            [-sy * cp, -sy * sp * sr - cy * cr, -sy * sp * cr + cy * sr],
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [0.0, 0.0, 0.0],
        ]
    )
    return R, dr, dp, dy


def euler_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """E with d(roll, pitch, yaw)/dt = E @ body angular velocity (clamped near pitch = +-90 deg)."""
    sr, cr = math.sin(roll), math.cos(roll)
    cp = math.cos(pitch)
    cp = cp if abs(cp) > 1e-6 else 1e-6
    tp = math.sin(pitch) / cp
    return np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr], [0.0, sr / cp, cr / cp]])


def _euler_rate_derivatives(roll: float, pitch: float) -> tuple[np.ndarray, np.ndarray]:
    sr, cr = math.sin(roll), math.cos(roll)
    cp = math.cos(pitch)
    cp = cp if abs(cp) > 1e-6 else 1e-6
    sp = math.sin(pitch)
    tp, sec2 = sp / cp, 1.0 / (cp * cp)
    d_roll = np.array([[0.0, cr * tp, -sr * tp], [0.0, -sr, -cr], [0.0, cr / cp, -sr / cp]])
    d_pitch = np.array([[0.0, sr * sec2, cr * sec2], [0.0, 0.0, 0.0], [0.0, sr * sp * sec2, cr * sp * sec2]])
    return d_roll, d_pitch


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def transition(x: np.ndarray, dt: float) -> np.ndarray:
    """Propagate the (15,) state by ``dt`` seconds (constant acceleration and body rates)."""
    out = x.copy()
    R = rotation_and_derivatives(x[3], x[4], x[5])[0]
    out[POS] = x[POS] + R @ (x[LIN_VEL] * dt + 0.5 * x[ACC] * dt * dt)
    ori = x[ORI] + euler_rate_matrix(x[3], x[4]) @ x[ANG_VEL] * dt
    out[3], out[4], out[5] = _wrap(ori[0]), _wrap(ori[1]), _wrap(ori[2])
    out[LIN_VEL] = x[LIN_VEL] + x[ACC] * dt
    return out


def transition_jacobian(x: np.ndarray, dt: float) -> np.ndarray:
    """(15, 15) d transition / d x, analytic."""
    F = np.eye(15)
    R, dr, dp, dy = rotation_and_derivatives(x[3], x[4], x[5])
    F[POS, LIN_VEL] = R * dt
    F[POS, ACC] = 0.5 * R * dt * dt
    body = x[LIN_VEL] * dt + 0.5 * x[ACC] * dt * dt
    F[POS, 3] = dr @ body
    F[POS, 4] = dp @ body
    F[POS, 5] = dy @ body
    F[ORI, ANG_VEL] = euler_rate_matrix(x[3], x[4]) * dt
    de_r, de_p = _euler_rate_derivatives(x[3], x[4])
    w = x[ANG_VEL]
    F[ORI, 3] += de_r @ w * dt
    F[ORI, 4] += de_p @ w * dt
    F[LIN_VEL, ACC] = np.eye(3) * dt
    return F
