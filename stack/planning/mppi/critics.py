"""The path, goal and motion critics of the MPPI controller, vectorised over the batch (Nav2's semantics).

Every critic adds ``(weight * term) ** power`` to the samples' costs (B,): the trajectories are x, y, yaw,
v (B, T); the path is the pruned global plan resampled every ``path_spacing`` m (P, 2), with
``valid`` (P,) marking the points that are not in collision on the costmap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from stack.core.messages import INSCRIBED, UNKNOWN, Costmap
from stack.core.transforms import wrap_angle
from stack.planning.mppi.config import MPPIConfig
from stack.planning.mppi.dynamics import Rollouts


@dataclass(frozen=True)
class PathContext:
    """What the critics know of the plan: ``path`` (P, 2) from the point closest to the robot, ``s`` (P,)
    arc length, ``valid`` (P,) not in collision, the goal (plan end) ``goal`` (2,) and ``goal_yaw`` (the
    last segment's heading), the robot pose (3,) and its distance to the goal."""

    path: np.ndarray
    s: np.ndarray
    valid: np.ndarray
    goal: np.ndarray
    goal_yaw: float
    robot: np.ndarray
    goal_dist: float


def prune_and_resample(plan: np.ndarray, robot_xy: np.ndarray, prune: float, spacing: float) -> np.ndarray:
    """The plan (N, 2) from its point closest to the robot to ``prune`` m along it, resampled every
    ``spacing`` m (end point kept)."""
    k0 = int(np.argmin(np.hypot(plan[:, 0] - robot_xy[0], plan[:, 1] - robot_xy[1])))
    seg = plan[k0:]
    if len(seg) == 1:
        return seg.copy()
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(seg, axis=0).T))])
    end = min(float(s[-1]), prune)
    q = np.arange(0.0, end, spacing)
    q = np.append(q, end) if len(q) == 0 or end - q[-1] > 1e-9 else q
    return np.stack([np.interp(q, s, seg[:, 0]), np.interp(q, s, seg[:, 1])], axis=1)


def path_context(plan: np.ndarray, robot: np.ndarray, costmap: Costmap, config: MPPIConfig) -> PathContext:
    """Prune and resample the plan (N, 2, at least one point) and mark its points in collision."""
    goal = plan[-1].astype(float)
    if len(plan) >= 2 and np.hypot(*(plan[-1] - plan[-2])) > 1e-9:
        d = plan[-1] - plan[-2]
        goal_yaw = math.atan2(d[1], d[0])
    else:
        goal_yaw = math.atan2(goal[1] - robot[1], goal[0] - robot[0])
    path = prune_and_resample(plan, robot[:2], config.prune_distance, config.path_spacing)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    ij = costmap.world_to_cell(path)
    inside = costmap.in_bounds(ij)
    cost = np.full(len(path), UNKNOWN, dtype=np.int64)
    cost[inside] = costmap.data[ij[inside, 0], ij[inside, 1]]
    valid = (cost < INSCRIBED) | ((cost == UNKNOWN) & (config.unknown_cost < INSCRIBED))
    return PathContext(path, s, valid, goal, goal_yaw, robot, float(np.hypot(*(goal - robot[:2]))))


def furthest_reached(r: Rollouts, ctx: PathContext) -> int:
    """Nav2's furthest reached path point: over the batch, the largest index of the path point closest to a
    trajectory's end."""
    return int(_furthest(np.ascontiguousarray(r.x[:, -1]), np.ascontiguousarray(r.y[:, -1]), ctx.path))


@numba.njit(cache=True, nogil=True)
def _furthest(ex: np.ndarray, ey: np.ndarray, path: np.ndarray) -> int:
    best = 0
    for b in range(ex.shape[0]):
        k, dmin = 0, np.inf
        for j in range(path.shape[0]):
            d = (path[j, 0] - ex[b]) ** 2 + (path[j, 1] - ey[b]) ** 2
            if d < dmin:
                k, dmin = j, d
        best = max(best, k)
    return best


def _add(costs: np.ndarray, term: np.ndarray, weight: float, power: int) -> None:
    costs += (weight * term) ** power if power > 1 else weight * term


def constraint_critic(costs: np.ndarray, r: Rollouts, cfg: MPPIConfig) -> None:
    """ConstraintCritic: the speed the sampled commands asked beyond the limits (the rollouts themselves
    keep to them), integrated over the horizon."""
    excess = np.abs(r.raw_v - r.v).sum(axis=1) * cfg.model_dt
    _add(costs, excess, cfg.constraint_weight, cfg.constraint_power)


def goal_critic(costs: np.ndarray, r: Rollouts, ctx: PathContext, cfg: MPPIConfig) -> None:
    """GoalCritic: near the goal, the mean distance of the trajectory to it."""
    if ctx.goal_dist >= cfg.goal_threshold:
        return
    d = np.hypot(r.x - ctx.goal[0], r.y - ctx.goal[1]).mean(axis=1)
    _add(costs, d, cfg.goal_weight, cfg.goal_power)


