"""A sweep's outputs: the SR / SPL / DR of every (point, configuration) best first, the heat map over the
first two parameters (one row of panels per value of a third) and the best point as a user preset."""

from __future__ import annotations

import json
import math
import re
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.bench.grid import Point, point_label
from stack.bench import stack_config, summarize

if TYPE_CHECKING:
    from app.bench.sweep import SweepOptions, SweepRun

HEATMAP = "heatmap.png"
METRICS = ("sr", "spl", "dr")


@dataclass(frozen=True)
class Row:
    """The metrics of one point for one configuration, averaged over its (world, goal) cells as Table I's
    averages are."""

    point_index: int
    point: Point
    label: str
    config: str
    runs: int
    sr: float
    spl: float
    dr: float


def score_rows(runs: Sequence[SweepRun], points: Sequence[Point]) -> list[Row]:
    """One row per (point, configuration) with runs, in point order."""
    groups: dict[tuple[int, str], list] = defaultdict(list)
    for r in runs:
        groups[(r.point_index, r.result.label)].append(r.result)
    rows = []
    for (k, label), results in sorted(groups.items()):
        m = summarize(results)["by_label"][0]
        rows.append(
            Row(
                k,
                points[k],
                label,
                results[0].config,
                len(results),
                m["sr"] or 0.0,
                m["spl"] or 0.0,
                m["dr"] or 0.0,
            )
        )
    return rows


def best_rows(rows: Sequence[Row]) -> list[Row]:
    """Best first: SR, then SPL, then DR (ties keep the point order)."""
    return sorted(rows, key=lambda r: (-r.sr, -r.spl, -r.dr, r.point_index, r.label))


def _fmt(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, float) else f"{v:g}"


def _table(rows: Sequence[Row], keys: Sequence[str]) -> list[str]:
    head = "| rank | " + " | ".join(f"`{k}`" for k in keys) + " | configuration | runs | SR | SPL | DR |"
    lines = [head, "|---|" + "---|" * (len(keys) + 5)]
    for n, r in enumerate(rows, 1):
        vals = " | ".join(_fmt(r.point[k]) for k in keys)
        lines.append(f"| {n} | {vals} | {r.label} | {r.runs} | {r.sr:.2f} | {r.spl:.2f} | {r.dr:.2f} |")
    return lines


def _axis(values: Sequence[Any]) -> list[Any]:
    """The distinct values of one parameter in sweep order (numbers sorted)."""
    uniq = list({json.dumps(v): v for v in values}.values())
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in uniq):
        uniq.sort()
    return uniq


