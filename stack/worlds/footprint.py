"""2-D footprints of a world's obstacles (odom x, y): rotated rectangles, convex rock hulls, trunk circles.

Shared by the rasterizer and by anything that needs the obstacles' ground outlines (the world top view,
oracle planners). Pure numpy.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from stack.worlds.loader import World
from stack.worlds.schema import BoxObstacle, RockObstacle, TreeObstacle

#: What a footprint outlines: a collider kind, a tree crown (seen, not a collider) or a grass patch.
FootprintKind = Literal["cube", "box", "wall", "trunk", "rock", "crown", "grass"]

#: The kinds the robot collides with.
SOLID_KINDS: tuple[FootprintKind, ...] = ("cube", "box", "wall", "trunk", "rock")


def rectangle_corners(x: float, y: float, yaw: float, size_x: float, size_y: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle centred at (x, y), rotated by ``yaw`` (rad, CCW), counter-clockwise."""
    hx, hy = 0.5 * size_x, 0.5 * size_y
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([x, y])


def circle_polygon(x: float, y: float, radius: float, segments: int = 24) -> np.ndarray:
    """A regular polygon (segments, 2) circumscribing the circle, counter-clockwise.

    Circumscribed (vertices at ``radius / cos(pi / segments)``) so that the polygon covers the circle.
    """
    a = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    r = radius / np.cos(np.pi / segments)
    return np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (K, 2) of (N, 2) points, counter-clockwise, no repeated closing vertex (monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(pts) < 3:
        return pts

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower = half(pts)
    upper = half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def obstacle_footprints(
    world: World, *, include: tuple[FootprintKind, ...] = SOLID_KINDS
) -> list[tuple[str, FootprintKind, np.ndarray | tuple[float, float, float]]]:
    """(id, kind, shape) for every footprint of a kind in ``include``.

    ``shape`` is a convex polygon (K, 2) counter-clockwise for boxes, walls, cubes, rocks and grass, or a
    circle ``(x, y, radius)`` for trunks and crowns. A tree without a trunk collider has no trunk footprint.
    """
    out: list[tuple[str, FootprintKind, np.ndarray | tuple[float, float, float]]] = []
    for o in world.spec.obstacles:
        if isinstance(o, BoxObstacle):
            if o.kind in include:
                out.append((o.id, o.kind, rectangle_corners(o.x, o.y, o.yaw, o.size[0], o.size[1])))
        elif isinstance(o, TreeObstacle):
            if "trunk" in include and o.trunk_collider and o.trunk_radius > 0:
                out.append((o.id, "trunk", (o.x, o.y, o.trunk_radius)))
            if "crown" in include:
                out.append((o.id, "crown", (o.x, o.y, o.crown_radius)))
        elif isinstance(o, RockObstacle) and "rock" in include:
            out.append((o.id, "rock", convex_hull(np.asarray(o.footprint))))
    if "grass" in include:
        for g in world.spec.grass:
            out.append((g.id, "grass", rectangle_corners(g.x, g.y, g.yaw, g.size[0], g.size[1])))
    return out


def collider_footprints(world: World, *, circle_segments: int = 24) -> list[tuple[str, np.ndarray]]:
    """(obstacle_id, polygon (K, 2)) for every collider of ``world`` (a ``World``); trunks as polygons."""
    out = []
    for oid, _kind, shape in obstacle_footprints(world, include=SOLID_KINDS):
        poly = circle_polygon(*shape, segments=circle_segments) if isinstance(shape, tuple) else shape
        out.append((oid, poly))
    return out
