"""``generate_world(family, seed, params)``: a procedural world checked feasible for the robot.

One seed fixes the whole world (parameters not given, terrain, layout, goals). A world in which the robot
cannot reach every goal from the start (the SE(2) search of ``feasibility``) is discarded and the next
seed derived from the requested one is tried (``derive_seed``); the world file records both.
"""

from __future__ import annotations

import hashlib
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from stack.worlds.generate import families as fam
from stack.worlds.generate.feasibility import FeasibilityConfig, Reachability, reachability
from stack.worlds.generate.params import FAMILIES, Family, draw_params
from stack.worlds.generate.terrain import TERRAIN_RESOLUTION, Arena, ramp, rolling
from stack.worlds.loader import World
from stack.worlds.schema import WorldSpec

log = logging.getLogger(__name__)

#: Goal names and their straight-line distances from the start (m).
GOAL_DISTANCES: dict[str, float] = {"10m": 10.0, "20m": 20.0, "30m": 30.0, "45m": 45.0}
#: Bearings (deg from +x) tried for a goal, in an order shuffled by the seed.
GOAL_BEARINGS_DEG = tuple(range(-40, 41, 5))
#: How close to the arena's walls a goal may be (m).
GOAL_WALL_CLEARANCE = 2.5


class InfeasibleWorldError(ValueError):
    """No feasible world within the allowed number of derived seeds (the parameters asked too much)."""


@dataclass(frozen=True)
class GeneratedWorld:
    """A generated world: its ``spec`` (goals included, ``spec.generator`` set), ``heights`` (ny, nx)
    float32 or None for flat terrain, how many seeds were tried and the time spent generating layouts
    and searching (s)."""

    spec: WorldSpec
    heights: np.ndarray | None
    attempts: int
    generate_s: float
    feasibility_s: float

    def world(self, path: Path | None = None) -> World:
        return World(spec=self.spec, path=path, heights=self.heights)


def derive_seed(seed: int, attempt: int) -> int:
    """The seed of ``attempt`` (0 = ``seed`` itself; then a hash of both, in [0, 2**31))."""
    if attempt == 0:
        return int(seed)
    digest = hashlib.sha256(f"offroad-nav world {int(seed)} attempt {int(attempt)}".encode()).digest()
    return int.from_bytes(digest[:4], "little") & 0x7FFFFFFF


def _terrain(family: Family, arena: Arena, rng: np.random.Generator, p: dict) -> np.ndarray | None:
    if family in ("rolling", "mixed"):
        return rolling(arena, rng, amplitude=p["amplitude"], wavelength=p["wavelength"])
    if family == "slope":
        return ramp(
            arena, rng, slope_deg=p["slope_deg"], height=p["ramp_height"], heading_deg=p["ramp_heading_deg"]
        )
    return None


def _terrain_spec(arena: Arena, heights: np.ndarray | None, name: str) -> dict:
    if heights is None:
        return {"kind": "flat", "extent": list(arena.extent), "height": 0.0}
    return {
        "kind": "heightfield",
        "file": f"{name}_heightfield.npy",
        "origin": [arena.xmin, -arena.half_width],
        "resolution": TERRAIN_RESOLUTION,
    }


def _layout(family: Family, lay: fam.Layout, rng: np.random.Generator, p: dict) -> None:
    if family == "forest":
        fam.scatter_trees(lay, rng, p["tree_density"], p["low_crown_fraction"], p["crown_radius"])
        fam.scatter_rocks(lay, rng, p["rock_density"])
    elif family == "gates":
        fam.gate_rows(lay, rng, p)
    elif family == "rocks":
        fam.rock_rows(lay, rng, p)
    elif family == "slope":
        fam.scatter_rocks(lay, rng, p["rock_density"])
    elif family in ("rolling", "grass", "mixed"):
        fam.scatter_trees(lay, rng, p["tree_density"], p["low_crown_fraction"])
        if family == "mixed":
            fam.scatter_rocks(lay, rng, p["rock_density"])


def _pick_goals(reach: Reachability, arena: Arena, rng: np.random.Generator, tol: float) -> dict | None:
    """Per goal distance, the first bearing (seeded order) whose point is inside the arena, where the
    robot can stand in any heading and which the search reaches; None when a distance has none."""
    goals: dict[str, dict[str, float]] = {}
    for name, d in GOAL_DISTANCES.items():
        for b in rng.permutation(np.array(GOAL_BEARINGS_DEG, dtype=float)):
            x, y = d * math.cos(math.radians(b)), d * math.sin(math.radians(b))
            inside = (
                arena.xmin + GOAL_WALL_CLEARANCE <= x <= arena.xmax - GOAL_WALL_CLEARANCE
                and abs(y) <= arena.half_width - GOAL_WALL_CLEARANCE
            )
            if inside and reach.stands(x, y) and reach.reaches(x, y, tol):
                goals[name] = {"x": round(x, 4), "y": round(y, 4)}
                break
        else:
            return None
    return goals


