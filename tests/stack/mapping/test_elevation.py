"""ElevationMap: circular-buffer shifting against a naive absolute-cell map, memory, overwrite, NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stack.core.messages import Costmap
from stack.mapping import ElevationMap, ElevationMapConfig

RES = 0.5


class NaiveMap:
    """Reference: a dict of absolute lattice cells, pruned to the window after each move."""

    def __init__(self, n: int, res: float):
        self.n, self.res, self.cells, self.k0 = n, res, {}, (0, 0)

    def move_to(self, x: float, y: float) -> None:
        h = self.n // 2
        self.k0 = (math.floor(x / self.res) - h, math.floor(y / self.res) - h)
        self.cells = {k: v for k, v in self.cells.items() if self._inside(k)}

    def _inside(self, k: tuple[int, int]) -> bool:
        return self.k0[0] <= k[0] < self.k0[0] + self.n and self.k0[1] <= k[1] < self.k0[1] + self.n

    def update(self, xy: np.ndarray, h: np.ndarray, g: np.ndarray, t: float) -> None:
        groups: dict[tuple[int, int], list[int]] = {}
        for idx, (x, y) in enumerate(xy):
            k = (math.floor(x / self.res), math.floor(y / self.res))
            if self._inside(k):
                groups.setdefault(k, []).append(idx)
        for k, ids in groups.items():
            count = self.cells.get(k, (0, 0, 0, 0))[3]
            self.cells[k] = (max(h[ids]), float(np.mean(g[ids])), t, count + 1)

    def layer(self, which: int) -> np.ndarray:
        out = np.full((self.n, self.n), 0.0 if which == 3 else np.nan)
        for (kx, ky), v in self.cells.items():
            out[ky - self.k0[1], kx - self.k0[0]] = v[which]
        return out


def _compare(emap: ElevationMap, naive: NaiveMap) -> None:
    assert emap.window_index == naive.k0
    for which, name in enumerate(["obstacle_height", "ground_height", "last_observed", "observations"]):
        np.testing.assert_allclose(emap.layer(name), naive.layer(which), rtol=1e-5, atol=1e-5, err_msg=name)


moves = st.tuples(st.floats(-12.0, 12.0), st.floats(-12.0, 12.0))


@settings(max_examples=40, deadline=None)
@given(steps=st.lists(moves, min_size=1, max_size=8), seed=st.integers(0, 2**16))
def test_circular_shift_matches_brute_force_reprojection(steps: list[tuple[float, float]], seed: int) -> None:
    rng = np.random.default_rng(seed)
    cfg = ElevationMapConfig(length=5.0, resolution=RES)  # 10 x 10 cells: moves of up to 24 m wrap often
    emap, naive = ElevationMap(cfg), NaiveMap(10, RES)
    x = y = 0.0
    for t, (dx, dy) in enumerate(steps):
        x, y = x + dx * rng.random(), y + dy * rng.random()
        emap.move_to(x, y)
        naive.move_to(x, y)
        xy = np.array([x, y]) + rng.uniform(-4.0, 4.0, size=(30, 2))
        h = rng.uniform(-0.5, 2.0, 30).astype(np.float32)
        g = rng.uniform(-1.0, 1.0, 30).astype(np.float32)
        emap.update(xy, h, g, float(t))
        naive.update(xy, h, g, float(t))
        _compare(emap, naive)


def test_move_copies_nothing_and_only_resets_entering_cells() -> None:
    emap = ElevationMap(ElevationMapConfig(length=5.0, resolution=RES))
    xy = np.array([[x, y] for x in np.arange(-2.25, 2.5, 0.5) for y in np.arange(-2.25, 2.5, 0.5)])
    emap.update(xy, np.ones(len(xy)), np.zeros(len(xy)), 0.0)
    storage = emap.storage("obstacle_height")
    before = storage.copy()
    emap.move_to(1.0, 0.0)  # two columns enter
    assert emap.storage("obstacle_height") is storage
    changed = np.isnan(storage) != np.isnan(before)
    assert changed.sum() == 2 * 10 and np.all(changed.sum(axis=0)[changed.any(axis=0)] == 10)
    unrolled = emap.layer("obstacle_height")
    assert np.isnan(unrolled[:, -2:]).all() and (unrolled[:, :-2] == 1.0).all()
    assert emap.origin == (-1.5, -2.5)


def test_memory_keeps_an_obstacle_out_of_view_and_reobservation_overwrites() -> None:
    emap = ElevationMap(ElevationMapConfig(length=30.0, resolution=0.15))
    emap.update(np.array([[5.0, 1.0], [5.05, 1.02]]), np.array([1.2, 0.8]), np.array([0.1, 0.1]), 1.0)
    ((i, j),) = emap.cell_of([[5.0, 1.0]])
    for step in range(1, 6):  # drive 5 m; later scans see only ground ahead, not the obstacle
        emap.move_to(float(step), 0.0)
        ahead = np.array([[step + 6.0, 0.0], [step + 7.0, 1.0]])
        emap.update(ahead, np.zeros(2), np.zeros(2), 1.0 + step)
    ((i, j),) = emap.cell_of([[5.0, 1.0]])
    assert emap.layer("obstacle_height")[i, j] == pytest.approx(1.2)
    assert emap.layer("last_observed")[i, j] == 1.0
    emap.update(np.array([[5.01, 1.01]]), np.array([0.05]), np.array([0.2]), 10.0)  # now seen as free
    assert emap.layer("obstacle_height")[i, j] == pytest.approx(0.05)
    assert emap.layer("ground_height")[i, j] == pytest.approx(0.2)
    assert emap.layer("observations")[i, j] == 2


def test_nan_points_are_dropped_and_cells_leaving_the_window_are_forgotten() -> None:
    emap = ElevationMap(ElevationMapConfig(length=10.0, resolution=0.5))
    xy = np.array([[1.0, 1.0], [np.nan, 0.0], [2.0, 2.0], [3.0, 3.0]])
    h = np.array([0.5, 9.0, np.nan, 0.7])
    g = np.array([0.0, 0.0, 0.0, np.inf])
    assert emap.update(xy, h, g, 0.0) == 1
    known = ~np.isnan(emap.layer("obstacle_height"))
    assert known.sum() == 1 and np.nanmax(emap.layer("obstacle_height")) == 0.5
    emap.move_to(20.0, 0.0)
    emap.move_to(0.0, 0.0)
    assert np.isnan(emap.layer("obstacle_height")).all() and (emap.layer("observations") == 0).all()


def test_per_cell_max_min_points_and_overhang_filter() -> None:
    cfg = ElevationMapConfig(length=10.0, resolution=1.0, min_points_per_cell=2, max_obstacle_height=2.0)
    emap = ElevationMap(cfg)
    xy = np.array([[0.2, 0.2], [0.5, 0.5], [0.7, 0.1], [0.9, 0.9], [3.5, 3.5]])
    h = np.array([0.1, 0.9, 0.4, 5.0, 1.0])  # 5.0 is an overhang; the cell at (3.5, 3.5) has one point only
    emap.update(xy, h, np.array([1.0, 2.0, 3.0, 4.0, 0.0]), 0.0)
    layer = emap.layer("obstacle_height")
    ((i, j),) = emap.cell_of([[0.5, 0.5]])
    assert layer[i, j] == pytest.approx(0.9)
    assert emap.layer("ground_height")[i, j] == pytest.approx(2.0)
    assert np.count_nonzero(~np.isnan(layer)) == 1


def test_cell_of_agrees_with_costmap_convention() -> None:
    emap = ElevationMap(ElevationMapConfig(length=30.0, resolution=0.15), center=(3.3, -7.1))
    cm = Costmap(
        t=0.0, frame="odom", data=np.zeros(emap.shape, np.uint8), resolution=0.15, origin=emap.origin
    )
    rng = np.random.default_rng(1)
    ij = rng.integers(0, emap.n, size=(200, 2))
    centres = cm.cell_to_world(ij)
    np.testing.assert_array_equal(emap.cell_of(centres), ij)
    np.testing.assert_array_equal(cm.world_to_cell(centres), ij)
    assert emap.cell_of([[3.3, -7.1]])[0].tolist() == [emap.n // 2, emap.n // 2]


def _overlap_area(square: np.ndarray, center: tuple[float, float], yaw: float, hx: float, hy: float) -> float:
    """Area of a polygon clipped by the rectangle (Sutherland-Hodgman on its four half-planes)."""
    c, s = math.cos(yaw), math.sin(yaw)
    poly = [tuple(p) for p in square]
    for axis, limit in (((c, s), hx), ((-c, -s), hx), ((-s, c), hy), ((s, -c), hy)):

        def inside(p: tuple[float, float], axis: tuple[float, float] = axis, limit: float = limit) -> float:
            return limit - ((p[0] - center[0]) * axis[0] + (p[1] - center[1]) * axis[1])

        out = []
        for k, p in enumerate(poly):
            q = poly[k - 1]
            dp, dq = inside(p), inside(q)
            if (dp >= 0) != (dq >= 0):
                t = dq / (dq - dp)
                out.append((q[0] + t * (p[0] - q[0]), q[1] + t * (p[1] - q[1])))
            if dp >= 0:
                out.append(p)
        poly = out
        if not poly:
            return 0.0
    xs, ys = np.array([p[0] for p in poly]), np.array([p[1] for p in poly])
    return 0.5 * abs(float(np.dot(xs, np.roll(ys, 1)) - np.dot(ys, np.roll(xs, 1))))


@settings(max_examples=30, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-math.pi, math.pi), st.sampled_from([0.15, 0.5]))
def test_footprint_clearing_zeroes_exactly_the_cells_the_footprint_overlaps(
    x: float, y: float, yaw: float, res: float
) -> None:
    emap = ElevationMap(ElevationMapConfig(length=12.0, resolution=res))
    emap.move_to(0.7, -0.4)  # a window whose storage is rolled
    g = np.arange(-5.5, 5.5, res / 2)
    gx, gy = np.meshgrid(g, g)
    xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
    emap.update(xy, np.full(len(xy), 0.8), np.zeros(len(xy)), 1.0, streak_height=0.3)
    before = emap.layer("obstacle_height")
    held = emap.clear_footprint(x, y, yaw, 1.9, 1.2)

    # brute force: clip every nearby cell by the footprint grown / shrunk by 1 um (cells that only touch
    # it, up to rounding, may go either way)
    ny, nx = emap.shape
    ox, oy = emap.origin
    must, may = np.zeros((ny, nx), dtype=bool), np.zeros((ny, nx), dtype=bool)
    for i in range(ny):
        for j in range(nx):
            x0, y0 = ox + j * res, oy + i * res
            if abs(x0 + res / 2 - x) < 1.6 and abs(y0 + res / 2 - y) < 1.6:  # beyond: cannot overlap
                sq = np.array([[x0, y0], [x0 + res, y0], [x0 + res, y0 + res], [x0, y0 + res]])
                must[i, j] = _overlap_area(sq, (x, y), yaw, 0.95 - 1e-6, 0.6 - 1e-6) > 0.0
                may[i, j] = _overlap_area(sq, (x, y), yaw, 0.95 + 1e-6, 0.6 + 1e-6) > 0.0
    after = emap.layer("obstacle_height")
    cleared = (after == 0.0) & (before > 0.0)
    assert must.sum() > 0 and held == int(cleared.sum())
    assert cleared[must].all() and not cleared[~may].any()
    assert (emap.layer("obstacle_streak")[cleared] == 0).all()
    np.testing.assert_array_equal(after[~cleared], before[~cleared])
    np.testing.assert_array_equal(emap.layer("ground_height"), np.where(np.isnan(before), np.nan, 0.0))


def _held_value(history: list[float], threshold: float, clear_updates: int) -> float:
    """What a cell shows after the observations ``history`` (each its max height), told from the history
    alone: the latest observation, unless fewer than ``clear_updates`` observations have come below
    ``threshold`` since the last one at or above it, which it then still shows."""
    high = [k for k, h in enumerate(history) if h >= threshold]
    if not high:
        return history[-1]
    lows_since = len(history) - 1 - high[-1]
    return history[-1] if lows_since == 0 or lows_since >= clear_updates else history[high[-1]]


@settings(max_examples=60, deadline=None)
@given(
    clear_updates=st.integers(1, 4),
    scans=st.lists(
        st.lists(st.sampled_from([0.0, 0.1, 0.29, 0.3, 0.8, 1.5]), min_size=4, max_size=4), max_size=12
    ),
)
def test_clear_updates_keeps_an_obstacle_until_that_many_lower_observations(
    clear_updates: int, scans: list[list[float]]
) -> None:
    """Four cells, each seen (or not: NaN height drops the point) in every scan; the map's obstacle layer
    equals the rule written on each cell's own observation history."""
    emap = ElevationMap(ElevationMapConfig(length=4.0, resolution=1.0))
    xy = np.array([[-1.5, -1.5], [-0.5, 0.5], [0.5, -0.5], [1.5, 1.5]])
    cells = emap.cell_of(xy)
    history: list[list[float]] = [[] for _ in xy]
    rng = np.random.default_rng(len(scans))
    for t, heights in enumerate(scans):
        seen = rng.random(len(xy)) < 0.8
        h = np.where(seen, np.asarray(heights, dtype=np.float32), np.nan)
        emap.update(xy, h, np.zeros(len(xy)), float(t), streak_height=0.3, clear_updates=clear_updates)
        for c in np.flatnonzero(seen):
            history[c].append(heights[c])
        layer = emap.layer("obstacle_height")
        for c, (i, j) in enumerate(cells):
            want = _held_value(history[c], 0.3, clear_updates) if history[c] else np.nan
            np.testing.assert_allclose(layer[i, j], want, atol=1e-6, err_msg=f"cell {c} after {history[c]}")


