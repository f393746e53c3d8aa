"""The timed elastic band: poses (x, y, theta) and the time gaps between them; initialisation from a path,
automatic resizing around ``dt_ref`` and the warm-start update (prune behind the robot, move the ends)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stack.core.transforms import wrap_angle


@dataclass
class Band:
    """One candidate trajectory: ``poses`` (n, 3) x, y, theta; ``dts`` (n - 1,) s between the poses."""

    poses: np.ndarray
    dts: np.ndarray
    cost: float = math.inf
    selected: bool = False
    signature: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        return len(self.poses)

    def duration(self) -> float:
        return float(np.sum(self.dts))


def polyline_yaws(xy: np.ndarray, start_yaw: float, goal_yaw: float) -> np.ndarray:
    """Headings along a sampled polyline (n, 2): direction of travel inside, given values at both ends."""
    d = np.diff(xy, axis=0)
    seg = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.empty(len(xy))
    yaw[0] = start_yaw
    yaw[-1] = goal_yaw
    if len(xy) > 2:
        # Mean of the two adjacent segment directions (on the circle).
        a, b = seg[:-1], seg[1:]
        yaw[1:-1] = np.arctan2(np.sin(a) + np.sin(b), np.cos(a) + np.cos(b))
    return yaw


def band_from_path(
    path: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    spacing: float,
    max_vel_x: float,
    max_vel_theta: float,
    min_samples: int,
) -> Band:
    """A band along the polyline ``path`` (K, 2) from pose ``start`` to pose ``goal`` (3,), poses every
    ``spacing`` m (at least ``min_samples``), time gaps from the speed limits."""
    pts = np.vstack([start[:2], np.asarray(path, dtype=float).reshape(-1, 2), goal[:2]])
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-6])
    pts = pts[keep]
    if len(pts) < 2:
        pts = np.vstack([start[:2], goal[:2]])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(min_samples, int(math.ceil(s[-1] / max(spacing, 1e-3))) + 1)
    q = np.linspace(0.0, s[-1], n)
    xy = np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], axis=1)
    if s[-1] < 1e-6:  # turning on the spot: spread the rotation over the poses
        yaw = start[2] + wrap_angle(goal[2] - start[2]) * np.linspace(0.0, 1.0, n)
    else:
        yaw = polyline_yaws(xy, float(start[2]), float(goal[2]))
    poses = np.column_stack([xy, yaw])
    dpos = np.hypot(*np.diff(xy, axis=0).T)
    dth = np.abs(wrap_angle(np.diff(yaw)))
    dts = np.maximum.reduce([dpos / max_vel_x, dth / max_vel_theta, np.full(n - 1, 0.05)])
    return Band(poses=poses, dts=dts)


def resize_band(band: Band, dt_ref: float, dt_hysteresis: float, min_samples: int, max_samples: int) -> None:
    """Insert a pose in gaps longer than dt_ref + hysteresis, merge gaps shorter than dt_ref - hysteresis
    (one pass, in place; the first and last poses never move)."""
    poses, dts = list(band.poses), list(band.dts)
    i = 0
    while i < len(dts):
        n = len(poses)
        if dts[i] > dt_ref + dt_hysteresis and n < max_samples:
            a, b = poses[i], poses[i + 1]
            mid = np.array([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), a[2] + 0.5 * wrap_angle(b[2] - a[2])])
            half = 0.5 * dts[i]
            poses.insert(i + 1, mid)
            dts[i : i + 1] = [half, half]
            i += 2
        elif dts[i] < dt_ref - dt_hysteresis and n > min_samples:
            if i < len(dts) - 1:  # remove pose i+1, the next gap absorbs this one
                dts[i + 1] += dts[i]
                del dts[i]
                del poses[i + 1]
            elif i > 0:  # last gap: remove pose i instead (the goal stays)
                dts[i - 1] += dts[i]
                del dts[i]
                del poses[i]
            i += 1
        else:
            i += 1
    band.poses = np.asarray(poses)
    band.dts = np.asarray(dts)


def update_band(band: Band, start: np.ndarray, goal: np.ndarray, min_samples: int) -> bool:
    """Warm start: drop the poses the robot has passed, pin the ends to ``start`` and ``goal`` (3,).

    Returns False when the band is no longer usable (fewer than two poses left).
    """
    p = band.poses
    look = max(1, min(len(p) - 1, len(p) // 2 + 1))
    d = np.hypot(p[:look, 0] - start[0], p[:look, 1] - start[1])
    k = int(np.argmin(d))
    if k > 0 and len(p) - k >= 2:
        band.poses = p[k:].copy()
        band.dts = band.dts[k:].copy()
    band.poses[0] = start
    band.poses[-1] = goal
    if band.n < 2:
        return False
    if band.n < min_samples:
        resample = band_from_path(
            band.poses[1:-1, :2],
            start,
            goal,
            spacing=1e9,
            max_vel_x=1.0,
            max_vel_theta=1.0,
            min_samples=min_samples,
        )
        total = band.duration()
        resample.dts = np.full(resample.n - 1, max(total, 0.1) / (resample.n - 1))
        band.poses, band.dts = resample.poses, resample.dts
    return True
