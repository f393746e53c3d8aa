"""`offroad-nav bench --quick`: the stack must reach the easy world's 10 m goal with LiDAR and with mono."""

from __future__ import annotations

import json

import pytest

from app.cli import main


def _quick(tmp_path, monkeypatch, configs: str) -> list[dict]:
    monkeypatch.setenv("OFFROAD_NAV_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "out"
    # timeout factor 1: l* + 30 s of simulated time is plenty for 12.4 m and keeps a failure short
    rc = main(
        [
            "bench",
            "--quick",
            "--configs",
            configs,
            "--out",
            str(out),
            "--timeout-factor",
            "1",
            "--no-progress",
        ]
    )
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    failures = [f"{r['label']}: {r['outcome']} {r['reason']}" for r in runs if not r["success"]]
    assert rc == 0 and not failures, failures
    assert (out / "report.md").read_text().count("| 10m |") >= len(runs)
    assert (out / "summary.json").exists() and (out / f"fig_easy_{runs[0]['label']}.png").exists()
    return runs


@pytest.mark.slow
def test_quick_lidar_reaches_the_easy_10m_goal(tmp_path, monkeypatch):
    runs = _quick(tmp_path, monkeypatch, "lidar-sim-tuned,lidar-real-params")
    assert sorted(r["config"] for r in runs) == ["lidar-real-params", "lidar-sim-tuned"]
    assert all(r["final_distance"] <= 2.0 for r in runs)


@pytest.mark.slow
def test_quick_mono_reaches_the_easy_10m_goal(tmp_path, monkeypatch):
    runs = _quick(tmp_path, monkeypatch, "mono-stcd")
    assert [r["config"] for r in runs] == ["mono-stcd"]
