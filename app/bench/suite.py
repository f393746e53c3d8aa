"""The generated suite: procedural worlds over every family, written beside the benchmark's results so that
a failed run can be reopened with ``world show`` and ``serve --world``; and its per-family table."""

from __future__ import annotations

import logging
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from stack.bench import EpisodeResult, summarize
from stack.worlds import World
from stack.worlds.generate import FAMILIES, generate, write_world

log = logging.getLogger(__name__)

#: Most worlds in one suite (world k of suite seed S has seed S * MAX_SUITE_WORLDS + k).
MAX_SUITE_WORLDS = 1000


def generated_suite(out: Path, count: int, seed: int) -> list[str]:
    """Write ``count`` worlds, families in turn (``FAMILIES``), to ``out/worlds/<family>-<seed>.yaml``;
    their paths in order. The same (count, seed) always writes the same files."""
    if not 1 <= count <= MAX_SUITE_WORLDS:
        raise ValueError(f"--suite-worlds must be 1..{MAX_SUITE_WORLDS}, got {count}")
    if seed < 0:
        raise ValueError(f"--suite-seed must be >= 0, got {seed}")
    paths = []
    for k in range(count):
        family = FAMILIES[k % len(FAMILIES)]
        world_seed = seed * MAX_SUITE_WORLDS + k
        g = generate(family, world_seed)
        path = write_world(g.spec, g.heights, Path(out) / "worlds" / f"{family}-{world_seed}.yaml")
        log.info("suite world %s (%d seed(s) tried, %.1f s search)", path, g.attempts, g.feasibility_s)
        paths.append(str(path))
    return paths


def _triple(c: dict | None) -> str:
    if c is None or not c["n"]:
        return "-"
    return f"{c['sr']:.2f} / {c['spl']:.2f} / {c['dr']:.2f}"


def family_sections(results: Sequence[EpisodeResult], worlds: dict[str, World]) -> list[str]:
    """Markdown: for each family with results in generated worlds, a Table I of its worlds (rows goal x
    configuration; columns each world and the family's average, SR / SPL / DR). Empty when no result is
    in a generated world."""
    by_family: dict[str, list[EpisodeResult]] = defaultdict(list)
    for r in results:
        info = worlds[r.world].spec.generator
        if info is not None:
            by_family[info.family].append(r)
    out: list[str] = []
    for family in [f for f in FAMILIES if f in by_family]:
        s = summarize(by_family[family])
        names = [worlds[w].name for w in s["worlds"]]
        cells = {(c["label"], c["world"], c["goal"]): c for c in s["cells"]}
        avg = {(c["label"], c["goal"]): c for c in s["by_goal"]}
        out += ["", f"### Family `{family}` ({len(names)} worlds)", ""]
        out += ["| goal | configuration | " + " | ".join(names) + " | average |"]
        out += ["|---|---|" + "---|" * (len(names) + 1)]
        for goal in s["goals"]:
            for label in s["labels"]:
                if (label, goal) in avg:
                    row = [_triple(cells.get((label, w, goal))) for w in s["worlds"]]
                    row.append(f"**{_triple(avg[(label, goal)])}**")
                    out.append(f"| {goal} | {label} | " + " | ".join(row) + " |")
    return out