def _attempt(family: Family, seed: int, given: dict, cfg: FeasibilityConfig, arena: Arena):
    """One layout from ``seed``: (spec dict without name, heights, goals or None, params, search seconds)."""
    rng = np.random.default_rng([seed, FAMILIES.index(family)])
    p = draw_params(family, rng, given)
    heights = _terrain(family, arena, rng, p)
    terrain = _terrain_spec(arena, heights, "terrain")
    probe = World(
        spec=WorldSpec.model_validate({"name": "probe", "terrain": terrain}), path=None, heights=heights
    )
    lay = fam.Layout(arena, lambda x, y: float(probe.ground_height(x, y)))
    _layout(family, lay, rng, p)
    zmin, zmax = (0.0, 0.0) if heights is None else (float(heights.min()), float(heights.max()))
    fam.add_walls(lay, zmin, zmax)
    data = {"terrain": terrain, "obstacles": lay.obstacles}
    world = World(spec=WorldSpec.model_validate({"name": "probe", **data}), path=None, heights=heights)
    t0 = time.perf_counter()
    reach = reachability(world, cfg)
    search_s = time.perf_counter() - t0
    goals = _pick_goals(reach, arena, rng, cfg.goal_tolerance) if reach.start_free else None
    if goals is not None and family in ("grass", "mixed"):
        fam.grass_across(
            lay, rng, [(g["x"], g["y"]) for g in goals.values()], count=int(round(p["patch_count"])),
            height=p["grass_height"], depth=p.get("patch_depth", 4.0), width=p.get("patch_width", 8.0),
        )  # fmt: skip
        data["grass"] = lay.grass
    return data, heights, goals, p, search_s


def generate(
    family: Family,
    seed: int,
    params: dict[str, float] | None = None,
    *,
    feasibility: FeasibilityConfig | None = None,
    max_attempts: int = 25,
) -> GeneratedWorld:
    """A feasible world of ``family`` from ``seed`` (see the module docstring); ``params`` fix some of the
    family's parameters (``FAMILY_RANGES``). Raises ``ValueError`` for a bad family or parameter and
    ``InfeasibleWorldError`` when ``max_attempts`` derived seeds all give infeasible worlds."""
    cfg = feasibility or FeasibilityConfig()
    given = dict(params or {})
    draw_params(family, np.random.default_rng(0), given)  # validate before spending time
    arena = Arena()
    t0 = time.perf_counter()
    search_s = 0.0
    for attempt in range(max_attempts):
        used = derive_seed(seed, attempt)
        data, heights, goals, p, s = _attempt(family, used, given, cfg, arena)
        search_s += s
        if goals is None:
            log.info("world %s seed %d (attempt %d) infeasible, deriving another seed", family, used, attempt)
            continue
        name = f"{family}-{seed}"
        if heights is not None:
            data["terrain"] = _terrain_spec(arena, heights, name)
        spec = WorldSpec.model_validate(
            {
                "name": name,
                "description": f"Procedural '{family}' world from seed {used} (offroad-nav world generate).",
                **data,
                "start": {"x": 0.0, "y": 0.0, "yaw": 0.0},
                "goals": goals,
                "generator": {
                    "family": family, "seed": used, "requested_seed": int(seed), "attempt": attempt,
                    "params": p,
                },
            }
        )  # fmt: skip
        total = time.perf_counter() - t0
        return GeneratedWorld(spec, heights, attempt + 1, total - search_s, search_s)
    raise InfeasibleWorldError(f"no feasible {family!r} world in {max_attempts} seeds derived from {seed}")


def generate_world(
    family: Family, seed: int, params: dict[str, float] | None = None, **kwargs
) -> tuple[WorldSpec, np.ndarray | None]:
    """(spec, heights) of ``generate(family, seed, params, **kwargs)``."""
    g = generate(family, seed, params, **kwargs)
    return g.spec, g.heights


def write_world(spec: WorldSpec, heights: np.ndarray | None, path: str | Path) -> Path:
    """Write ``spec`` as YAML at ``path`` and, for a heightfield, ``<stem>_heightfield.npy`` beside it
    (the terrain's ``file`` is set to that name). Returns the YAML's path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if heights is not None:
        npy = f"{path.stem}_heightfield.npy"
        spec = spec.model_copy(update={"terrain": spec.terrain.model_copy(update={"file": npy})})
        np.save(path.parent / npy, np.asarray(heights, dtype=np.float32))
    data = spec.model_dump(mode="json", exclude_none=True)
    header = "# Procedural world written by offroad-nav world generate; format: settings/worlds/README.md\n"
    path.write_text(header + yaml.safe_dump(data, sort_keys=False, width=120))
    return path
