"""The simulated cloth as a regular grid of heights, in the points' original (non-inverted) z."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClothGrid:
    """Cloth particle heights on a regular grid.

    ``heights[j, i]`` is the height (metres, original z up) of the particle at
    ``(origin[0] + i * resolution, origin[1] + j * resolution)``; ``movable[j, i]`` tells whether the
    particle was still free (never touched the terrain) when the simulation ended.
    """

    heights: np.ndarray  # (ny, nx) float32
    origin: tuple[float, float]
    resolution: float
    movable: np.ndarray | None = None  # (ny, nx) bool

    def __post_init__(self) -> None:
        if self.heights.ndim != 2:
            raise ValueError(f"heights must be (ny, nx), got shape {self.heights.shape}")
        if self.resolution <= 0:
            raise ValueError("resolution must be positive")
        if self.movable is not None and self.movable.shape != self.heights.shape:
            raise ValueError("movable must have the shape of heights")
        self.heights.setflags(write=False)
        if self.movable is not None:
            self.movable.setflags(write=False)

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.heights.shape  # type: ignore[return-value]

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Bilinear cloth height at ``xy`` ((N, 2) metres); NaN outside the grid. Returns (N,) float32."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ny, nx = self.heights.shape
        out = np.full(len(xy), np.nan, dtype=np.float32)
        if ny < 2 or nx < 2 or len(xy) == 0:
            return out
        u = (xy[:, 0] - self.origin[0]) / self.resolution
        v = (xy[:, 1] - self.origin[1]) / self.resolution
        inside = (u >= 0) & (v >= 0) & (u <= nx - 1) & (v <= ny - 1)
        u, v = u[inside], v[inside]
        i0 = np.minimum(u.astype(np.intp), nx - 2)
        j0 = np.minimum(v.astype(np.intp), ny - 2)
        out[inside] = bilinear(self.heights, i0, j0, u - i0, v - j0)
        return out


def bilinear(grid: np.ndarray, i0: np.ndarray, j0: np.ndarray, fu: np.ndarray, fv: np.ndarray) -> np.ndarray:
    """Bilinear blend of ``grid`` (ny, nx) at cells (j0, i0) with fractions fu (along i), fv (along j)."""
    flat = grid.ravel()
    k = j0 * grid.shape[1] + i0
    h00 = flat[k]
    h10 = flat[k + 1]
    h01 = flat[k + grid.shape[1]]
    h11 = flat[k + grid.shape[1] + 1]
    top = h00 + (h10 - h00) * fu
    bottom = h01 + (h11 - h01) * fu
    return top + (bottom - top) * fv
