"""Phantom points of a metric cloud against the world's true geometry (``offroad-nav perf perception`` in
simulation).

A phantom is a point more than ``elevated`` above the true terrain (``World.ground_height`` at its x, y)
that lies in free space: at least ``free_space`` from every obstacle surface and outside every obstacle.
The obstacles are the world's own geometry, not a frame's visible surfaces, so a point behind or inside an
object (a crown, a grass volume) is never counted as free space: boxes / walls / cubes, trunk cylinders,
crown cones, rocks (their dome as horizontal slices of the shrinking footprint) and grass boxes.
Elevated points within ``free_space`` of an obstacle are the true obstacle points.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from scipy.spatial import cKDTree

from stack.worlds import BoxObstacle, RockObstacle, TreeObstacle, World

#: Rock dome profile of the simulator's mesh: (height fraction, footprint scale about the centroid).
_ROCK_PROFILE = ((0.0, 1.0), (0.35, 0.93), (0.65, 0.75), (0.88, 0.45), (1.0, 0.0))
#: The simulator's trunks and rocks reach this far below their ground_z, grass boxes too (m).
_BELOW = 0.3


def _box_distance(p: np.ndarray, centre, half, yaw: float) -> np.ndarray:
    """Distance (0 inside) of points (N, 3) from a box rotated by ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    d = p - np.asarray(centre, dtype=float)
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
    q = np.abs(local) - np.asarray(half, dtype=float)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1)


def _segment_distance(px: np.ndarray, pz: np.ndarray, a: tuple, b: tuple) -> np.ndarray:
    """2D distance of points (px, pz) from the segment a-b."""
    ax, az = a
    dx, dz = b[0] - ax, b[1] - az
    t = np.clip(((px - ax) * dx + (pz - az) * dz) / max(dx * dx + dz * dz, 1e-12), 0.0, 1.0)
    return np.hypot(px - ax - t * dx, pz - az - t * dz)


def _cylinder_distance(
    p: np.ndarray, axis: tuple[float, float], r: float, zs: tuple[float, float]
) -> np.ndarray:
    """Distance from a solid vertical cylinder (radius ``r``, from ``zs[0]`` to ``zs[1]``)."""
    z0, z1 = zs
    rho = np.hypot(p[:, 0] - axis[0], p[:, 1] - axis[1]) - r
    dz = np.maximum(z0 - p[:, 2], p[:, 2] - z1)
    return np.hypot(np.maximum(rho, 0.0), np.maximum(dz, 0.0))


def _cone_distance(p: np.ndarray, axis: tuple[float, float], r: float, zs: tuple[float, float]) -> np.ndarray:
    """Distance from a solid cone (base radius ``r`` at ``zs[0]``, apex at ``zs[1]``), via its (rho, z)
    section."""
    z0, z1 = zs
    rho = np.hypot(p[:, 0] - axis[0], p[:, 1] - axis[1])
    z = p[:, 2]
    inside = (z >= z0) & (z <= z1) & (rho <= r * (z1 - z) / (z1 - z0))
    d = np.minimum(
        _segment_distance(rho, z, (r, z0), (0.0, z1)), _segment_distance(rho, z, (0.0, z0), (r, z0))
    )
    return np.where(inside, 0.0, d)


