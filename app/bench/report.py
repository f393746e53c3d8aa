"""``report.md``: Table I (SR / SPL / DR, ours beside the paper's), Table IV (ablation), reference lengths,
failure reasons and timings, from the benchmark's records and summary."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from app.bench.paper import REFERENCE_LENGTHS, TABLE_I_AVERAGE, TABLE_IV_SPL, is_paper_world
from app.bench.suite import family_sections
from stack.bench import Diagnosis, EpisodeResult, OraclePath, diagnose
from stack.core import RobotModel, polyline_length
from stack.worlds import World


def _fmt(v: float | None, digits: int = 2) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def _triple(m: dict[str, Any] | None) -> str:
    if not m:
        return "–"
    return f"{_fmt(m['sr'])} / {_fmt(m['spl'])} / {_fmt(m['dr'])}"


def _paper_triple(config: str, goal: str) -> str:
    p = TABLE_I_AVERAGE.get((config, goal))
    return "–" if p is None else " / ".join(f"{v:.2f}" for v in p)


def world_names(worlds: dict[str, World]) -> dict[str, str]:
    """What each world (by the name or path the benchmark was given) is called in the tables: its ``name``,
    with the file's stem beside it when two worlds share a name."""
    count = Counter(w.name for w in worlds.values())
    return {
        key: w.name if count[w.name] == 1 else f"{w.name} ({Path(key).stem})" for key, w in worlds.items()
    }


def paper_comparable(worlds: dict[str, World]) -> bool:
    """Whether the paper's columns mean something: every world is one of the paper's."""
    return bool(worlds) and all(is_paper_world(w) for w in worlds.values())


def reference_table(
    worlds: dict[str, World],
    refs: dict[tuple[str, str], OraclePath],
    goals: Sequence[str],
    *,
    paper: bool = True,
) -> list[str]:
    """Oracle l* beside the straight-line distance, the world file's hand-drawn polyline and (``paper``)
    the paper's l*."""
    names = world_names(worlds)
    head = "| world | goal | oracle ℓ* (m) | straight line (m) | hand-drawn polyline (m) |"
    lines = [
        head + (" paper's ℓ* (m) |" if paper else ""),
        "|---|---|---|---|---|" + ("---|" if paper else ""),
    ]
    for (world, goal), ref in sorted(refs.items(), key=lambda kv: (list(worlds).index(kv[0][0]), kv[0][1])):
        if goal not in goals:
            continue
        w = worlds[world]
        g = w.spec.goals[goal]
        s = w.spec.start
        straight = math.hypot(g.x - s.x, g.y - s.y)
        hand = w.spec.reference_paths.get(goal)
        hand_s = "–"
        if hand is not None:
            hand_s = f"{polyline_length(np.asarray(hand.points)):.2f}" + (
                "" if hand.reliable else " (unreliable)"
            )
        row = f"| {names[world]} | {goal} | {ref.length:.2f} | {straight:.2f} | {hand_s} |"
        lines.append(row + (f" {_fmt(REFERENCE_LENGTHS.get((w.name, goal)))} |" if paper else ""))
    return lines


def table_i(summary: dict[str, Any], *, names: dict[str, str] | None = None, paper: bool = True) -> list[str]:
    """Rows: goal x configuration; columns: each world (``names``: how to call them), our average and
    (``paper``) the paper's average (SR / SPL / DR)."""
    worlds, goals = summary["worlds"], summary["goals"]
    cells = {(c["label"], c["world"], c["goal"]): c for c in summary["cells"]}
    avg = {(c["label"], c["goal"]): c for c in summary["by_goal"]}
    shown = [(names or {}).get(w, w) for w in worlds]
    head = "| goal | configuration | " + " | ".join(shown) + " | average (ours) |"
    head += " average (paper) |" if paper else ""
    lines = [head, "|---|---|" + "---|" * (len(worlds) + 1 + int(paper))]
    for goal in goals:
        for label in summary["labels"]:
            if (label, goal) not in avg:
                continue
            row = [_triple(cells.get((label, w, goal))) for w in worlds]
            line = f"| {goal} | {label} | " + " | ".join(row) + f" | **{_triple(avg[(label, goal)])}** |"
            lines.append(line + (f" {_paper_triple(label, goal)} |" if paper else ""))
    return lines


def spl_standard_table(summary: dict[str, Any]) -> list[str]:
    """The standard SPL (with max(ℓ̂, ℓ*)) averaged over worlds, beside the paper-style SPL."""
    goals = summary["goals"]
    avg = {(c["label"], c["goal"]): c for c in summary["by_goal"]}
    lines = ["| configuration | " + " | ".join(goals) + " |", "|---|" + "---|" * len(goals)]
    for label in summary["labels"]:
        vals = []
        for g in goals:
            c = avg.get((label, g))
            vals.append("–" if c is None else f"{_fmt(c['spl_standard'])} (paper-style {_fmt(c['spl'])})")
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    return lines


