"""Obstacle layouts of the procedural families: firs, rows of firs with gates, rock barriers, cubes, grass.

Each builder fills a ``Layout`` with world-file dictionaries (``settings/worlds/README.md``) from the
family's parameters and a random generator; nothing is placed within ``START_CLEAR`` m of the start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from stack.worlds.generate.terrain import Arena

#: Radius (m) kept free around the start pose.
START_CLEAR = 3.5
#: m a goal keeps from every grass patch: the benchmark's 2 m success radius plus about half the robot's
#: length, so a goal can be reached without entering the grass.
GOAL_CLEAR = 3.0
PATCH_TRIES = 20  # draws of a patch's place along its line before it is left out

Ground = Callable[[float, float], float]


@dataclass
class Layout:
    """What a family places: obstacle and grass dictionaries of the world format."""

    arena: Arena
    ground: Ground
    obstacles: list[dict] = field(default_factory=list)
    grass: list[dict] = field(default_factory=list)

    def next_id(self, prefix: str) -> str:
        return f"{prefix}_{sum(1 for o in self.obstacles if o['id'].startswith(prefix + '_')) + 1}"


def _r(v: float) -> float:
    return round(float(v), 4)


def add_tree(
    lay: Layout, x: float, y: float, *, crown: float, branch: float, rng: np.random.Generator
) -> None:
    """A fir at (x, y): trunk 0.1-0.25 m, crown radius ``crown``, lowest branch ``branch`` m above ground."""
    g = lay.ground(x, y)
    lay.obstacles.append(
        {
            "kind": "tree",
            "id": lay.next_id("tree"),
            "x": _r(x),
            "y": _r(y),
            "ground_z": _r(g),
            "trunk_radius": _r(rng.uniform(0.1, 0.25)),
            "trunk_collider": True,
            "crown_radius": _r(crown),
            "lowest_branch_z": _r(g + branch),
            "top_z": _r(g + branch + rng.uniform(4.0, 10.0)),
        }
    )


def add_rock(
    lay: Layout, x: float, y: float, *, radius: float, height: float, rng: np.random.Generator
) -> None:
    """A rock: a convex polygon of 7 vertices on a jittered ellipse of mean ``radius`` around (x, y)."""
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, 7))
    aspect = rng.uniform(0.7, 1.0)
    yaw = rng.uniform(0.0, math.pi)
    rr = radius * rng.uniform(0.85, 1.0, 7)
    px, py = rr * np.cos(angles), rr * aspect * np.sin(angles)
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [[_r(x + c * a - s * b), _r(y + s * a + c * b)] for a, b in zip(px, py, strict=True)]
    z = min(lay.ground(p[0], p[1]) for p in pts)
    lay.obstacles.append(
        {"kind": "rock", "id": lay.next_id("rock"), "footprint": pts, "ground_z": _r(z),
         "height_above_ground": _r(height)}
    )  # fmt: skip


def add_cube(lay: Layout, x: float, y: float, rng: np.random.Generator) -> None:
    """A one-metre cube on the ground at (x, y), random yaw."""
    lay.obstacles.append(
        {"kind": "cube", "id": lay.next_id("cube"), "x": _r(x), "y": _r(y), "z": _r(lay.ground(x, y) + 0.5),
         "yaw": _r(rng.uniform(0.0, math.pi / 2)), "size": [1.0, 1.0, 1.0]}
    )  # fmt: skip


def add_walls(lay: Layout, zmin: float, zmax: float) -> None:
    """Four 1 m thick walls around the arena, from ``zmin`` - 0.5 m to ``zmax`` + 3 m."""
    a = lay.arena
    z0, z1 = zmin - 0.5, zmax + 3.0
    zc, sz = _r(0.5 * (z0 + z1)), _r(z1 - z0)
    cx, lx = 0.5 * (a.xmin + a.xmax), a.xmax - a.xmin + 2.0
    w = a.half_width
    for name, x, y, sx, sy in (
        ("south", cx, -w - 0.5, lx, 1.0),
        ("north", cx, w + 0.5, lx, 1.0),
        ("west", a.xmin - 0.5, 0.0, 1.0, 2 * w),
        ("east", a.xmax + 0.5, 0.0, 1.0, 2 * w),
    ):
        lay.obstacles.append(
            {
                "kind": "wall",
                "id": f"wall_{name}",
                "x": _r(x),
                "y": _r(y),
                "z": zc,
                "size": [_r(sx), _r(sy), sz],
            }
        )


def _scatter(
    lay: Layout, rng: np.random.Generator, density: float, spacing: float
) -> list[tuple[float, float]]:
    """Points at ``density`` per 100 m2 over the arena (1 m from the walls), at least ``spacing`` m apart
    and outside the start's clear disc (dart throwing; fewer when the arena is full)."""
    a = lay.arena
    area = (a.xmax - a.xmin - 2) * (2 * a.half_width - 2)
    want = int(round(density * area / 100.0))
    pts: list[tuple[float, float]] = []
    for _ in range(30 * want):
        if len(pts) >= want:
            break
        x = rng.uniform(a.xmin + 1, a.xmax - 1)
        y = rng.uniform(-a.half_width + 1, a.half_width - 1)
        if math.hypot(x, y) < START_CLEAR + spacing:
            continue
        if all((x - px) ** 2 + (y - py) ** 2 >= spacing**2 for px, py in pts):
            pts.append((x, y))
    return pts


