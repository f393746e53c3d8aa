"""Occupancy grids of a world's footprints (and optionally its too-steep terrain), vectorised numpy.

Used by the planners' closed-loop tests and by the benchmark's oracle reference path. A cell is marked
when its square overlaps a footprint (``coverage="any"``, so thin trunks are never lost between cell
centres) or when its centre lies inside one (``coverage="center"``), after growing every footprint by
``margin`` metres. Both are exact for convex polygons and circles: the cell square is folded into the
footprint (Minkowski sum) and the cell centre is tested against the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from stack.core.grid import GridGeometry
from stack.worlds.footprint import SOLID_KINDS, FootprintKind, convex_hull, obstacle_footprints
from stack.worlds.loader import World

IncludeKind = Literal["solid", "cube", "box", "wall", "trunk", "rock", "crown", "grass"]


@dataclass(frozen=True)
class OccupancyGrid(GridGeometry):
    """A boolean grid in odom: ``occupied`` (ny, nx), row i = y index, column j = x index; cell (i, j)
    covers x in [origin[0] + j*res, origin[0] + (j+1)*res), same for y (the ``Costmap`` convention)."""

    occupied: np.ndarray
    origin: tuple[float, float]
    resolution: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def is_occupied(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each (N, 2) point falls in an occupied cell (points outside the grid: False)."""
        ij = self.world_to_cell(xy)
        inside = self.in_bounds(ij)
        out = np.zeros(len(ij), dtype=bool)
        out[inside] = self.occupied[ij[inside, 0], ij[inside, 1]]
        return out


def _inside_convex(poly: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Whether points lie in a convex CCW polygon (K, 2) (on the left of, or on, every edge)."""
    inside = np.ones(px.shape, dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        inside &= (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0]) >= 0
    return inside


def _polygon_distance(poly: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Distance of points to a convex CCW polygon (K, 2); 0 inside. ``px``, ``py``: same shape."""
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    inside = _inside_convex(poly, px, py)
    len2 = np.maximum((e**2).sum(axis=1), 1e-18)[:, None, None]
    t = (px[None] - a[:, 0, None, None]) * e[:, 0, None, None] + (py[None] - a[:, 1, None, None]) * e[
        :, 1, None, None
    ]
    t = np.clip(t / len2, 0.0, 1.0)
    dx = px[None] - (a[:, 0, None, None] + t * e[:, 0, None, None])
    dy = py[None] - (a[:, 1, None, None] + t * e[:, 1, None, None])
    d = np.sqrt(dx * dx + dy * dy).min(axis=0)
    return np.where(inside, 0.0, d)


def _expand_kinds(include: tuple[IncludeKind, ...]) -> tuple[FootprintKind, ...]:
    kinds: list[FootprintKind] = []
    for k in include:
        for kk in SOLID_KINDS if k == "solid" else (k,):
            if kk not in kinds:
                kinds.append(kk)
    return tuple(kinds)


def _bounds(world: World, footprints: list) -> tuple[float, float, float, float]:
    """The terrain's extent grown to hold every footprint (the arena walls stick out of the terrain)."""
    xmin, xmax, ymin, ymax = world.extent()
    for _oid, _kind, shape in footprints:
        if isinstance(shape, tuple):
            lo = np.array(shape[:2]) - shape[2]
            hi = np.array(shape[:2]) + shape[2]
        else:
            lo, hi = shape.min(axis=0), shape.max(axis=0)
        xmin, ymin = min(xmin, float(lo[0])), min(ymin, float(lo[1]))
        xmax, ymax = max(xmax, float(hi[0])), max(ymax, float(hi[1]))
    return xmin, xmax, ymin, ymax


def rasterize_colliders(
    world: World,
    resolution: float,
    *,
    extent: tuple[float, float, float, float] | None = None,
    include: tuple[IncludeKind, ...] = ("solid",),
    margin: float = 0.0,
    coverage: Literal["any", "center"] = "any",
    max_slope_deg: float | None = None,
) -> OccupancyGrid:
    """Mark the cells covered by the footprints of ``include`` (``"solid"`` = cube, box, wall, trunk, rock).

    ``extent``: xmin, xmax, ymin, ymax (m, odom), default the terrain's grown to hold every included
    footprint (so that the arena walls are whole); the grid has
    ceil(width / resolution) columns from xmin. ``margin``: grow every footprint by this distance (m), e.g.
    the robot's inscribed radius. ``max_slope_deg``: also mark cells whose terrain slope at the centre
    exceeds this angle (heightfield terrain only). Rock footprints are used through their convex hull.
    """
    if resolution <= 0:
        raise ValueError("resolution must be > 0")
    footprints = obstacle_footprints(world, include=_expand_kinds(include))
    xmin, xmax, ymin, ymax = extent if extent is not None else _bounds(world, footprints)
    nx = max(1, math.ceil((xmax - xmin) / resolution - 1e-9))
    ny = max(1, math.ceil((ymax - ymin) / resolution - 1e-9))
    occ = np.zeros((ny, nx), dtype=bool)
    h = 0.5 * resolution if coverage == "any" else 0.0
    square = np.array([[h, h], [-h, h], [-h, -h], [h, -h]])

    for _oid, _kind, shape in footprints:
        if isinstance(shape, tuple):
            cx, cy, r = shape
            lo = np.array([cx - r, cy - r]) - h - margin
            hi = np.array([cx + r, cy + r]) + h + margin
        else:
            grown = convex_hull((shape[:, None, :] + square[None]).reshape(-1, 2)) if h > 0 else shape
            lo = grown.min(axis=0) - margin
            hi = grown.max(axis=0) + margin
        j0 = max(0, math.floor((lo[0] - xmin) / resolution - 0.5))
        j1 = min(nx, math.ceil((hi[0] - xmin) / resolution + 0.5))
        i0 = max(0, math.floor((lo[1] - ymin) / resolution - 0.5))
        i1 = min(ny, math.ceil((hi[1] - ymin) / resolution + 0.5))
        if j0 >= j1 or i0 >= i1:
            continue
        px = xmin + (np.arange(j0, j1) + 0.5) * resolution
        py = ymin + (np.arange(i0, i1) + 0.5) * resolution
        gx, gy = np.meshgrid(px, py)
        if isinstance(shape, tuple):
            # Distance from the circle's centre to the cell square (half-size h) around each centre.
            qx = np.maximum(np.abs(gx - cx) - h, 0.0)
            qy = np.maximum(np.abs(gy - cy) - h, 0.0)
            hit = qx * qx + qy * qy <= (r + margin) ** 2
        else:
            hit = _inside_convex(grown, gx, gy) if margin <= 0 else _polygon_distance(grown, gx, gy) <= margin
        occ[i0:i1, j0:j1] |= hit

    if max_slope_deg is not None and world.heights is not None:
        px = xmin + (np.arange(nx) + 0.5) * resolution
        py = ymin + (np.arange(ny) + 0.5) * resolution
        gx, gy = np.meshgrid(px, py)
        occ |= world.ground_slope_deg(gx, gy) > max_slope_deg
    return OccupancyGrid(occupied=occ, origin=(float(xmin), float(ymin)), resolution=float(resolution))
