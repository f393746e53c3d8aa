"""A parameter sweep: every point of a search space run as a benchmark variant whose parameters apply on top
of each configuration, with ``sweep.jsonl``, ``report.md``, a heat map and the best point as a user preset.

Every point runs the same episodes (configuration, world, goal, seed): common random numbers, so points
are compared on the same sensor noise and start jitter. A run is reused from ``--reuse`` folders when the
commit, the protocol, the point and the run (configuration, world, goal, seed) are the same.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.bench.cluster import ClusterReport
from app.bench.execute import references, run_specs
from app.bench.grid import Point, SweepParam, check_params, grid_points, point_id, random_points
from app.bench.progress import ProgressBar
from app.bench.reuse import check_meta, run_key, write_meta
from app.bench.session import _git_commit, _git_dirty
from app.bench.sweep_report import best_rows, score_rows, write_best_preset, write_sweep_report
from stack.bench import (
    CONFIG_NAMES,
    EpisodeHooks,
    EpisodeResult,
    EpisodeSpec,
    Protocol,
    episode_specs,
    stack_config,
)

SWEEP_FILE = "sweep.jsonl"
PARTIAL_FILE = "sweep.partial.jsonl"


@dataclass
class SweepOptions:
    """What to sweep and run (the CLI's options)."""

    params: list[SweepParam]
    random: int | None = None  # None: the full grid; N: N points drawn with ``search_seed``
    search_seed: int = 0
    configs: list[str] = field(default_factory=lambda: ["lidar-real-params"])
    worlds: list[str] = field(default_factory=lambda: ["easy"])
    goals: list[str] = field(default_factory=lambda: ["10m"])
    runs: int = 2
    seed: int = 0  # base seed of the runs
    jobs: int = 1
    ray: str | None = None
    out: Path = Path("out/sweep")
    timeout_factor: float = 3.0
    protocol: Protocol | None = None  # the whole protocol (default: the paper's with ``timeout_factor``)
    progress: bool = True
    figures: bool = True
    reuse: list[Path] = field(default_factory=list)
    presets_dir: Path | None = None  # None: the service's default user presets folder
    preset_name: str | None = None  # None: sweep-<name of the output folder>


@dataclass(frozen=True)
class SweepRun:
    """One episode of the sweep and the point it ran at."""

    point_index: int
    point: Point
    result: EpisodeResult

    def to_json(self) -> str:
        data = dataclasses.asdict(self.result) | {"point_index": self.point_index, "point": self.point}
        return json.dumps(data, sort_keys=True, allow_nan=True)

    @classmethod
    def from_json(cls, line: str) -> SweepRun:
        data = json.loads(line)
        index, point = data.pop("point_index"), data.pop("point")
        return cls(int(index), point, EpisodeResult.from_dict(data))


def read_sweep(path: Path) -> list[SweepRun]:
    """Every record of a ``sweep.jsonl`` file."""
    return [SweepRun.from_json(line) for line in Path(path).read_text().splitlines() if line.strip()]


def sweep_points(opts: SweepOptions) -> list[Point]:
    """The points of ``opts`` after checking every key and value against each configuration it runs."""
    for c in opts.configs:
        if c not in CONFIG_NAMES:
            raise ValueError(f"unknown configuration {c!r}; known: {', '.join(CONFIG_NAMES)}")
    if not opts.params:
        raise ValueError("sweep needs at least one --param KEY=V1,V2,...")
    bases = [stack_config(c, w) for c in opts.configs for w in opts.worlds]  # type: ignore[arg-type]
    check_params(opts.params, bases)
    if opts.random is None:
        return grid_points(opts.params)
    return random_points(opts.params, opts.random, opts.search_seed, bases[0])


def _sweep_key(point: Point, spec: EpisodeSpec | EpisodeResult) -> tuple:
    return (
        point_id(point),
        *run_key(spec.config, spec.world, spec.goal, spec.seed, edge_mask=None, smoothing=None),
    )


def _reusable(dirs: list[Path], *, commit: str, protocol: Protocol) -> dict[tuple, EpisodeResult]:
    pool: dict[tuple, EpisodeResult] = {}
    for d in dirs:
        check_meta(Path(d), commit=commit, protocol=protocol)
        for name in (SWEEP_FILE, PARTIAL_FILE):
            if (Path(d) / name).exists():
                for r in read_sweep(Path(d) / name):
                    if r.result.outcome != "error":
                        pool.setdefault(_sweep_key(r.point, r.result), r.result)
    return pool


def _split_reused(
    jobs: list[tuple[int, Point, EpisodeSpec]], pool: dict[tuple, EpisodeResult]
) -> tuple[dict[int, SweepRun], list[int]]:
    """``({job index: reused run}, [job indices still to run])``."""
    done: dict[int, SweepRun] = {}
    todo: list[int] = []
    for j, (k, p, s) in enumerate(jobs):
        r = pool.get(_sweep_key(p, s))
        if r is None:
            todo.append(j)
        else:
            done[j] = SweepRun(k, p, dataclasses.replace(r, run=s.run))
    return done, todo


def run_sweep(opts: SweepOptions, *, command: str = "") -> dict[str, Any]:
    """Run the sweep and write its outputs under ``opts.out``; returns ``{"rows", "best", "preset", ...}``."""
    points = sweep_points(opts)
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    protocol = opts.protocol or Protocol(timeout_factor=opts.timeout_factor)
    base = episode_specs(
        [(c, None, None) for c in opts.configs], opts.worlds, opts.goals, opts.runs, opts.seed
    )  # type: ignore[misc]
    references(base)
    jobs = [(k, p, s) for k, p in enumerate(points) for s in base]
    commit = _git_commit()
    done_runs, todo = _split_reused(jobs, _reusable(opts.reuse, commit=commit, protocol=protocol))
    n_reused = len(done_runs)
    write_meta(out, commit=commit, dirty=_git_dirty(), protocol=protocol)
    bar = ProgressBar(len(jobs), enabled=opts.progress, already=n_reused)
    engine = f"{opts.jobs} job(s)" if opts.ray is None else f"Ray {opts.ray}"
    bar.update(n_reused, f"{len(points)} points x {len(base)} runs ({n_reused} reused), {engine}")
    partial = (out / PARTIAL_FILE).open("w")
    for r in done_runs.values():
        partial.write(r.to_json() + "\n")
    partial.flush()

    def on_result(done: int, r: EpisodeResult) -> None:
        verdict = "ok" if r.success else f"FAIL {r.outcome}"
        bar.update(done + n_reused, f"{r.label} {r.world} {r.goal} #{r.run}: {verdict}")

    def on_spec_result(index: int, r: EpisodeResult) -> None:
        j = todo[index]
        done_runs[j] = SweepRun(jobs[j][0], jobs[j][1], r)
        partial.write(done_runs[j].to_json() + "\n")  # as they finish: an interrupted sweep keeps them
        partial.flush()

    cluster = ClusterReport()
    t0 = time.perf_counter()
    try:
        run_specs(
            [jobs[j][2] for j in todo],
            protocol=protocol,
            jobs=opts.jobs,
            on_result=on_result,
            on_spec_result=on_spec_result,
            hooks=[EpisodeHooks(params=dict(jobs[j][1])) for j in todo],
            ray=opts.ray,
            cluster=cluster,
        )
    finally:
        partial.close()
    wall_s = time.perf_counter() - t0
    runs = [done_runs[j] for j in sorted(done_runs)]
    (out / SWEEP_FILE).write_text("".join(r.to_json() + "\n" for r in runs))
    (out / PARTIAL_FILE).unlink(missing_ok=True)
    rows = best_rows(score_rows(runs, points))
    preset = write_best_preset(rows[0], opts, out) if rows else None
    notes = [f"{n_reused} of the {len(jobs)} runs were reused from {', '.join(map(str, opts.reuse))}."]
    notes = (notes if n_reused else []) + (cluster.notes() if opts.ray is not None else [])
    write_sweep_report(
        runs, rows, opts, out, points=points, preset=preset, command=command, commit=commit, wall_s=wall_s,
        notes=notes,
    )  # fmt: skip
    return {
        "rows": rows,
        "best": rows[0] if rows else None,
        "preset": preset,
        "wall_s": wall_s,
        "episodes": len(runs),
        "points": len(points),
    }
