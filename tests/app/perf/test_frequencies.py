"""The frequency benchmark: statistics from recorded steps, the sensor -> costmap chain, target evaluation and
the reports on synthetic records; the live service built as ``serve`` builds it; a short live run (slow)."""

from __future__ import annotations

import argparse
import json
from types import SimpleNamespace

import pytest

from app.perf import frequencies
from app.perf._freq_report import RATE_TOLERANCE, evaluate_targets, format_markdown, format_text
from app.perf._live_meter import LiveRecords, StepRecord, StepRecorder, chain_stats, stage_stats


def test_stage_stats_counts_outputs_in_the_window_and_times_producing_steps():
    steps = [StepRecord(t=0.1 * k, wall_s=0.010, cpu_s=0.008, produced=True) for k in range(40)]
    # steps that ran without an output (a planner with nothing due): counted as steps, never timed
    steps += [StepRecord(t=1.0 + 0.1 * k + 0.05, wall_s=0.500, cpu_s=0.4, produced=False) for k in range(20)]
    steps += [StepRecord(t=2.95, wall_s=0.030, cpu_s=0.020, produced=True)]
    s = stage_stats(steps, 1.0, 3.0)  # t = 1.0 .. 2.9 at 10 Hz, plus the one at 2.95
    assert s["outputs"] == 21
    assert s["steps"] == 41
    assert s["hz"] == pytest.approx(10.5)
    assert s["step_ms_median"] == pytest.approx(10.0)
    assert 10.0 <= s["step_ms_p95"] < 30.0
    assert s["cpu_ms_median"] == pytest.approx(8.0)
    assert s["max_hz_from_step"] == pytest.approx(100.0)


def test_stage_stats_of_a_silent_stage():
    s = stage_stats([StepRecord(0.5, 0.01, 0.01, False)], 0.0, 2.0)
    assert (s["hz"], s["outputs"], s["steps"]) == (0.0, 0, 1)
    assert s["step_ms_median"] is None and s["max_hz_from_step"] is None


def test_chain_matches_each_costmap_to_its_sample_by_stamp():
    rec = LiveRecords()
    # 10 frames stamped k / 10, seen 5 ms later; every other one reaches a costmap 120 ms after it was seen
    rec.sensor["frame"] = [(k / 10 + 0.005, k / 10) for k in range(10)]
    rec.maps = [(k / 10 + 0.125, k / 10) for k in range(0, 10, 2)]
    rec.maps.append((0.9, 123.0))  # a costmap of a sample never seen (another topic): not counted
    rec.maps.append((1.05, 0.9))  # frame 0.9 reaches its costmap after the window: reached, not in the rate
    c = chain_stats(rec, "frame", 0.0, 1.0)
    assert c["costmaps"] == 5
    assert c["hz"] == pytest.approx(5.0)
    assert c["sensor_hz"] == pytest.approx(10.0)
    assert c["reached"] == pytest.approx(0.6)
    assert c["latency_ms_median"] == pytest.approx(120.0)
    assert chain_stats(rec, "scan", 0.0, 1.0)["costmaps"] == 0


def test_recorder_keeps_steps_sensor_samples_and_costmaps():
    now = [0.0]
    rec = StepRecorder(lambda: now[0])
    now[0] = 1.25
    rec.on_step("mapping", 1.0, {"map": object()}, 0.2)
    rec.on_step("mapping", 1.2, {}, 0.01)
    rec.on_publish("frame", SimpleNamespace(t=0.9), 1.0)
    rec.on_publish("map", SimpleNamespace(output=SimpleNamespace(t=0.9)), 1.0)
    rec.on_publish("cloud", SimpleNamespace(t=0.9), 1.0)  # neither a sensor sample nor a costmap
    steps = rec.records.steps["mapping"]
    assert steps[0] == StepRecord(1.0, pytest.approx(0.25), 0.2, True)
    assert steps[1].produced is False
    assert rec.records.sensor == {"frame": [(1.25, 0.9)]}
    assert rec.records.maps == [(1.25, 0.9)]


