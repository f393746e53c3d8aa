"""Leaving an obstacle the footprint already overlaps, without creeping further in.

Footprint clearing lets the cost critic score trajectories from a pose whose footprint covers lethal cells
(otherwise every sample would collide and the robot could never leave). Cleared cells no longer stop
anything, though: a robot that overlaps an obstacle by a coarse cell could drive on into it on trajectories
the critic calls free. The guard keeps what was cleared: each cleared cell's penetration depth into the
footprint at the current pose is recorded, and a trajectory that takes any of them deeper is a collision.
Moving away, turning away or sliding along the obstacle stays free, so the robot can always back out.
Only cells near the footprint's edge are guarded (within ``band`` m of it, inside): a cell deeper than that
lies under the robot, where no obstacle the robot has not already driven onto can be, so it is the
sensing artefact footprint clearing is for, and the robot may turn over it. A padded footprint's margin
(``margin`` m outside the bare footprint) is free to move in: a cell in the margin may come deeper as long as
it stays in the margin, so the robot can still turn beside an obstacle it has not touched.

Depth of a point in the (convex) footprint: its distance to the nearest edge, positive inside, negative
outside; a cleared cell is represented by its centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import ConvexHull

from stack.core.messages import LETHAL, Costmap
from stack.planning.mppi.cost_critic import cells_under


@dataclass(frozen=True)
class Overlap:
    """The lethal cells the footprint covers at the current pose and how deep each one lies.

    ``cells`` (C, 2): world centres of the guarded cells; ``depth`` (C,): the depth (m) each may reach:
    its depth at the current pose, or the margin where that is deeper;
    ``normals`` (E, 2) and ``offsets`` (E,): the convex footprint's edges in base_link as half-planes
    ``normal · p <= offset``.
    """

    cells: np.ndarray
    depth: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray


def half_planes(footprint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, 2) outward unit normals and (E,) offsets of the convex hull of ``footprint`` (V, 2)."""
    hull = ConvexHull(np.asarray(footprint, dtype=float))
    eq = hull.equations  # rows (nx, ny, c) with nx·x + ny·y + c <= 0 inside, (nx, ny) unit
    return np.ascontiguousarray(eq[:, :2]), np.ascontiguousarray(-eq[:, 2])


def overlap_at(
    costmap: Costmap, pose: np.ndarray, footprint: np.ndarray, band: float, margin: float = 0.0
) -> Overlap | None:
    """The lethal cells of ``costmap`` under ``footprint`` at ``pose`` within ``band`` m of its edge, with
    the depth each may reach (``margin``: the padding's width, see the module docstring); None when the
    footprint covers none."""
    ij = cells_under(costmap, pose, footprint)
    ij = ij[costmap.data[ij[:, 0], ij[:, 1]] == LETHAL]
    if len(ij) == 0:
        return None
    res = costmap.resolution
    cells = np.stack(
        [costmap.origin[0] + (ij[:, 1] + 0.5) * res, costmap.origin[1] + (ij[:, 0] + 0.5) * res], axis=1
    )
    normals, offsets = half_planes(footprint)
    depth = np.empty(len(cells))
    _depths(cells, float(pose[0]), float(pose[1]), float(pose[2]), normals, offsets, depth)
    near = depth <= band
    if not near.any():
        return None
    return Overlap(np.ascontiguousarray(cells[near]), np.maximum(depth[near], margin), normals, offsets)


def goes_deeper(
    overlap: Overlap, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, *, point_step: int, tolerance: float
) -> np.ndarray:
    """(B,) bool: which trajectories x, y, yaw (B, T) take some guarded cell deeper than it may reach (by
    more than ``tolerance`` m), at every ``point_step``-th pose."""
    out = np.zeros(x.shape[0], dtype=np.bool_)
    _deeper(
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        np.ascontiguousarray(yaw, dtype=np.float64),
        overlap.cells,
        overlap.normals,
        overlap.offsets,
        overlap.depth + tolerance,
        int(point_step),
        out,
    )
    return out


@numba.njit(cache=True, nogil=True)
def _depth(cx, cy, px, py, yaw, normals, offsets):  # noqa: PLR0917
    """Depth of the world point (cx, cy) in the footprint at pose (px, py, yaw)."""
    cs, sn = math.cos(yaw), math.sin(yaw)
    dx, dy = cx - px, cy - py
    lx, ly = cs * dx + sn * dy, -sn * dx + cs * dy
    d = math.inf
    for e in range(normals.shape[0]):
        v = offsets[e] - (normals[e, 0] * lx + normals[e, 1] * ly)
        d = min(d, v)
    return d


@numba.njit(cache=True, nogil=True)
def _depths(cells, px, py, yaw, normals, offsets, out):  # noqa: PLR0917
    for c in range(cells.shape[0]):
        out[c] = _depth(cells[c, 0], cells[c, 1], px, py, yaw, normals, offsets)


@numba.njit(cache=True, nogil=True)
def _deeper(x, y, yaw, cells, normals, offsets, bound, step, out):  # noqa: PLR0917
    for b in range(x.shape[0]):
        for k in range(0, x.shape[1], step):
            for c in range(cells.shape[0]):
                if _depth(cells[c, 0], cells[c, 1], x[b, k], y[b, k], yaw[b, k], normals, offsets) > bound[c]:
                    out[b] = True
                    break
            if out[b]:
                break
