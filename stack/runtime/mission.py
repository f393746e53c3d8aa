"""Goal and mission manager: Nav2 NavigateToPose-like states, reason, distance and time remaining.

``MissionManager`` is pure (no threads, explicit time); ``stack.runtime.stages.mission.MissionStage``
schedules it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from stack.config import SafetyConfig
from stack.core import RobotState, polyline_length
from stack.planning.local import MAKING_PROGRESS, GoalChecker
from stack.runtime.snapshots import GlobalPlanSnapshot, GoalStatus, LocalPlanSnapshot, MissionStatus


@dataclass(frozen=True)
class SetGoal:
    """Navigate to (x, y); replaces the current goal (and cancels a running mission unless it is its own)."""

    goal_id: str
    x: float
    y: float
    frame: str = "odom"
    tolerance: float | None = None
    mission_id: str | None = None
    waypoint_index: int | None = None


@dataclass(frozen=True)
class CancelGoal:
    """Cancel the current goal (and the mission it belongs to)."""

    reason: str = "canceled by operator"


@dataclass(frozen=True)
class StartMission:
    """Run ``waypoints`` in order; ``loop`` starts over after the last one."""

    mission_id: str
    waypoints: tuple[tuple[float, float], ...]
    loop: bool = False
    frame: str = "odom"
    tolerance: float | None = None


@dataclass(frozen=True)
class CancelMission:
    mission_id: str


def remaining_along(path: np.ndarray | None, xy: np.ndarray, goal: np.ndarray) -> float:
    """Distance left: from the path vertex nearest ``xy`` to the path's end, else straight to ``goal``."""
    if path is None or len(path) < 2:
        return float(np.linalg.norm(goal - xy))
    k = int(np.argmin(np.linalg.norm(path - xy, axis=1)))
    return (
        float(np.linalg.norm(path[k] - xy))
        + polyline_length(path[k:])
        + float(np.linalg.norm(goal - path[-1]))
    )


#: Finished missions kept for ``GET /missions`` (oldest pruned first); active ones are always kept.
KEEP_FINISHED = 20


def _finite_goal(x: float, y: float) -> bool:
    return math.isfinite(x) and math.isfinite(y)


