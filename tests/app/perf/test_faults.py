"""``perf faults`` reduced: the measuring code on the console tests' light pipeline (a unicycle source, a
straight-line planner, the real mission manager and command gate on the threaded runner), three faults."""

from __future__ import annotations

import argparse
import time

import pytest

from app.commands import UsageError
from app.perf import faults
from stack.config import StackConfig, apply_params
from stack.runtime import NavStack
from tests.app.fakes import fake_stages

KEYS = {
    "fault",
    "stage",
    "speed_at_injection",
    "reason",
    "condition_after_ms",
    "zero_cmd_ms",
    "stopped_ms",
    "zero_cmd_from_injection_ms",
    "stopped_from_injection_ms",
    "recovered_s",
    "alive",
}


def test_perf_faults_reduced_reports_finite_stop_times_and_a_live_service():
    cfg = apply_params(StackConfig(), {"runner.restart_backoff_s": 0.2})
    nav = NavStack(cfg, stages=fake_stages(cfg))
    nav.start(timeout=10)
    t0 = time.monotonic()
    try:
        # the fake pipeline's global map spans +-10 m: goals inside it, alternating so one is always ahead
        goals = [(9.0, 0.0), (-9.0, 0.0)]
        rows = faults.run_faults(
            nav, ["crash", "hang", "lost_pose"], stage="mapping", goals=goals, speed=0.9, timeout=5.0
        )
    finally:
        nav.stop()
    assert time.monotonic() - t0 < 20.0
    assert [r["fault"] for r in rows] == ["crash", "hang", "lost_pose"]
    reasons = {r["fault"]: r["reason"] for r in rows}
    assert reasons == {
        "crash": "stage_failed:mapping",
        "hang": "stage_stalled:mapping",
        "lost_pose": "stale_state",
    }
    for r in rows:
        assert set(r) == KEYS
        assert r["speed_at_injection"] >= 0.9
        assert (
            r["zero_cmd_ms"] is not None and 0.0 <= r["zero_cmd_ms"] < 1000.0
        )  # finite, after the condition
        assert r["stopped_ms"] is not None and r["alive"]
    assert nav.runner.stage("mapping").step.__func__ is type(nav.runner.stage("mapping")).step  # uninstalled
    text = faults.format_text(
        {
            "config": "fake",
            "world": "-",
            "targets": {"zero_cmd_ms": 200.0, "stopped_ms": 1000.0},
            "wall_s": 1.0,
            "faults": rows,
        }
    )
    assert "stage_stalled:mapping" in text


def test_perf_faults_refuses_an_unknown_fault():
    args = argparse.Namespace(faults="crash,meteor", config="lidar-real-params", world="easy")
    with pytest.raises(UsageError, match="meteor"):
        faults.run(args)


def test_perf_faults_times_the_operator_stop_and_the_deadman():
    cfg = apply_params(StackConfig(), {"safety.heartbeat_timeout_s": 0.6})
    nav = NavStack(cfg, stages=fake_stages(cfg))
    nav.start(timeout=10)
    try:
        goals = [(9.0, 0.0), (-9.0, 0.0)]
        rows = faults.run_faults(
            nav, ["operator_stop", "heartbeat_lapse"], stage="mapping", goals=goals, speed=0.9, timeout=5.0
        )
    finally:
        nav.stop()
    stop, lapse = rows
    assert (stop["fault"], stop["reason"], stop["stage"]) == ("operator_stop", "disarmed", "operator")
    assert stop["condition_after_ms"] is not None and 0.0 <= stop["condition_after_ms"] < 50.0
    assert lapse["reason"] == "heartbeat_lapsed"
    # the deadman holds 0.6 s after the last renewal, which came at most one renewal period before the pause
    assert 0.0 < lapse["condition_after_ms"] <= 600.0
    for r in rows:
        assert set(r) == KEYS and r["speed_at_injection"] >= 0.9
        assert r["zero_cmd_ms"] is not None and 0.0 <= r["zero_cmd_ms"] < 1000.0
        assert r["stopped_ms"] is not None and r["alive"]  # armed again, it drives
