"""Recovery behaviours shared by every local planner, and an oscillation detector planners may use.

:class:`RecoveringPlanner` wraps any :class:`~stack.planning.local.base.LocalPlanner`: after
``after_failures`` failed cycles it shortens the horizon (the global path handed on is cut at
``lookahead``), then rotates in place towards the path, backs up, re-seeds the planner (``reset``) and
retries with the short horizon; a failure there aborts. Each motion is checked against the local costmap
with the robot's footprint first, so a recovery never drives into a lethal cell. With
``planning.local.manoeuvre`` enabled it also starts the manoeuvres of
:mod:`stack.planning.local.manoeuvres` (rotation in place, short reversing) when the planner keeps failing
or the robot makes no progress facing away from its path.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from stack.core.geometry import pose_spread
from stack.core.messages import Costmap, RobotState, VelocityCommand
from stack.core.robot import RobotModel
from stack.core.transforms import wrap_angle
from stack.planning.costmaps import footprint_collides
from stack.planning.local.base import LocalPlan, LocalPlanner, LocalPlanStatus, RecoveryStage
from stack.planning.local.config import ManoeuvreConfig, RecoveryConfig
from stack.planning.local.manoeuvres import ManoeuvreRunner, choose_manoeuvre

log = logging.getLogger(__name__)

#: Footprint check of a rotation: the pose this far (rad) towards the turn must be free.
ROTATE_CHECK_RAD = 0.2
#: Footprint check of backing up: the pose this far (m) behind the robot must be free.
BACKUP_CHECK_M = 0.3
#: Heading error (rad) under which rotate-in-place is done.
ROTATE_DONE_RAD = 0.1


class OscillationDetector:
    """Oscillating when, over the last ``window`` commands, the mean speed and yaw rate are small (below
    ``v_eps`` / ``omega_eps`` of the limits ``max_v`` / ``max_omega``) while the yaw rate changed sign at
    least ``sign_changes`` times (teb_local_planner's failure detector; it only watches commands)."""

    def __init__(
        self,
        window: int,
        v_eps: float,
        omega_eps: float,
        sign_changes: int,
        *,
        max_v: float,
        max_omega: float,
    ) -> None:
        self.v_eps, self.omega_eps, self.sign_changes = v_eps, omega_eps, sign_changes
        self.max_v, self.max_omega = max_v, max_omega
        self._v: deque[float] = deque(maxlen=window)
        self._w: deque[float] = deque(maxlen=window)

    def clear(self) -> None:
        self._v.clear()
        self._w.clear()

    def update(self, v: float, omega: float) -> bool:
        """Record a command; returns whether the recent commands oscillate."""
        self._v.append(v / self.max_v)
        self._w.append(omega / self.max_omega)
        if len(self._v) < self._v.maxlen:
            return False
        w = np.asarray(self._w)
        signs = np.sign(w[np.abs(w) > 1e-3])
        flips = int(np.count_nonzero(np.diff(signs))) if len(signs) > 1 else 0
        return (
            abs(float(np.mean(self._v))) < self.v_eps
            and abs(float(np.mean(w))) < self.omega_eps
            and flips >= self.sign_changes
        )


@dataclass
class RecoverySequence:
    """Where the recovery sequence is: the stage, cycles spent in it, failures counted, the last reason."""

    stage: RecoveryStage = "none"
    cycles: int = 0
    failures: int = 0
    reason: str = ""

    def reset(self) -> None:
        self.stage, self.cycles, self.failures, self.reason = "none", 0, 0, ""

    def on_failure(self, reason: str, cfg: RecoveryConfig) -> RecoveryStage:
        """Count a failed planning cycle and advance the sequence; returns the stage to apply now.

        none -> (``after_failures`` failures) shrink_horizon -> (``stage_cycles`` more failures) rotate ->
        back_up -> retry (planning, short horizon) -> a failure there: aborted. The motion stages advance
        with :meth:`next_motion_stage`; any successful cycle resets.
        """
        self.failures += 1
        self.reason = reason
        if not cfg.enabled or self.stage == "aborted":
            return self.stage
        if self.stage == "none":
            if self.failures >= cfg.after_failures:
                self.stage, self.cycles = "shrink_horizon", 0
        elif self.stage == "shrink_horizon":
            self.cycles += 1
            if self.cycles >= cfg.stage_cycles:
                self.stage, self.cycles = "rotate", 0
        elif self.stage == "retry":
            self.stage = "aborted"
        return self.stage

    def next_motion_stage(self) -> None:
        """The current motion stage is over: rotate -> back_up -> retry."""
        self.stage = "back_up" if self.stage == "rotate" else "retry"
        self.cycles = 0


def path_ahead(path: np.ndarray, robot_xy: np.ndarray, distance: float) -> np.ndarray:
    """The part of ``path`` (N, 2) from its vertex nearest ``robot_xy`` to ``distance`` m further along
    (its end interpolated); at least that vertex."""
    k0 = int(np.argmin(np.hypot(path[:, 0] - robot_xy[0], path[:, 1] - robot_xy[1])))
    seg = path[k0:]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(seg, axis=0).T))])
    if s[-1] <= distance:
        return seg.copy()
    end = np.array([np.interp(distance, s, seg[:, 0]), np.interp(distance, s, seg[:, 1])])
    return np.vstack([seg[s < distance], end])


