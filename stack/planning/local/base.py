"""The local planner's contract: what every planner returns each cycle (:class:`LocalPlan`), the statuses it
may report (:data:`LocalPlanStatus`) and the interface the local planner stage drives (:class:`LocalPlanner`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from stack.core.messages import Costmap, RobotState, VelocityCommand

#: What a planner reports for one cycle. ``goal_reached``: the goal checker says the robot is at the goal
#: (zero command); ``failed``: no usable trajectory this cycle (zero command, ``reason`` says why);
#: ``recovering``: a recovery behaviour runs (its command); ``aborted``: the recoveries are exhausted.
LocalPlanStatus = Literal["ok", "goal_reached", "failed", "recovering", "aborted"]

#: The statuses that mean the local planner is making progress (anything else counts as a recovery).
MAKING_PROGRESS: frozenset[LocalPlanStatus] = frozenset({"ok", "goal_reached"})

#: Why a cycle failed ("" when it did not).
FailureReason = Literal["", "no_feasible_trajectory", "goal_unreachable", "oscillating", "timeout"]

#: Where the recovery sequence is (:mod:`stack.planning.local.recoveries`).
RecoveryStage = Literal["none", "shrink_horizon", "rotate", "back_up", "retry", "aborted"]


@dataclass(frozen=True)
class LocalPlan:
    """A local planner's output for one cycle (odom frame, metres, seconds, radians).

    ``cmd``: the (v, omega) to apply now (zero with a ``reason`` on failure). ``trajectory`` (M, 3) x, y, yaw
    and ``dts`` (M-1,) s: the motion the planner intends from the robot's pose, for display and diagnostics
    only (the command is what drives); empty when there is none. ``candidates``: alternatives the planner
    evaluated, for display (planner-specific objects with a ``band`` (K, 3) array and a ``feasible`` flag,
    e.g. TEB's homotopy classes), ``selected`` the index of the chosen one or -1. ``local_goal`` (3,): the
    pose the planner steered to this cycle. ``planning_time``: wall-clock seconds of the cycle.
    ``recovery``: the recovery stage that produced or followed this cycle.
    """

    t: float
    cmd: VelocityCommand
    trajectory: np.ndarray
    dts: np.ndarray
    candidates: list[Any] = field(default_factory=list)
    status: LocalPlanStatus = "ok"
    reason: str = ""
    local_goal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    selected: int = -1
    planning_time: float = 0.0
    recovery: RecoveryStage = "none"


class LocalPlanner(Protocol):
    """A local planner as the local planner stage drives it (stateful: warm starts between cycles).

    A planner follows the global path; it does not decide whether the goal is reached (the stage's
    :class:`~stack.planning.local.goal_checker.GoalChecker` does, before calling :meth:`step`) and it does not
    run recoveries (:class:`~stack.planning.local.recoveries.RecoveringPlanner` wraps every planner): on
    failure it returns status ``failed`` with its reason and a zero command.
    """

    def step(
        self, state: RobotState, global_path: np.ndarray, local_costmap: Costmap, *, t: float
    ) -> LocalPlan:
        """One cycle: ``global_path`` (N, 2) metres in the costmap's (odom) frame, start first and ending at
        the goal (or the cell the global planner put in its place); ``local_costmap`` the rolling costmap
        around the robot; ``t`` the time of ``state`` (s). Returns the command and the intended motion."""
        ...

    def reset(self) -> None:
        """Forget warm starts and failure history (a new goal, an episode, a re-seed)."""
        ...

    def set_config(self, config: Any) -> None:
        """Apply a new config of the planner's own section between cycles."""
        ...


@dataclass(frozen=True)
class InflationLaw:
    """How the inflated local costmap was made (Nav2's InflationLayer): 253 within ``inscribed_radius`` (m)
    of a lethal cell, ``252 * exp(-cost_scaling_factor * (d - inscribed_radius))`` out to
    ``inflation_radius``, 0 beyond."""

    inscribed_radius: float
    inflation_radius: float
    cost_scaling_factor: float
