"""Planning stages: A* on the inflated global costmap, the local planner (``planning.local.kind``) on the
local costmap."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from stack.config import StackConfig
from stack.core import polyline_length
from stack.runtime.freshness import map_staleness
from stack.runtime.snapshots import GlobalPlanSnapshot, GoalStatus, LocalPlanSnapshot, MapSnapshot
from stack.runtime.stage import Inputs, ResetStage, Stage
from stack.runtime.stages.localization import goal_in_odom

log = logging.getLogger(__name__)


#: The route hysteresis lets go of the current path when the robot moved less than this (m) ...
NO_PROGRESS_M = 0.5
#: ... over this many seconds.
NO_PROGRESS_S = 10.0


def _as_path(plan: Any) -> np.ndarray | None:
    if plan is None:
        return None
    path = getattr(plan, "path", plan)
    path = np.asarray(path, dtype=float)
    return path[:, :2] if path.ndim == 2 and len(path) else None


class GlobalPlannerStage(Stage):
    """Publishes ``global_plan`` for the active goal: on a new goal, every ``1 / astar.replan_rate_hz`` s, and
    as soon as the newest costmap blocks the current path. Periodic replans hand A* the current path (its
    route hysteresis, ``astar.switch_margin``, may keep it); a new goal, a blocked path or a recovery counted
    by the mission since the last plan replan from scratch, and so does a robot that has not moved
    :data:`NO_PROGRESS_M` in :data:`NO_PROGRESS_S` (a kept path it cannot follow is dropped)."""

    name = "global_planner"
    inputs = ("map", "state", "goal", "map_odom")
    outputs = ("global_plan",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.planner = None
        self._goal_id: str | None = None
        self._path: np.ndarray | None = None
        self._last_plan_t = -np.inf
        self._recoveries = 0
        self._progress: tuple[float, np.ndarray] | None = None  # (t, robot xy) at the last progress
        self.replans = 0
        self.blocked_replans = 0
        self.kept_plans = 0
        self.optimistic_plans = 0
        self.last_plan = ""  # status of the newest plan, with its reason ("ok", "no_path: ...")

    def rate_hz(self) -> float:
        return self.config.runner.global_tick_hz

    def work_period_s(self) -> float:
        """A* is due every ``1 / astar.replan_rate_hz`` s; the ticks between only check for a blocked path."""
        return max(1.0 / self.rate_hz(), 1.0 / self.config.planning.astar.replan_rate_hz)

    def latency_s(self) -> float:
        return self.config.runner.global_latency_s

    def setup(self) -> None:
        from stack.planning import AStarPlanner

        self.planner = AStarPlanner(self.config.planning.astar)
        self._goal_id, self._path, self._last_plan_t = None, None, -np.inf
        self._recoveries, self._progress = 0, None

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        if new.planning.astar != old.planning.astar and self.planner is not None:
            from stack.planning import AStarPlanner

            self.planner = AStarPlanner(new.planning.astar)
            self._last_plan_t = -np.inf

    def on_reset(self, command: ResetStage) -> None:
        self.setup()

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        from stack.planning import path_blocked

        goal: GoalStatus | None = inputs["goal"]
        snap: MapSnapshot | None = inputs["map"]
        state = inputs["state"]
        if goal is None or goal.state != "active" or state is None:
            self._goal_id = None
            return None
        new_goal = goal.id != self._goal_id
        start = np.array([state.pose.x, state.pose.y])
        rate = float(getattr(self.config.planning.astar, "replan_rate_hz", 2.0))
        due = t - self._last_plan_t >= 1.0 / rate - 1e-9
        blocked = (
            self._path is not None
            and snap is not None
            and inputs.is_fresh("map")
            and path_blocked(snap.global_, self._path, from_xy=(start[0], start[1]))
        )
        if not (new_goal or due or blocked):
            return None
        if new_goal or self._progress is None or np.hypot(*(start - self._progress[1])) >= NO_PROGRESS_M:
            self._progress = (t, start)
        stuck = t - self._progress[0] >= NO_PROGRESS_S
        if stuck:
            self._progress = (t, start)
        fresh = new_goal or blocked or stuck or goal.recoveries != self._recoveries
        self._goal_id = goal.id
        self._last_plan_t = t
        self._recoveries = goal.recoveries
        if snap is None:
            self.last_plan = "no_map: no costmap yet"
            return {"global_plan": GlobalPlanSnapshot(t, goal.id, None, "no_map", reason="no costmap yet")}
        self.replans += 1
        self.blocked_replans += int(blocked)
        current = None if fresh else self._path
        goal_xy = np.array(goal_in_odom(goal.x, goal.y, goal.frame, inputs["map_odom"]))
        plan = self.planner.plan(snap.global_, start, goal_xy, current=current)
        reason = ""
        if plan is None:
            plan, reason = self._plan_optimistic(snap, start, goal_xy)
        self.kept_plans += int(bool(getattr(plan, "kept", False)))
        path = _as_path(plan)
        self._path = path
        stale = map_staleness(snap.global_, inputs.age("map"), start, self.config.safety.map_timeout_s)
        if path is None:
            why = f"A* found no path on a stale map ({stale}): waiting for a fresh one" if stale else ""
            self.last_plan = "no_path: A* found no path"
            if stale:
                self.last_plan = f"waiting: no path on a stale map ({stale})"
            return {
                "global_plan": GlobalPlanSnapshot(
                    t, goal.id, None, "no_path", reason=why or "A* found no path", stale_map=stale
                )
            }
        self.last_plan = f"ok: {reason}" if reason else "ok"
        length = polyline_length(path)
        return {
            "global_plan": GlobalPlanSnapshot(t, goal.id, path, "ok", length, reason=reason, stale_map=stale)
        }

    def _plan_optimistic(self, snap: MapSnapshot, start: np.ndarray, goal_xy: np.ndarray) -> tuple[Any, str]:
        """The ``astar.camera_trust_range`` fallback: a plan through lethal cells last seen by the camera
        from farther than that range; (None, "") when it is off, nothing is doubtful or still no path."""
        cfg = self.config.planning.astar
        view_range = getattr(snap.output, "global_view_range", None)
        if cfg.camera_trust_range <= 0.0 or view_range is None:
            return None, ""
        from stack.planning import relax_doubtful

        with np.errstate(invalid="ignore"):  # NaN: unknown, not a lethal cell
            doubtful = view_range > cfg.camera_trust_range
        relaxed = relax_doubtful(
            snap.global_, doubtful, self.config.robot.inscribed_radius, cost=cfg.doubtful_cost
        )
        if relaxed is None:
            return None, ""
        plan = self.planner.plan(relaxed, start, goal_xy)
        if plan is None:
            return None, ""
        self.optimistic_plans += 1
        return plan, f"through camera obstacles seen from beyond {cfg.camera_trust_range:g} m"

    def info(self) -> dict[str, Any]:
        return {
            "replans": self.replans,
            "blocked_replans": self.blocked_replans,
            "kept_plans": self.kept_plans,
            "optimistic_plans": self.optimistic_plans,
            "last_plan": self.last_plan or None,
        }


class LocalPlannerStage(Stage):
    """Publishes ``local_plan`` for the active goal at ``runner.planning_hz``: the planner
    ``planning.local.kind`` names (built through :func:`stack.planning.local.build_local_planner`, the shared
    recoveries around it), or a zero-command ``goal_reached`` plan once the goal checker (the one the
    mission manager uses, with the goal's own tolerance) says the robot is at the goal."""

    name = "local_planner"
    inputs = ("state", "map", "global_plan", "goal", "map_odom")
    outputs = ("local_plan",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.planner = None
        self.goal_checker = None
        self._reads_inflated = False  # the planner's registry entry: the inflated local costmap
        self.last_status = ""

    def rate_hz(self) -> float:
        return self.config.runner.planning_hz

    def latency_s(self) -> float:
        return self.config.runner.planning_latency_s

    def setup(self) -> None:
        from stack.planning.local import build_local_planner, goal_checker, planner_entry

        self.planner = build_local_planner(self.config)
        self.goal_checker = goal_checker(self.config.planning.local)
        self._reads_inflated = planner_entry(self.config.planning.local.kind).costmap == "inflated"

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        if self.planner is None:
            return
        from stack.planning.local import goal_checker, planner_config

        if new.planning.local.kind != old.planning.local.kind:
            self.setup()
            return
        if planner_config(new) != planner_config(old):
            self.planner.set_config(planner_config(new))
        self.planner.set_recovery_config(new.planning.local.recovery)
        self.planner.set_manoeuvre_config(new.planning.local.manoeuvre)
        self.goal_checker = goal_checker(new.planning.local)

    def on_reset(self, command: ResetStage) -> None:
        self.setup()

    def _costmap(self, snap: MapSnapshot) -> Any:
        """The local costmap the selected planner reads (its registry entry says raw or inflated)."""
        return snap.local_inflated if self._reads_inflated else snap.local

    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        goal: GoalStatus | None = inputs["goal"]
        plan: GlobalPlanSnapshot | None = inputs["global_plan"]
        snap: MapSnapshot | None = inputs["map"]
        state = inputs["state"]
        if goal is None or goal.state != "active" or state is None or snap is None:
            return None
        if plan is None or plan.goal_id != goal.id or plan.path is None:
            return None
        xy = (state.pose.x, state.pose.y)
        stale = map_staleness(snap.local, inputs.age("map"), xy, self.config.safety.map_timeout_s)
        if stale:  # no band on a map that fell behind: the gate holds the robot until a fresh one
            self.last_status = f"waiting: {stale}"
            return None
        goal_xy = goal_in_odom(goal.x, goal.y, goal.frame, inputs["map_odom"])
        if self.goal_checker.reached(state, goal_xy, xy_tolerance=goal.tolerance):
            from stack.planning.local import goal_reached_plan

            self.planner.reset()
            local = goal_reached_plan(state, goal_xy, t=t)
        else:
            local = self.planner.step(state, plan.path, self._costmap(snap), t=t)
        self.last_status = local.status
        return {"local_plan": LocalPlanSnapshot(t, goal.id, local)}

    def info(self) -> dict[str, Any]:
        return {"status": self.last_status or None}
