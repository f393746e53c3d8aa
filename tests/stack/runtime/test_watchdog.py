"""The threaded runner's watchdog with the real command gate: a hung stage stops the robot and is named in
``/status``-level health, a slow stage scales the speed, a crashed stage stops it and restarts, a stalled
gate is replaced by the watchdog's zero command, and ``stop()`` is bounded with a stage stuck in a step."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import pytest

from stack.config import StackConfig, apply_params
from stack.core import Pose3D, RobotState, VelocityCommand
from stack.runtime import CommandGate, GoalStatus, Inputs, LocalPlanSnapshot, NavStack, Stage
from stack.runtime.stages.planning import GlobalPlannerStage
from stack.runtime.watchdog import RATE_WINDOW_S, Watchdog, achieved_rate_hz, classify, stall_after_s


def wait_for(cond, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.005)
    return False


@dataclass(frozen=True)
class _Plan:
    cmd: VelocityCommand


class Feeder(Stage):
    """Everything the gate needs to drive at 1 m/s: an active goal, a fresh state, cloud and plan."""

    name = "feeder"
    outputs = ("goal", "state", "cloud", "local_plan")

    def rate_hz(self) -> float:
        return 50.0

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        return {
            "goal": GoalStatus("g", 20.0, 0.0, "odom", 1.0, "active", 0.0),
            "state": RobotState(t, Pose3D()),
            "cloud": object(),
            "local_plan": LocalPlanSnapshot(t, "g", _Plan(VelocityCommand(t, 1.0, 0.2))),
        }


class Faulty(Stage):
    """A 20 Hz stage whose step can hang (until released), take 100 ms, or raise once."""

    name = "faulty"
    outputs = ("faulty",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.mode = "ok"
        self.release = threading.Event()
        self.hang_t: float | None = None
        self.resets = 0

    def rate_hz(self) -> float:
        return 20.0

    def reset(self) -> None:
        self.resets += 1

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        if self.mode == "hang":
            self.hang_t = t
            self.release.wait(10.0)
            self.mode = "ok"
        elif self.mode == "slow":
            time.sleep(0.1)  # 2 periods: past the 1.5 x period of "slow", far below the stall time
        elif self.mode == "crash":
            self.mode = "ok"
            raise RuntimeError("injected")
        return {"faulty": t}


def _nav(*extra: Stage, cfg: StackConfig | None = None) -> tuple[NavStack, Faulty]:
    cfg = cfg or apply_params(StackConfig(), {"runner.restart_backoff_s": 0.3})
    faulty = Faulty(cfg)
    nav = NavStack(cfg, stages=[Feeder(cfg), faulty, *extra, CommandGate(cfg)])
    nav.start(timeout=10)
    assert wait_for(lambda: (c := nav.latest("cmd")) is not None and c.v == 1.0)
    return nav, faulty


def test_classify_follows_the_timing_table():
    s = StackConfig().safety
    assert stall_after_s(0.05, s) == 0.5 and stall_after_s(1.0, s) == 3.0
    kw = {"period_s": 0.05, "expected_period_s": 0.05, "safety": s}
    assert classify(busy_s=0.49, recent_step_s=[0.01], **kw) == "ok"
    assert classify(busy_s=0.51, recent_step_s=[0.01], **kw) == "stalled"
    assert classify(busy_s=None, recent_step_s=[0.08, 0.08, 0.01], **kw) == "slow"
    assert classify(busy_s=None, recent_step_s=[0.07, 0.08, 0.01], **kw) == "ok"  # median 70 ms < 75 ms
    # a triggered stage fed every 100 ms may take 80 ms a step
    assert (
        classify(busy_s=None, recent_step_s=[0.08] * 3, period_s=0.05, expected_period_s=0.1, safety=s)
        == "ok"
    )


def test_stall_time_follows_long_recent_steps_up_to_stall_max():
    s = StackConfig().safety  # stall_factor 3, stall_min_s 0.5, stall_max_s 5
    assert stall_after_s(0.05, s, 0.01) == 0.5  # short steps: the table's value
    assert stall_after_s(0.05, s, 0.4) == pytest.approx(1.2)  # 400 ms steps under load: 3 x that
    assert stall_after_s(0.05, s, 10.0) == s.stall_max_s  # never later than stall_max_s
    assert stall_after_s(4.0, s, 0.0) == 12.0  # a slow stage's own period still counts in full
    kw = {"recent_step_s": [0.01], "period_s": 0.05, "expected_period_s": 0.05, "safety": s}
    assert classify(busy_s=0.9, **kw) == "stalled"
    assert classify(busy_s=0.9, longest_recent_s=0.4, **kw) == "ok"
    assert classify(busy_s=1.3, longest_recent_s=0.4, **kw) == "stalled"


def test_a_stage_loaded_for_a_while_is_late_not_stalled():
    s = StackConfig().safety
    dog = Watchdog(["global_planner"])
    for k in range(10):  # an A* of 700 ms every second (CPU pressure), 10 Hz ticks between them
        dog.begin("global_planner", float(k))
        dog.end("global_planner", k + 0.7, 0.7)
    dog.begin("global_planner", 10.0)
    # slow (its steps are 7 periods long), not stalled: 1.5 s is within 3 x its 700 ms steps
    assert dog.check("global_planner", 11.5, period_s=0.1, trigger_version=None, safety=s) == "slow"
    assert dog.check("global_planner", 12.2, period_s=0.1, trigger_version=None, safety=s) == "stalled"
    fresh = Watchdog(["global_planner"])  # the same 1.5 s step without that history: stalled
    fresh.begin("global_planner", 10.0)
    assert fresh.check("global_planner", 11.5, period_s=0.1, trigger_version=None, safety=s) == "stalled"


def test_a_planner_that_ticks_often_is_judged_on_its_work_period():
    s = StackConfig().safety
    dog = Watchdog(["global_planner"])
    for k in range(5):  # 400 ms A* back to back: 4 tick periods, within the 500 ms replan period
        dog.end("global_planner", 0.4 * (k + 1), 0.4)
    assert dog.check("global_planner", 2.0, period_s=0.1, trigger_version=None, safety=s) == "slow"
    kw = {"period_s": 0.1, "trigger_version": None, "safety": s, "work_period_s": 0.5}
    assert dog.check("global_planner", 2.0, **kw) == "ok"
    for k in range(5):  # 800 ms: past 1.5 x its replan period
        dog.end("global_planner", 2.0 + 0.8 * (k + 1), 0.8)
    assert dog.check("global_planner", 6.0, **kw) == "slow"
    cfg = StackConfig()
    assert GlobalPlannerStage(cfg).work_period_s() == 1.0 / cfg.planning.astar.replan_rate_hz


def test_achieved_rate_and_behind():
    assert achieved_rate_hz([], 5.0) == 0.0
    ends = [0.1 * k for k in range(50)]  # 10 Hz for 5 s
    assert achieved_rate_hz(ends, 4.95) == pytest.approx(10.0, abs=0.4)
    assert achieved_rate_hz([1.0, 1.5, 2.0], 2.0) == pytest.approx(2.0)  # not yet a whole window
    s = StackConfig().safety
    dog = Watchdog(["mapping", "planner"])
    for k in range(40):  # mapping: a step on every 10 Hz cloud
        dog.end("mapping", 0.1 * k, 0.02)
        dog.check("mapping", 0.1 * k, period_s=1 / 16, trigger_version=k + 1, safety=s)
    for k in range(16):  # the planner: 4 steps a second of its 12 Hz
        dog.end("planner", 0.25 * k, 0.2)
    dog.check("planner", 3.95, period_s=1 / 12, trigger_version=None, safety=s)
    m, p = dog.summary("mapping", 3.95), dog.summary("planner", 3.95)
    assert not m["behind"] and m["expected_hz"] == pytest.approx(10.0, abs=0.5)  # its trigger's rate
    assert p["behind"] and p["expected_hz"] == 12.0 and p["achieved_hz"] == pytest.approx(4.0, abs=0.4)
    assert RATE_WINDOW_S <= 3.95


def test_watchdog_measures_a_triggers_interval():
    s = StackConfig().safety
    dog = Watchdog(["perception"])
    for k in range(12):  # 12 steps of 80 ms at a 20 Hz period, each on a new scan every 100 ms
        dog.begin("perception", 0.1 * k)
        dog.end("perception", 0.1 * k + 0.08, 0.08)
        dog.check("perception", 0.1 * k + 0.09, period_s=0.05, trigger_version=k + 1, safety=s)
    assert dog.timing("perception") == "ok"
    assert dog.check("perception", 1.2, period_s=0.05, trigger_version=None, safety=s) == "slow"


def test_a_hung_stage_stops_the_robot_and_is_named_until_it_returns():
    nav, faulty = _nav()
    try:
        cmd_box = nav.bus["cmd"]
        faulty.mode = "hang"
        assert wait_for(lambda: faulty.hang_t is not None)
        v_hang = cmd_box.version
        assert wait_for(lambda: cmd_box.latest().value.v == 0.0, timeout=2.0)
        zero = cmd_box.latest().value
        limit = stall_after_s(1 / 20.0, nav.config.safety) + 0.2  # stalled, then one zero within 200 ms
        assert zero.reason == "stage_stalled:faulty"
        assert zero.t - faulty.hang_t <= limit
        status = nav.status()
        assert status["health"]["stalled"] == ["faulty"] and status["health"]["speed_scale"] == 0.0
        assert status["health"]["stop_reason"] == "stage_stalled:faulty"
        assert status["stages"]["faulty"]["state"] == "stalled" and status["stages"]["faulty"]["busy_s"] > 0.5
        assert cmd_box.version > v_hang + 5  # the gate kept running beside the hung thread
        faulty.release.set()  # the step returns: the stage runs again and so does the robot
        assert wait_for(lambda: cmd_box.latest().value.v == 1.0, timeout=2.0)
        assert nav.status()["health"]["stalled"] == [] and nav.runner.stats()["faulty"]["state"] == "running"
    finally:
        faulty.release.set()
        nav.stop()


def test_a_slow_stage_scales_the_speed():
    nav, faulty = _nav()
    try:
        faulty.mode = "slow"
        assert wait_for(lambda: nav.latest("cmd").reason == "slow:faulty", timeout=3.0)
        cmd = nav.latest("cmd")
        scale = nav.config.safety.slow_speed_scale
        assert (cmd.v, cmd.omega) == (1.0 * scale, 0.2 * scale)
        status = nav.status()
        assert status["health"]["slow"] == ["faulty"] and status["health"]["speed_scale"] == scale
        assert status["stages"]["faulty"]["timing"] == "slow"
        assert status["stages"]["faulty"]["state"] == "running"  # slow, not stuck
        faulty.mode = "ok"
        assert wait_for(lambda: nav.latest("cmd").v == 1.0, timeout=4.0)
    finally:
        nav.stop()


def test_a_crashed_stage_stops_the_robot_then_restarts():
    nav, faulty = _nav()
    try:
        t_crash = nav.now()
        faulty.mode = "crash"
        assert wait_for(lambda: nav.latest("cmd").reason == "stage_failed:faulty", timeout=2.0)
        assert nav.latest("cmd").t - t_crash <= 0.05 + 0.2  # the next 20 Hz step raises, then <= 200 ms
        assert nav.status()["health"]["failed"] == ["faulty"]
        assert wait_for(lambda: nav.latest("cmd").v == 1.0, timeout=3.0)  # restarted after the backoff
        assert faulty.resets == 1 and nav.status()["health"]["failed"] == []
    finally:
        nav.stop()


class HangingGate(CommandGate):
    hang = threading.Event()
    release = threading.Event()

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        if self.hang.is_set():
            self.release.wait(10.0)
        return super().step(inputs, t)


def test_a_stalled_gate_is_replaced_by_the_watchdogs_zero_and_stop_is_bounded():
    cfg = StackConfig()
    gate = HangingGate(cfg)
    nav = NavStack(cfg, stages=[Feeder(cfg), gate])
    nav.start(timeout=10)
    try:
        assert wait_for(lambda: (c := nav.latest("cmd")) is not None and c.v == 1.0)
        gate.hang.set()
        assert wait_for(lambda: nav.latest("cmd").reason == "stage_stalled:command", timeout=2.0)
        assert nav.latest("cmd").v == 0.0
        t0 = time.monotonic()
        nav.runner.stop(timeout=0.5)  # the stuck gate is left behind, not waited for
        assert time.monotonic() - t0 < 1.5
    finally:
        gate.release.set()
        nav.stop()
