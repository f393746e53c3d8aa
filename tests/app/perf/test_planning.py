"""perf planning: the per-configuration local-planner CPU read back from a benchmark folder."""

from __future__ import annotations

import json

import pytest

from app.perf.planning import _bench_cpu


def test_bench_cpu_is_the_median_per_configuration(tmp_path) -> None:
    rows = [
        {"label": "lidar-real-params", "wall": {"local_planner_s": 4.0, "cpu_s": 40.0}},
        {"label": "lidar-real-params", "wall": {"local_planner_s": 2.0, "cpu_s": 30.0}},
        {"label": "lidar-real-params", "wall": {"local_planner_s": 9.0, "cpu_s": 50.0}},
        {"label": "lidar-real-params-mppi", "wall": {"local_planner_s": 7.0, "cpu_s": 44.0}},
    ]
    (tmp_path / "runs.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    got = _bench_cpu(str(tmp_path))
    assert got["lidar-real-params"] == {"episodes": 3, "local_planner_s": 4.0, "cpu_s": 40.0}
    assert got["lidar-real-params-mppi"]["local_planner_s"] == pytest.approx(7.0)