def test_clear_updates_needs_a_streak_height() -> None:
    emap = ElevationMap(ElevationMapConfig(length=4.0, resolution=1.0))
    with pytest.raises(ValueError, match="streak_height"):
        emap.update(np.zeros((1, 2)), np.zeros(1), np.zeros(1), 0.0, clear_updates=2)


def test_view_range_is_the_sensor_to_cell_centre_distance_and_zero_without_a_sensor() -> None:
    emap = ElevationMap(ElevationMapConfig(length=20.0, resolution=0.5))
    emap.move_to(3.3, -1.2)  # a shifted window: storage and unrolled indices differ
    pts = np.array([[7.1, 2.2], [0.2, -4.9], [7.3, 2.4]])
    emap.update(pts, np.array([1.0, 0.1, 0.5]), np.zeros(3), 1.0, sensor_xy=(3.0, -1.0))
    rng = emap.layer("view_range")
    (a, b, c) = emap.cell_of(pts)
    centre = (np.floor(pts / 0.5) + 0.5) * 0.5
    want = np.hypot(centre[:, 0] - 3.0, centre[:, 1] + 1.0)
    assert rng[tuple(a)] == pytest.approx(want[0]) and rng[tuple(b)] == pytest.approx(want[1])
    assert tuple(a) == tuple(c)  # two points, one cell, one range
    assert np.count_nonzero(~np.isnan(rng)) == 2
    emap.update(pts[:1], np.array([1.0]), np.zeros(1), 2.0)  # a LiDAR update: a measured range
    assert emap.layer("view_range")[tuple(a)] == 0.0
    assert emap.layer("view_range")[tuple(b)] == pytest.approx(want[1])  # not updated: kept
