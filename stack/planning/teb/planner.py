"""``TEBPlanner``: one local-planning cycle — local goal and via-points from the global plan, obstacle field
from the local costmap, warm-started candidate bands in distinct homotopy classes, joint LM optimisation,
selection with hysteresis, footprint feasibility check, command extraction and failure detection (stalls
and oscillations re-seed the bands). The goal check and the recoveries are the local planner stage's
(:mod:`stack.planning.local`)."""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from stack.core.geometry import polyline_length, pose_spread
from stack.core.messages import LETHAL, Costmap, RobotState, VelocityCommand
from stack.core.robot import RobotModel
from stack.core.transforms import wrap_angle
from stack.planning.costmaps import footprint_collides
from stack.planning.local.base import FailureReason, LocalPlan
from stack.planning.local.recoveries import OscillationDetector
from stack.planning.teb.band import Band, band_from_path, update_band
from stack.planning.teb.config import TEBConfig
from stack.planning.teb.homotopy import explore_paths, same_class, winding_signature
from stack.planning.teb.obstacles import ObstacleField, build_obstacle_field
from stack.planning.teb.optimizer import optimize

log = logging.getLogger(__name__)

__all__ = ["Candidate", "FailureReason", "LocalPlan", "TEBPlanner", "local_goal_and_vias"]


@dataclass(frozen=True)
class Candidate:
    """One optimised band: poses (n, 3), time gaps (n-1,), cost, winding signature, footprint feasibility."""

    band: np.ndarray
    dts: np.ndarray
    cost: float
    signature: np.ndarray
    feasible: bool


def local_goal_and_vias(
    plan: np.ndarray, robot_xy: np.ndarray, lookahead: float, sep: float, costmap: Costmap
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The local goal pose (3,) at ``lookahead`` m along the plan from its point closest to the robot (kept
    inside the costmap), the via-points (V, 2) every ``sep`` m before it, the pruned plan (K, 2), and
    whether the local goal is the plan's end."""
    k0 = int(np.argmin(np.hypot(plan[:, 0] - robot_xy[0], plan[:, 1] - robot_xy[1])))
    seg = plan[k0:]
    if len(seg) == 1:
        seg = np.vstack([robot_xy, seg])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(seg, axis=0).T))])
    inside = costmap.in_bounds(costmap.world_to_cell(seg))
    limit = lookahead
    if not inside.all():
        first_out = int(np.argmin(inside)) if not inside[0] else int(np.argmax(~inside))
        limit = min(limit, s[max(first_out - 1, 0)]) if first_out > 0 else limit
    is_end = s[-1] <= limit + 1e-9
    s_goal = min(s[-1], limit)
    gx, gy = np.interp(s_goal, s, seg[:, 0]), np.interp(s_goal, s, seg[:, 1])
    ds = 0.3
    a = np.array(
        [np.interp(max(s_goal - ds, 0.0), s, seg[:, 0]), np.interp(max(s_goal - ds, 0.0), s, seg[:, 1])]
    )
    b = np.array(
        [np.interp(min(s_goal + ds, s[-1]), s, seg[:, 0]), np.interp(min(s_goal + ds, s[-1]), s, seg[:, 1])]
    )
    d = b - a
    yaw = math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-6 else math.atan2(gy - robot_xy[1], gx - robot_xy[0])
    q = np.arange(sep, s_goal - 0.5 * sep, sep)
    vias = (
        np.stack([np.interp(q, s, seg[:, 0]), np.interp(q, s, seg[:, 1])], axis=1)
        if len(q)
        else np.zeros((0, 2))
    )
    keep = s <= s_goal
    pruned = np.vstack([seg[keep], [gx, gy]])
    return np.array([gx, gy, yaw]), vias, pruned, is_end


@functools.cache
def compile_kernels() -> None:
    """Run the optimiser and the homotopy exploration once on a small scene (once per process), so that their
    compiled kernels are loaded from numba's cache (or compiled) before the first cycle, whose
    ``max_planning_time`` budget would otherwise be spent on it."""
    data = np.zeros((40, 60), dtype=np.uint8)
    data[16:24, 28:32] = LETHAL
    cm = Costmap(t=0.0, frame="odom", data=data, resolution=0.1, origin=(0.0, 0.0))
    cfg, robot = TEBConfig(max_planning_time=None), RobotModel()
    start, goal = np.array([0.5, 2.0, 0.0]), np.array([5.5, 2.0, 0.0])
    fld = build_obstacle_field(cm, (0.5, 2.0), 0.0, 6.0)
    paths = explore_paths(
        start[:2], goal[:2], fld, clearance=0.3, keypoint_offset=0.5, corridor_width=3.0, max_obstacles=2
    )
    bands = [
        band_from_path(p[1:-1], start, goal, spacing=0.45, max_vel_x=1.5, max_vel_theta=2.0, min_samples=3)
        for p in paths[:2]
    ]
    optimize(bands, cfg, fld, v0=0.0, w0=0.0, via=np.array([[3.0, 2.0]]), robot=robot)
    exponent = cfg.model_copy(update={"obstacle_cost_exponent": 2.0, "no_outer_iterations": 1})
    optimize(bands, exponent, fld, v0=0.0, w0=0.0, via=np.zeros((0, 2)), robot=robot)


