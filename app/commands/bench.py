"""`offroad-nav bench`: the paper's benchmark (SR / SPL / DR, Table I; mono ablation, Table IV)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from app.commands import UsageError


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _on_off(text: str) -> bool:
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError("expected on or off")
    return text == "on"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="the paper's benchmark: SR / SPL / DR over worlds, goals and configs")
    p.add_argument(
        "--configs",
        type=_csv,
        default=None,
        help="comma-separated: lidar-all-terrain,mono-all-terrain,lidar-sim-tuned,lidar-real-params,"
        "lidar-real-params-ekf,lidar-real-params-mppi,lidar-real-params-manoeuvre,mono-stcd,"
        "lidar-real-params-veg,mono-stcd-veg (default: all but the manoeuvre and vegetation rows)",
    )
    p.add_argument("--edge-mask", type=_on_off, default=None, help="mono: edge mask on|off (default: preset)")
    p.add_argument("--smoothing", type=_on_off, default=None, help="mono: scale/shift EMA on|off")
    p.add_argument(
        "--ablation",
        action="store_true",
        help="the four mono variants (edge mask x smoothing, Table IV); LiDAR too if --configs names it",
    )
    p.add_argument("--worlds", type=_csv, default=["easy", "medium", "hard"], help="world names or paths")
    p.add_argument("--goals", type=_csv, default=["10m", "20m", "30m"], help="goal names of the worlds")
    p.add_argument(
        "--suite",
        choices=["generated"],
        default=None,
        help="generated: instead of --worlds, procedural worlds over every family written to OUT/worlds",
    )
    p.add_argument("--suite-worlds", type=int, default=20, help="worlds of the generated suite (default 20)")
    p.add_argument("--suite-seed", type=int, default=0, help="seed of the generated suite (default 0)")
    p.add_argument("--runs", type=int, default=10, help="runs per (configuration, world, goal)")
    p.add_argument("--seed", type=int, default=0, help="base seed (each run's seed derives from it)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (single-threaded each)")
    p.add_argument("--out", type=Path, default=Path("out/bench"), help="output folder")
    p.add_argument(
        "--quick",
        action="store_true",
        help="easy world, 10m goal, one run per configuration; exit 1 if one fails",
    )
    p.add_argument("--timeout-factor", type=float, default=3.0, help="timeout = factor x l* / (1 m/s) + 30 s")
    p.add_argument("--no-figures", action="store_true", help="skip the PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--report-only",
        type=Path,
        default=None,
        metavar="DIR",
        help="rebuild summary, report and PNGs from DIR/runs.jsonl (or runs.partial.jsonl) without running",
    )
    p.add_argument(
        "--reuse",
        type=lambda t: [Path(x) for x in _csv(t)],
        default=[],
        metavar="DIR[,DIR]",
        help="take finished runs from these benchmark folders (same commit and protocol) instead of "
        "driving them again: resumes an interrupted benchmark (--reuse OUT), or shares the full benchmark's "
        "mono-stcd runs with the ablation's edge=on,smooth=on variant",
    )
    p.add_argument(
        "--record", type=Path, default=None, metavar="DIR", help="write one MCAP recording per episode here"
    )
    add_ray_option(p)
    p.set_defaults(func=_run)


def add_ray_option(p: argparse.ArgumentParser) -> None:
    """``--ray local|auto|ADDRESS`` (shared by ``bench`` and ``sweep``)."""
    p.add_argument(
        "--ray",
        default=None,
        metavar="local|auto|ADDRESS",
        help="run each episode as a Ray task: local starts a Ray here (--jobs CPUs, all cores when 1), auto "
        "joins this machine's cluster, HOST:PORT the cluster whose head is there (pip install "
        "'offroad-nav[cluster]' on every node)",
    )


def _run(args: argparse.Namespace) -> int:
    from app.bench import BenchOptions, run_benchmark
    from app.bench.session import report_from
    from stack.bench import DEFAULT_CONFIGS

    if args.report_only is not None:
        if not any((args.report_only / n).is_file() for n in ("runs.jsonl", "runs.partial.jsonl")):
            raise UsageError(f"--report-only {args.report_only}: no runs.jsonl or runs.partial.jsonl there")
        summary = report_from(args.report_only, figures=not args.no_figures)
        print(f"report: {args.report_only / 'report.md'} ({summary['wall']['episodes']} runs)")
        return 0

    opts = BenchOptions(
        configs=args.configs or list(DEFAULT_CONFIGS),
        edge_mask=args.edge_mask,
        smoothing=args.smoothing,
        ablation=args.ablation,
        ablation_only=args.configs is None,
        worlds=args.worlds,
        goals=args.goals,
        runs=args.runs,
        seed=args.seed,
        jobs=max(1, args.jobs),
        out=args.out,
        timeout_factor=args.timeout_factor,
        figures=not args.no_figures,
        progress=not args.no_progress,
        reuse=args.reuse,
        record=args.record,
        ray=args.ray,
    )
    if args.quick:
        opts.worlds, opts.goals, opts.runs = ["easy"], ["10m"], 1
    try:
        if args.suite == "generated":
            from app.bench.suite import generated_suite

            opts.worlds = generated_suite(opts.out, args.suite_worlds, args.suite_seed)
        summary = run_benchmark(opts, command="offroad-nav " + shlex.join(sys.argv[1:]))
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for c in summary["by_goal"]:
        print(f"{c['label']:32s} {c['goal']:>4s}  SR {c['sr']:.2f}  SPL {c['spl']:.2f}  DR {c['dr']:.2f}")
    print(f"report: {Path(opts.out) / 'report.md'}")
    failed = any(c["sr"] is not None and c["sr"] < 1.0 for c in summary["cells"])
    return 1 if args.quick and failed else 0
