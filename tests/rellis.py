"""The RELLIS-3D sample scan (``../shared/data/real/rellis3d``): its points, labels and class groups, and
where its points fall in a costmap."""

from __future__ import annotations

from pathlib import Path

import numpy as np

RELLIS_GROUND = (1, 3, 10, 23, 31, 33)  # dirt, grass, asphalt, concrete, puddle, mud
RELLIS_OBSTACLE = (4, 17, 18, 19)  # tree, person, fence, bush


def read_scan(root: Path) -> tuple[np.ndarray, np.ndarray]:
    """(raw (N, 4) float32 x y z intensity in the os1 frame, labels (N,) uint8) of scan 000104."""
    raw = np.fromfile(root / "000104.bin", dtype="<f4").reshape(-1, 4)
    labels = (np.fromfile(root / "000104.label", dtype=np.uint32) & 0xFFFF).astype(np.uint8)
    return raw, labels


def cell_values(costmap, points: np.ndarray) -> np.ndarray:
    """(N,) int: the cost of the cell under each point ((N, 2+) in the costmap's frame), -1 outside it."""
    ij = np.floor((np.asarray(points)[:, :2] - np.asarray(costmap.origin)) / costmap.resolution).astype(int)
    ny, nx = costmap.data.shape
    inside = (ij >= 0).all(1) & (ij[:, 0] < nx) & (ij[:, 1] < ny)
    out = np.full(len(ij), -1)
    out[inside] = costmap.data[ij[inside, 1], ij[inside, 0]]
    return out
