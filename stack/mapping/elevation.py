"""Robot-centric elevation map stored as a 2D circular buffer (grid_map style).

The map is aligned to the global lattice of ``resolution``-sized cells: absolute cell ``(ky, kx) =
floor((y, x) / resolution)`` lives in storage cell ``(ky mod n, kx mod n)``. The map window covers absolute
cells ``[k0, k0 + n)`` on each axis; moving the window changes ``k0`` (the start index is ``k0 mod n``) and
only resets the rows/columns that enter the window. Nothing else is copied.
"""

from __future__ import annotations

import math
from typing import Literal, get_args

import numpy as np

from stack.mapping.cell_stats import cell_stats
from stack.mapping.config import ElevationMapConfig
from stack.mapping.fusion import highest_per_cell, kalman_fuse, merge_runs, share_variance, spread_along_rays
from stack.mapping.noise import NoiseModel

LayerName = Literal[
    "obstacle_height",
    "ground_height",
    "last_observed",
    "observations",
    "obstacle_streak",
    "clear_streak",
    "view_range",
    "height_variance",
]
LAYERS: tuple[LayerName, ...] = get_args(LayerName)
_DTYPES = {
    "obstacle_height": np.float32,
    "ground_height": np.float32,
    "last_observed": np.float64,
    "view_range": np.float32,
    "height_variance": np.float32,
}


