"""A whole benchmark invocation: options -> episodes -> ``runs.jsonl``, ``summary.json``, ``report.md``,
PNGs."""

from __future__ import annotations

import json
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from app.bench.cluster import ClusterReport
from app.bench.execute import _world, references, run_specs
from app.bench.progress import ProgressBar
from app.bench.report import write_report
from app.bench.reuse import load_reusable, read_meta, split_reused, write_meta
from stack.bench import (
    ABLATION_VARIANTS,
    CONFIG_NAMES,
    DEFAULT_CONFIGS,
    EpisodeHooks,
    EpisodeResult,
    EpisodeSpec,
    Protocol,
    episode_specs,
    read_jsonl,
    summarize,
)

RUNS_FILE = "runs.jsonl"


@dataclass
class BenchOptions:
    """What to run (the CLI's options)."""

    configs: list[str] = field(default_factory=lambda: list(DEFAULT_CONFIGS))
    edge_mask: bool | None = None
    smoothing: bool | None = None
    ablation: bool = False
    ablation_only: bool = True  # with ablation: drop the configs that were not asked for explicitly
    worlds: list[str] = field(default_factory=lambda: ["easy", "medium", "hard"])
    goals: list[str] = field(default_factory=lambda: ["10m", "20m", "30m"])
    runs: int = 10
    seed: int = 0
    jobs: int = 1
    out: Path = Path("out/bench")
    timeout_factor: float = 3.0
    figures: bool = True
    progress: bool = True
    reuse: list[Path] = field(default_factory=list)  # folders whose finished runs are taken as they are
    record: Path | None = None  # one MCAP recording per episode in this folder
    ray: str | None = None  # run the episodes on Ray: "local", "auto" or the head's address


def config_list(opts: BenchOptions) -> list[tuple[str, bool | None, bool | None]]:
    """(configuration, edge mask, smoothing) of every configuration to run."""
    out: list[tuple[str, bool | None, bool | None]] = []
    for c in opts.configs:
        if c not in CONFIG_NAMES:
            raise ValueError(f"unknown configuration {c!r}; known: {', '.join(CONFIG_NAMES)}")
        if c.startswith("mono"):
            if not opts.ablation:
                out.append((c, opts.edge_mask, opts.smoothing))
        elif not (opts.ablation and opts.ablation_only):
            out.append((c, None, None))
    if opts.ablation:
        out += [("mono-stcd", e, s) for e, s in ABLATION_VARIANTS]
    return out


