"""Footprint collision: the robot's rectangle against the world's colliders in 2D, gated by height.

Boxes, walls and rocks are convex polygons (separating-axis test); trunks are circles (closest point on the
rectangle). An obstacle only counts when its vertical extent overlaps the robot body's. Grass and crowns are
never colliders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.sim.meshes import ROCK_SKIRT
from stack.worlds import BoxObstacle, RockObstacle, TreeObstacle, World


@dataclass(frozen=True)
class Collision:
    """A contact: the obstacle's ``obstacle_id``, the sim time ``t`` (s) and the robot's base_link
    ``position`` (x, y) in odom at the pose that overlapped the obstacle."""

    obstacle_id: str
    t: float
    position: tuple[float, float]


def _box_polygon(o: BoxObstacle) -> np.ndarray:
    c, s = np.cos(o.yaw), np.sin(o.yaw)
    hx, hy = 0.5 * o.size[0], 0.5 * o.size[1]
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([o.x, o.y])


def _axes(poly: np.ndarray) -> np.ndarray:
    """Unit edge normals of a polygon (K, 2)."""
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)
    norm = np.linalg.norm(n, axis=1)
    return n[norm > 1e-9] / norm[norm > 1e-9, None]


def polygons_overlap(
    a: np.ndarray, b: np.ndarray, *, axes_a: np.ndarray | None = None, axes_b: np.ndarray | None = None
) -> bool:
    """Separating-axis test of two convex polygons (K, 2) and (M, 2) (touching counts as overlap).

    ``axes_a`` / ``axes_b``: the polygons' ``_axes`` when the caller already has them (the same arrays, so
    the same result)."""
    axes = np.concatenate([_axes(a) if axes_a is None else axes_a, _axes(b) if axes_b is None else axes_b])
    pa = a @ axes.T
    pb = b @ axes.T
    return bool(np.all((pa.max(axis=0) >= pb.min(axis=0)) & (pb.max(axis=0) >= pa.min(axis=0))))


def rectangle_circle_overlap(
    centre: np.ndarray, yaw: float, half: tuple[float, float], point: np.ndarray, radius: float
) -> bool:
    """Whether a circle overlaps a rectangle of half sizes ``half`` centred at ``centre`` with ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(point) - centre
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    closest = np.clip(local, -np.asarray(half), np.asarray(half))
    return bool(np.sum((local - closest) ** 2) <= radius * radius)


class ColliderSet:
    """The world's colliders, prepared for repeated footprint tests."""

    def __init__(self, world: World) -> None:
        self.ids: list[str] = []
        self.polygons: list[np.ndarray | None] = []
        #: Unit edge normals of each polygon (None for trunks), computed once for the separating-axis tests.
        self.axes: list[np.ndarray | None] = []
        self.radius = []  # circle radius for trunks
        centres, bound, zmin, zmax = [], [], [], []
        for o in world.colliders():
            if isinstance(o, BoxObstacle):
                poly = _box_polygon(o)
                z0, z1 = o.z - 0.5 * o.size[2], o.z + 0.5 * o.size[2]
                self.radius.append(0.0)
            elif isinstance(o, RockObstacle):
                poly = np.asarray(o.footprint, dtype=float)
                z0, z1 = o.ground_z - ROCK_SKIRT, o.ground_z + o.height_above_ground
                self.radius.append(0.0)
            elif isinstance(o, TreeObstacle):
                poly = None
                z0, z1 = o.ground_z - ROCK_SKIRT, o.top_z
                self.radius.append(o.trunk_radius)
            else:  # pragma: no cover - world.colliders() returns only the kinds above
                continue
            self.ids.append(o.id)
            self.polygons.append(poly)
            self.axes.append(None if poly is None else _axes(poly))
            if poly is None:
                centres.append((o.x, o.y))
                bound.append(o.trunk_radius)
            else:
                ctr = poly.mean(axis=0)
                centres.append(tuple(ctr))
                bound.append(float(np.max(np.linalg.norm(poly - ctr, axis=1))))
            zmin.append(z0)
            zmax.append(z1)
        self.centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        self.bound = np.asarray(bound, dtype=float)
        self.zmin = np.asarray(zmin, dtype=float)
        self.zmax = np.asarray(zmax, dtype=float)

    def first_overlap(
        self, x: float, y: float, yaw: float, half: tuple[float, float], z_range: tuple[float, float]
    ) -> str | None:
        """Id of the first collider overlapping the footprint at (x, y, yaw), or None.

        ``z_range``: the robot body's vertical extent (m, odom); colliders entirely below or above it are
        ignored.
        """
        if len(self.ids) == 0:
            return None
        reach = float(np.hypot(*half))
        d = np.hypot(self.centres[:, 0] - x, self.centres[:, 1] - y)
        near = (d <= self.bound + reach) & (self.zmax > z_range[0]) & (self.zmin < z_range[1])
        if not near.any():
            return None
        centre = np.array([x, y])
        c, s = np.cos(yaw), np.sin(yaw)
        rect = np.array([[-half[0], -half[1]], [half[0], -half[1]], [half[0], half[1]], [-half[0], half[1]]])
        rect = rect @ np.array([[c, s], [-s, c]]) + centre
        rect_axes = None
        for k in np.flatnonzero(near):
            poly = self.polygons[k]
            if poly is None:
                hit = rectangle_circle_overlap(centre, yaw, half, self.centres[k], self.radius[k])
            else:
                if rect_axes is None:
                    rect_axes = _axes(rect)
                hit = polygons_overlap(rect, poly, axes_a=rect_axes, axes_b=self.axes[k])
            if hit:
                return self.ids[k]
        return None
