"""The command / safety gate: every zero-velocity rule and the cancel latch."""

from __future__ import annotations

from dataclasses import dataclass

from stack.config import StackConfig, apply_params
from stack.core import Pose3D, RobotState, VelocityCommand
from stack.runtime import (
    Arm,
    CancelGoal,
    CommandGate,
    Disarm,
    GoalStatus,
    HealthSnapshot,
    LocalPlanSnapshot,
    SetGoal,
    StageHealth,
)
from stack.runtime.mailbox import Sample
from stack.runtime.snapshots import LocalizationHealth
from stack.runtime.stage import Inputs


@dataclass(frozen=True)
class _Plan:
    cmd: VelocityCommand
    status: str = "ok"


def _goal(gid: str = "g", state: str = "active") -> GoalStatus:
    return GoalStatus(gid, 5.0, 0.0, "odom", 1.0, state, 0.0)


def _inputs(
    t: float,
    *,
    plan_t=0.9,
    cloud_t=0.9,
    state_t=0.95,
    goal=None,
    plan_goal="g",
    health=None,
    localization=None,
    heartbeat_t=None,
) -> Inputs:
    samples = {
        "local_plan": None
        if plan_t is None
        else Sample(
            LocalPlanSnapshot(plan_t, plan_goal, _Plan(VelocityCommand(plan_t, 1.2, 0.3))), plan_t, 1
        ),
        "goal": Sample(goal or _goal(), 0.9, 1),
        "cloud": None if cloud_t is None else Sample(object(), cloud_t, 1),
        "state": Sample(RobotState(state_t, Pose3D()), state_t, 1),
        "health": None if health is None else Sample(health, 0.0, 1),
        "localization": None if localization is None else Sample(localization, 0.0, 1),
        "heartbeat": None if heartbeat_t is None else Sample(object(), heartbeat_t, 1),
    }
    return Inputs(samples, t, frozenset())


def _run(gate: CommandGate, inputs: Inputs) -> VelocityCommand:
    gate.apply_pending(inputs.t)
    return gate.step(inputs, inputs.t)["cmd"]


def test_tracks_a_fresh_plan():
    cmd = _run(CommandGate(StackConfig()), _inputs(1.0))
    assert (cmd.v, cmd.omega) == (1.2, 0.3)


def test_zero_rules():
    gate = CommandGate(StackConfig())
    failed = HealthSnapshot(0.0, {"mapping": StageHealth("failed", 1, "boom")})
    cases = {
        "stale_plan": _inputs(1.0, plan_t=0.4),
        "stale_perception": _inputs(2.0, plan_t=1.9, state_t=1.95, cloud_t=0.5),
        "stale_state": _inputs(1.0, state_t=0.3),
        "stage_failed:mapping": _inputs(1.0, health=failed),
        "succeeded": _inputs(1.0, goal=_goal(state="succeeded")),
    }
    for reason, inputs in cases.items():
        cmd = _run(gate, inputs)
        assert (cmd.v, cmd.omega, cmd.reason) == (0.0, 0.0, reason)
    assert _run(gate, _inputs(1.0, plan_goal="other")).reason == "stale_plan"
    assert _run(gate, _inputs(1.0, plan_t=None)).reason == "stale_plan"


def test_cancel_stops_at_once_until_a_new_goal():
    gate = CommandGate(StackConfig())
    assert _run(gate, _inputs(1.0)).v == 1.2
    gate.submit(CancelGoal())
    assert _run(gate, _inputs(1.0)).reason == "canceled"  # mission manager has not confirmed yet
    assert _run(gate, _inputs(1.0)).reason == "canceled"
    gate.submit(SetGoal("h", 1.0, 1.0))
    assert _run(gate, _inputs(1.0, goal=_goal("h"), plan_goal="h")).v == 1.2


def test_fault_rules_stalled_diverged_and_deadman():
    gate = CommandGate(StackConfig())
    stalled = HealthSnapshot(0.0, {"mapping": StageHealth("running", timing="stalled")})
    diverged = LocalizationHealth(0.9, True, "innovation 40 sigma")
    assert _run(gate, _inputs(1.0, health=stalled)).reason == "stage_stalled:mapping"
    assert _run(gate, _inputs(1.0, localization=diverged)).reason == "localization_diverged"
    assert _run(gate, _inputs(1.0, localization=LocalizationHealth(0.9, False))).v == 1.2
    assert _run(gate, _inputs(1.0)).v == 1.2  # no deadman configured: no heartbeat needed
    deadman = CommandGate(apply_params(StackConfig(), {"safety.heartbeat_timeout_s": 0.5}))
    assert _run(deadman, _inputs(1.0, heartbeat_t=0.6)).v == 1.2
    assert _run(deadman, _inputs(1.0, heartbeat_t=0.4)).reason == "heartbeat_lapsed"
    # the lapse disarmed the robot: a fresh heartbeat alone does not move it again, an arm does
    assert _run(deadman, _inputs(1.0, heartbeat_t=0.9)).reason == "heartbeat_lapsed"
    deadman.submit(Arm())
    assert _run(deadman, _inputs(1.0, heartbeat_t=0.9)).v == 1.2
    never = CommandGate(apply_params(StackConfig(), {"safety.heartbeat_timeout_s": 0.5}))
    assert _run(never, _inputs(1.0)).reason == "heartbeat_lapsed"  # never renewed


