"""Global obstacle-height grid (100 x 100 m in odom by default) merged from the robot-centric map.

It shares the local map's lattice (same resolution, cells at ``floor(xy / resolution)``), so a merge is a
slice copy. It stores obstacle heights, not costs, so a live change of the thresholds re-levels it as well.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from stack.mapping.config import CostmapConfig
from stack.mapping.costmap import inflate, inflation_radius, obstacle_costs
from stack.mapping.vegetation import with_vegetation_costs

MergeMode = Literal["overwrite", "max"]


class GlobalHeightMap:
    """A fixed square of ``length`` metres around ``center``, NaN = never observed.

    Merge rules (``merge``): ``"overwrite"``: every known cell of the local window replaces the global
    cell, so a lethal cell persists while it is out of view and clears when the robot re-observes it free
    (the elevation map's own rule); ``"max"``: the global keeps the highest obstacle ever seen. Cells of the
    local window outside the global square are ignored.

    :meth:`inflated_costs` caches the inflated costmap and recomputes only the region a merge touched
    (plus two inflation radii), so a 667 x 667 global map costs about as much as the local window.
    """

    def __init__(self, resolution: float, length: float, center: tuple[float, float] = (0.0, 0.0)):
        self.resolution = float(resolution)
        self.n = max(1, round(length / self.resolution))
        half = self.n // 2
        self._k0 = (
            math.floor(center[0] / self.resolution) - half,
            math.floor(center[1] / self.resolution) - half,
        )
        self.heights = np.full((self.n, self.n), np.nan, dtype=np.float32)
        #: the sensor-to-cell distance of the observation each stored height came from (ElevationMap's
        #: ``view_range``: 0 for LiDAR), NaN where the height is unknown
        self.view_range = np.full((self.n, self.n), np.nan, dtype=np.float32)
        #: whether the stored height came from a cell classified as traversable vegetation (its height is
        #: then the terrain's; the costmap gives it ``vegetation_cost``)
        self.vegetation = np.zeros((self.n, self.n), dtype=bool)
        self._inflated: np.ndarray | None = None
        self._key: tuple | None = None
        self._dirty: tuple[int, int, int, int] | None = None  # (y0, y1, x0, x1) touched since last costs
        self._has_vegetation = False

    @property
    def origin(self) -> tuple[float, float]:
        """(x, y) of the lower-left corner of cell (0, 0), metres."""
        return self._k0[0] * self.resolution, self._k0[1] * self.resolution

    @property
    def window_index(self) -> tuple[int, int]:
        """Absolute lattice index (kx0, ky0) of cell (0, 0)."""
        return self._k0

    def merge(
        self,
        local: np.ndarray,
        local_index: tuple[int, int],
        mode: MergeMode = "overwrite",
        view_range: np.ndarray | None = None,
        *,
        vegetation: np.ndarray | None = None,
    ) -> None:
        """Merge an unrolled local obstacle-height layer (ny, nx) whose cell (0, 0) has absolute lattice
        index ``local_index`` = (kx0, ky0). ``view_range`` (ny, nx): the local ``view_range`` layer, stored
        wherever the height is (0 when None); ``vegetation`` (ny, nx) bool: the local vegetation mask,
        likewise (False when None)."""
        ny, nx = local.shape
        gx0, gy0 = self._k0
        x0, x1 = max(local_index[0], gx0), min(local_index[0] + nx, gx0 + self.n)
        y0, y1 = max(local_index[1], gy0), min(local_index[1] + ny, gy0 + self.n)
        if x0 >= x1 or y0 >= y1:
            return
        window = (
            slice(y0 - local_index[1], y1 - local_index[1]),
            slice(x0 - local_index[0], x1 - local_index[0]),
        )
        src = local[window]
        dst = self.heights[y0 - gy0 : y1 - gy0, x0 - gx0 : x1 - gx0]
        rdst = self.view_range[y0 - gy0 : y1 - gy0, x0 - gx0 : x1 - gx0]
        if mode == "max":
            with np.errstate(invalid="ignore"):
                take = ~np.isnan(src) & ~(dst >= src)  # fmax keeps dst where dst >= src
            np.fmax(dst, src, out=dst)
        else:
            take = ~np.isnan(src)
            dst[take] = src[take]
        rdst[take] = 0.0 if view_range is None else view_range[window][take]
        if vegetation is not None or self._has_vegetation:
            vdst = self.vegetation[y0 - gy0 : y1 - gy0, x0 - gx0 : x1 - gx0]
            vdst[take] = False if vegetation is None else vegetation[window][take]
            self._has_vegetation = True
        box = (y0 - gy0, y1 - gy0, x0 - gx0, x1 - gx0)
        d = self._dirty
        self._dirty = (
            box if d is None else (min(d[0], box[0]), max(d[1], box[1]), min(d[2], box[2]), max(d[3], box[3]))
        )

    def clear(self) -> None:
        """Forget everything."""
        self.heights.fill(np.nan)
        self.view_range.fill(np.nan)
        self.vegetation.fill(False)
        self._inflated = None

    def _raw(self, config: CostmapConfig, rows: slice, cols: slice) -> np.ndarray:
        """The raw (uninflated) costs of a region: the heights' levels, vegetation cells at their cost."""
        raw = obstacle_costs(self.heights[rows, cols], config.thresholds)
        if config.vegetation_cost is not None and self._has_vegetation:
            raw = with_vegetation_costs(raw, self.vegetation[rows, cols], config.vegetation_cost)
        return raw

    def inflated_costs(self, config: CostmapConfig, inscribed_radius: float) -> np.ndarray:
        """The inflated uint8 costmap of the whole square (255 unknown; a fresh copy each call);
        ``inscribed_radius``: the robot's (m)."""
        radius = inflation_radius(config, inscribed_radius)
        key = (
            tuple(config.thresholds),
            inscribed_radius,
            radius,
            config.cost_scaling_factor,
            config.inflate_unknown,
            config.vegetation_cost,
        )
        if self._inflated is None or key != self._key:
            self._inflated = inflate(
                self._raw(config, slice(None), slice(None)), self.resolution, config, inscribed_radius
            )
        elif self._dirty is not None:
            r = math.ceil(radius / self.resolution) + 1  # reach of one lethal cell, cells
            y0, y1, x0, x1 = self._dirty
            inner = (max(y0 - r, 0), min(y1 + r, self.n), max(x0 - r, 0), min(x1 + r, self.n))
            outer = (max(y0 - 2 * r, 0), min(y1 + 2 * r, self.n), max(x0 - 2 * r, 0), min(x1 + 2 * r, self.n))
            src = self._raw(config, slice(outer[0], outer[1]), slice(outer[2], outer[3]))
            patch = inflate(src, self.resolution, config, inscribed_radius)
            self._inflated[inner[0] : inner[1], inner[2] : inner[3]] = patch[
                inner[0] - outer[0] : inner[1] - outer[0], inner[2] - outer[2] : inner[3] - outer[2]
            ]
        self._key, self._dirty = key, None
        return self._inflated.copy()