def _polygon_distance(xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Horizontal distance (0 inside) of points (N, 2) from a convex polygon (K, 2)."""
    k = len(poly)
    d = np.full(len(xy), np.inf)
    cross = np.zeros((len(xy), k))
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        d = np.minimum(d, _segment_distance(xy[:, 0], xy[:, 1], tuple(a), tuple(b)))
        cross[:, i] = (b[0] - a[0]) * (xy[:, 1] - a[1]) - (b[1] - a[1]) * (xy[:, 0] - a[0])
    inside = np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
    return np.where(inside, 0.0, d)


def _rock_distance(p: np.ndarray, rock: RockObstacle, step: float = 0.1) -> np.ndarray:
    """Distance from the rock's dome, approximated by horizontal slices every ``step`` metres."""
    fp = np.asarray(rock.footprint, dtype=float)
    centre = fp.mean(axis=0)
    h = rock.height_above_ground
    fr, sc = zip(*_ROCK_PROFILE, strict=True)
    d = np.full(len(p), np.inf)
    for z in np.arange(rock.ground_z - _BELOW, rock.ground_z + h + 1e-9, step):
        s = float(np.interp(max(z - rock.ground_z, 0.0) / h, fr, sc))
        horizontal = _polygon_distance(p[:, :2], centre + (fp - centre) * s)
        d = np.minimum(d, np.hypot(horizontal, np.abs(p[:, 2] - z)))
    return d


def _shapes(world: World) -> list[tuple[np.ndarray, float, object]]:
    """[(xy centre, bounding radius, distance function of points (N, 3))] of every obstacle."""
    out: list = []
    for o in world.spec.obstacles:
        if isinstance(o, BoxObstacle):
            half = tuple(0.5 * s for s in o.size)
            dist = partial(_box_distance, centre=(o.x, o.y, o.z), half=half, yaw=o.yaw)
            out.append((np.array([o.x, o.y]), float(np.hypot(half[0], half[1])), dist))
        elif isinstance(o, TreeObstacle):
            axis = (o.x, o.y)
            if o.trunk_radius > 0:
                zs = (o.ground_z - _BELOW, min(o.top_z, o.lowest_branch_z + 0.3))
                dist = partial(_cylinder_distance, axis=axis, r=o.trunk_radius, zs=zs)
                out.append((np.array(axis), o.trunk_radius, dist))
            dist = partial(_cone_distance, axis=axis, r=o.crown_radius, zs=(o.lowest_branch_z, o.top_z))
            out.append((np.array(axis), o.crown_radius, dist))
        elif isinstance(o, RockObstacle):
            fp = np.asarray(o.footprint, dtype=float)
            c = fp.mean(axis=0)
            out.append((c, float(np.max(np.hypot(*(fp - c).T))), partial(_rock_distance, rock=o)))
    for g in world.spec.grass:
        hx, hy = 0.5 * g.size[0], 0.5 * g.size[1]
        bottom = g.ground_z - _BELOW - 5.0  # deep: only points above the terrain are ever classified
        top = g.ground_z + g.height
        centre = (g.x, g.y, 0.5 * (bottom + top))
        dist = partial(_box_distance, centre=centre, half=(hx, hy, 0.5 * (top - bottom)), yaw=g.yaw)
        out.append((np.array([g.x, g.y]), float(np.hypot(hx, hy)), dist))
    return out


class ObstacleGeometry:
    """Distance queries against every obstacle of a world (solids, crowns, grass volumes)."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.shapes = _shapes(world)
        self.centres = np.array([s[0] for s in self.shapes]).reshape(-1, 2)
        self.radii = np.array([s[1] for s in self.shapes])

    def near(self, points: np.ndarray, margin: float) -> np.ndarray:
        """Boolean (N,): the point lies inside an obstacle or within ``margin`` of its surface."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.zeros(len(p), bool)
        if len(p) == 0 or len(self.shapes) == 0:
            return out
        tree = cKDTree(p[:, :2])
        for (_centre, _radius, dist), cand in zip(
            self.shapes, tree.query_ball_point(self.centres, self.radii + margin), strict=True
        ):
            if cand:
                idx = np.asarray(cand)
                idx = idx[~out[idx]]
                if len(idx):
                    out[idx] = dist(p[idx]) < margin
        return out

    def classify(
        self, points: np.ndarray, *, elevated: float = 0.3, free_space: float = 0.5
    ) -> tuple[np.ndarray, np.ndarray]:
        """(phantom, obstacle) boolean (N,) masks: elevated points in free space / near an obstacle."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        high = p[:, 2] - self.world.ground_height(p[:, 0], p[:, 1]) > elevated
        near = np.zeros(len(p), bool)
        near[high] = self.near(p[high], free_space)
        return high & ~near, high & near
