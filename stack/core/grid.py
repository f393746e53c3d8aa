"""Cell <-> metre conversions shared by every 2D grid snapshot (costmaps, occupancy grids)."""

from __future__ import annotations

import numpy as np


class GridGeometry:
    """Mixin for frozen grid dataclasses with ``origin`` (x, y of the lower-left corner of cell (0, 0), m),
    ``resolution`` (m) and ``shape`` (ny, nx); row i = y index, column j = x index."""

    origin: tuple[float, float]
    resolution: float

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) metres -> (N, 2) integer (i, j) indices (may be out of bounds)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        j = np.floor((xy[:, 0] - self.origin[0]) / self.resolution).astype(int)
        i = np.floor((xy[:, 1] - self.origin[1]) / self.resolution).astype(int)
        return np.stack([i, j], axis=1)

    def cell_to_world(self, ij: np.ndarray) -> np.ndarray:
        """(N, 2) (i, j) indices -> (N, 2) cell-centre coordinates (m)."""
        ij = np.atleast_2d(np.asarray(ij, dtype=float))
        x = self.origin[0] + (ij[:, 1] + 0.5) * self.resolution
        y = self.origin[1] + (ij[:, 0] + 0.5) * self.resolution
        return np.stack([x, y], axis=1)

    def in_bounds(self, ij: np.ndarray) -> np.ndarray:
        """Boolean mask of (N, 2) indices that lie inside the grid."""
        ij = np.atleast_2d(ij)
        ny, nx = self.shape
        return (ij[:, 0] >= 0) & (ij[:, 0] < ny) & (ij[:, 1] >= 0) & (ij[:, 1] < nx)
