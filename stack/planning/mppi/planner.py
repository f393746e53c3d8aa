"""``MPPIPlanner``: one cycle of the sampling-based MPC local planner (Nav2's MPPI controller): noisy
control sequences around the shifted previous optimum, rolled out through the kinematic model with its
limits, scored by the critics on the path and the local costmap, softmax-averaged into the new optimum,
smoothed, and the first step commanded."""

from __future__ import annotations

import logging
import math
import time
from collections import deque

import numpy as np

from stack.core.geometry import pose_spread
from stack.core.messages import UNKNOWN, Costmap, RobotState, VelocityCommand
from stack.core.robot import RobotModel
from stack.planning.local.base import LocalPlan
from stack.planning.mppi import critics as cr
from stack.planning.mppi.config import MPPIConfig
from stack.planning.mppi.cost_critic import (
    CostScore,
    Inflation,
    circumscribed_cost,
    clear_footprint,
    covering_circles,
    footprint_outline,
    looks_inflated,
    score_costmap,
)
from stack.planning.mppi.dynamics import KinematicLimits, Rollouts, rollout
from stack.planning.mppi.escape import Overlap, goes_deeper, overlap_at
from stack.planning.mppi.update import savitzky_golay, shift, weighted_update

log = logging.getLogger(__name__)


def rectangle_footprint(half_length: float | None = None, half_width: float | None = None) -> np.ndarray:
    """(4, 2) corners of a rectangular footprint centred on base_link, counter-clockwise (default: the
    default robot's half extents)."""
    robot = RobotModel()
    hl = robot.half_length if half_length is None else half_length
    hw = robot.half_width if half_width is None else half_width
    return np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]], dtype=float)


def _usable_costmap(costmap: Costmap | None) -> Costmap | None:
    """The costmap with uint8 cells (non-finite values become unknown), or None when it has no cells."""
    if costmap is None:
        return None
    data = np.asarray(costmap.data)
    if data.ndim != 2 or data.size == 0:
        return None
    if data.dtype != np.uint8:
        f = data.astype(float)
        bad = ~np.isfinite(f)
        f[bad] = UNKNOWN
        data = np.clip(np.round(f), 0, UNKNOWN).astype(np.uint8)
        costmap = Costmap(
            t=costmap.t, frame=costmap.frame, data=data, resolution=costmap.resolution, origin=costmap.origin
        )
    if not (math.isfinite(costmap.resolution) and costmap.resolution > 0.0):
        return None
    if not all(math.isfinite(o) for o in costmap.origin):
        return None
    return costmap


