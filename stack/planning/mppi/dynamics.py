"""The skid-steer / differential-drive kinematic model of the rollouts: the sampled controls clipped to the
acceleration and velocity limits, then integrated as a unicycle, every sample in one compiled loop (numba:
about 4x faster than the same steps as numpy array operations over the batch, which need one pass over
(B, T) arrays per operation)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from stack.planning.mppi.config import MPPIConfig


@dataclass(frozen=True)
class KinematicLimits:
    """Speed (m/s), yaw-rate (rad/s) and acceleration (m/s^2, rad/s^2) limits of the rollouts.

    ``vx_min`` <= 0 is the reverse limit; ``ax_min`` < 0 the deceleration limit (towards zero speed).
    """

    vx_max: float
    vx_min: float
    wz_max: float
    ax_max: float
    ax_min: float
    az_max: float

    @classmethod
    def from_config(cls, config: MPPIConfig) -> KinematicLimits:
        """The limits written in an :class:`MPPIConfig`."""
        return cls(config.vx_max, config.vx_min, config.wz_max, config.ax_max, config.ax_min, config.az_max)

    def __post_init__(self) -> None:
        if not (self.vx_min <= 0.0 < self.vx_max and self.wz_max > 0.0):
            raise ValueError(f"need vx_min <= 0 < vx_max and wz_max > 0, got {self}")
        if not (self.ax_max > 0.0 > self.ax_min and self.az_max > 0.0):
            raise ValueError(f"need ax_min < 0 < ax_max and az_max > 0, got {self}")


@dataclass(frozen=True)
class Rollouts:
    """Sampled trajectories: the poses x, y, yaw after each step and the velocities v, w the robot follows
    (the commands ``raw_v``, ``raw_w`` clipped to the limits), all (B, T)."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    w: np.ndarray
    raw_v: np.ndarray
    raw_w: np.ndarray


def rollout(  # noqa: PLR0917
    raw_v: np.ndarray,
    raw_w: np.ndarray,
    pose: tuple[float, float, float],
    v0: float,
    w0: float,
    limits: KinematicLimits,
    dt: float,
) -> Rollouts:
    """Roll commands ``raw_v``, ``raw_w`` (B, T) out from ``pose`` (x, y, yaw) at speed ``v0``, ``w0``.

    Each step's command is clipped to the acceleration limits around the previous step's velocity
    (deceleration ``ax_min`` towards zero speed, ``ax_max`` away from it), then to the velocity limits (which
    win when the robot starts outside them); a step moves along the heading it starts with, then turns.
    """
    raw_v = np.ascontiguousarray(raw_v, dtype=np.float64)
    raw_w = np.ascontiguousarray(raw_w, dtype=np.float64)
    out = [np.empty_like(raw_v) for _ in range(5)]
    lim = limits
    _rollout(
        raw_v, raw_w, float(pose[0]), float(pose[1]), float(pose[2]), float(v0), float(w0),
        lim.vx_min, lim.vx_max, lim.wz_max, lim.ax_max * dt, -lim.ax_min * dt, lim.az_max * dt, dt, *out,
    )  # fmt: skip
    x, y, yaw, v, w = out
    return Rollouts(x, y, yaw, v, w, raw_v, raw_w)


@numba.njit(cache=True, nogil=True)
def _rollout(raw_v, raw_w, x0, y0, yaw0, v0, w0, vmin, vmax, wmax, dv_up, dv_down, dw, dt, x, y, yaw, v, w):  # noqa: E501, PLR0917
    for b in range(raw_v.shape[0]):
        vp, wp = v0, w0
        px, py, pyaw = x0, y0, yaw0
        for k in range(raw_v.shape[1]):
            lo, hi = (vp - dv_down, vp + dv_up) if vp >= 0.0 else (vp - dv_up, vp + dv_down)
            vk = min(max(min(max(raw_v[b, k], lo), hi), vmin), vmax)
            wk = min(max(min(max(raw_w[b, k], wp - dw), wp + dw), -wmax), wmax)
            px += vk * math.cos(pyaw) * dt
            py += vk * math.sin(pyaw) * dt
            pyaw += wk * dt
            x[b, k], y[b, k], yaw[b, k], v[b, k], w[b, k] = px, py, pyaw, vk, wk
            vp, wp = vk, wk