def scatter_trees(lay: Layout, rng: np.random.Generator, density: float, low_fraction: float,
                  crown_radius: float = 1.3) -> None:  # fmt: skip
    """Firs at ``density`` per 100 m2; ``low_fraction`` of them with the lowest branch 0.2-0.9 m above
    ground (below the body), the others 1.6-3.0 m (above it)."""
    for x, y in _scatter(lay, rng, density, spacing=1.5):
        crown = crown_radius * rng.uniform(0.7, 1.3)
        low = rng.uniform() < low_fraction
        branch = rng.uniform(0.2, 0.9) if low else rng.uniform(1.6, 3.0)
        add_tree(lay, x, y, crown=crown, branch=branch, rng=rng)


def scatter_rocks(lay: Layout, rng: np.random.Generator, density: float) -> None:
    """Rocks of radius 0.4-1.2 m and height 0.3-1.5 m at ``density`` per 100 m2."""
    for x, y in _scatter(lay, rng, density, spacing=3.0):
        add_rock(lay, x, y, radius=rng.uniform(0.4, 1.2), height=rng.uniform(0.3, 1.5), rng=rng)


def _row_spans(lay: Layout, centre: float, gap: float, pitch: float) -> list[float]:
    """Centres along y of a row's elements, ``pitch`` m apart, from the edges of a ``gap`` m opening
    centred at ``centre`` out to the walls (the first element's centre is pitch / 2 beyond the edge)."""
    w = lay.arena.half_width
    ys: list[float] = []
    y = centre + 0.5 * gap + 0.5 * pitch
    while y - 0.5 * pitch < w:
        ys.append(y)
        y += pitch
    y = centre - 0.5 * gap - 0.5 * pitch
    while y + 0.5 * pitch > -w:
        ys.append(y)
        y -= pitch
    return ys


def _row_xs(lay: Layout, spacing: float, first: float = 6.0) -> list[float]:
    return list(np.arange(first, lay.arena.xmax - 3.0, spacing))


def gate_rows(lay: Layout, rng: np.random.Generator, p: dict) -> None:
    """Rows of firs across the arena every ``row_spacing`` m, crowns touching, each with one opening of
    ``gap_width`` m between crown edges at ``gap_offset`` m alternately left and right (a slalom)."""
    r = p["crown_radius"]
    side = 1.0 if rng.uniform() < 0.5 else -1.0
    for x in _row_xs(lay, p["row_spacing"]):
        centre = side * p["gap_offset"] + rng.uniform(-0.3, 0.3)
        for y in _row_spans(lay, centre, p["gap_width"], 2 * r):
            add_tree(lay, x + rng.uniform(-0.2, 0.2), y, crown=r, branch=rng.uniform(0.2, 0.9), rng=rng)
        side = -side