def table_iv(
    results: Sequence[EpisodeResult], summary: dict[str, Any], *, paper: bool = True
) -> list[str] | None:
    """Edge mask x smoothing, average SPL (mono), when all four variants ran; ``paper``: the paper's SPL
    beside."""
    by_label = {c["label"]: c for c in summary["by_label"]}
    variants: dict[tuple[bool, bool], str] = {}
    for r in results:
        if r.config.startswith("mono") and r.edge_mask is not None and r.smoothing is not None:
            variants[(r.edge_mask, r.smoothing)] = r.label
    if len(variants) < 4:
        return None
    lines = [
        "| edge mask | smoothing | SPL (ours) | SR (ours) | standard SPL (ours) |"
        + (" SPL (paper) |" * paper),
        "|---|---|---|---|---|" + "---|" * paper,
    ]
    for key in ((False, False), (False, True), (True, False), (True, True)):
        c = by_label[variants[key]]
        line = (
            f"| {'on' if key[0] else 'off'} | {'on' if key[1] else 'off'} "
            f"| {_fmt(c['spl'])} | {_fmt(c['sr'])} | {_fmt(c['spl_standard'])} |"
        )
        lines.append(line + (f" {TABLE_IV_SPL[key]:.2f} |" if paper else ""))
    return lines


def contact_table(results: Sequence[EpisodeResult]) -> list[str]:
    """Collisions and crown contacts per configuration (crowns are not colliders: a contact is the
    footprint entering a crown whose lowest branch is below the robot's body, :mod:`stack.bench.crowns`);
    empty when no record has crown contacts (records written before they were counted)."""
    by: dict[str, list[EpisodeResult]] = defaultdict(list)
    for r in results:
        by[r.label].append(r)
    if all(r.crown_contacts is None for r in results):
        return []
    lines = [
        "| configuration | runs | collisions | runs with crown contacts | crown contacts | s in crowns |",
        "|---|---|---|---|---|---|",
    ]
    for label, rs in sorted(by.items()):
        counted = [r for r in rs if r.crown_contacts is not None]
        lines.append(
            f"| {label} | {len(rs)} | {sum(r.outcome == 'collision' for r in rs)} "
            f"| {sum(r.crown_contacts > 0 for r in counted)} | {sum(r.crown_contacts for r in counted)} "
            f"| {sum(r.crown_contact_s or 0.0 for r in counted):.1f} |"
        )
    return lines


def failure_classes(results: Sequence[EpisodeResult]) -> list[str]:
    """Counts of failure kinds per configuration (reason with the obstacle id / numbers stripped)."""
    counts: dict[str, Counter] = defaultdict(Counter)
    for r in results:
        if r.success:
            continue
        reason = r.reason
        if r.outcome == "collision":
            reason = "collision with " + (r.obstacle_id or "?").split("_")[0]
        elif r.outcome == "abort":
            reason = reason.split(":")[0].split("(")[0].strip() or "abort"
        elif r.outcome == "timeout":
            reason = "timeout"
        counts[r.label][f"{r.outcome}: {reason}"] += 1
    lines = ["| configuration | failure class | runs |", "|---|---|---|"]
    for label in sorted(counts):
        for k, n in counts[label].most_common():
            lines.append(f"| {label} | {k} | {n} |")
    return lines if len(lines) > 2 else ["No failures."]


def cause_table(results: Sequence[EpisodeResult]) -> list[str]:
    """Counts of failure causes in user terms per configuration (:func:`stack.bench.diagnose`), with what
    to try."""
    counts: Counter = Counter()
    for r in results:
        if not r.success:
            counts[(r.label, diagnose(r).cause)] += 1
    if not counts:
        return ["No failures."]
    lines = ["| configuration | cause | runs | what to try |", "|---|---|---|---|"]
    for (label, cause), n in sorted(counts.items(), key=lambda kv: (kv[0][0], -kv[1], kv[0][1])):
        advice = Diagnosis(cause).advice
        lines.append(f"| {label} | {cause.replace('_', ' ')} | {n} | {advice or '–'} |")
    return lines