def goal_angle_critic(costs: np.ndarray, r: Rollouts, ctx: PathContext, cfg: MPPIConfig) -> None:
    """GoalAngleCritic: very near the goal, the mean heading error to the goal's heading."""
    if ctx.goal_dist >= cfg.goal_angle_threshold:
        return
    e = np.abs(wrap_angle(r.yaw - ctx.goal_yaw)).mean(axis=1)
    _add(costs, e, cfg.goal_angle_weight, cfg.goal_angle_power)


def prefer_forward_critic(costs: np.ndarray, r: Rollouts, ctx: PathContext, cfg: MPPIConfig) -> None:
    """PreferForwardCritic: away from the goal, the distance driven in reverse."""
    if ctx.goal_dist < cfg.prefer_forward_threshold:
        return
    back = np.maximum(-r.v, 0.0).sum(axis=1) * cfg.model_dt
    _add(costs, back, cfg.prefer_forward_weight, cfg.prefer_forward_power)


def path_align_critic(
    costs: np.ndarray, r: Rollouts, ctx: PathContext, furthest: int, cfg: MPPIConfig
) -> None:
    """PathAlignCritic: the mean distance of the (strided) trajectory points to the path point at the same
    arc length, over the path up to the furthest reached point; off near the goal, before the samples
    reach ``offset_from_furthest`` points along, and when too much of that path is in collision."""
    n = furthest
    if ctx.goal_dist < cfg.path_align_threshold or n < max(cfg.path_align_offset_from_furthest, 2):
        return
    invalid = np.cumsum(~ctx.valid[:n])
    ratio = invalid / max(n, 1)
    if np.any((ratio > cfg.path_align_max_path_occupancy_ratio) & (invalid > 2)):
        return
    term = _align(r.x, r.y, cfg.path_align_trajectory_point_step, ctx.path[:n], ctx.s[:n], ctx.valid[:n])
    _add(costs, term, cfg.path_align_weight, cfg.path_align_power)


def path_follow_critic(
    costs: np.ndarray, r: Rollouts, ctx: PathContext, furthest: int, cfg: MPPIConfig
) -> None:
    """PathFollowCritic: the distance from the trajectory's end to the first valid path point
    ``offset_from_furthest`` points beyond the furthest reached one (drives progress along the path)."""
    last = len(ctx.path) - 1
    if last < 1 or ctx.goal_dist < cfg.path_follow_threshold:
        return
    k = min(furthest + cfg.path_follow_offset_from_furthest, last)
    while k < last - 1 and not ctx.valid[k]:
        k += 1
    d = np.hypot(r.x[:, -1] - ctx.path[k, 0], r.y[:, -1] - ctx.path[k, 1])
    _add(costs, d, cfg.path_follow_weight, cfg.path_follow_power)


def path_angle_critic(
    costs: np.ndarray, r: Rollouts, ctx: PathContext, furthest: int, cfg: MPPIConfig
) -> None:
    """PathAngleCritic: while the robot faces away from the path point ``offset_from_furthest`` beyond the
    furthest reached one by more than ``max_angle_to_furthest``, the mean heading error of the trajectory
    to that point (turn towards the path first)."""
    if ctx.goal_dist < cfg.path_angle_threshold:
        return
    k = min(furthest + cfg.path_angle_offset_from_furthest, len(ctx.path) - 1)
    px, py = ctx.path[k]
    rx, ry, ryaw = ctx.robot
    if abs(wrap_angle(math.atan2(py - ry, px - rx) - ryaw)) < cfg.path_angle_max_angle_to_furthest:
        return
    bearing = np.arctan2(py - r.y, px - r.x)
    e = np.abs(wrap_angle(r.yaw - bearing)).mean(axis=1)
    _add(costs, e, cfg.path_angle_weight, cfg.path_angle_power)


@numba.njit(cache=True, nogil=True)
def _align(x, y, step, path, s, valid):  # noqa: PLR0917
    """Mean distance of every ``step``-th trajectory point to the valid path point nearest in arc length."""
    out = np.zeros(x.shape[0])
    n = path.shape[0]
    for b in range(x.shape[0]):
        total, count, dist, j = 0.0, 0, 0.0, 0
        px, py = x[b, 0], y[b, 0]
        for k in range(step, x.shape[1], step):
            dist += math.hypot(x[b, k] - px, y[b, k] - py)
            px, py = x[b, k], y[b, k]
            while j + 1 < n and abs(s[j + 1] - dist) <= abs(s[j] - dist):
                j += 1
            if valid[j]:
                total += math.hypot(path[j, 0] - px, path[j, 1] - py)
                count += 1
        out[b] = total / count if count > 0 else 0.0
    return out
