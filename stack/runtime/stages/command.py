"""Command / safety gate: the only stage that writes the velocity the robot executes.

Zero velocity (with a ``reason``) while any stage is failed or stalled, while the state estimator reports
divergence (``localization``), while the robot is disarmed (``disarmed``: not yet armed where arming is
required, after an operator stop, after a lapsed deadman), when the operator's heartbeat lapsed while armed
(``heartbeat``, older than :func:`stack.runtime.drive.deadman_timeout`: the gate disarms), when there is no
active goal, after a cancel, when the robot state or
the perception input is stale, when the costmap is stale (older than ``safety.map_timeout_s`` or not
covering the robot: it waits for a fresh one), or when the local plan is older than
``safety.cmd_timeout_s`` or belongs to another goal. While any stage is slow the command is scaled by
``safety.slow_speed_scale``; every command it passes is clamped to the robot's velocity limits. The robot
never keeps moving on stale data; the gate ticks at ``runner.command_hz``, so a zero command follows a
condition within one gate period (the stop timing table, ``docs/ARCHITECTURE.md``, "Stopping").

``heartbeat``: any value, published by whatever renews the operator's deadman; only its age is read.
``drive``: the gate's :class:`~stack.runtime.drive.DriveStatus`, published when it changes.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from stack.config import StackConfig
from stack.core import RobotModel, VelocityCommand
from stack.runtime.drive import Arm, Disarm, DriveStatus, arming_required, deadman_timeout
from stack.runtime.freshness import map_staleness
from stack.runtime.mission import CancelGoal, SetGoal
from stack.runtime.snapshots import GoalStatus, LocalizationHealth, LocalPlanSnapshot
from stack.runtime.stage import Inputs, Stage
from stack.runtime.stats import HealthSnapshot


def clamp_to_robot(v: float, omega: float, robot: RobotModel) -> tuple[float, float]:
    """(v, omega) within the robot's forward / backward speed and yaw-rate limits."""
    v = min(max(v, -robot.max_vel_backward), robot.max_vel_forward)
    return v, min(max(omega, -robot.max_yaw_rate), robot.max_yaw_rate)


class CommandGate(Stage):
    """Publishes ``cmd`` (``VelocityCommand``) every tick and ``drive`` when the arming state changes;
    takes ``Arm`` / ``Disarm`` (applied before its next tick, so a stop is a zero on that tick)."""

    name = "command"
    inputs = ("local_plan", "goal", "cloud", "state", "health", "localization", "heartbeat", "map")
    outputs = ("cmd", "drive")

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self._cancel_pending = False
        self._canceled_goal: str | None = None
        self.last_reason = "idle"
        required = arming_required(config)
        self._armed = not required  # where arming is not required the robot starts armed
        self._disarm_reason: str | None = "not_armed" if required else None
        self._armed_t = -math.inf
        self._published: DriveStatus | None = None

    def rate_hz(self) -> float:
        return self.config.runner.command_hz

    def handle(self, command: Any) -> None:
        # Cancel stops at once (the mission manager confirms on its next tick); a new goal lifts the latch.
        if isinstance(command, CancelGoal):
            self._cancel_pending = True
        elif isinstance(command, SetGoal):
            self._cancel_pending = False
        elif isinstance(command, Arm):
            self._armed, self._disarm_reason, self._armed_t = True, None, self.now
        elif isinstance(command, Disarm):
            self._disarm(command.reason)
        else:
            super().handle(command)

    def _disarm(self, reason: str) -> None:
        if self._armed:
            self._armed, self._disarm_reason = False, reason

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        if arming_required(new) and not arming_required(old):
            self._disarm("not_armed")

    def reset(self) -> None:
        self._cancel_pending = False
        if arming_required(self.config):  # a restarted gate never comes back armed
            self._disarm("command_restarted")

    def drive_status(self, t: float) -> DriveStatus:
        """The arming state now (what ``drive`` carries)."""
        return DriveStatus(
            t,
            arming_required(self.config),
            self._armed,
            self._disarm_reason,
            self._armed_t,
            deadman_timeout(self.config),
        )

    def _deadman_lapsed(self, inputs: Inputs) -> bool:
        """Armed, a deadman in force, and neither a heartbeat nor the arm itself within its timeout."""
        timeout = deadman_timeout(self.config)
        if not self._armed or timeout is None:
            return False
        return min(inputs.age("heartbeat"), inputs.t - self._armed_t) > timeout

    def _fault_reason(self, inputs: Inputs) -> str | None:
        """A stop that no goal state lifts: a failed or stalled stage, divergence, a disarmed robot (named
        ``heartbeat_lapsed`` when the deadman disarmed it)."""
        health: HealthSnapshot | None = inputs["health"]
        if health is not None and health.failed():
            return "stage_failed:" + ",".join(health.failed())
        if health is not None and health.stalled():
            return "stage_stalled:" + ",".join(health.stalled())
        loc: LocalizationHealth | None = inputs["localization"]
        if loc is not None and loc.diverged:
            return "localization_diverged"
        if not self._armed:  # a lapsed deadman keeps its own name for as long as it holds the robot
            return "heartbeat_lapsed" if self._disarm_reason == "heartbeat_lapsed" else "disarmed"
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
        if inputs["map"] is not None:  # before the first map there is no local plan either (stale_plan)
            state = inputs["state"]
            xy = (state.pose.x, state.pose.y)
            if map_staleness(inputs["map"].local, inputs.age("map"), xy, s.map_timeout_s):
                return "stale_map"
        if plan is None or plan.goal_id != goal.id or inputs.age("local_plan") > s.cmd_timeout_s:
            return "stale_plan"
        return None

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        if self._deadman_lapsed(inputs):
            self._disarm("heartbeat_lapsed")
        out = self._command(inputs, t)
        drive = self.drive_status(t)
        if self._published is None or replace(self._published, t=t) != drive:
            out["drive"] = self._published = drive
        return out

    def _command(self, inputs: Inputs, t: float) -> dict[str, Any]:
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