def _stage(hz: float) -> dict:
    return {
        "hz": hz,
        "configured_hz": 10.0,
        "paper_hz": None,
        "step_ms_median": 5.0,
        "step_ms_p95": 9.0,
        "cpu_ms_median": 4.0,
        "max_hz_from_step": 200.0,
        "errors": 0,
        "timing": "ok",
    }


def _chain(topic: str, hz: float) -> dict:
    return {
        "topic": topic,
        "hz": hz,
        "costmaps": 10,
        "sensor_hz": 10.0,
        "reached": 0.5,
        "latency_ms_median": 100.0,
        "latency_ms_p95": 150.0,
    }


def _result(*, perception: float, mapping: float, local: float, glob: float | None, e2e: float) -> dict:
    lidar = {"perception": _stage(perception), "mapping": _stage(mapping), "local_planner": _stage(local)}
    if glob is not None:
        lidar["global_planner"] = _stage(glob)
    mode = {"preset": "sim-tuned", "settle_s": 5, "seconds": 60.0, "goal_state": "active", "robot_xy": [1, 2]}
    return {
        "command": "offroad-nav perf frequencies --seconds 60",
        "commit": "abc1234",
        "date": "2026-12-20 03:00 UTC",
        "machine": {
            "cpu": "Test CPU",
            "cores": 2,
            "usable_cores": 2,
            "loadavg_at_start": [0.1, 0.1, 0.1],
            "os": "Linux",
            "python": "3.11",
        },
        "service": "offroad-nav serve",
        "world": "medium",
        "goal": "30m",
        "modes": [
            mode
            | {
                "mode": "lidar",
                "depth_model": None,
                "replan_hz": 2.0,
                "stages": lidar,
                "chain": _chain("scan", 9.0),
            },
            mode
            | {
                "mode": "mono",
                "depth_model": "standin",
                "replan_hz": 2.0,
                "stages": {"mapping": _stage(e2e)},
                "chain": _chain("frame", e2e),
            },
        ],
        "depth_network": {
            "weights": "random (seed 0; no checkpoint on disk)",
            "onnxruntime": "1.0",
            "providers": "CPUExecutionProvider",
            "input": "644x364",
            "image": "640x360",
            "frames": 30,
            "ms_median": 250.0,
            "ms_p95": 300.0,
            "hz": 4.0,
        },
    }


def test_targets_pass_within_the_tolerance_and_fail_below_it():
    low = RATE_TOLERANCE * 12.0 - 0.05
    r = _result(perception=10.0, mapping=9.6, local=low, glob=1.95, e2e=4.0)
    verdicts = {t["key"]: t["passed"] for t in evaluate_targets(r) if t["mode"] == "lidar"}
    assert verdicts == {
        "stage:perception": True,
        "stage:mapping": True,  # 9.6 >= 0.95 * 10
        "stage:local_planner": False,
        "stage:global_planner": True,
    }
    mono = [t for t in evaluate_targets(r) if t["mode"] == "mono"]
    assert [(t["key"], t["hz"], t["passed"]) for t in mono] == [("chain:frame", 4.0, False)]
    assert {
        t["key"]: t["passed"]
        for t in evaluate_targets(_result(perception=10, mapping=10, local=12, glob=2, e2e=5.2))
    }["chain:frame"] is True


def test_a_stage_missing_from_the_result_is_not_a_pass():
    r = _result(perception=10.0, mapping=10.0, local=12.0, glob=None, e2e=6.0)
    glob = next(t for t in evaluate_targets(r) if t["key"] == "stage:global_planner")
    assert glob["passed"] is None and glob["hz"] is None


