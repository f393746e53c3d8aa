"""Procedural worlds: per family, the layout and the SE(2) feasibility search times and the seeds tried.

Each family generates seeds 0..n-1 (``stack.worlds.generate.generate``); a seed whose world is infeasible
costs one more layout and one more search, so the search time per world is reported both per world
generated and per search.
"""

from __future__ import annotations

import argparse
import time

from app.perf._timing import median
from stack.worlds.generate import FAMILIES, generate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, default=5, help="seeds per family (0..n-1)")
    parser.add_argument("--families", default=",".join(FAMILIES), help="comma-separated families")


def run(args: argparse.Namespace) -> dict:
    out: dict[str, dict] = {}
    for family in [f.strip() for f in args.families.split(",") if f.strip()]:
        worlds = []
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            g = generate(family, seed)  # type: ignore[arg-type]
            worlds.append((g.attempts, g.generate_s, g.feasibility_s, time.perf_counter() - t0))
        searches = sum(w[0] for w in worlds)
        out[family] = {
            "worlds": len(worlds),
            "searches": searches,
            "layout_s_median": median([w[1] for w in worlds]),
            "search_s_per_search": sum(w[2] for w in worlds) / searches,
            "world_s_median": median([w[3] for w in worlds]),
            "world_s_max": max(w[3] for w in worlds),
        }
    return out


def format_text(result: dict) -> str:
    lines = [
        f"{'family':8s} {'worlds':>6s} {'searches':>8s} {'layout s':>9s} {'search s':>9s} "
        f"{'world s (median)':>16s} {'world s (max)':>13s}"
    ]
    for family, r in result.items():
        lines.append(
            f"{family:8s} {r['worlds']:6d} {r['searches']:8d} {r['layout_s_median']:9.3f} "
            f"{r['search_s_per_search']:9.2f} {r['world_s_median']:16.2f} {r['world_s_max']:13.2f}"
        )
    return "\n".join(lines)