class TEBPlanner:
    """Timed-Elastic-Band local planner with homotopy-class exploration (stateful: warm starts)."""

    def __init__(self, config: TEBConfig | None = None, *, robot: RobotModel | None = None) -> None:
        """``robot``: the footprint planned for (default ``RobotModel()``)."""
        compile_kernels()
        self.config = config if config is not None else TEBConfig()
        self.robot = robot if robot is not None else RobotModel()
        self.bands: list[Band] = []
        self._goal: np.ndarray | None = None
        self._osc = _oscillation_detector(self.config)
        self._samples = self.robot.footprint_samples(0.1)
        self._stalled = 0  # consecutive ok cycles with a ~zero command
        self._ok_poses: list[np.ndarray] = []  # robot poses of the last ok cycles (stall_progress_cycles)
        self._moving = 0  # consecutive cycles with a moving command
        self.clearance = self.config.min_obstacle_dist  # min_obstacle_dist the optimiser uses now
        self.stall_resets = 0

    def set_config(self, config: TEBConfig) -> None:
        """Apply a new config between cycles, keeping the warm-start bands."""
        self.config = config
        self._osc = _oscillation_detector(config)
        self.clearance = config.min_obstacle_dist

    def reset(self) -> None:
        """Forget the bands and the failure history (new goal or new episode)."""
        self.bands = []
        self._goal = None
        self._osc.clear()
        self.clearance = self.config.min_obstacle_dist
        self._stalled = self._moving = 0
        self._ok_poses = []

    # ------------------------------------------------------------------ cycle
    def step(
        self, state: RobotState, global_plan: np.ndarray, local_costmap: Costmap, *, t: float
    ) -> LocalPlan:
        """One planning cycle (:meth:`stack.planning.local.LocalPlanner.step`). ``global_plan``: (N, 2)
        metres in the costmap frame, start first."""
        cfg = self.config
        t0 = time.perf_counter()
        deadline = None if cfg.max_planning_time is None else t0 + cfg.max_planning_time
        robot = np.array([state.pose.x, state.pose.y, state.pose.yaw])
        plan = np.asarray(global_plan, dtype=float).reshape(-1, 2)
        if len(plan) == 0:
            return self._fail(t, t0, robot, "goal_unreachable")
        lookahead = cfg.max_global_plan_lookahead_dist
        goal, vias, pruned, is_end = local_goal_and_vias(
            plan, robot[:2], lookahead, cfg.global_plan_viapoint_sep, local_costmap
        )
        radius = lookahead + cfg.obstacle_window_margin + self.robot.half_length
        fld = build_obstacle_field(
            local_costmap,
            (robot[0], robot[1]),
            robot[2],
            radius,
            behind_dist=cfg.costmap_obstacles_behind_robot_dist,
        )
        if is_end and float(fld.distance(goal[None, :2])[0]) < 0.0:
            return self._fail(t, t0, robot, "goal_unreachable")
        self._prepare_bands(robot, goal, pruned, fld, state.v)
        ocfg = cfg
        if self.clearance < cfg.min_obstacle_dist:
            ocfg = cfg.model_copy(update={"min_obstacle_dist": self.clearance})
        costs, done = optimize(
            self.bands, ocfg, fld, v0=state.v, w0=state.omega, via=vias, robot=self.robot, deadline=deadline
        )
        if done == 0:
            return self._fail(t, t0, robot, "timeout")
        cands, chosen = self._choose(costs, fld, local_costmap)
        if chosen < 0:
            return self._fail(t, t0, robot, "no_feasible_trajectory", cands=cands, goal=goal)
        for i, b in enumerate(self.bands):
            b.selected = i == chosen
        best = self.bands[chosen]
        v, w = self._command(best)
        self._note_stall(v, w, robot)
        if self._osc.update(v, w):
            self._osc.clear()
            self._lower_clearance()
            if cfg.oscillation_reseed:
                self._drop_bands()
            return self._fail(t, t0, robot, "oscillating", cands=cands, goal=goal)
        return LocalPlan(
            t,
            VelocityCommand(t, v, w),
            best.poses.copy(),
            best.dts.copy(),
            cands,
            "ok",
            "",
            goal,
            chosen,
            time.perf_counter() - t0,
        )

    # --------------------------------------------------------------- helpers
    def _choose(
        self, costs: np.ndarray, fld: ObstacleField, local_costmap: Costmap
    ) -> tuple[list[Candidate], int]:
        """Store the optimised bands' costs and homotopy signatures, drop duplicates and pick the first
        feasible band in selection order; returns (every band as a candidate, chosen index or -1)."""
        for b, c in zip(self.bands, costs, strict=True):
            b.cost = float(c)
            b.signature = winding_signature(b.poses[:, :2], fld.reps)
        self._dedupe()
        order = self._selection_order()
        feasible = [self._feasible(b, local_costmap) for b in self.bands]
        chosen = next((i for i in order if feasible[i]), -1)
        cands = [
            Candidate(b.poses.copy(), b.dts.copy(), b.cost, b.signature, feasible[i])
            for i, b in enumerate(self.bands)
        ]
        return cands, chosen

    def _prepare_bands(
        self, robot: np.ndarray, goal: np.ndarray, pruned: np.ndarray, fld: ObstacleField, v0: float
    ) -> None:
        cfg = self.config
        if (
            self._goal is not None
            and math.hypot(*(goal[:2] - self._goal[:2])) > cfg.force_reinit_new_goal_dist
        ):
            self.bands = []
        self._goal = goal.copy()
        kept = [b for b in self.bands if update_band(b, robot, goal, cfg.min_samples)]
        if cfg.max_detour_factor is not None:
            ref = polyline_length(pruned)
            limit = cfg.max_detour_factor * ref + cfg.max_detour_margin
            kept = [b for b in kept if polyline_length(b.poses) <= limit]
        # Keep one band per class, the selected one first, then by last cost.
        kept.sort(key=lambda b: (not b.selected, b.cost))
        sigs: list[np.ndarray] = []
        bands: list[Band] = []
        for b in kept:
            s = winding_signature(b.poses[:, :2], fld.reps)
            if not any(same_class(s, q) for q in sigs) and len(bands) < self._max_classes():
                bands.append(b)
                sigs.append(s)
        spacing = max(0.2, min(cfg.max_vel_x * cfg.dt_ref, 0.5))
        paths = [pruned[1:-1]]
        if self._max_classes() > 1:
            half = self.robot.half_width
            for p in explore_paths(
                robot[:2],
                goal[:2],
                fld,
                clearance=half + 0.5 * cfg.min_obstacle_dist,
                keypoint_offset=half + cfg.min_obstacle_dist + cfg.homotopy_keypoint_clearance,
                corridor_width=cfg.homotopy_corridor_width,
                max_obstacles=cfg.homotopy_max_obstacles,
            ):
                paths.append(p[1:-1])
        for p in paths:
            if len(bands) >= self._max_classes():
                break
            nb = band_from_path(
                p,
                robot,
                goal,
                spacing=spacing,
                max_vel_x=cfg.max_vel_x,
                max_vel_theta=cfg.max_vel_theta,
                min_samples=cfg.min_samples,
            )
            s = winding_signature(nb.poses[:, :2], fld.reps)
            if not any(same_class(s, q) for q in sigs):
                bands.append(nb)
                sigs.append(s)
        self.bands = bands

    def _no_progress(self, robot: np.ndarray | None) -> bool:
        """Record ``robot`` (x, y, yaw) of this ok cycle; True when the last ``stall_progress_cycles`` ok
        cycles' poses all stayed within stall_progress_dist / stall_progress_yaw of the first of them."""
        cfg = self.config
        n = cfg.stall_progress_cycles
        if n is None or robot is None:
            return False
        self._ok_poses.append(np.asarray(robot, dtype=float).copy())
        if len(self._ok_poses) > n:
            del self._ok_poses[0]
        if len(self._ok_poses) < n:
            return False
        moved, turned = pose_spread(np.asarray(self._ok_poses))
        return moved < cfg.stall_progress_dist and turned < cfg.stall_progress_yaw

    def _note_stall(self, v: float, w: float, robot: np.ndarray | None = None) -> None:
        """Count ok cycles whose command is ~zero, and watch the robot's progress over the last ok cycles;
        after ``stall_reset_cycles`` such commands, or ``stall_progress_cycles`` ok cycles without progress,
        drop the bands so the next cycle re-seeds them from the global plan (and explores the homotopy
        classes afresh)."""
        cfg = self.config
        still = (
            abs(v) < cfg.oscillation_v_eps * cfg.max_vel_x
            and abs(w) < cfg.oscillation_omega_eps * cfg.max_vel_theta
        )
        self._stalled = self._stalled + 1 if still else 0
        self._moving = 0 if still else self._moving + 1
        if self._moving >= cfg.stall_clearance_restore_cycles:
            self.clearance = cfg.min_obstacle_dist
        stuck = self._no_progress(robot)
        if stuck or (cfg.stall_reset_cycles is not None and self._stalled >= cfg.stall_reset_cycles):
            log.debug(
                "TEB: stalled (%d still cycles, no progress: %s), re-seeding the bands", self._stalled, stuck
            )
            self._stalled = 0
            self._ok_poses = []
            self.stall_resets += 1
            self._drop_bands()
            self._lower_clearance()

    def _drop_bands(self) -> None:
        """Forget the warm-start bands and the local goal; the next cycle re-seeds them from the plan."""
        self.bands = []
        self._goal = None

    def _lower_clearance(self) -> None:
        """Stall handling (``stall_clearance_factor`` < 1): optimise with a smaller min_obstacle_dist."""
        cfg = self.config
        floor = min(cfg.stall_clearance_min, cfg.min_obstacle_dist)
        self.clearance = max(floor, self.clearance * cfg.stall_clearance_factor)
        self._moving = 0

    def _max_classes(self) -> int:
        cfg = self.config
        return cfg.max_number_classes if cfg.enable_homotopy_class_planning else 1

    def _dedupe(self) -> None:
        """After optimisation two bands may have slid into the same class: keep the cheaper one."""
        out: list[Band] = []
        for b in sorted(self.bands, key=lambda b: (not b.selected, b.cost)):
            dup = next((o for o in out if same_class(o.signature, b.signature)), None)
            if dup is None:
                out.append(b)
            elif b.cost < dup.cost and not dup.selected:
                out[out.index(dup)] = b
        self.bands = out

    def _selection_order(self) -> list[int]:
        """Band indices by cost, except that the previously selected band keeps first place unless another is
        cheaper than ``selection_cost_hysteresis`` times its cost."""
        costs = np.array([b.cost for b in self.bands])
        order = [int(i) for i in np.argsort(costs)]
        prev = next((i for i, b in enumerate(self.bands) if b.selected), None)
        if (
            prev is not None
            and order[0] != prev
            and costs[order[0]] >= self.config.selection_cost_hysteresis * costs[prev]
        ):
            order.remove(prev)
            order.insert(0, prev)
        return order

    def _feasible(self, band: Band, costmap: Costmap) -> bool:
        """Footprint check of the first ``feasibility_check_no_poses`` poses (interpolated every 0.1 m / 0.1
        rad), the robot's own start pose excluded."""
        p = band.poses[: self.config.feasibility_check_no_poses + 1]
        pts = []
        for a, b in zip(p[:-1], p[1:], strict=True):
            dyaw = wrap_angle(b[2] - a[2])
            k = max(1, int(math.ceil(max(math.hypot(b[0] - a[0], b[1] - a[1]) / 0.1, abs(dyaw) / 0.1))))
            f = np.arange(1, k + 1)[:, None] / k
            pts.append(np.column_stack([a[:2] + f * (b[:2] - a[:2]), a[2] + f[:, 0] * dyaw]))
        if not pts:
            return True
        return not bool(footprint_collides(costmap, np.vstack(pts), self._samples).any())

    def _command(self, band: Band) -> tuple[float, float]:
        """(v, omega) of the first edge, saturated to the limits."""
        cfg = self.config
        a, b = band.poses[0], band.poses[1]
        dt = max(float(band.dts[0]), 1e-3)
        d = b[:2] - a[:2]
        sgn = 1.0 if d[0] * math.cos(a[2]) + d[1] * math.sin(a[2]) >= 0.0 else -1.0
        v = sgn * math.hypot(*d) / dt
        w = wrap_angle(float(b[2] - a[2])) / dt
        v = float(np.clip(v, -cfg.max_vel_x_backwards, cfg.max_vel_x))
        w = float(np.clip(w, -cfg.max_vel_theta, cfg.max_vel_theta))
        return v, w

    def _fail(
        self,
        t: float,
        t0: float,
        robot: np.ndarray,
        reason: FailureReason,
        *,
        cands: list[Candidate] | None = None,
        goal: np.ndarray | None = None,
    ) -> LocalPlan:
        """A failed cycle: zero command with ``reason`` (the recoveries around the planner take it from
        there)."""
        cands = cands or []
        log.debug("TEB: %s", reason)
        return LocalPlan(
            t,
            VelocityCommand(t, 0.0, 0.0, reason),
            np.zeros((0, 3)),
            np.zeros(0),
            cands,
            "failed",
            reason,
            goal if goal is not None else robot.copy(),
            -1,
            time.perf_counter() - t0,
        )


def _oscillation_detector(cfg: TEBConfig) -> OscillationDetector:
    return OscillationDetector(
        cfg.oscillation_window,
        cfg.oscillation_v_eps,
        cfg.oscillation_omega_eps,
        cfg.oscillation_sign_changes,
        max_v=cfg.max_vel_x,
        max_omega=cfg.max_vel_theta,
    )