def save_heatmap(rows: Sequence[Row], keys: Sequence[str], path: Path) -> Path:
    """SR / SPL / DR over the first two keys (one key: a single row of cells), one row of panels per value
    of a third key, one per configuration label when several ran; cells average the points that share them
    (a fourth key and beyond)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    kx = keys[0]
    ky = keys[1] if len(keys) > 1 else None
    kf = keys[2] if len(keys) > 2 else None
    xs = _axis([r.point[kx] for r in rows])
    ys = _axis([r.point[ky] for r in rows]) if ky else [None]
    facets = [
        (label, f)
        for label in dict.fromkeys(r.label for r in rows)
        for f in (_axis([r.point[kf] for r in rows]) if kf else [None])
    ]
    fig = Figure(figsize=(3.6 * len(METRICS), 2.8 * len(facets) + 0.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(facets), len(METRICS), squeeze=False)
    for row_axes, (label, fval) in zip(axes, facets, strict=True):
        for ax, metric in zip(row_axes, METRICS, strict=True):
            grid = np.full((len(ys), len(xs)), np.nan)
            acc: dict[tuple[int, int], list[float]] = defaultdict(list)
            for r in rows:
                if r.label != label or (kf and json.dumps(r.point[kf]) != json.dumps(fval)):
                    continue
                i = [json.dumps(y) for y in ys].index(json.dumps(r.point[ky])) if ky else 0
                j = [json.dumps(x) for x in xs].index(json.dumps(r.point[kx]))
                acc[(i, j)].append(getattr(r, metric))
            for (i, j), vs in acc.items():
                grid[i, j] = float(np.mean(vs))
            im = ax.imshow(grid, origin="lower", cmap="viridis", vmin=0.0, vmax=1.0, aspect="auto")
            for (i, j), v in np.ndenumerate(grid):
                if not math.isnan(v):
                    ax.text(
                        j, i, f"{v:.2f}", ha="center", va="center", color="w" if v < 0.6 else "k", fontsize=8
                    )
            ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs], fontsize=8)
            ax.set_yticks(range(len(ys)), [_fmt(y) if ky else "" for y in ys], fontsize=8)
            ax.set_xlabel(kx, fontsize=8)
            if ky:
                ax.set_ylabel(ky, fontsize=8)
            title = f"{metric.upper()} - {label}" + (f"\n{kf}={_fmt(fval)}" if kf else "")
            ax.set_title(title, fontsize=9)
        fig.colorbar(im, ax=row_axes.tolist(), shrink=0.8)
    fig.savefig(path, dpi=110)
    return path


def _preset_name(opts: SweepOptions) -> str:
    if opts.preset_name:
        return opts.preset_name
    stem = re.sub(r"[^A-Za-z0-9_-]", "-", Path(opts.out).resolve().name).strip("-_") or "best"
    return (stem if stem.startswith("sweep") else f"sweep-{stem}")[:64]


def write_best_preset(best: Row, opts: SweepOptions, out: Path) -> dict[str, str]:
    """The best row's configuration with its point applied, saved as a user preset (``serve --preset
    NAME``, ``POST /params/preset``); returns its name and path."""
    from app.service.presets import default_presets_dir, save_preset
    from stack.config import apply_params

    world = opts.worlds[0]
    cfg = apply_params(stack_config(best.config, world), best.point)  # type: ignore[arg-type]
    folder = Path(opts.presets_dir) if opts.presets_dir is not None else default_presets_dir()
    folder.mkdir(parents=True, exist_ok=True)
    name = _preset_name(opts)
    note = (
        f"best point of the sweep in {out} ({best.label}, {point_label(best.point)}: SR {best.sr:.2f}, "
        f"SPL {best.spl:.2f}, DR {best.dr:.2f}), with the {world} world's overrides"
    )
    path = save_preset(name, cfg, folder, note=note)
    return {"name": name, "path": str(path)}


def write_sweep_report(
    runs: Sequence[SweepRun],
    rows: Sequence[Row],
    opts: SweepOptions,
    out: Path,
    *,
    points: Sequence[Point],
    preset: dict[str, str] | None,
    command: str,
    commit: str,
    wall_s: float,
    notes: Sequence[str] = (),
) -> Path:
    """``report.md`` (and the heat map unless ``opts.figures`` is off) under ``out``."""
    keys = list(points[0]) if points else []
    lines = [
        "# Sweep report",
        "",
        f"Command: `{command or 'offroad-nav sweep'}`  ",
        f"Commit {commit}; {len(points)} point(s) x {len(runs) // max(len(points), 1)} runs "
        f"({', '.join(opts.configs)} on {', '.join(opts.worlds)}, goals {', '.join(opts.goals)}, "
        f"{opts.runs} run(s) each, base seed {opts.seed}); wall time {wall_s / 60:.1f} min. "
        "Every point runs the same seeds; its parameters apply on top of each configuration.",
        *notes,
        "",
        "## Points, best first (SR, then SPL, then DR; averages over the worlds and goals)",
        "",
        *_table(rows, keys),
    ]
    if opts.figures and rows:
        save_heatmap(rows, keys, out / HEATMAP)
        lines += ["", f"![heat map]({HEATMAP})"]
    if preset is not None:
        lines += [
            "",
            f"Best point saved as user preset `{preset['name']}` ({preset['path']}): "
            f"`offroad-nav serve --preset {preset['name']}` or `POST /params/preset "
            f'{{"name": "{preset["name"]}"}}` loads it.',
        ]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return out / "report.md"
