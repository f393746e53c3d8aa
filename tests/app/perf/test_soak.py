"""The soak test's load and summary, for a few seconds against an in-process service over fake stages
(the real run, ``offroad-nav perf soak --minutes N``, starts ``serve`` and is not run in CI)."""

from __future__ import annotations

import argparse
import os
import pkgutil

import pytest

import app.perf
from app.perf.api import _children
from app.perf.soak import add_arguments, slope_mb_per_min, soak
from app.service import Service, ServiceSettings
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.fakes import fake_stages


@pytest.fixture
def service():
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    svc = Service(nav, ServiceSettings(port=0, viewer=False, token="soak-token-123"))
    svc.start()
    yield svc
    svc.stop()


def test_slope_is_a_least_squares_line_in_mb_per_minute():
    samples = [(t, 100.0 + 2.0 * t / 60.0 + (0.5 if k % 2 else -0.5)) for k, t in enumerate(range(0, 600, 5))]
    assert slope_mb_per_min(samples) == pytest.approx(2.0, abs=0.05)
    assert slope_mb_per_min(samples[:2]) is None


def test_soak_drives_goals_polls_and_streams_without_errors(service):
    pids = {"stack": [os.getpid()], "front": _children(os.getpid())}
    assert pids["front"], "the service runs its front process"
    # five subscribers, more than the four streams one address may hold: each needs its own address
    assert service.settings.max_streams_per_client < 5
    r = soak(
        service.url,
        service.settings.token,
        pids,
        [(3.0, 2.0), (-3.0, -2.0)],
        seconds=3.0,
        pollers=4,
        poll_hz=5.0,
        subscribers=5,
        sample_s=0.5,
    )
    assert r["errors"] == 0, r["error_examples"]
    assert r["requests"] >= 30 and 0 < r["status_p50_ms"] <= r["status_p99_ms"] <= r["status_max_ms"]
    assert len(r["stream_frames"]) == 5 and min(r["stream_frames"]) > 0
    assert r["goals"] >= 1 and sum(r["goal_outcomes"].values()) == r["goals"]
    for name in ("stack", "front"):
        assert r["rss"][name]["samples"] >= 5 and r["rss"][name]["first_mb"] > 10
        assert r["rss"][name]["slope_mb_per_min"] is not None
    assert len(r["load_avg"]) == 6 and r["cpu_count"] >= 1


def test_soak_is_a_perf_command_with_minutes():
    assert "soak" in {m.name for m in pkgutil.iter_modules(app.perf.__path__)}  # how perf finds commands
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--minutes", "0.1"])
    assert args.minutes == 0.1 and args.pollers == 20 and args.subscribers == 5
