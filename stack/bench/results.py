"""Benchmark records: one ``EpisodeResult`` per run (a JSONL line) and their summary per cell.

A JSONL line holds everything that is deterministic for a seed; wall-clock measurements live under the
single key ``wall`` so that determinism checks drop exactly that key.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from stack.bench.map_quality import pooled
from stack.bench.metrics import CellMetrics, RunScore, aggregate, mean_metrics

Outcome = Literal["goal_reached", "collision", "abort", "timeout", "error"]

#: Key of the non-deterministic (wall-clock) fields of a record.
WALL_KEY = "wall"


@dataclass(frozen=True)
class EpisodeResult:
    """One benchmark run.

    ``outcome``: how the run ended (``goal_reached``: the planner's goal tolerance was met and the robot
    stopped); ``success``: the paper's criterion (final position within 2 m of the goal, no collision);
    ``trajectory``: [[t, x, y], ...] every ``record_dt`` s (odom metres); ``path_length``: its length;
    ``reference_length``: l* of the oracle path; ``spl`` / ``spl_standard`` / ``dr``: this run's terms (all
    from the simulator's true pose); ``ekf_rms_m``: with the EKF in the loop, the RMS (m) of the map-frame
    estimate's horizontal position against the true pose over the run (None without it).

    What explains a failure (:mod:`stack.bench.signals`; None / empty in records written before they
    existed): ``start_footprint_lethal`` / ``start_surround_lethal``: fraction of the footprint, and of the
    known cells within the circumscribed disc + 1 m, that were lethal on the first local map;
    ``footprint_lethal_max``: the largest footprint fraction over the run; ``local_lethal_median``: the
    median fraction of the local map's known cells that were lethal; ``no_path_s``: seconds the global
    planner had no path; ``local_failures``: the local planner's failed cycles by reason; ``manoeuvres``:
    tight-spot manoeuvres started; ``stationary_s`` / ``stationary_end_s``: seconds the robot's centre stood
    still (below the protocol's stop speed), in all and at the end of the run; ``crown_contacts`` /
    ``crown_contact_s``: how often, and how long, the footprint entered a crown whose lowest branch is below
    the robot's body (:mod:`stack.bench.crowns`; crowns are not colliders).

    ``map_quality``: the local costmap against the world's obstacles (:mod:`stack.bench.map_quality`;
    empty in records written before it existed): costmap samples, lethal / false lethal cells, seen / missed
    obstacle cells summed over the samples, ``false_lethal_frac`` and ``missed_obstacle_frac``.
    """

    config: str
    label: str
    world: str
    goal: str
    run: int
    seed: int
    goal_xy: tuple[float, float]
    start: tuple[float, float, float]
    outcome: Outcome
    success: bool
    reason: str
    obstacle_id: str | None
    path_length: float
    reference_length: float
    final_xy: tuple[float, float]
    final_distance: float
    t_end: float
    timeout_s: float
    spl: float
    spl_standard: float
    dr: float
    edge_mask: bool | None = None
    smoothing: bool | None = None
    ekf_rms_m: float | None = None
    start_footprint_lethal: float | None = None
    start_surround_lethal: float | None = None
    footprint_lethal_max: float | None = None
    local_lethal_median: float | None = None
    no_path_s: float | None = None
    local_failures: dict[str, int] = field(default_factory=dict)
    manoeuvres: int = 0
    stationary_s: float | None = None
    stationary_end_s: float | None = None
    map_quality: dict[str, Any] = field(default_factory=dict)
    crown_contacts: int | None = None
    crown_contact_s: float | None = None
    stage_errors: list[str] = field(default_factory=list)
    trajectory: list[list[float]] = field(default_factory=list)
    wall: dict[str, float] = field(default_factory=dict)

    def score(self) -> RunScore:
        return RunScore(self.success, self.path_length, self.reference_length, self.dr)

    def to_json(self) -> str:
        """One JSONL line (keys sorted, so equal records give equal lines)."""
        return json.dumps(asdict(self), sort_keys=True, allow_nan=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeResult:
        d = dict(data)
        d["goal_xy"] = tuple(d["goal_xy"])
        d["start"] = tuple(d["start"])
        d["final_xy"] = tuple(d["final_xy"])
        return cls(**d)


def deterministic_line(line: str) -> str:
    """A JSONL line without its wall-clock fields (for determinism checks)."""
    data = json.loads(line)
    data.pop(WALL_KEY, None)
    return json.dumps(data, sort_keys=True)


def read_jsonl(path: str | Path) -> list[EpisodeResult]:
    """All records of a results file."""
    out = []
    for line in Path(path).read_text().splitlines():
        if line.strip():
            out.append(EpisodeResult.from_dict(json.loads(line)))
    return out


def _f(v: float) -> float | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else round(float(v), 4)


def _cell_dict(m: CellMetrics) -> dict[str, Any]:
    return {k: (_f(v) if k != "n" else v) for k, v in m.as_dict().items()}


def summarize(results: Iterable[EpisodeResult]) -> dict[str, Any]:
    """Metrics per (label, world, goal), per (label, goal) averaged over worlds (the paper's Table I
    averages), and per label averaged over every (world, goal) cell (Table IV's average SPL); outcome counts
    and failure reasons per cell; the local costmap's quality per label and per (label, world), its cell
    counts pooled over the episodes (``map_quality``)."""
    cells: dict[tuple[str, str, str], list[EpisodeResult]] = defaultdict(list)
    for r in results:
        cells[(r.label, r.world, r.goal)].append(r)
    per_cell: dict[tuple[str, str, str], CellMetrics] = {
        k: aggregate(r.score() for r in sorted(v, key=lambda x: x.run)) for k, v in cells.items()
    }
    labels = sorted({k[0] for k in cells})
    worlds = list(dict.fromkeys(k[1] for k in cells))
    goals = list(dict.fromkeys(k[2] for k in cells))
    out: dict[str, Any] = {"labels": labels, "worlds": worlds, "goals": goals, "cells": [], "by_goal": []}
    for (label, world, goal), m in sorted(per_cell.items()):
        runs = cells[(label, world, goal)]
        outcomes: dict[str, int] = defaultdict(int)
        for r in runs:
            outcomes[r.outcome] += 1
        failures = [
            {"run": r.run, "seed": r.seed, "outcome": r.outcome, "reason": r.reason}
            for r in sorted(runs, key=lambda x: x.run)
            if not r.success
        ]
        out["cells"].append(
            {
                "label": label,
                "world": world,
                "goal": goal,
                "reference_length": _f(runs[0].reference_length),
                **_cell_dict(m),
                "outcomes": dict(sorted(outcomes.items())),
                "failures": failures,
            }
        )
    for label in labels:
        for goal in goals:
            ms = [per_cell[(label, w, goal)] for w in worlds if (label, w, goal) in per_cell]
            if ms:
                out["by_goal"].append({"label": label, "goal": goal, **_cell_dict(mean_metrics(ms))})
    out["by_label"] = [
        {"label": label, **_cell_dict(mean_metrics(m for k, m in per_cell.items() if k[0] == label))}
        for label in labels
    ]
    out["map_quality"] = map_quality_rows(cells)
    return out


def map_quality_rows(cells: dict[tuple[str, str, str], list[EpisodeResult]]) -> list[dict[str, Any]]:
    """Per label (``world`` None) and per (label, world): the episodes' ``map_quality`` counts pooled (a
    fraction over all their samples, not a mean of episode fractions); labels without records are left
    out."""
    groups: dict[tuple[str, str | None], list[dict[str, Any]]] = defaultdict(list)
    for (label, world, _goal), runs in cells.items():
        for r in runs:
            if r.map_quality:
                groups[(label, None)].append(r.map_quality)
                groups[(label, world)].append(r.map_quality)
    rows = []
    for (label, world), records in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] or "")):
        rows.append({"label": label, "world": world, "episodes": len(records), **pooled(records).as_dict()})
    return rows
