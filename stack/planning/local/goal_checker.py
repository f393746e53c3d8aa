"""The one goal check: the local planner stage and the mission manager both ask it whether the robot is at
the goal, so the planner never stops short of a goal that the mission still calls active."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.messages import RobotState, VelocityCommand
from stack.core.transforms import wrap_angle
from stack.planning.local.base import LocalPlan
from stack.planning.local.config import LocalPlannerConfig


@dataclass(frozen=True)
class GoalChecker:
    """Reached when the robot's centre (``base_link``) is within ``xy_tolerance`` m of the goal itself (the
    requested point, not the end of the global path, which the global planner may have moved to a free cell)
    and, when a goal yaw is given and ``yaw_tolerance`` is set, its heading within ``yaw_tolerance`` rad."""

    xy_tolerance: float = 1.0
    yaw_tolerance: float | None = None

    @staticmethod
    def distance(state: RobotState, goal_xy: tuple[float, float]) -> float:
        """Straight-line distance (m) from the robot's centre to the goal."""
        return math.hypot(goal_xy[0] - state.pose.x, goal_xy[1] - state.pose.y)

    def reached(
        self,
        state: RobotState,
        goal_xy: tuple[float, float],
        *,
        goal_yaw: float | None = None,
        xy_tolerance: float | None = None,
    ) -> bool:
        """Whether ``state`` is at the goal ``goal_xy`` (odom frame, m). ``xy_tolerance``: a per-goal
        tolerance that replaces the checker's own (a goal request may carry one)."""
        tol = self.xy_tolerance if xy_tolerance is None else xy_tolerance
        if self.distance(state, goal_xy) > tol:
            return False
        if goal_yaw is None or self.yaw_tolerance is None:
            return True
        return abs(wrap_angle(goal_yaw - state.pose.yaw)) <= self.yaw_tolerance


def goal_checker(config: LocalPlannerConfig) -> GoalChecker:
    """The checker ``planning.local`` describes."""
    return GoalChecker(config.xy_goal_tolerance, config.yaw_goal_tolerance)


def goal_reached_plan(state: RobotState, goal_xy: tuple[float, float], *, t: float) -> LocalPlan:
    """The plan the local planner stage publishes at the goal: a zero command, status ``goal_reached``."""
    pose = np.array([state.pose.x, state.pose.y, state.pose.yaw])
    return LocalPlan(
        t,
        VelocityCommand(t, 0.0, 0.0, "goal_reached"),
        pose[None, :],
        np.zeros(0),
        status="goal_reached",
        local_goal=np.array([goal_xy[0], goal_xy[1], pose[2]]),
    )
