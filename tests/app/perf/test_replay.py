"""perf replay: a recorded simulator drive is replayed to its end through the pipeline and timed."""

from __future__ import annotations

import argparse

import pytest

from app.perf.replay import format_text, run


def test_a_recorded_drive_is_replayed_to_its_end_and_its_speed_reported():
    args = argparse.Namespace(modes="lidar", world="easy", drive_s=1.0, recording=None, robot=None)
    result = run(args)
    r = result["lidar"]
    assert r["recording_s"] == pytest.approx(1.0, abs=0.11)  # the whole drive was played, not a prefix
    assert r["published"]["scan"] >= 9 and r["published"]["truth_state"] >= 45
    assert r["errors"] == 0 and not r["issues"]
    assert r["messages_read"] > sum(r["published"].values())  # the recorded outputs are read, not replayed
    assert r["speed_x_realtime"] == pytest.approx(r["recording_s"] / r["wall_s"])
    text = format_text(result)
    assert text.splitlines()[2].startswith("lidar") and ">= 2" in text