def rotate_command(
    robot: np.ndarray, target_xy: np.ndarray, costmap: Costmap, samples: np.ndarray, rate: float
) -> float:
    """Yaw rate (rad/s) turning ``robot`` (x, y, yaw) towards ``target_xy`` at ``rate``; 0 when it already
    faces it or when the footprint ``samples`` (K, 2) turned :data:`ROTATE_CHECK_RAD` would touch a lethal
    cell."""
    err = wrap_angle(math.atan2(target_xy[1] - robot[1], target_xy[0] - robot[0]) - robot[2])
    turned = robot + np.array([0.0, 0.0, math.copysign(ROTATE_CHECK_RAD, err)])
    if abs(err) <= ROTATE_DONE_RAD or footprint_collides(costmap, turned, samples)[0]:
        return 0.0
    return math.copysign(rate, err)


def backup_command(
    robot: np.ndarray, start: np.ndarray, costmap: Costmap, samples: np.ndarray, cfg: RecoveryConfig
) -> float:
    """Speed (m/s, negative) backing ``robot`` up; 0 once it is ``backup_dist`` from ``start`` or when the
    footprint :data:`BACKUP_CHECK_M` behind it would touch a lethal cell."""
    back = robot - np.array([BACKUP_CHECK_M * math.cos(robot[2]), BACKUP_CHECK_M * math.sin(robot[2]), 0.0])
    gone = math.hypot(*(robot[:2] - start[:2]))
    if gone >= cfg.backup_dist or footprint_collides(costmap, back, samples)[0]:
        return 0.0
    return -cfg.backup_vel