def test_reports_show_the_table_the_targets_and_the_weights():
    r = _result(perception=10.0, mapping=8.0, local=12.0, glob=2.0, e2e=5.5)
    r["targets"] = evaluate_targets(r)
    text = format_text(r)
    assert "FAIL" in text and "random (seed 0; no checkpoint on disk)" in text
    assert "frame -> costmap: 5.50 Hz" in text
    md = format_markdown(r)
    assert "`offroad-nav perf frequencies --seconds 60`" in md and "`abc1234`" in md and "Test CPU" in md
    assert "| mapping | 8.0 | 10.0 | - | 5.0 | 9.0 | 4.0 | 200.0 | ok |" in md
    assert "depth model" not in md.split("## mono")[0]  # LiDAR runs no depth model
    assert "| lidar | mapping | 10 | 8.00 | FAIL |" in md
    assert "| mono | mono end to end: camera frames reaching a costmap | 5 | 5.50 | pass |" in md


def _args(*flags: str, **kw) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    frequencies.add_arguments(parser)
    return parser.parse_args([*flags, *(f"--{k.replace('_', '-')}={v}" for k, v in kw.items())])


def test_the_service_is_built_from_serves_own_arguments(tmp_path):
    from app.commands.serve import _settings

    args = frequencies._serve_args(_args(world="easy"), "mono", tmp_path)
    assert (args.mode, args.depth_model, args.preset, args.fresh) == ("mono", "standin", "sim-tuned", True)
    settings = _settings(args, tmp_path / "presets")
    assert settings.viewer and settings.front_process  # as `make run`
    assert (settings.port, settings.viser_port, settings.host) == (0, 0, "127.0.0.1")
    assert frequencies._serve_args(_args(), "lidar", tmp_path).depth_model is None
    no_viewer = frequencies._serve_args(_args("--no-viewer"), "lidar", tmp_path)
    assert not _settings(no_viewer, tmp_path).viewer


def test_bad_modes_and_goals_are_refused_before_anything_starts():
    from app.commands import UsageError

    with pytest.raises(UsageError, match="--modes"):
        frequencies.run(_args(modes="lidar,radar"))
    with pytest.raises(UsageError, match="--goal 'far': world easy has goals"):
        frequencies.run(_args(world="easy", goal="far"))


@pytest.mark.slow
def test_a_short_live_run_writes_the_table(tmp_path):
    args = _args(seconds=3, settle=3, world="easy", goal="10m", modes="lidar", depth_frames=0, out=tmp_path)
    result = frequencies.run(args)
    mode = result["modes"][0]
    assert mode["stages"]["perception"]["outputs"] > 0
    assert mode["stages"]["mapping"]["outputs"] > 0
    assert mode["chain"]["costmaps"] > 0 and mode["chain"]["latency_ms_median"] > 0
    assert json.loads((tmp_path / "frequencies.json").read_text())["modes"][0]["mode"] == "lidar"
    assert "| perception |" in (tmp_path / "README.md").read_text()
    assert result["depth_network"] == {"skipped": "--depth-frames 0"}


def test_the_patrol_sends_the_next_goal_when_one_ends() -> None:
    from types import SimpleNamespace

    from app.perf.frequencies import _Patrol

    class FakeNav:
        def __init__(self) -> None:
            self.sent: list[tuple[float, float]] = []
            self.state = "active"

        def set_goal(self, x: float, y: float) -> str:
            self.sent.append((x, y))
            self.state = "active"
            return str(len(self.sent))

        def current_goal(self):
            return SimpleNamespace(state=self.state)

    nav = FakeNav()
    patrol = _Patrol(nav, [(30.0, 1.0), (0.0, 0.0)])
    patrol.drive(0.25)
    assert nav.sent == [(30.0, 1.0)]  # active: nothing more
    nav.state = "succeeded"
    patrol.drive(0.25)
    nav.state = "aborted"
    patrol.drive(0.25)
    assert nav.sent == [(30.0, 1.0), (0.0, 0.0), (30.0, 1.0)]
    assert patrol.ended == {"succeeded": 1, "aborted": 1}