class MissionManager:
    """Tracks one goal at a time and the missions that feed it goals.

    A goal succeeds when ``goal_checker`` (the local planner stage's too) says the robot is there, with the
    goal's own tolerance (a request's, else the checker's ``xy_tolerance``). It aborts on a collision, when
    the local planner gives up, after more than ``safety.max_recoveries`` failures close together, when the
    global planner has found no path for ``safety.no_path_abort_s`` or after ``safety.goal_timeout_s``. A "no
    path" on a stale map (``GlobalPlanSnapshot.stale_map``) is neither a failure nor part of a no-path run:
    the goal waits (``GoalStatus.waiting``) until a fresh map decides. A
    goal with a non-finite coordinate (which ``NavStack`` refuses before it gets here) is aborted at once,
    never driven.
    """

    def __init__(
        self,
        safety: SafetyConfig,
        goal_checker: GoalChecker | None = None,
        *,
        keep_finished: int = KEEP_FINISHED,
    ):
        self.safety = safety
        self.goal_checker = goal_checker if goal_checker is not None else GoalChecker()
        self.goal: GoalStatus | None = None
        self.missions: dict[str, MissionStatus] = {}
        self._speed = 0.0
        self._last_global_t: float | None = None
        self._local_bad = False
        self._ids = 0
        self._recent = 0  # failures counted towards max_recoveries (reset after recovery_reset_s of success)
        self._ok_since: float | None = None
        self._no_path_since: float | None = None  # first of the current run of "no_path" global plans
        self.keep_finished = keep_finished

    # -- commands ---------------------------------------------------------------------------------
    def set_goal(self, cmd: SetGoal, t: float) -> None:
        if self.goal is not None and self.goal.state == "active":
            self.goal = self._finish(self.goal, "canceled", t, "preempted by a new goal")
        if cmd.mission_id is None:
            self._end_mission(t, "canceled", "preempted by a new goal")
        tol = cmd.tolerance if cmd.tolerance is not None else self.goal_checker.xy_tolerance
        self.goal = GoalStatus(
            cmd.goal_id,
            float(cmd.x),
            float(cmd.y),
            cmd.frame,
            float(tol),
            "active",
            t,
            mission_id=cmd.mission_id,
            waypoint_index=cmd.waypoint_index,
        )
        self._last_global_t = None
        self._local_bad = False
        self._recent, self._ok_since, self._no_path_since = 0, None, None
        if not _finite_goal(self.goal.x, self.goal.y):
            self.goal = self._finish(self.goal, "aborted", t, "goal is not a finite point")
            if cmd.mission_id is not None:
                self._advance_mission(self.goal, t)

    def cancel(self, t: float, reason: str = "canceled by operator") -> None:
        if self.goal is not None and self.goal.state == "active":
            self.goal = self._finish(self.goal, "canceled", t, reason)
        self._end_mission(t, "canceled", reason)

    def start_mission(self, cmd: StartMission, t: float) -> None:
        self.cancel(t, "preempted by a new mission")
        m = MissionStatus(cmd.mission_id, tuple(cmd.waypoints), cmd.loop, "active")
        self.missions[m.id] = m
        self._prune()
        self._mission_frame = (cmd.frame, cmd.tolerance)
        self._next_waypoint(m, t)

    def cancel_mission(self, mission_id: str, t: float) -> None:
        m = self.missions.get(mission_id)
        if m is None or m.state != "active":
            return
        self.cancel(t, "mission canceled")

    # -- progress ---------------------------------------------------------------------------------
    def update(
        self,
        t: float,
        state: RobotState | None,
        global_plan: GlobalPlanSnapshot | None,
        local_plan: LocalPlanSnapshot | None,
        collision: Any = None,
    ) -> GoalStatus | None:
        """Advance the current goal's state from the newest robot state and plans."""
        g = self.goal
        if g is None or g.state != "active" or state is None:
            return g
        xy = np.array([state.pose.x, state.pose.y])
        goal_xy = np.array([g.x, g.y])
        self._speed = 0.8 * self._speed + 0.2 * abs(state.v)
        path, global_bad, waiting, added = self._global_plan_state(g, global_plan)
        recoveries = g.recoveries + added
        if local_plan is not None and local_plan.goal_id == g.id:
            bad = local_plan.status not in MAKING_PROGRESS
            if bad and not self._local_bad:
                recoveries += 1
            self._local_bad = bad
        self._recent += recoveries - g.recoveries
        reset_s = self.safety.recovery_reset_s
        if global_bad or waiting or self._local_bad:
            self._ok_since = None
        elif self._ok_since is None:
            self._ok_since = t
        elif reset_s is not None and t - self._ok_since >= reset_s:
            self._recent = 0
        dist = remaining_along(path, xy, goal_xy)
        direct = self.goal_checker.distance(state, (g.x, g.y))
        eta = dist / self._speed if self._speed > 0.05 else None
        g = replace(
            g,
            distance_remaining=round(dist, 3),
            eta_s=None if eta is None else round(eta, 2),
            recoveries=recoveries,
            waiting=f"no path on a stale map ({waiting})" if waiting else "",
        )
        if self.goal_checker.reached(state, (g.x, g.y), xy_tolerance=g.tolerance):
            g = self._finish(g, "succeeded", t, "")
            g = replace(g, distance_remaining=round(direct, 3), eta_s=0.0)
        elif local_plan is not None and local_plan.goal_id == g.id and local_plan.status == "aborted":
            why = getattr(local_plan.plan, "reason", "") or "local planner gave up"
            g = self._finish(g, "aborted", t, why)
        elif collision is not None:
            g = self._finish(
                g, "aborted", t, f"collision with {getattr(collision, 'obstacle_id', collision)}"
            )
        elif self._recent > self.safety.max_recoveries:
            why = (
                global_plan.reason or global_plan.status
                if global_plan is not None and global_plan.status != "ok"
                else ""
            )
            g = self._finish(
                g, "aborted", t, f"too many recoveries ({self._recent}){': ' + why if why else ''}"
            )
        elif self._no_path_since is not None and t - self._no_path_since >= self.safety.no_path_abort_s:
            why = (global_plan.reason if global_plan is not None else "") or "no path"
            g = self._finish(g, "aborted", t, f"unreachable: {why} for {t - self._no_path_since:.1f} s")
        elif t - g.t_start > self.safety.goal_timeout_s:
            g = self._finish(g, "aborted", t, "timeout")
        self.goal = g
        if g.state != "active" and g.mission_id is not None:
            self._advance_mission(g, t)
        return self.goal

    # -- internals --------------------------------------------------------------------------------
    def _global_plan_state(
        self, g: GoalStatus, global_plan: GlobalPlanSnapshot | None
    ) -> tuple[np.ndarray | None, bool, str, int]:
        """The global plan's share of an update: its path, whether it found no path on a fresh map, why the
        goal waits instead ("no path" on a map that fell behind says nothing about the goal: wait, count
        nothing) and the recoveries it adds (one per new failed plan)."""
        if global_plan is None or global_plan.goal_id != g.id:
            return None, False, "", 0
        waiting = global_plan.stale_map if global_plan.status == "no_path" else ""
        global_bad = global_plan.status == "no_path" and not waiting
        if not global_bad:
            self._no_path_since = None
        elif self._no_path_since is None:
            self._no_path_since = global_plan.t
        added = 0
        if global_plan.t != self._last_global_t:
            self._last_global_t = global_plan.t
            added = int(global_bad)
        return global_plan.path, global_bad, waiting, added

    @staticmethod
    def _finish(g: GoalStatus, state: str, t: float, reason: str) -> GoalStatus:
        return replace(g, state=state, reason=reason, t_end=t)

    def _active_mission(self) -> MissionStatus | None:
        return next((m for m in self.missions.values() if m.state == "active"), None)

    def _prune(self) -> None:
        """Forget the oldest finished missions beyond ``keep_finished`` (dicts keep insertion order)."""
        finished = [mid for mid, m in self.missions.items() if m.state != "active"]
        for mid in finished[: max(0, len(finished) - self.keep_finished)]:
            del self.missions[mid]

    def _end_mission(self, t: float, state: str, reason: str) -> None:
        m = self._active_mission()
        if m is not None:
            self.missions[m.id] = replace(m, state=state, reason=reason)

    def _next_waypoint(self, m: MissionStatus, t: float) -> None:
        self._ids += 1
        gid = f"{m.id}-{len(m.goal_ids)}"
        x, y = m.waypoints[m.index]
        frame, tol = getattr(self, "_mission_frame", ("odom", None))
        self.missions[m.id] = replace(m, goal_ids=(*m.goal_ids, gid))
        self.set_goal(SetGoal(gid, x, y, frame, tol, mission_id=m.id, waypoint_index=m.index), t)

    def _advance_mission(self, g: GoalStatus, t: float) -> None:
        m = self.missions.get(g.mission_id)
        if m is None or m.state != "active":
            return
        if g.state != "succeeded":
            self.missions[m.id] = replace(m, state=g.state, reason=f"waypoint {m.index}: {g.reason}")
            return
        index, laps = m.index + 1, m.laps
        if index >= len(m.waypoints):
            if not m.loop:
                self.missions[m.id] = replace(m, state="succeeded", index=len(m.waypoints) - 1)
                return
            index, laps = 0, laps + 1
        m = replace(m, index=index, laps=laps)
        self.missions[m.id] = m
        self._next_waypoint(m, t)