class MPPIPlanner:
    """Model Predictive Path Integral local planner (stateful: the warm-started control sequence).

    ``robot``: whose footprint polygon is planned for; ``footprint``: a (V, 2) polygon in base_link instead
    (default: the default robot's rectangle), padded by the config's
    ``footprint_padding`` (and, for the cost critic, ``cell_padding`` costmap cells); ``limits``: the robot's
    kinematic limits (default: those in ``config``); ``inflation``: the local costmap's inflation (its cost
    at the checked footprint's circumscribed radius decides where the footprint is checked; None:
    everywhere).
    """

    def __init__(
        self,
        config: MPPIConfig | None = None,
        *,
        robot: RobotModel | None = None,
        footprint: np.ndarray | None = None,
        limits: KinematicLimits | None = None,
        inflation: Inflation | None = None,
    ) -> None:
        self.config = config if config is not None else MPPIConfig()
        if footprint is None:
            footprint = robot.polygon if robot is not None else rectangle_footprint()
        poly = np.asarray(footprint, dtype=float)
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
            raise ValueError(f"footprint must be a (V >= 3, 2) polygon, got shape {poly.shape}")
        # Nav2's footprint_padding: every vertex moves outwards on x and on y
        self.footprint = poly + np.sign(poly) * self.config.footprint_padding
        self._limits = limits
        self._config_limits = KinematicLimits.from_config(self.config)
        self.inflation = inflation
        self._outline: tuple[tuple[float, float], np.ndarray, np.ndarray, int] | None = None
        self._inflated = True  # whether the last costmap carried an inflation
        self._warned_raw = False
        self.footprint_checks = 0  # poses whose footprint was checked in the last cycle
        self._overlap: Overlap | None = None  # the lethal cells cleared under the footprint this cycle
        self._padding = self.config.cell_padding  # the cell padding checked this cycle
        self.fallback_cycles = 0  # cycles planned with the bare footprint
        self.reset()

    @property
    def limits(self) -> KinematicLimits:
        """The kinematic limits the rollouts keep to."""
        return self._limits if self._limits is not None else self._config_limits

    def set_config(self, config: MPPIConfig) -> None:
        """Apply a new config between cycles; the sequence is kept when its length is unchanged."""
        old = self.config
        self.config = config
        self._config_limits = KinematicLimits.from_config(config)
        if (config.time_steps, config.seed) != (old.time_steps, old.seed):
            self.reset()
        elif config.clearance_stall_cycles != old.clearance_stall_cycles:
            self._ok_poses = deque(self._ok_poses, maxlen=config.clearance_stall_cycles or 1)

    def reset(self) -> None:
        """Zero the control sequence and re-seed the noise (new goal or new episode)."""
        self.rng = np.random.default_rng(self.config.seed)
        self.sequence = np.zeros((self.config.time_steps, 2))
        self._seq_t: float | None = None
        self._bare = False  # the padding is relaxed until the robot drives on
        self._moving = 0  # consecutive cycles commanding motion
        self._ok_poses: deque[np.ndarray] = deque(maxlen=self.config.clearance_stall_cycles or 1)

    # ------------------------------------------------------------------ cycle
    def step(
        self, state: RobotState, global_path: np.ndarray, local_costmap: Costmap, *, t: float
    ) -> LocalPlan:
        """One cycle. ``global_path``: (N, 2) metres in the costmap frame, start first."""
        cfg = self.config
        t0 = time.perf_counter()
        robot = np.array([state.pose.x, state.pose.y, state.pose.yaw], dtype=float)
        if not (np.isfinite(robot).all() and math.isfinite(state.v) and math.isfinite(state.omega)):
            return self._fail(t, t0, np.zeros(3), "invalid_state")
        plan = np.asarray(global_path, dtype=float).reshape(-1, 2)
        plan = plan[np.isfinite(plan).all(axis=1)]
        if len(plan) == 0:
            return self._fail(t, t0, robot, "goal_unreachable")
        costmap = _usable_costmap(local_costmap)
        if costmap is None:
            return self._fail(t, t0, robot, "no_costmap")
        if self._seq_t is not None and cfg.shift_control_sequence:
            self.sequence = shift(self.sequence, int(round((t - self._seq_t) / cfg.model_dt)))
        self._overlap = None
        self._padding = 0.0 if self._bare else cfg.cell_padding
        close_quarters = abs(float(state.v)) <= cfg.close_quarters_speed
        if cfg.clear_footprint:
            # the checked footprint: a robot within its padding of an obstacle must still be able to leave,
            # but no trajectory may take a cleared cell deeper into it (the escape guard)
            checked = self.checked_footprint(costmap.resolution)
            if cfg.escape_guard:
                # guarded: cells within the cell padding and one cell more of the footprint's edge; those in
                # the padding's margin may come nearer only at close-quarters speed
                margin = float(np.max(np.abs(checked - self.footprint)))
                free = margin if close_quarters else 0.0
                self._overlap = overlap_at(costmap, robot, checked, margin + costmap.resolution, free)
            costmap = clear_footprint(costmap, robot, checked)
        self._inflated = looks_inflated(costmap)
        if not self._inflated and not self._warned_raw:
            log.warning("MPPI: the local costmap has no inflation; checking the footprint at every pose")
            self._warned_raw = True
        ctx = cr.path_context(plan, robot, costmap, cfg)
        v0, w0 = float(state.v), float(state.omega)
        ok, best = self._optimise_with_retries(robot, v0, w0, ctx, costmap)
        if not ok and self._padding > 0.0 and cfg.clearance_fallback and close_quarters:
            # no sample fits with the padding: check the bare footprint (clearing and guard stay as they
            # were); faster, the cycle fails and the robot brakes before it may come closer
            self._relax_padding()
            ok, best = self._optimise_with_retries(robot, v0, w0, ctx, costmap)
        self.fallback_cycles += self._padding == 0.0 < cfg.cell_padding
        if not ok:
            return self._fail(t, t0, robot, "no_feasible_trajectory", goal=ctx.goal)
        if cfg.smoothing:
            head = np.tile([v0, w0], (cfg.smoothing_window // 2, 1))
            self.sequence = savitzky_golay(self.sequence, head, cfg.smoothing_window, cfg.smoothing_order)
        lim = self.limits
        self.sequence[:, 0] = np.clip(self.sequence[:, 0], lim.vx_min, lim.vx_max)
        self.sequence[:, 1] = np.clip(self.sequence[:, 1], -lim.wz_max, lim.wz_max)
        opt = self._rollout_sequence(robot, v0, w0)
        if self._score(opt, ctx, costmap).collides[0]:
            # the average of collision-free samples on both sides of an obstacle can hit it: take the best
            self.sequence = best
            opt = self._rollout_sequence(robot, v0, w0)
        self._seq_t = t
        self._note_progress(robot, float(opt.v[0, 0]), float(opt.w[0, 0]))
        band = np.vstack([robot[None, :], np.stack([opt.x[0], opt.y[0], opt.yaw[0]], axis=1)])
        return LocalPlan(
            t,
            VelocityCommand(t, float(opt.v[0, 0]), float(opt.w[0, 0])),
            band,
            np.full(len(band) - 1, cfg.model_dt),
            status="ok",
            local_goal=np.array([ctx.goal[0], ctx.goal[1], ctx.goal_yaw]),
            selected=0,
            planning_time=time.perf_counter() - t0,
        )

    # --------------------------------------------------------------- helpers
    def _optimise_with_retries(
        self, robot: np.ndarray, v0: float, w0: float, ctx: cr.PathContext, costmap: Costmap
    ) -> tuple[bool, np.ndarray]:
        """:meth:`_optimise`, from a zero sequence again up to ``retry_attempt_limit`` times while every
        sample collides (Nav2's fallback)."""
        for _attempt in range(self.config.retry_attempt_limit + 1):
            ok, best = self._optimise(robot, v0, w0, ctx, costmap)
            if ok:
                return ok, best
            self.sequence = np.zeros_like(self.sequence)
        return False, best

    def _optimise(
        self, robot: np.ndarray, v0: float, w0: float, ctx: cr.PathContext, costmap: Costmap
    ) -> tuple[bool, np.ndarray]:
        """``iteration_count`` sample / score / update iterations on ``self.sequence``; returns whether
        some sample was collision-free and the best sample's bounded sequence (T, 2)."""
        cfg = self.config
        std = np.array([cfg.vx_std, cfg.wz_std])
        lim = self.limits
        ok, best = False, self.sequence
        pose = (float(robot[0]), float(robot[1]), float(robot[2]))
        for _ in range(cfg.iteration_count):
            noise = self.rng.standard_normal((2, cfg.batch_size, cfg.time_steps))
            r = rollout(
                self.sequence[None, :, 0] + cfg.vx_std * noise[0],
                self.sequence[None, :, 1] + cfg.wz_std * noise[1],
                pose, v0, w0, lim, cfg.model_dt,
            )  # fmt: skip
            score = self._score(r, ctx, costmap)
            self.footprint_checks = score.footprint_checks
            if score.collides.all():
                continue
            costs = score.cost.copy()
            cr.constraint_critic(costs, r, cfg)
            self._path_critics(costs, r, ctx)
            samples = np.stack([r.v, r.w], axis=2)
            ok = True
            self.sequence, _ = weighted_update(
                self.sequence, samples, costs, std=std, gamma=cfg.gamma, temperature=cfg.temperature
            )
            best = samples[int(np.argmin(costs))].copy()
        return ok, best

    def _path_critics(self, costs: np.ndarray, r: cr.Rollouts, ctx: cr.PathContext) -> None:
        cfg = self.config
        furthest = cr.furthest_reached(r, ctx)
        cr.goal_critic(costs, r, ctx, cfg)
        cr.goal_angle_critic(costs, r, ctx, cfg)
        cr.prefer_forward_critic(costs, r, ctx, cfg)
        cr.path_align_critic(costs, r, ctx, furthest, cfg)
        cr.path_follow_critic(costs, r, ctx, furthest, cfg)
        cr.path_angle_critic(costs, r, ctx, furthest, cfg)

    def _score(self, r: Rollouts, ctx: cr.PathContext, cm: Costmap) -> CostScore:
        cfg = self.config
        outline, circles, circumscribed = self._outline_for(cm.resolution)
        blocked = None
        if self._overlap is not None:
            blocked = goes_deeper(
                self._overlap, r.x, r.y, r.yaw, point_step=cfg.cost_trajectory_point_step, tolerance=1e-3
            )
        return score_costmap(
            r.x,
            r.y,
            r.yaw,
            cm,
            outline,
            circles if self._inflated else circles[:0],
            circumscribed=circumscribed if self._inflated else 0,
            consider_footprint=cfg.consider_footprint,
            unknown_cost=cfg.unknown_cost,
            critical_cost=cfg.critical_cost,
            collision_cost=cfg.collision_cost,
            near_goal=ctx.goal_dist < cfg.near_goal_distance,
            weight=cfg.cost_weight,
            power=cfg.cost_power,
            point_step=cfg.cost_trajectory_point_step,
            blocked=blocked,
        )

    def _rollout_sequence(self, robot: np.ndarray, v0: float, w0: float) -> Rollouts:
        """The optimal sequence rolled out (1, T) from the robot's pose and speed."""
        pose = (float(robot[0]), float(robot[1]), float(robot[2]))
        seq = self.sequence
        return rollout(seq[None, :, 0], seq[None, :, 1], pose, v0, w0, self.limits, self.config.model_dt)

    def _relax_padding(self) -> None:
        """Check the bare footprint from now until the robot has driven on (``clearance_restore_cycles``)."""
        self._padding = 0.0
        self._bare = True
        self._moving = 0
        self._ok_poses.clear()

    def _note_progress(self, robot: np.ndarray, v: float, w: float) -> None:
        """After a planned cycle: relax the padding when the robot made no progress over the last
        ``clearance_stall_cycles`` (it stands before a passage only the bare footprint fits, where samples
        that stop short stay free); restore it after ``clearance_restore_cycles`` cycles of motion."""
        cfg, lim = self.config, self.limits
        moving = abs(v) > 0.1 * lim.vx_max or abs(w) > 0.1 * lim.wz_max
        self._moving = self._moving + 1 if moving else 0
        if self._bare:
            if self._moving >= cfg.clearance_restore_cycles:
                self._bare = False
                self._ok_poses.clear()
            return
        if cfg.clearance_stall_cycles is None or cfg.cell_padding == 0.0:
            return
        self._ok_poses.append(robot.copy())
        if len(self._ok_poses) < cfg.clearance_stall_cycles:
            return
        moved, turned = pose_spread(np.asarray(self._ok_poses))
        if moved < cfg.clearance_stall_dist and turned < cfg.clearance_stall_yaw:
            log.debug("MPPI: no progress over %d cycles, checking the bare footprint", len(self._ok_poses))
            self._relax_padding()

    def checked_footprint(self, resolution: float) -> np.ndarray:
        """(V, 2) the footprint the cost critic checks on a costmap of ``resolution`` m: the padded
        footprint grown by ``cell_padding`` cells on x and y (a lethal cell locates an obstacle point only
        to within a cell, and the obstacle's edge can lie in the free cell beside it)."""
        return self.footprint + np.sign(self.footprint) * self._padding * resolution

    def _outline_for(self, resolution: float) -> tuple[np.ndarray, np.ndarray, int]:
        """The checked footprint's outline sampled every half cell (so no cell the outline crosses is
        skipped), its covering circles and its circumscribed cost (cached per resolution and padding)."""
        key = (resolution, self._padding)
        if self._outline is None or self._outline[0] != key:
            fp = self.checked_footprint(resolution)
            self._outline = (
                key,
                footprint_outline(fp, 0.5 * resolution),
                covering_circles(fp, self.inflation, resolution),
                circumscribed_cost(fp, self.inflation),
            )
        return self._outline[1], self._outline[2], self._outline[3]

    def _fail(
        self, t: float, t0: float, robot: np.ndarray, reason: str, *, goal: np.ndarray | None = None
    ) -> LocalPlan:
        log.debug("MPPI: %s", reason)
        self.sequence = np.zeros_like(self.sequence)
        self._seq_t = None
        local_goal = np.array([goal[0], goal[1], robot[2]]) if goal is not None else robot.copy()
        return LocalPlan(
            t,
            VelocityCommand(t, 0.0, 0.0, reason),
            np.zeros((0, 3)),
            np.zeros(0),
            status="failed",
            reason=reason,
            local_goal=local_goal,
            planning_time=time.perf_counter() - t0,
        )