def failure_list(results: Sequence[EpisodeResult], names: dict[str, str] | None = None) -> list[str]:
    """Every failed run with its cause in user terms (``names``: how to call the worlds)."""
    rows = [r for r in results if not r.success]
    if not rows:
        return ["No failures."]
    lines = [
        "| configuration | world | goal | run | seed | outcome | reason | cause | final distance (m) | DR |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda x: (x.label, x.world, x.goal, x.run)):
        reason = r.reason.replace("|", "/")
        world = (names or {}).get(r.world, r.world)
        d = diagnose(r)
        cause = d.cause.replace("_", " ") + (f" ({d.detail})" if d.detail and d.detail != r.reason else "")
        lines.append(
            f"| {r.label} | {world} | {r.goal} | {r.run} | {r.seed} | {r.outcome} | {reason} "
            f"| {cause.replace('|', '/')} | {_fmt(r.final_distance)} | {_fmt(r.dr)} |"
        )
    return lines


def timing_table(results: Sequence[EpisodeResult]) -> list[str]:
    """Median seconds per episode (wall and CPU) and CPU seconds per stage, per configuration."""
    by: dict[str, list[EpisodeResult]] = defaultdict(list)
    for r in results:
        if r.wall:
            by[r.label].append(r)
    if not by:
        return []
    stages = sorted(
        {k for r in results for k in r.wall if k.endswith("_s") and k not in ("setup_s", "total_s", "cpu_s")}
    )
    head = "| configuration | runs | wall s | CPU s | sim s / CPU s | " + " | ".join(
        s.removesuffix("_s") for s in stages
    )
    lines = [head + " |", "|---|---|---|---|---|" + "---|" * len(stages)]
    for label, rs in sorted(by.items()):

        def med(k: str, rs: list[EpisodeResult] = rs) -> float:
            return float(np.median([r.wall.get(k, 0.0) for r in rs]))

        lines.append(
            f"| {label} | {len(rs)} | {med('total_s'):.1f} | {med('cpu_s'):.1f} "
            f"| {np.median([r.t_end / max(r.wall.get('cpu_s', 0.0), 1e-9) for r in rs]):.2f} | "
            + " | ".join(f"{med(s):.1f}" for s in stages)
            + " |"
        )
    return lines


def map_quality_table(summary: dict[str, Any]) -> list[str]:
    """The local costmap against the world per configuration (all worlds, then each world): false lethal
    and missed obstacle cells, pooled over every sampled map of the episodes."""
    rows = summary.get("map_quality") or []
    if not rows:
        return []
    lines = [
        "| configuration | world | episodes | lethal cells | false_lethal_frac | seen obstacle cells | "
        "missed_obstacle_frac |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['label']} | {r['world'] or 'all'} | {r['episodes']} | {r['lethal_cells']} | "
            f"{_fmt(r['false_lethal_frac'], 3)} | {r['seen_obstacle_cells']} | "
            f"{_fmt(r['missed_obstacle_frac'], 3)} |"
        )
    return lines


def write_report(
    results: Sequence[EpisodeResult],
    summary: dict[str, Any],
    worlds: dict[str, World],
    refs: dict[tuple[str, str], OraclePath],
    *,
    figures: Sequence[str] = (),
    header: Sequence[str] = (),
) -> str:
    """The whole report as markdown text. Worlds are called by their ``name``; the paper's columns appear
    only when every world is one of the paper's (elsewhere they compare nothing)."""
    names = world_names({w: worlds[w] for w in summary["worlds"]})
    paper = paper_comparable({w: worlds[w] for w in summary["worlds"]})
    out = ["# Benchmark report", ""]
    out += list(header)
    out += [
        "",
        "Metrics as in the paper: success = final position within 2 m of the goal (no collision); "
        "SPL = (1/N) Σ S_i ℓ*/ℓ̂_i (no max, so a run that stops inside the 1 m goal tolerance before the "
        "goal can score above 1); DR = 1 for a success, else the largest reference progress over the "
        "robot's positions within δ = 2 m of the reference. ℓ* is our oracle's shortest collision-free path "
        f"for the robot (colliders grown by its {RobotModel().inscribed_radius:g} m inscribed radius), "
        "shorter than the paper's hand-drawn paths, so our SPL is stricter than the paper's for the same "
        "driving.",
        "",
        "## Table I: SR / SPL / DR",
        "",
    ]
    out += table_i(summary, names=names, paper=paper)
    out += ["", "Standard SPL (ℓ*/max(ℓ̂, ℓ*)), average over worlds:", ""]
    out += spl_standard_table(summary)
    contacts = contact_table(results)
    if contacts:
        out += ["", "## Collisions and crown contacts", ""] + contacts
    families = family_sections(results, worlds)
    if families:
        out += ["", "## Table I per family of generated worlds (SR / SPL / DR)"] + families
    t4 = table_iv(results, summary, paper=paper)
    if t4:
        out += ["", "## Table IV: mono ablation (average SPL over every world and goal)", ""] + t4
    quality = map_quality_table(summary)
    if quality:
        out += [
            "",
            "## Map quality (local costmap against the world, sampled every second)",
            "",
            "false_lethal_frac: lethal cells with no world obstacle (solid, crown, grass) within 0.5 m; "
            "missed_obstacle_frac: cells overlapping a solid obstacle that the sensor hit in the last 2 s "
            "and that are not lethal (unknown counts as missed).",
            "",
        ] + quality
    out += ["", "## Reference paths", ""] + reference_table(
        {w: worlds[w] for w in summary["worlds"]}, refs, summary["goals"], paper=paper
    )
    out += ["", "## Failures", "", "By class:", ""] + failure_classes(results)
    out += ["", "By cause (what the episode records say, and what to try):", ""] + cause_table(results)
    out += ["", "Every failed run:", ""] + failure_list(results, names)
    timing = timing_table(results)
    if timing:
        out += [
            "",
            "## Cost per episode on this machine (median; stage columns: CPU seconds of each stage's steps)",
            "",
        ] + timing
    if figures:
        out += ["", "## Trajectories", ""]
        out += [f"![{f}]({f})" for f in figures]
    return "\n".join(out) + "\n"
