"""The cloth's 16 spring neighbours in the order the authors' neighbour lists hold them (``Cloth.cpp``)."""

from __future__ import annotations

import numpy as np

# Neighbour offsets (dx, dy) in the order the reference's neighbour lists hold them.
NEIGHBOUR_OFFSETS: tuple[tuple[int, int], ...] = tuple(
    (dx * s, dy * s)
    for s in (1, 2)
    for dx, dy in ((-1, -1), (-1, 0), (-1, 1), (0, -1), (1, -1), (1, 0), (0, 1), (1, 1))
)
#: The same offsets as int64 arrays (dx, dy), for the compiled kernels.
NEIGHBOUR_DX = np.array([o[0] for o in NEIGHBOUR_OFFSETS], dtype=np.int64)
NEIGHBOUR_DY = np.array([o[1] for o in NEIGHBOUR_OFFSETS], dtype=np.int64)
