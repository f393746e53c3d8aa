"""The obstacle critic on the local costmap, with Nav2's CostCritic semantics.

Each scored pose reads the cost of the cell under the robot's centre. A centre cost of 254 (lethal) is a
collision. Where the centre cost reaches the cost the inflation gives at the footprint's circumscribed
radius, an obstacle may touch the footprint, and only there the footprint outline is checked cell by cell
(a lethal cell under it is a collision; an inscribed centre cost alone is not, since a coarse costmap
marks whole cells inscribed that reach beyond the inscribed radius): the inflated costmap is the potential
field that spares the footprint check elsewhere. Without the footprint check (the circular-robot model)
an inscribed centre cost is a collision. The same argument on a few circles covering the footprint skips
the outline where the cells under their centres are cheap enough. A colliding trajectory scores
``collision_cost``; otherwise each pose adds its centre cost (``critical_cost`` at 253 or more), and the
sum is scaled by ``weight / 254 / time_steps``; unknown and off-map cells count as ``unknown_cost`` (254: a
collision). The per-trajectory loop runs compiled (numba) so it can stop at the first collision and check
the footprint only at the few poses that need it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from stack.core.messages import INSCRIBED, LETHAL, UNKNOWN, Costmap
from stack.planning.local.base import InflationLaw

#: The costmap inflation the cost critic reads costs against.
Inflation = InflationLaw


def inflation_cost_at(radius: float, inflation: Inflation | None) -> int:
    """The inflation cost at ``radius`` m from a lethal cell (Nav2 InflationLayer::computeCost); 0 when it
    is unknown or beyond the inflation radius (a cost then says nothing about that distance)."""
    if inflation is None or inflation.inflation_radius < radius:
        return 0
    if radius <= inflation.inscribed_radius:
        return INSCRIBED
    decay = (INSCRIBED - 1) * math.exp(-inflation.cost_scaling_factor * (radius - inflation.inscribed_radius))
    return int(math.floor(decay + 1e-9))


def circumscribed_cost(footprint: np.ndarray, inflation: Inflation | None) -> int:
    """The inflation cost at the footprint's circumscribed radius: a centre cost below it means no lethal
    cell is within that radius, so the footprint cannot touch one. 0 when unknown or when the inflation
    does not reach that radius (then the footprint is checked at every pose)."""
    return inflation_cost_at(float(np.max(np.hypot(footprint[:, 0], footprint[:, 1]))), inflation)


def covering_circles(footprint: np.ndarray, inflation: Inflation | None, resolution: float) -> np.ndarray:
    """(C, 3) circles (x, y in base_link, cost threshold) covering the footprint's bounding box along its
    long side: where the cell under every circle centre costs less than its threshold, no lethal cell can
    lie under the footprint (the radius is padded by half a cell diagonal, since the outline check reads
    whole cells), and the outline check is skipped. Thresholds are 0 (never skip) when the inflation does
    not reach that far."""
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    length, width = hi - lo
    along_x = length >= width
    long_side, short_side = (length, width) if along_x else (width, length)
    n = max(1, int(math.ceil(long_side / max(short_side, 1e-6))))
    piece = long_side / n
    radius = 0.5 * math.hypot(piece, short_side) + 0.5 * math.sqrt(2.0) * resolution
    thr = float(inflation_cost_at(radius, inflation))
    centre = 0.5 * (lo + hi)
    offsets = (np.arange(n) + 0.5) * piece - 0.5 * long_side
    xs = centre[0] + offsets if along_x else np.full(n, centre[0])
    ys = np.full(n, centre[1]) if along_x else centre[1] + offsets
    return np.stack([xs, ys, np.full(n, thr)], axis=1)


def footprint_outline(footprint: np.ndarray, spacing: float) -> np.ndarray:
    """(K, 2) points along the closed polygon ``footprint`` (V, 2), base_link, at most ``spacing`` apart."""
    poly = np.asarray(footprint, dtype=float).reshape(-1, 2)
    pts = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / spacing)))
        f = np.arange(n)[:, None] / n
        pts.append(a + f * (b - a))
    return np.vstack(pts)


def footprint_inside(footprint: np.ndarray, spacing: float) -> np.ndarray:
    """(K, 2) grid points ``spacing`` apart inside the closed polygon ``footprint`` (V, 2), base_link."""
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1e-9, spacing), np.arange(lo[1], hi[1] + 1e-9, spacing))
    local = np.stack([gx.ravel(), gy.ravel()], axis=1)
    return local[_inside(local, footprint)]


def cells_under(costmap: Costmap, pose: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """(N, 2) int row / column indices of the distinct in-bounds cells ``footprint`` covers at ``pose``
    (x, y, yaw): its interior sampled every half cell, and its outline."""
    res = costmap.resolution
    local = np.vstack([footprint_inside(footprint, 0.5 * res), footprint_outline(footprint, 0.5 * res)])
    c, s = math.cos(pose[2]), math.sin(pose[2])
    world = np.stack(
        [pose[0] + c * local[:, 0] - s * local[:, 1], pose[1] + s * local[:, 0] + c * local[:, 1]], axis=1
    )
    ij = costmap.world_to_cell(world)
    return np.unique(ij[costmap.in_bounds(ij)], axis=0)


def clear_footprint(costmap: Costmap, pose: np.ndarray, footprint: np.ndarray) -> Costmap:
    """A copy of ``costmap`` whose lethal cells under the footprint at ``pose`` (x, y, yaw) are inscribed
    (Nav2's footprint clearing): the robot stands there, so they are sensing artefacts or coarse cells it
    shares with an obstacle beside it; trajectories may then leave them, while every cell the footprint
    does not cover yet is still checked (and :mod:`stack.planning.mppi.escape` keeps them from going
    deeper)."""
    ij = cells_under(costmap, pose, footprint)
    lethal = costmap.data[ij[:, 0], ij[:, 1]] == LETHAL
    if not lethal.any():
        return costmap
    data = costmap.data.copy()
    data[ij[lethal, 0], ij[lethal, 1]] = INSCRIBED
    return Costmap(
        t=costmap.t, frame=costmap.frame, data=data, resolution=costmap.resolution, origin=costmap.origin
    )


def _inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) bool: which ``points`` (N, 2) lie inside the closed ``polygon`` (V, 2) (even-odd rule)."""
    x, y = points[:, 0:1], points[:, 1:2]
    a, b = polygon[None], np.roll(polygon, -1, axis=0)[None]
    crosses = (a[..., 1] > y) != (b[..., 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[..., 0] + (y - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    return np.count_nonzero(crosses & (x < xc), axis=1) % 2 == 1


def looks_inflated(costmap: Costmap) -> bool:
    """Whether the costmap carries an inflation (inscribed cells beside its lethal ones): a raw obstacle map
    gives no potential field, so the footprint must be checked at every pose."""
    lethal = costmap.data == LETHAL
    return not lethal.any() or bool((costmap.data == INSCRIBED).any())


@dataclass(frozen=True)
class CostScore:
    """The critic's output: ``cost`` (B,) added to the samples' costs, ``collides`` (B,) bool, and how many
    poses needed the footprint check (``footprint_checks``)."""

    cost: np.ndarray
    collides: np.ndarray
    footprint_checks: int


def score_costmap(  # noqa: PLR0917
    x: np.ndarray,
    y: np.ndarray,
    yaw: np.ndarray,
    costmap: Costmap,
    outline: np.ndarray,
    circles: np.ndarray,
    *,
    circumscribed: int,
    consider_footprint: bool,
    unknown_cost: int,
    critical_cost: float,
    collision_cost: float,
    near_goal: bool,
    weight: float,
    power: int,
    point_step: int,
    blocked: np.ndarray | None = None,
) -> CostScore:
    """Score trajectories x, y, yaw (B, T) on ``costmap`` (see the module docstring); ``outline`` (K, 2)
    from :func:`footprint_outline`, ``circles`` (C, 3) from :func:`covering_circles` (an empty (0, 3)
    array: always check the outline); ``near_goal``: the graded costs do not repel; ``blocked`` (B,) bool:
    trajectories already known to collide (scored as collisions without being walked)."""
    raw = np.zeros(x.shape[0])
    collides = np.zeros(x.shape[0], dtype=np.bool_) if blocked is None else blocked.astype(np.bool_)
    checks = _score(
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        np.ascontiguousarray(yaw, dtype=np.float64),
        np.ascontiguousarray(costmap.data, dtype=np.uint8),
        float(costmap.origin[0]),
        float(costmap.origin[1]),
        float(costmap.resolution),
        np.ascontiguousarray(outline, dtype=np.float64),
        np.ascontiguousarray(circles, dtype=np.float64),
        int(circumscribed) if consider_footprint else 1000,  # above every cost: never the footprint
        int(unknown_cost),
        float(critical_cost),
        bool(near_goal),
        int(point_step),
        raw,
        collides,
    )
    raw[collides] = collision_cost
    cost = (weight / float(LETHAL) * raw / x.shape[1]) ** power
    return CostScore(cost, collides, int(checks))


@numba.njit(cache=True, nogil=True)
def _cell(data: np.ndarray, ox: float, oy: float, res: float, px: float, py: float) -> int:  # noqa: PLR0917
    """The cell value at (px, py); off the map is unknown."""
    j = int(math.floor((px - ox) / res))
    i = int(math.floor((py - oy) / res))
    if i < 0 or j < 0 or i >= data.shape[0] or j >= data.shape[1]:
        return UNKNOWN
    return int(data[i, j])


@numba.njit(cache=True, nogil=True)
def _score(  # noqa: PLR0917
    x, y, yaw, data, ox, oy, res, outline, circles, circ, unknown, critical, near_goal, step, raw, collides
):
    checks = 0
    for b in range(x.shape[0]):
        if collides[b]:
            continue
        acc = 0.0
        for k in range(0, x.shape[1], step):
            c = _cell(data, ox, oy, res, x[b, k], y[b, k])
            if c == UNKNOWN:
                c = unknown
                if c >= LETHAL:
                    collides[b] = True
                    break
            elif c == LETHAL or (c == INSCRIBED and circ > INSCRIBED):
                collides[b] = True
                break
            if c >= circ:
                checks += 1
                cs, sn = math.cos(yaw[b, k]), math.sin(yaw[b, k])
                near = circles.shape[0] == 0
                for q in range(circles.shape[0]):
                    px = x[b, k] + cs * circles[q, 0] - sn * circles[q, 1]
                    py = y[b, k] + sn * circles[q, 0] + cs * circles[q, 1]
                    if _cell(data, ox, oy, res, px, py) >= circles[q, 2]:
                        near = True
                        break
                for p in range(outline.shape[0] if near else 0):
                    px = x[b, k] + cs * outline[p, 0] - sn * outline[p, 1]
                    py = y[b, k] + sn * outline[p, 0] + cs * outline[p, 1]
                    f = _cell(data, ox, oy, res, px, py)
                    if f == LETHAL or (f == UNKNOWN and unknown >= LETHAL):
                        collides[b] = True
                        break
                if collides[b]:
                    break
            if c >= INSCRIBED:
                acc += critical
            elif not near_goal:
                acc += c
        raw[b] = acc
    return checks
