"""Slope post-processing (the reference's ``bSloopSmooth``, ``Cloth::movableFilter``).

On steep slopes a stiff cloth can stay hanging above the terrain. The reference takes every 4-connected
region of still-movable particles larger than 50 particles and pins to the terrain each particle reachable
from an already pinned neighbour through 4-neighbour steps whose terrain heights differ by less than the
step threshold (0.3 m in the reference).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

MIN_REGION = 50  # the reference's MAX_PARTICLE_FOR_POSTPROCESSIN: regions of at most 50 are left alone


def smooth_slopes(heights: np.ndarray, movable: np.ndarray, terrain: np.ndarray, step: float) -> int:
    """Pin, in place, the movable particles the reference's slope post-processing pins; returns how many."""
    labels, count = ndimage.label(movable)
    if count == 0:
        return 0
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cand = (sizes > MIN_REGION)[labels]
    if not cand.any():
        return 0
    ny, nx = terrain.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    source = ny * nx  # virtual node joined to every particle with a pinned, close-enough 4-neighbour
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    pinned = ~movable
    for a, b in (((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                 ((slice(None, -1), slice(None)), (slice(1, None), slice(None)))):  # fmt: skip
        close = np.abs(terrain[a] - terrain[b]) < step
        both = close & cand[a] & cand[b]
        rows.append(index[a][both])
        cols.append(index[b][both])
        for c_side, p_side in ((a, b), (b, a)):
            seed = close & cand[c_side] & pinned[p_side]
            rows.append(index[c_side][seed])
            cols.append(np.full(int(seed.sum()), source))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(source + 1, source + 1))
    _, comp = connected_components(graph, directed=False)
    reached = (comp[:source] == comp[source]).reshape(ny, nx) & cand
    heights[reached] = terrain[reached]
    movable[reached] = False
    return int(reached.sum())
