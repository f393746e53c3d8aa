"""Command / safety gate: the only stage that writes the velocity the robot executes.

Zero velocity (with a ``reason``) while any stage is failed or stalled, while the state estimator reports
divergence (``localization``), when the operator's heartbeat lapsed (``heartbeat``, with
``safety.heartbeat_timeout_s`` set), when there is no active goal, after a cancel, when the robot state or
the perception input is stale, or when the local plan is older than ``safety.cmd_timeout_s`` or belongs to
another goal. While any stage is slow the command is scaled by ``safety.slow_speed_scale``; every command
it passes is clamped to the robot's velocity limits. The robot never keeps moving on stale data; the gate
ticks at ``runner.command_hz``, so a zero command follows a condition within one gate period (the stop
timing table, ``docs/ARCHITECTURE.md``, "Stopping").

``heartbeat``: any value, published by whatever renews the operator's deadman; only its age is read.
"""

from __future__ import annotations

from typing import Any

from stack.config import StackConfig
from stack.core import RobotModel, VelocityCommand
from stack.runtime.mission import CancelGoal, SetGoal
from stack.runtime.snapshots import GoalStatus, LocalizationHealth, LocalPlanSnapshot
from stack.runtime.stage import Inputs, Stage
from stack.runtime.stats import HealthSnapshot


def clamp_to_robot(v: float, omega: float, robot: RobotModel) -> tuple[float, float]:
    """(v, omega) within the robot's forward / backward speed and yaw-rate limits."""
    v = min(max(v, -robot.max_vel_backward), robot.max_vel_forward)
    return v, min(max(omega, -robot.max_yaw_rate), robot.max_yaw_rate)


class CommandGate(Stage):
    """Publishes ``cmd`` (``VelocityCommand``) every tick."""

    name = "command"
    inputs = ("local_plan", "goal", "cloud", "state", "health", "localization", "heartbeat")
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

    def _fault_reason(self, inputs: Inputs) -> str | None:
        """A stop that no goal state lifts: a failed or stalled stage, divergence, a lapsed deadman."""
        s = self.config.safety
        health: HealthSnapshot | None = inputs["health"]
        if health is not None and health.failed():
            return "stage_failed:" + ",".join(health.failed())
        if health is not None and health.stalled():
            return "stage_stalled:" + ",".join(health.stalled())
        loc: LocalizationHealth | None = inputs["localization"]
        if loc is not None and loc.diverged:
            return "localization_diverged"
        if s.heartbeat_timeout_s is not None and inputs.age("heartbeat") > s.heartbeat_timeout_s:
            return "heartbeat_lapsed"
        return None

    def _zero_reason(self, inputs: Inputs) -> str | None:
        s = self.config.safety
        goal: GoalStatus | None = inputs["goal"]
        plan: LocalPlanSnapshot | None = inputs["local_plan"]
        fault = self._fault_reason(inputs)
        if fault is not None:
            return fault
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
        why = cmd.reason
        health: HealthSnapshot | None = inputs["health"]
        slow = [] if health is None else health.slow()
        if slow:  # a late pipeline sees obstacles late: drive slower until it keeps its rates again
            scale = self.config.safety.slow_speed_scale
            v, omega, why = v * scale, omega * scale, "slow:" + ",".join(slow)
            self.last_reason = why
        return {"cmd": VelocityCommand(t, v, omega, why)}

    def info(self) -> dict[str, Any]:
        return {"reason": self.last_reason}