class ElevationMap:
    """Square robot-centric grid with these layers (unknown = NaN, counts 0):

    - ``obstacle_height``: max point height above the cloth in the cell at its last observation (m);
    - ``ground_height``: mean cloth height under the cell's points at its last observation (m, odom z);
    - ``last_observed``: time of the last scan that updated the cell (s);
    - ``observations``: number of scans that updated the cell since it entered the window;
    - ``obstacle_streak``: consecutive updates of the cell that saw it at least ``streak_height`` high
      (counted only when :meth:`update` gets a ``streak_height``);
    - ``clear_streak``: consecutive updates that saw a cell holding an obstacle (at least ``streak_height``)
      lower, while ``clear_updates`` > 1 keeps the obstacle;
    - ``view_range``: horizontal distance (m) from the sensor to the cell's centre at its last update when
      :meth:`update` got the sensor's position (camera clouds, whose depth error grows with range), else 0
      (a LiDAR measures its range: trusted at any distance).

    Memory: a cell out of view keeps its values; a scan that observes a cell overwrites them (with
    ``clear_updates`` > 1, a stored obstacle only after that many consecutive lower observations).
    """

    def __init__(self, config: ElevationMapConfig | None = None, *, center: tuple[float, float] = (0.0, 0.0)):
        self.config = config if config is not None else ElevationMapConfig()
        self.resolution = float(self.config.resolution)
        self.n = max(1, round(self.config.length / self.resolution))
        self._layers: dict[str, np.ndarray] = {
            name: np.empty((self.n, self.n), dtype=_DTYPES.get(name, np.int32)) for name in LAYERS
        }
        self._flat = {name: a.reshape(-1) for name, a in self._layers.items()}
        self._k0 = self._window_start(*center)
        self.clear()

    # -- geometry -------------------------------------------------------------------------------------------
    def _window_start(self, x: float, y: float) -> tuple[int, int]:
        """Absolute (kx0, ky0) of the window centred on (x, y): the centre cell has unrolled index n // 2."""
        half = self.n // 2
        return math.floor(x / self.resolution) - half, math.floor(y / self.resolution) - half

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx) = (n, n)."""
        return self.n, self.n

    @property
    def origin(self) -> tuple[float, float]:
        """(x, y) of the lower-left corner of unrolled cell (0, 0), metres."""
        return self._k0[0] * self.resolution, self._k0[1] * self.resolution

    @property
    def window_index(self) -> tuple[int, int]:
        """Absolute lattice index (kx0, ky0) of unrolled cell (0, 0)."""
        return self._k0

    @property
    def start_index(self) -> tuple[int, int]:
        """Storage (row, col) of unrolled cell (0, 0)."""
        return self._k0[1] % self.n, self._k0[0] % self.n

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) metres -> (N, 2) unrolled (i, j) = (row = y, col = x) indices (may be out of bounds)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        k = np.floor(xy / self.resolution).astype(np.int64)
        return np.stack([k[:, 1] - self._k0[1], k[:, 0] - self._k0[0]], axis=1)

    # -- state ----------------------------------------------------------------------------------------------
    def clear(self) -> None:
        """Mark every cell unknown."""
        for a in self._layers.values():
            a.fill(0 if a.dtype.kind == "i" else np.nan)

    def _reset(self, rows: np.ndarray | slice, cols: np.ndarray | slice) -> None:
        for a in self._layers.values():
            a[rows, cols] = 0 if a.dtype.kind == "i" else np.nan

    def move_to(self, x: float, y: float) -> None:
        """Re-centre the window on (x, y) by whole cells; cells entering the window become unknown."""
        new = self._window_start(x, y)
        n = self.n
        for axis in (0, 1):  # 0 = x (columns), 1 = y (rows)
            old0, new0 = self._k0[axis], new[axis]
            d = new0 - old0
            if d == 0:
                continue
            if abs(d) >= n:
                self.clear()
                break
            entering = np.arange(old0 + n, new0 + n) if d > 0 else np.arange(new0, old0)
            idx = entering % n
            if axis == 0:
                self._reset(slice(None), idx)
            else:
                self._reset(idx, slice(None))
        self._k0 = new

    def update(
        self,
        points_xy: np.ndarray,
        obstacle_height: np.ndarray,
        ground_height: np.ndarray,
        t: float,
        *,
        streak_height: float | None = None,
        clear_updates: int = 1,
        sensor_xy: tuple[float, float] | None = None,
    ) -> int:
        """Fuse one scan: ``points_xy`` (N, 2) odom metres, ``obstacle_height`` (N,) height above the
        cloth, ``ground_height`` (N,) cloth height at each point. Points with a non-finite value or outside
        the window are dropped. Every cell with at least ``min_points_per_cell`` points is overwritten:
        obstacle height = max over its points, ground = mean. Returns the number of cells updated.

        ``clear_updates`` > 1 (needs ``streak_height``): a cell that holds an obstacle at least
        ``streak_height`` high keeps its obstacle height until this many consecutive updates saw it lower;
        the other layers are still overwritten. A higher observation always overwrites at once.

        ``sensor_xy``: the sensor's (x, y) in odom; the updated cells' ``view_range`` is their centre's
        distance from it (0 when None)."""
        if clear_updates > 1 and streak_height is None:
            raise ValueError("clear_updates > 1 needs a streak_height (the obstacle height it keeps)")
        xy = np.asarray(points_xy).reshape(-1, 2)
        h = np.asarray(obstacle_height, dtype=np.float32).reshape(-1)
        g = np.asarray(ground_height, dtype=np.float32).reshape(-1)
        if not (len(xy) == len(h) == len(g)):
            raise ValueError(f"length mismatch: {len(xy)} points, {len(h)} heights, {len(g)} ground heights")
        n, res = self.n, self.resolution
        kx0, ky0 = self._k0
        r0, c0 = self.start_index
        kept, counts, hmax, gsum = cell_stats(
            xy,
            h,
            g,
            resolution=res,
            window_index=self._k0,
            start_index=(r0, c0),
            n=n,
            max_height=self.config.max_obstacle_height,
        )
        if kept == 0:
            return 0
        cells = np.flatnonzero(counts >= self.config.min_points_per_cell)
        f = self._flat
        new = hmax[cells]
        if clear_updates > 1:
            stored = f["obstacle_height"][cells]
            with np.errstate(invalid="ignore"):  # NaN: unknown, holds nothing
                held = (stored >= streak_height) & (new < streak_height)
            lows = np.where(held, f["clear_streak"][cells] + 1, 0)
            keep = held & (lows < clear_updates)
            f["clear_streak"][cells] = np.where(keep, lows, 0)
            new = np.where(keep, stored, new)
        f["obstacle_height"][cells] = new
        f["ground_height"][cells] = gsum[cells] / counts[cells]
        f["last_observed"][cells] = t
        f["observations"][cells] += 1
        if sensor_xy is None:
            f["view_range"][cells] = 0.0
        else:
            rows, cols = np.divmod(cells, n)
            cy = ((rows - r0) % n + ky0 + 0.5) * res - sensor_xy[1]
            cx = ((cols - c0) % n + kx0 + 0.5) * res - sensor_xy[0]
            f["view_range"][cells] = np.hypot(cx, cy)
        if streak_height is not None:
            high = hmax[cells] >= streak_height
            f["obstacle_streak"][cells] = np.where(high, f["obstacle_streak"][cells] + 1, 0)
        return len(cells)

    def _flat_cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ok (N,) bool, flat storage index (ok.sum(),)) of odom ``xy`` (N, 2): ok = finite and inside."""
        n, res = self.n, self.resolution
        kx0, ky0 = self._k0
        j = np.floor(xy[:, 0].astype(np.float64) / res) - kx0
        i = np.floor(xy[:, 1].astype(np.float64) / res) - ky0
        ok = (j >= 0) & (j < n) & (i >= 0) & (i < n)
        r0, c0 = self.start_index
        row = (i[ok].astype(np.int64) + r0) % n
        col = (j[ok].astype(np.int64) + c0) % n
        return ok, row * n + col

    def fuse(
        self,
        points_xy: np.ndarray,
        obstacle_height: np.ndarray,
        ground_height: np.ndarray,
        noise: NoiseModel,
        t: float,
        *,
        sensor_xy: tuple[float, float] | None = None,
    ) -> int:
        """Gaussian fusion of one scan (``fusion: gaussian``; :mod:`stack.mapping.fusion`): per cell the
        highest point (cells with at least ``min_points_per_cell`` points), spread along its ray by
        ``noise.horizontal_sigma`` (``spread_sigmas``), in each cell the share whose height minus
        ``confidence_k`` sigmas is highest Kalman-fused into the
        stored height and ``height_variance`` (replaced past ``mahalanobis_bound``). The ground height of a
        point's own cell is the mean cloth height, as in :meth:`update`. Inputs as :meth:`update`; ``noise``
        gives the noise of the points it is asked for (the kept ones). Samples are half a cell apart, at most
        16 per point (a vaguer point's samples skip cells: thin shares, they hardly count). Returns the number
        of cells fused."""
        cfg, n = self.config, self.n
        xy = np.asarray(points_xy).reshape(-1, 2)
        h = np.asarray(obstacle_height, dtype=np.float32).reshape(-1)
        g = np.asarray(ground_height, dtype=np.float32).reshape(-1)
        if not (len(xy) == len(h) == len(g)):
            raise ValueError(f"length mismatch: {len(xy)} points, {len(h)} heights, {len(g)} ground heights")
        inside, flat = self._flat_cells(xy)
        sel = np.flatnonzero(inside)
        keep = np.isfinite(h[sel]) & np.isfinite(g[sel])
        if cfg.max_obstacle_height is not None:
            keep &= h[sel] <= cfg.max_obstacle_height
        sel, flat = sel[keep], flat[keep]
        if len(sel) == 0:
            return 0
        counts = np.bincount(flat, minlength=n * n)
        gsum = np.bincount(flat, weights=g[sel], minlength=n * n)
        own, top = highest_per_cell(flat, h[sel], n * n)
        enough = counts[own] >= cfg.min_points_per_cell
        own, top = own[enough], sel[top[enough]]
        if len(top) == 0:
            return 0
        f = self._flat
        f["ground_height"][own] = gsum[own] / counts[own]
        pn = noise(top)
        sxy, src, mass = spread_along_rays(
            xy[top],
            pn.horizontal_sigma,
            pn.ray_xy,
            n_sigmas=cfg.spread_sigmas,
            step=0.5 * self.resolution,
            min_sigma=0.5 * self.resolution,
            max_samples=16,
        )
        inside, cell = self._flat_cells(sxy)
        src, cell, mass = merge_runs(src[inside], cell, mass[inside])
        hs = h[top][src]
        var = share_variance(pn.height_var[src], hs, mass)
        # per cell the share that surely reaches highest (height - confidence_k sigma): a whole point of the
        # cell beats a thin share of a slightly higher neighbour, a sure ground point a far, vague obstacle
        cells, pick = highest_per_cell(cell, hs - cfg.confidence_k * np.sqrt(var), n * n)
        z, r = hs[pick], var[pick]
        mu, v, replaced = kalman_fuse(
            f["obstacle_height"][cells], f["height_variance"][cells], z, r, bound=cfg.mahalanobis_bound
        )
        f["obstacle_height"][cells] = mu
        f["height_variance"][cells] = v
        f["last_observed"][cells] = t
        f["observations"][cells] += 1
        self._set_view_range(cells, sensor_xy)
        return len(cells)

    def fuse_free(self, storage_index: np.ndarray, variance: np.ndarray) -> None:
        """Free-space evidence: an observation of obstacle height 0 with ``variance`` (M,) m^2 at the flat
        storage indices ``storage_index`` (M,), fused like any other (``fusion: gaussian``)."""
        f = self._flat
        mu, v, _ = kalman_fuse(
            f["obstacle_height"][storage_index],
            f["height_variance"][storage_index],
            np.zeros(len(storage_index)),
            variance,
            bound=self.config.mahalanobis_bound,
        )
        f["obstacle_height"][storage_index] = mu
        f["height_variance"][storage_index] = v

    def _set_view_range(self, cells: np.ndarray, sensor_xy: tuple[float, float] | None) -> None:
        """``view_range`` of flat storage ``cells``: their centre's distance from ``sensor_xy`` (0: None)."""
        f, n, res = self._flat, self.n, self.resolution
        if sensor_xy is None:
            f["view_range"][cells] = 0.0
            return
        kx0, ky0 = self._k0
        r0, c0 = self.start_index
        rows, cols = np.divmod(cells, n)
        cy = ((rows - r0) % n + ky0 + 0.5) * res - sensor_xy[1]
        cx = ((cols - c0) % n + kx0 + 0.5) * res - sensor_xy[0]
        f["view_range"][cells] = np.hypot(cx, cy)

    def clear_footprint(self, x: float, y: float, yaw: float, length: float, width: float) -> int:
        """Set the obstacle height of every cell that overlaps the ``length`` x ``width`` rectangle centred
        on (x, y) with heading ``yaw`` to 0 (known, no obstacle) and its obstacle streak to 0; the ground
        height and observation layers are kept. Overlap is exact (separating axes), so these are the cells a
        footprint collision check on this map can touch (Nav2 clears the cells its footprint polygon
        rasterises to). Returns how many of those cells held an obstacle (height > 0) before."""
        res, n = self.resolution, self.n
        c, s = math.cos(yaw), math.sin(yaw)
        hx, hy = 0.5 * length, 0.5 * width
        ex, ey = abs(c) * hx + abs(s) * hy, abs(s) * hx + abs(c) * hy  # half extents of the bounding box
        kx0, ky0 = self._k0
        # the cells the bounding box touches overlap the rectangle on the grid's axes ...
        jx = np.arange(math.floor((x - ex) / res), math.floor((x + ex) / res) + 1) - kx0
        iy = np.arange(math.floor((y - ey) / res), math.floor((y + ey) / res) + 1) - ky0
        jx, iy = jx[(jx >= 0) & (jx < n)], iy[(iy >= 0) & (iy < n)]
        if len(jx) == 0 or len(iy) == 0:
            return 0
        cx = (jx + kx0 + 0.5) * res - x
        cy = (iy + ky0 + 0.5) * res - y
        along = c * cx[None, :] + s * cy[:, None]
        across = -s * cx[None, :] + c * cy[:, None]
        # ... and on the rectangle's axes when the cell's projection (half-width r) reaches it
        r = 0.5 * res * (abs(c) + abs(s))
        inside = (np.abs(along) < hx + r) & (np.abs(across) < hy + r)
        if not inside.any():
            return 0
        r0, c0 = self.start_index
        ii, jj = np.nonzero(inside)
        rows, cols = (iy[ii] + r0) % n, (jx[jj] + c0) % n
        flat = rows * n + cols
        held = int(np.count_nonzero(self._flat["obstacle_height"][flat] > 0.0))
        self.clear_obstacles(flat)
        return held

    def clear_obstacles(self, storage_index: np.ndarray) -> None:
        """Known free, no obstacle: obstacle height 0 (variance ``height_sigma_min^2``) and both streaks 0 at
        the flat storage indices ``storage_index`` (``row * n + col`` of :meth:`storage`); ground and
        observation layers are kept."""
        f = self._flat
        f["obstacle_height"][storage_index] = 0.0
        f["height_variance"][storage_index] = self.config.height_sigma_min**2
        f["obstacle_streak"][storage_index] = 0
        f["clear_streak"][storage_index] = 0

    def layer(self, name: LayerName) -> np.ndarray:
        """A copy of one layer unrolled to (ny, nx): row i = y index, column j = x index from ``origin``."""
        if name not in self._layers:
            raise KeyError(f"unknown layer {name!r}; layers: {', '.join(LAYERS)}")
        r0, c0 = self.start_index
        return np.roll(self._layers[name], (-r0, -c0), axis=(0, 1))

    def storage(self, name: LayerName) -> np.ndarray:
        """The raw circular storage of a layer (read it with ``start_index``; for tests and tools)."""
        return self._layers[name]
