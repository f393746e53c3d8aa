"""Command / safety gate: the only stage that writes the velocity the robot executes.

Zero velocity (with a ``reason``) when there is no active goal, after a cancel, when the local plan is
older than ``safety.cmd_timeout_s`` or belongs to another goal, when the perception input or the robot
state is stale, or while any stage is failed. The robot never keeps moving on stale data. Every command
it passes is clamped to the robot's velocity limits.
"""

from __future__ import annotations

from typing import Any

from stack.config import StackConfig
from stack.core import RobotModel, VelocityCommand
from stack.runtime.mission import CancelGoal, SetGoal
from stack.runtime.snapshots import GoalStatus, LocalPlanSnapshot
from stack.runtime.stage import Inputs, Stage


def clamp_to_robot(v: float, omega: float, robot: RobotModel) -> tuple[float, float]:
    """(v, omega) within the robot's forward / backward speed and yaw-rate limits."""
    v = min(max(v, -robot.max_vel_backward), robot.max_vel_forward)
    return v, min(max(omega, -robot.max_yaw_rate), robot.max_yaw_rate)


class CommandGate(Stage):
    """Publishes ``cmd`` (``VelocityCommand``) every tick."""

    name = "command"
    inputs = ("local_plan", "goal", "cloud", "state", "health")
    outputs = ("cmd",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self._cancel_pending = False
        self._canceled_goal: str | None = None
        self.last_reason = "idle"

    def rate_hz(self) -> float:
        return self.config.runner.command_hz

    def handle(self, command: Any) -> None:
        # Cancel stops at once (the mission manager confirms on its next tick); a new goal lifts the latch.
        if isinstance(command, CancelGoal):
            self._cancel_pending = True
        elif isinstance(command, SetGoal):
            self._cancel_pending = False
        else:
            super().handle(command)

    def reset(self) -> None:
        self._cancel_pending = False

    def _zero_reason(self, inputs: Inputs) -> str | None:
        s = self.config.safety
        goal: GoalStatus | None = inputs["goal"]
        plan: LocalPlanSnapshot | None = inputs["local_plan"]
        health = inputs["health"]
        if health is not None and health.failed():
            return "stage_failed:" + ",".join(health.failed())
        if goal is None:
            return "idle"
        if self._cancel_pending:  # the goal shown now is the one the operator canceled
            self._canceled_goal = goal.id
            self._cancel_pending = False
        if goal.id == self._canceled_goal:
            return "canceled"
        if goal.state != "active":
            return goal.state
        if inputs.age("state") > s.state_timeout_s:
            return "stale_state"
        if inputs.age("cloud") > s.perception_timeout_s:
            return "stale_perception"
        if plan is None or plan.goal_id != goal.id or inputs.age("local_plan") > s.cmd_timeout_s:
            return "stale_plan"
        return None

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        reason = self._zero_reason(inputs)
        self.last_reason = reason or "tracking"
        if reason is not None:
            return {"cmd": VelocityCommand(t, 0.0, 0.0, reason)}
        cmd = inputs["local_plan"].cmd
        v, omega = clamp_to_robot(float(cmd.v), float(cmd.omega), self.config.robot)
        return {"cmd": VelocityCommand(t, v, omega, getattr(cmd, "reason", "") or "")}

    def info(self) -> dict[str, Any]:
        return {"reason": self.last_reason}
