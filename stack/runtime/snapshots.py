"""Snapshots the runtime adds on top of ``stack.core.messages``: maps, plans, goal and mission status.

All frozen; arrays inside are never written after publication.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from stack.core import Costmap

GoalState = Literal["active", "succeeded", "aborted", "canceled"]


@dataclass(frozen=True)
class MapSnapshot:
    """One mapping cycle: the mapping output plus the config it was computed with.

    ``output``: ``stack.mapping.MappingOutput`` (``local``, ``local_inflated``, ``global_``, layers, points);
    ``params``: the ``ground.csf`` / ``mapping.*`` values used (plain data); ``config_version``: the stack
    config version the stage had applied.
    """

    t: float
    output: Any
    params: dict[str, Any]
    config_version: int
    source: str = "lidar"

    @property
    def local(self) -> Costmap:
        return self.output.local

    @property
    def local_inflated(self) -> Costmap:
        return self.output.local_inflated

    @property
    def global_(self) -> Costmap:
        return self.output.global_


@dataclass(frozen=True)
class GlobalPlanSnapshot:
    """The A* result for goal ``goal_id``. ``path``: (N, 2) float metres in odom, None when no path.
    ``stale_map``: why the costmap A* planned on was stale (``stack.runtime.freshness``), ``""`` when it was
    fresh; a ``no_path`` on a stale map is a wait, not evidence that the goal is unreachable."""

    t: float
    goal_id: str
    path: np.ndarray | None
    status: Literal["ok", "no_path", "no_map"] = "ok"
    length: float = 0.0
    reason: str = ""
    stale_map: str = ""


@dataclass(frozen=True)
class LocalPlanSnapshot:
    """The local planner's result for goal ``goal_id``: ``plan`` is ``stack.planning.local.LocalPlan``
    (``cmd``, ``trajectory`` (M, 3), ``candidates``, ``status``, ``reason``)."""

    t: float
    goal_id: str
    plan: Any

    @property
    def cmd(self):
        return self.plan.cmd

    @property
    def status(self) -> str:
        return str(self.plan.status)


@dataclass(frozen=True)
class GoalStatus:
    """A goal's state, as Nav2's NavigateToPose result + feedback. ``waiting``: why an active goal is held
    without counting failures (the global planner found no path on a stale map), ``""`` otherwise."""

    id: str
    x: float
    y: float
    frame: str
    tolerance: float
    state: GoalState
    t_start: float
    reason: str = ""
    distance_remaining: float | None = None
    eta_s: float | None = None
    recoveries: int = 0
    t_end: float | None = None
    mission_id: str | None = None
    waypoint_index: int | None = None
    waiting: str = ""


@dataclass(frozen=True)
class MissionStatus:
    """A sequence of waypoints run in order (``loop``: start over after the last)."""

    id: str
    waypoints: tuple[tuple[float, float], ...]
    loop: bool
    state: GoalState
    index: int = 0
    laps: int = 0
    reason: str = ""
    goal_ids: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class LocalizationHealth:
    """Published on the ``localization`` mailbox by a state estimator (e.g. an EKF): ``diverged`` stops the
    robot (the command gate) until a sample says otherwise; ``reason`` is shown in ``/status``."""

    t: float
    diverged: bool
    reason: str = ""