def rock_rows(lay: Layout, rng: np.random.Generator, p: dict) -> None:
    """Barriers of rocks across the arena every ``row_spacing`` m with one ``gap_width`` m opening at
    ``gap_offset`` m alternately left and right; one-metre cubes scattered at ``cube_density``."""
    side = 1.0 if rng.uniform() < 0.5 else -1.0
    pitch = 1.6
    for x in _row_xs(lay, p["row_spacing"]):
        centre = side * p["gap_offset"] + rng.uniform(-0.5, 0.5)
        # rocks of radius up to pitch / 2 + 0.25 overlap their neighbours; the opening is at least
        # gap_width between the edge rocks (their shapes are random, never wider than the radius)
        radius = 0.5 * pitch + 0.25
        for y in _row_spans(lay, centre, p["gap_width"] + 2 * radius - pitch, pitch):
            xr = x + rng.uniform(-0.2, 0.2)
            add_rock(lay, xr, y, radius=radius, height=p["rock_height"] * rng.uniform(0.8, 1.2), rng=rng)
        side = -side
    rows = _row_xs(lay, p["row_spacing"])
    for x, y in _scatter(lay, rng, p["cube_density"], spacing=2.5):
        if min(abs(x - rx) for rx in rows) > 2.0:
            add_cube(lay, x, y, rng)


def grass_across(
    lay: Layout, rng: np.random.Generator, goals: list[tuple[float, float]], *, count: int, height: float,
    depth: float, width: float,
) -> None:  # fmt: skip
    """``count`` high-grass patches, each across the straight line from the start to one of ``goals``
    (cycled), its long side across the line, centred up to 85 % of the way, its near edge at least
    ``START_CLEAR`` m from the start and every goal at least ``GOAL_CLEAR`` m outside it: goals stay on free
    ground, the grass lies across the routes to them. A patch with no such place on its line (after
    ``PATCH_TRIES`` draws) goes on the next goal's line, and is left out when no line has one."""
    for k in range(count):
        for offset in range(len(goals)):
            placed = _patch_on_line(rng, goals, (k + offset) % len(goals), depth, width)
            if placed is not None:
                break
        else:
            continue
        (x, y), yaw = placed
        lay.grass.append(
            {"id": f"grass_{len(lay.grass) + 1}", "x": _r(x), "y": _r(y), "yaw": _r(yaw),
             "size": [_r(depth), _r(width)], "ground_z": _r(lay.ground(x, y)), "height": _r(height)}
        )  # fmt: skip


def _patch_on_line(
    rng: np.random.Generator, goals: list[tuple[float, float]], index: int, depth: float, width: float
) -> tuple[tuple[float, float], float] | None:
    """A (centre, yaw) for a patch across the line from the start to ``goals[index]`` that keeps the start
    and every goal clear (see :func:`grass_across`); None when ``PATCH_TRIES`` draws find none."""
    gx, gy = goals[index]
    dist = math.hypot(gx, gy)
    lo = (START_CLEAR + 0.5 * depth) / dist
    hi = min(0.85, (dist - GOAL_CLEAR - 0.5 * depth) / dist)
    if hi < lo:
        return None
    yaw = math.atan2(gy, gx)
    for _ in range(PATCH_TRIES):
        f = rng.uniform(lo, hi)
        centre = (f * gx, f * gy)
        if all(_box_distance(centre, yaw, (depth, width), goal) >= GOAL_CLEAR for goal in goals):
            return centre, yaw
    return None


def _box_distance(
    centre: tuple[float, float], yaw: float, size: tuple[float, float], point: tuple[float, float]
) -> float:
    """Distance (m) from ``point`` to the rectangle of ``size`` (along, across) centred at ``centre`` with
    its first side along ``yaw``; 0 inside."""
    dx, dy = point[0] - centre[0], point[1] - centre[1]
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = abs(c * dx + s * dy) - 0.5 * size[0], abs(-s * dx + c * dy) - 0.5 * size[1]
    return math.hypot(max(u, 0.0), max(v, 0.0))
