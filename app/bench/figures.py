"""Top views of the benchmark runs like the paper's Fig. 4: oracle reference dashed, runs solid, one colour
per goal, collisions / aborts / timeouts marked."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from app.plots import Trajectory, save_world_png
from stack.bench import EpisodeResult, OraclePath
from stack.worlds import World
from stack.worlds.schema import ReferencePath

_END = {"goal_reached": "success", "collision": "collision", "abort": "abort", "timeout": "timeout"}


def with_oracle_references(world: World, refs: dict[str, OraclePath]) -> World:
    """A copy of ``world`` whose reference paths are the oracle's (drawn dashed)."""
    paths = {
        goal: ReferencePath(points=[tuple(map(float, p)) for p in ref.points], reliable=True, note="oracle")
        for goal, ref in refs.items()
        if goal in world.spec.goals
    }
    spec = world.spec.model_copy(update={"reference_paths": paths})
    return World(spec=spec, path=world.path, heights=world.heights)


def _end(r: EpisodeResult) -> str:
    if r.outcome == "goal_reached" and not r.success:
        return "abort"
    return _END.get(r.outcome, "abort")


def figure_name(world: str, label: str) -> str:
    """File name of one (world, configuration) figure."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in f"{Path(world).stem}_{label}")
    return f"fig_{safe.strip('_')}.png"


def save_run_figures(
    results: Sequence[EpisodeResult],
    worlds: dict[str, World],
    refs: dict[tuple[str, str], OraclePath],
    out_dir: Path,
) -> list[Path]:
    """One PNG per (world, configuration label) with every run of every goal; returns the paths."""
    groups: dict[tuple[str, str], list[EpisodeResult]] = defaultdict(list)
    for r in results:
        groups[(r.world, r.label)].append(r)
    paths = []
    for (world_name, label), runs in sorted(groups.items()):
        world = worlds[world_name]
        goals = sorted({r.goal for r in runs})
        drawn = with_oracle_references(
            world, {g: refs[(world_name, g)] for g in goals if (world_name, g) in refs}
        )
        trajs = [
            Trajectory(
                xy=np.asarray(r.trajectory, dtype=float).reshape(-1, 3)[:, 1:3],
                goal=r.goal,
                label=f"run {r.run}",
                end=_end(r),
                linewidth=1.2,
                alpha=0.8,
            )
            for r in sorted(runs, key=lambda x: (x.goal, x.run))
        ]
        n_ok = sum(r.success for r in runs)
        title = f"{world.name}: {label} ({n_ok}/{len(runs)} successes; oracle reference dashed)"
        paths.append(
            save_world_png(
                drawn,
                out_dir / figure_name(world_name, label),
                trajectories=trajs,
                only_goals=goals,
                title=title,
            )
        )
    return paths