class RecoveringPlanner:
    """Any local planner with the shared recovery sequence around it (a :class:`LocalPlanner` itself).

    ``robot``: whose footprint the motions' clearance check uses; ``manoeuvre``: the tight-spot manoeuvres
    (default: off). ``manoeuvres``: how many were started since construction.
    """

    def __init__(
        self,
        planner: LocalPlanner,
        config: RecoveryConfig,
        *,
        robot: RobotModel,
        manoeuvre: ManoeuvreConfig | None = None,
    ) -> None:
        self.planner = planner
        self.config = config
        self.sequence = RecoverySequence()
        self._samples = robot.footprint_samples(0.1)
        self._backup_start: np.ndarray | None = None
        self._radius = robot.circumscribed_radius
        self.manoeuvre_config = manoeuvre if manoeuvre is not None else ManoeuvreConfig()
        self.manoeuvres = 0
        self._active: ManoeuvreRunner | None = None
        self._fails = 0  # consecutive cycles that did not make progress (manoeuvre trigger)
        self._poses: deque[np.ndarray] = deque(maxlen=self.manoeuvre_config.stall_cycles)
        self._failed_window: deque[bool] = deque(maxlen=self.manoeuvre_config.stall_cycles)
        self._in_a_row = 0  # manoeuvres since the robot last drove stall_dist away from one's end
        self._last_end: np.ndarray | None = None
        self._why = ""  # the failure reason that started the manoeuvre under way

    def set_config(self, config: Any) -> None:
        """A new config of the wrapped planner's section."""
        self.planner.set_config(config)

    def set_recovery_config(self, config: RecoveryConfig) -> None:
        """New recovery settings; the sequence keeps its place."""
        self.config = config

    def set_manoeuvre_config(self, config: ManoeuvreConfig) -> None:
        """New manoeuvre settings (a manoeuvre under way finishes with the old ones)."""
        if config.stall_cycles != self.manoeuvre_config.stall_cycles:
            self._poses = deque(self._poses, maxlen=config.stall_cycles)
            self._failed_window = deque(self._failed_window, maxlen=config.stall_cycles)
        self.manoeuvre_config = config

    def reset(self) -> None:
        """Reset the wrapped planner, the recovery sequence and any manoeuvre (a new goal, the goal
        reached)."""
        self.planner.reset()
        self.sequence.reset()
        self._active, self._last_end = None, None
        self._fails = self._in_a_row = 0
        self._poses.clear()
        self._failed_window.clear()

    def step(
        self, state: RobotState, global_path: np.ndarray, local_costmap: Costmap, *, t: float
    ) -> LocalPlan:
        """One cycle: a manoeuvre under way, else the recoveries around the wrapped planner (:meth:`_plan`),
        after which a manoeuvre may start."""
        if not self.manoeuvre_config.enabled:
            return self._plan(state, global_path, local_costmap, t=t)
        pose = np.array([state.pose.x, state.pose.y, state.pose.yaw])
        if self._active is not None:
            out = self._drive_manoeuvre(pose, local_costmap, t)
            if out is not None:
                return out
        plan = self._plan(state, global_path, local_costmap, t=t)
        started = self._maybe_start(pose, global_path, local_costmap, plan, t)
        return started if started is not None else plan

    def _maybe_start(
        self, pose: np.ndarray, global_path: np.ndarray, costmap: Costmap, plan: LocalPlan, t: float
    ) -> LocalPlan | None:
        """Start a manoeuvre after ``after_failures`` consecutive failed cycles, or after ``stall_cycles``
        without progress: the robot within ``stall_dist`` and ``stall_yaw`` while the path ahead is
        ``min_heading_error`` or more off the heading, or within ``stall_dist`` (however it turned) while
        ``after_failures`` of those cycles failed (failures between 'ok' cycles, e.g. oscillations). Returns
        its first cycle, or None (none started, or none the footprint can do)."""
        cfg = self.manoeuvre_config
        failed = plan.status in ("failed", "recovering")
        self._fails = self._fails + 1 if failed else 0
        self._failed_window.append(failed)
        self._poses.append(pose)
        if self._last_end is not None and math.hypot(*(pose[:2] - self._last_end[:2])) >= cfg.stall_dist:
            self._in_a_row, self._last_end = 0, None
        path = np.asarray(global_path, dtype=float).reshape(-1, 2)
        if plan.status in ("aborted", "goal_reached") or not len(path) or self._in_a_row >= cfg.max_in_a_row:
            return None
        target = path_ahead(path, pose[:2], cfg.lookahead)[-1]
        err = abs(wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2]))
        stuck = False
        failing = sum(self._failed_window) >= cfg.after_failures
        if len(self._poses) == self._poses.maxlen and (err >= cfg.min_heading_error or failing):
            moved, turned = pose_spread(np.asarray(self._poses))
            # failing cycles while turning to and fro on the spot are no progress either
            stuck = moved < cfg.stall_dist and (failing or turned < cfg.stall_yaw)
        if not (stuck or self._fails >= cfg.after_failures):
            return None
        m = choose_manoeuvre(pose, target, costmap, self._samples, circumscribed_radius=self._radius, cfg=cfg)
        if m is None:
            return None
        log.debug("local planner: manoeuvre %s (stuck %s, %d failed cycles)", m, stuck, self._fails)
        self._active = ManoeuvreRunner(m, cfg, self._samples, self._radius)
        self._in_a_row += 1
        self.manoeuvres += 1
        self._why = plan.reason or "stalled"
        return self._drive_manoeuvre(pose, costmap, t)

    def _drive_manoeuvre(self, pose: np.ndarray, costmap: Costmap, t: float) -> LocalPlan | None:
        """This cycle of the manoeuvre under way; None when it has ended (the planner is re-seeded and the
        failure history forgotten, so it plans afresh from the new pose)."""
        assert self._active is not None
        t0 = time.perf_counter()
        v, w = self._active.command(pose, costmap)
        phase = self._active.phase
        if phase == "done" and v == 0.0 and w == 0.0:
            self._active, self._last_end = None, pose.copy()
            self.planner.reset()
            self.sequence.reset()
            self._fails = 0
            self._poses.clear()
            self._failed_window.clear()
            return None
        stage: RecoveryStage = "rotate" if phase == "rotate" else "back_up"
        return LocalPlan(
            t,
            VelocityCommand(t, v, w, f"manoeuvre_{phase}"),
            pose[None, :],
            np.zeros(0),
            status="recovering",
            reason=self._why,
            local_goal=pose.copy(),
            planning_time=time.perf_counter() - t0,
            recovery=stage,
        )

    def _plan(
        self, state: RobotState, global_path: np.ndarray, local_costmap: Costmap, *, t: float
    ) -> LocalPlan:
        """The current recovery motion, or the wrapped planner (on a path cut at ``lookahead``
        while the horizon is shortened) with its failures counted into the sequence."""
        seq = self.sequence
        if seq.stage == "aborted":
            robot = np.array([state.pose.x, state.pose.y, state.pose.yaw])
            return self._failed(
                LocalPlan(t, VelocityCommand(t, 0.0, 0.0), np.zeros((0, 3)), np.zeros(0), local_goal=robot),
                seq.reason or "no_feasible_trajectory",
            )
        if seq.stage in ("rotate", "back_up"):
            return self._motion(state, global_path, local_costmap, t)
        path = np.asarray(global_path, dtype=float).reshape(-1, 2)
        if seq.stage in ("shrink_horizon", "retry") and len(path):
            path = path_ahead(path, np.array([state.pose.x, state.pose.y]), self.config.lookahead)
        plan = self.planner.step(state, path, local_costmap, t=t)
        if plan.status == "failed":
            return self._failed(plan, plan.reason)
        if plan.status == "ok":
            seq.reset()
        return plan

    def _failed(self, plan: LocalPlan, reason: str) -> LocalPlan:
        """Count the failure; the plan's status and stage become the sequence's."""
        stage = self.sequence.on_failure(reason, self.config)
        status: LocalPlanStatus = (
            "aborted" if stage == "aborted" else ("recovering" if stage != "none" else "failed")
        )
        log.debug("local planner: %s (recovery stage %s)", reason, stage)
        cmd = plan.cmd if plan.cmd.reason else VelocityCommand(plan.t, 0.0, 0.0, reason)
        return replace(plan, cmd=cmd, status=status, reason=reason, recovery=stage)

    def _motion(self, state: RobotState, path: np.ndarray, costmap: Costmap, t: float) -> LocalPlan:
        """Rotate in place towards the path, then back up while the footprint behind stays free; each for
        at most ``stage_cycles`` cycles. After the motion the planner is re-seeded."""
        t0 = time.perf_counter()
        cfg, seq = self.config, self.sequence
        robot = np.array([state.pose.x, state.pose.y, state.pose.yaw])
        seq.cycles += 1
        v = w = 0.0
        stage = seq.stage
        if stage == "rotate":
            path = np.asarray(path, dtype=float).reshape(-1, 2)
            if len(path):
                target = path_ahead(path, robot[:2], cfg.lookahead)[-1]
                w = rotate_command(robot, target, costmap, self._samples, cfg.rotate_vel)
        else:
            if seq.cycles == 1 or self._backup_start is None:
                self._backup_start = robot.copy()
            v = backup_command(robot, self._backup_start, costmap, self._samples, cfg)
        if (v == 0.0 and w == 0.0) or seq.cycles >= cfg.stage_cycles:
            seq.next_motion_stage()
            if seq.stage == "retry":
                self.planner.reset()
        return LocalPlan(
            t,
            VelocityCommand(t, v, w, f"recovery_{stage}"),
            robot[None, :],
            np.zeros(0),
            status="recovering",
            reason=seq.reason,
            local_goal=robot.copy(),
            planning_time=time.perf_counter() - t0,
            recovery=stage,
        )