def _git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True, timeout=5
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _git_dirty() -> bool:
    """Whether tracked files differ from the commit (the runs then do not exactly match it)."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            timeout=5,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return True
    return bool(out.strip())


def write_outputs(
    results: list[EpisodeResult],
    out: Path,
    *,
    protocol: Protocol,
    runs: int,
    seed: int,
    jobs: int,
    wall_s: float,
    figures: bool = True,
    command: str = "",
    notes: list[str] | None = None,
    commit: str | None = None,
) -> dict:
    """``summary.json``, ``report.md`` and the PNGs of ``results`` under ``out``; returns the summary.
    ``commit``: the commit the runs were made at (default: the checkout's current one)."""
    specs = [EpisodeSpec(r.config, r.world, r.goal, r.run, r.seed) for r in results]  # type: ignore[arg-type]
    refs = references(specs)
    summary = summarize(results)
    summary["references"] = [
        {"world": w, "goal": g, "length": round(ref.length, 4), "points": ref.as_dict()["points"]}
        for (w, g), ref in refs.items()
    ]
    summary["protocol"] = protocol.__dict__ | {"runs": runs, "seed": seed}
    wall = {"total_s": round(wall_s, 1), "jobs": jobs, "episodes": len(results)}
    (out / "summary.json").write_text(json.dumps(summary | {"wall": wall}, indent=1, allow_nan=True) + "\n")
    worlds = {w: _world(w) for w in dict.fromkeys(r.world for r in results)}
    names: list[str] = []
    if figures:
        from app.bench.figures import save_run_figures  # matplotlib only when drawing

        names = [p.name for p in save_run_figures(results, worlds, refs, out)]
    header = [
        f"Command: `{command or 'offroad-nav bench'}`  ",
        f"Commit {commit or _git_commit()}; {len(results)} runs (up to {runs} per cell, base seed {seed}); "
        f"{jobs} job(s); wall time {wall_s / 60:.1f} min. Runs use the stepped runner (simulated "
        "time; stage rates and latencies from the paper's Jetson figures), so the numbers do not depend on "
        "this machine's speed.",
        *(notes or []),
    ]
    (out / "report.md").write_text(write_report(results, summary, worlds, refs, figures=names, header=header))
    return summary | {"wall": wall}


def report_from(out: Path, *, figures: bool = True) -> dict:
    """Rebuild ``summary.json``, ``report.md`` and the PNGs from ``runs.jsonl`` (or, for an interrupted
    benchmark, ``runs.partial.jsonl``) in ``out``."""
    src = out / RUNS_FILE
    if not src.exists():
        src = out / "runs.partial.jsonl"
    results = read_jsonl(src)
    rank = {"easy": 0, "medium": 1, "hard": 2}
    results.sort(key=lambda r: (rank.get(r.world, 9), r.world, r.goal, r.label, r.run))
    runs = max((r.run for r in results), default=0) + 1
    return write_outputs(
        results,
        out,
        protocol=Protocol(),
        runs=runs,
        seed=-1,
        jobs=0,
        wall_s=0.0,
        figures=figures,
        command=f"offroad-nav bench --report-only {out}  (from {src.name})",
        commit=(read_meta(out) or {}).get("commit"),
    )


def run_benchmark(opts: BenchOptions, *, command: str = "") -> dict:
    """Run the benchmark and write its outputs under ``opts.out``; returns the summary (with ``wall_s``)."""
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    protocol = Protocol(timeout_factor=opts.timeout_factor)
    specs = episode_specs(config_list(opts), opts.worlds, opts.goals, opts.runs, opts.seed)
    references(specs)  # every oracle path before the workers start (cached on disk for them)

    def on_result(done: int, r: EpisodeResult) -> None:
        verdict = "ok" if r.success else f"FAIL {r.outcome}"
        bar.update(done, f"{r.label} {r.world} {r.goal} #{r.run}: {verdict}")

    commit = _git_commit()
    reused, todo = split_reused(specs, load_reusable(opts.reuse, commit=commit, protocol=protocol))
    notes = []
    if reused:
        names = ", ".join(str(d) for d in opts.reuse)
        notes.append(
            f"{len(reused)} of the {len(specs)} runs were reused from {names} (same commit and protocol, "
            "same configuration, variant, world, goal and seed); the wall time is that of the other "
            f"{len(todo)}."
        )
        (out / "runs.reused.jsonl").write_text("".join(r.to_json() + "\n" for r in reused.values()))
    write_meta(out, commit=commit, dirty=_git_dirty(), protocol=protocol)
    bar = ProgressBar(len(specs), enabled=opts.progress, already=len(reused))
    engine = f"{opts.jobs} job(s)" if opts.ray is None else f"Ray {opts.ray}"
    bar.update(len(reused), f"{len(specs)} runs ({len(reused)} reused), {engine}")
    cluster = ClusterReport()
    t0 = time.perf_counter()
    fresh = run_specs(
        [specs[k] for k in todo],
        protocol=protocol,
        jobs=opts.jobs,
        on_result=lambda done, r: on_result(done + len(reused), r),
        partial_path=out / "runs.partial.jsonl",
        hooks=None if opts.record is None else EpisodeHooks(record_dir=opts.record),
        ray=opts.ray,
        cluster=cluster,
    )
    wall_s = time.perf_counter() - t0
    if opts.ray is not None:
        notes += cluster.notes()
    by_index = dict(reused) | dict(zip(todo, fresh, strict=True))
    results = [by_index[k] for k in sorted(by_index)]
    (out / RUNS_FILE).write_text("".join(r.to_json() + "\n" for r in results))
    (out / "runs.partial.jsonl").unlink(missing_ok=True)
    (out / "runs.reused.jsonl").unlink(missing_ok=True)
    return write_outputs(
        results,
        out,
        protocol=protocol,
        runs=opts.runs,
        seed=opts.seed,
        jobs=opts.jobs,
        wall_s=wall_s,
        figures=opts.figures,
        command=command,
        notes=notes,
        commit=commit,
    )