def _armed_config(**safety) -> StackConfig:
    return StackConfig.model_validate({"safety": {"require_arm": True, **safety}})


def _drive(gate: CommandGate, inputs: Inputs) -> tuple[VelocityCommand, object]:
    gate.apply_pending(inputs.t)
    out = gate.step(inputs, inputs.t)
    return out["cmd"], out.get("drive")


def test_disarmed_until_armed_where_arming_is_required():
    gate = CommandGate(_armed_config())
    cmd, drive = _drive(gate, _inputs(1.0, heartbeat_t=0.99))
    assert (cmd.v, cmd.omega, cmd.reason) == (0.0, 0.0, "disarmed")
    assert (drive.required, drive.armed, drive.reason) == (True, False, "not_armed")
    assert drive.heartbeat_timeout_s == 1.0  # the default deadman where arming is required
    gate.submit(Arm())
    cmd, drive = _drive(gate, _inputs(1.0))
    assert (cmd.v, cmd.omega) == (1.2, 0.3)  # arming counts as a renewal: no heartbeat yet needed
    assert (drive.armed, drive.reason, drive.armed_t) == (True, None, 1.0)
    cmd, drive = _drive(gate, _inputs(1.0))
    assert cmd.v == 1.2 and drive is None  # published only when the arming state changes


def test_a_stop_zeroes_on_the_next_tick_and_stays_disarmed():
    gate = CommandGate(_armed_config())
    gate.submit(Arm())
    assert _run(gate, _inputs(1.0, heartbeat_t=0.95)).v == 1.2
    gate.submit(Disarm())
    cmd, drive = _drive(gate, _inputs(1.04, heartbeat_t=1.0))
    assert (cmd.v, cmd.omega, cmd.reason) == (0.0, 0.0, "disarmed")
    assert (drive.armed, drive.reason) == (False, "operator_stop")
    gate.submit(SetGoal("h", 1.0, 1.0))  # neither a new goal nor a heartbeat lifts the stop
    assert _run(gate, _inputs(1.08, goal=_goal("h"), plan_goal="h", heartbeat_t=1.05)).reason == "disarmed"
    gate.submit(Arm())
    assert _run(gate, _inputs(1.1, goal=_goal("h"), plan_goal="h")).v == 1.2


def test_a_lapsed_heartbeat_while_armed_disarms():
    gate = CommandGate(_armed_config(heartbeat_timeout_s=0.5))
    assert _run(gate, _inputs(0.1, heartbeat_t=0.05)).reason == "disarmed"  # no deadman while disarmed
    gate.submit(Arm())
    assert _run(gate, _inputs(0.2, heartbeat_t=0.05)).v == 1.2  # counted from the arm at 0.2
    assert _run(gate, _inputs(0.95, heartbeat_t=0.6)).v == 1.2
    cmd, drive = _drive(gate, _inputs(1.15, heartbeat_t=0.6))
    assert (cmd.v, cmd.omega, cmd.reason) == (0.0, 0.0, "heartbeat_lapsed")
    assert (drive.armed, drive.reason) == (False, "heartbeat_lapsed")
    assert _run(gate, _inputs(1.2, heartbeat_t=1.19)).reason == "heartbeat_lapsed"  # latched
    # a lapse behind another fault still disarms
    gate.submit(Arm())
    failed = HealthSnapshot(0.0, {"mapping": StageHealth("failed", 1, "boom")})
    assert _run(gate, _inputs(1.3, heartbeat_t=1.19)).v == 1.2
    assert _run(gate, _inputs(2.0, heartbeat_t=1.19, health=failed)).reason == "stage_failed:mapping"
    assert _run(gate, _inputs(2.0, heartbeat_t=1.99)).reason == "heartbeat_lapsed"


def test_the_simulator_starts_armed_and_a_restart_disarms_only_where_arming_is_required():
    sim = CommandGate(StackConfig())
    cmd, drive = _drive(sim, _inputs(1.0))
    assert cmd.v == 1.2 and (drive.required, drive.armed, drive.heartbeat_timeout_s) == (False, True, None)
    sim.reset()
    assert _run(sim, _inputs(1.0)).v == 1.2
    live = CommandGate(_armed_config())
    live.submit(Arm())
    assert _run(live, _inputs(1.0)).v == 1.2
    live.reset()
    assert _run(live, _inputs(1.0)).reason == "disarmed"


def test_a_slow_stage_scales_the_command():
    gate = CommandGate(StackConfig())
    slow = HealthSnapshot(0.0, {"perception": StageHealth("running", timing="slow")})
    cmd = _run(gate, _inputs(1.0, health=slow))
    assert (cmd.v, cmd.omega, cmd.reason) == (0.6, 0.15, "slow:perception")
    assert gate.info()["reason"] == "slow:perception"
