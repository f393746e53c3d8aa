"""`offroad-nav sweep`: a grid (or random) search over tunable parameters, each point a benchmark variant."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from app.commands import UsageError
from app.commands.bench import _csv, add_ray_option


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="grid or random search over tunable parameters: SR / SPL / DR per point, best as a preset",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="a tunable dotted key and its values (repeat for a grid); list values in brackets "
        "(mapping.costmap.thresholds=[0.25],[0.3]); with --random, LO..HI draws from a range",
    )
    p.add_argument(
        "--random", type=int, default=None, metavar="N", help="N random points instead of the grid"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the random search (default 0)")
    p.add_argument("--run-seed", type=int, default=0, help="base seed of the runs, as bench's --seed")
    p.add_argument("--configs", type=_csv, default=["lidar-real-params"], help="configurations (as bench)")
    p.add_argument("--worlds", type=_csv, default=["easy"], help="world names or paths (default easy)")
    p.add_argument("--goals", type=_csv, default=["10m"], help="goal names (default 10m)")
    p.add_argument("--runs", type=int, default=2, help="runs per (point, configuration, world, goal)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (single-threaded each)")
    p.add_argument("--out", type=Path, default=Path("out/sweep"), help="output folder")
    p.add_argument("--timeout-factor", type=float, default=3.0, help="timeout = factor x l* / (1 m/s) + 30 s")
    p.add_argument("--no-figures", action="store_true", help="skip the heat map")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--reuse",
        type=lambda t: [Path(x) for x in _csv(t)],
        default=[],
        metavar="DIR[,DIR]",
        help="take finished runs from these sweep folders (same commit, protocol, point and seed): resumes "
        "an interrupted sweep (--reuse OUT)",
    )
    p.add_argument(
        "--presets-dir",
        type=Path,
        default=None,
        help="where the best point is saved as a user preset (default: the service's user presets folder)",
    )
    p.add_argument("--preset-name", default=None, help="name of that preset (default sweep-<out folder>)")
    add_ray_option(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from app.bench.grid import SweepError, parse_param, point_label
    from app.bench.sweep import SweepOptions, run_sweep

    if args.runs < 1:
        raise UsageError(f"--runs must be >= 1, got {args.runs}")
    try:
        params = [parse_param(t) for t in args.param]
        opts = SweepOptions(
            params=params,
            random=args.random,
            search_seed=args.seed,
            configs=args.configs,
            worlds=args.worlds,
            goals=args.goals,
            runs=args.runs,
            seed=args.run_seed,
            jobs=max(1, args.jobs),
            ray=args.ray,
            out=args.out,
            timeout_factor=args.timeout_factor,
            progress=not args.no_progress,
            figures=not args.no_figures,
            reuse=args.reuse,
            presets_dir=args.presets_dir,
            preset_name=args.preset_name,
        )
        result = run_sweep(opts, command="offroad-nav " + shlex.join(sys.argv[1:]))
    except (SweepError, ValueError) as err:
        print(f"offroad-nav sweep: error: {err}", file=sys.stderr)
        return 2
    for row in result["rows"]:
        print(
            f"{row.label:24s} {point_label(row.point):48s} "
            f"SR {row.sr:.2f}  SPL {row.spl:.2f}  DR {row.dr:.2f}"
        )
    if result["preset"] is not None:
        print(f"best point: preset {result['preset']['name']} ({result['preset']['path']})")
    print(f"report: {Path(opts.out) / 'report.md'}")
    return 0
