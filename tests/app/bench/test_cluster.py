"""``bench --ray``: on one machine a local Ray gives the process pool's episodes bit for bit, and a task
whose worker dies is run again and reported."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

from app.bench.cluster import ClusterReport, cpu_model
from app.bench.execute import run_specs
from stack.bench import EpisodeHooks, Protocol, deterministic_line, episode_specs

pytest.importorskip("ray")

#: short episodes (the timeout ends them after a few simulated seconds): the records still hold every
#: pose, stage error and metric of those seconds, which is what must match
SHORT = Protocol(timeout_factor=0.0, timeout_margin_s=2.0)


def _die_once(marker: Path, runner: object) -> None:
    """Kill the worker the first time (the marker file then exists), do nothing after."""
    if not marker.exists():
        marker.write_text("died")
        os._exit(1)


@pytest.mark.slow
@pytest.mark.timeout(600)  # a Ray start and eight episode set-ups: minutes on a loaded 2-core machine
def test_a_local_ray_gives_the_process_pools_episodes_and_retries_a_dead_worker(tmp_path):
    configs = [("lidar-real-params", None, None), ("lidar-sim-tuned", None, None)]
    specs = episode_specs(configs, ["easy"], ["10m"], runs=2, base_seed=7)
    assert len(specs) == 4
    pool = run_specs(specs, protocol=SHORT, jobs=2)
    killer = EpisodeHooks(on_runner=functools.partial(_die_once, tmp_path / "died"))
    cluster = ClusterReport()
    done: list[int] = []
    on_ray = run_specs(
        specs,
        protocol=SHORT,
        jobs=2,
        ray="local",
        cluster=cluster,
        hooks=[killer, None, None, None],
        on_result=lambda n, r: done.append(n),
    )
    assert (tmp_path / "died").exists()  # the first attempt of episode 0 did die
    assert [deterministic_line(r.to_json()) for r in on_ray] == [
        deterministic_line(r.to_json()) for r in pool
    ]
    assert all(r.outcome != "error" for r in on_ray)
    assert done == [1, 2, 3, 4]
    assert len(cluster.retried) == 1 and "lidar-real-params easy 10m #0" in cluster.retried[0]
    assert [n.episodes for n in cluster.nodes.values()] == [4]
    assert next(iter(cluster.nodes.values())).cpu == cpu_model()
    notes = " ".join(cluster.notes())
    assert "1 node(s)" in notes and "Retried once" in notes
