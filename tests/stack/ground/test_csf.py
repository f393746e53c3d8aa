"""Cloth simulation filter: behaviour on synthetic terrain, robustness, and agreement with the reference."""

from __future__ import annotations

import ctypes
import os
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from stack.ground import ClothGrid, CSFConfig, CSFResult, cloth_simulation_filter
from stack.ground.config import MAX_RIGIDNESS


def plane(n: int = 8000, size: float = 20.0, seed: int = 0, noise: float = 0.01) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, size, (n, 2))
    return np.column_stack([xy, rng.normal(0.0, noise, n)])


def hill(height: float = 0.6, width: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """A 30 m square with a Gaussian hill in the middle; returns (points, mask of points on the hill)."""
    rng = np.random.default_rng(0)
    xy = rng.uniform(0.0, 30.0, (20000, 2))
    r = np.hypot(xy[:, 0] - 15.0, xy[:, 1] - 15.0)
    return np.column_stack([xy, height * np.exp(-((r / width) ** 2))]), r < width


@contextmanager
def _one_openmp_thread() -> Iterator[None]:
    """Every OpenMP runtime loaded in this process set to one thread, and restored after. The package's
    libgomp can be the copy another wheel (torch) loaded first, with the thread count of that moment."""
    libs = []
    if os.path.exists("/proc/self/maps"):
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "libgomp" in line or "libomp" in line}
        for path in sorted(paths):
            lib = ctypes.CDLL(path)
            libs.append((lib, lib.omp_get_max_threads()))
            lib.omp_set_num_threads(1)
    try:
        yield
    finally:
        for lib, n in libs:
            lib.omp_set_num_threads(n)


def reference_mask(points: np.ndarray, config: CSFConfig) -> np.ndarray:
    """The authors' labels, single-threaded: their OpenMP spring loop races (98.9-99.9 % self-agreement)."""
    previous = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # read once, when the package's private libgomp loads
    try:
        CSF = pytest.importorskip("CSF")
    finally:
        if previous is None:
            del os.environ["OMP_NUM_THREADS"]
        else:
            os.environ["OMP_NUM_THREADS"] = previous
    csf = CSF.CSF()
    csf.params.bSloopSmooth = config.slope_smooth
    csf.params.cloth_resolution = config.cloth_resolution
    csf.params.rigidness = config.rigidness
    csf.params.time_step = config.time_step
    csf.params.class_threshold = config.class_threshold
    csf.params.interations = config.iterations
    csf.setPointCloud(np.asarray(points[:, :3], dtype=np.float64))
    ground, non_ground = CSF.VecInt(), CSF.VecInt()
    with _one_openmp_thread():
        csf.do_filtering(ground, non_ground, exportCloth=False)
    mask = np.zeros(len(points), dtype=bool)
    mask[np.asarray(ground, dtype=np.intp)] = True
    return mask


def test_flat_plane_is_all_ground() -> None:
    pts = plane()
    out = cloth_simulation_filter(pts, CSFConfig())
    assert isinstance(out, CSFResult)
    assert out.ground_mask.all()
    assert out.height_above_cloth.dtype == np.float32
    assert np.abs(out.height_above_cloth).max() < 0.05
    span = pts.max(axis=0) - pts.min(axis=0)
    expected = tuple(int(np.floor(span[k] / 0.5)) + 4 for k in (1, 0))  # bounding box + 2 particles a side
    assert out.cloth.heights.shape == expected
    assert out.iterations_run >= 1


def test_box_on_slope_found_with_its_height() -> None:
    rng = np.random.default_rng(1)
    xy = rng.uniform(0.0, 20.0, (20000, 2))
    z = 0.05 * xy[:, 0]  # a 5 % slope
    on_box = (np.abs(xy[:, 0] - 10.0) < 1.0) & (np.abs(xy[:, 1] - 10.0) < 1.0)
    z = z + np.where(on_box, 1.0, 0.0)
    config = CSFConfig(cloth_resolution=0.5, rigidness=3, time_step=0.65)
    out = cloth_simulation_filter(np.column_stack([xy, z]), config)
    inner = (np.abs(xy[:, 0] - 10.0) < 0.5) & (np.abs(xy[:, 1] - 10.0) < 0.5)
    assert not out.ground_mask[inner].any()
    assert np.median(out.height_above_cloth[inner]) == pytest.approx(1.0, abs=config.cloth_resolution)
    far = np.hypot(xy[:, 0] - 10.0, xy[:, 1] - 10.0) > 4.0
    assert out.ground_mask[far].mean() > 0.95


def test_soft_cloth_follows_a_hill_that_a_stiff_one_bridges() -> None:
    pts, on_hill = hill()
    soft = cloth_simulation_filter(pts, CSFConfig(rigidness=1))
    stiff = cloth_simulation_filter(pts, CSFConfig(rigidness=3))
    assert soft.ground_mask[on_hill].mean() > stiff.ground_mask[on_hill].mean() + 0.2
    assert stiff.ground_mask[on_hill].mean() < 0.4
    assert soft.ground_mask[~on_hill].mean() > 0.97
    assert soft.ground_mask[on_hill].mean() > 0.6


def test_every_table_rigidness_runs() -> None:
    pts, on_hill = hill()
    fractions = [
        cloth_simulation_filter(pts, CSFConfig(rigidness=r)).ground_mask[on_hill].mean()
        for r in (1, 6, MAX_RIGIDNESS)
    ]
    assert fractions[0] > fractions[1] >= fractions[2]


def test_deterministic() -> None:
    pts, _ = hill()
    config = CSFConfig()
    a = cloth_simulation_filter(pts, config)
    b = cloth_simulation_filter(pts.copy(), config)
    np.testing.assert_array_equal(a.ground_mask, b.ground_mask)
    np.testing.assert_array_equal(a.height_above_cloth, b.height_above_cloth)
    np.testing.assert_array_equal(a.cloth.heights, b.cloth.heights)


def test_non_finite_points_are_dropped_with_aligned_outputs() -> None:
    pts, _ = hill()
    dirty = pts.copy()
    bad = np.zeros(len(pts), dtype=bool)
    bad[::97] = True
    dirty[bad[:, None] & np.array([True, False, False])] = np.nan
    dirty[np.flatnonzero(bad)[::2], 2] = np.inf
    config = CSFConfig()
    out = cloth_simulation_filter(dirty, config)
    clean = cloth_simulation_filter(pts[~bad], config)
    assert np.isnan(out.height_above_cloth[bad]).all()
    assert not out.ground_mask[bad].any()
    np.testing.assert_array_equal(out.ground_mask[~bad], clean.ground_mask)
    np.testing.assert_allclose(out.height_above_cloth[~bad], clean.height_above_cloth)


@pytest.mark.parametrize("n", [0, 1, 2, 5])
def test_empty_and_tiny_clouds(n: int) -> None:
    pts = plane(n=n)
    out = cloth_simulation_filter(pts, CSFConfig())
    assert out.ground_mask.shape == (n,)
    assert out.height_above_cloth.shape == (n,)
    if n:
        assert np.isfinite(out.height_above_cloth).all()
    assert not cloth_simulation_filter(np.full((3, 3), np.nan)).ground_mask.any()


def test_rejects_a_bad_shape_and_a_huge_box() -> None:
    with pytest.raises(ValueError, match="N, 3"):
        cloth_simulation_filter(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="crop"):
        cloth_simulation_filter(np.array([[0.0, 0.0, 0.0], [1e5, 1e5, 0.0]]), CSFConfig(max_particles=10_000))


def test_cloth_grid_bilinear_and_nan_outside() -> None:
    heights = np.array([[0.0, 1.0, 2.0], [10.0, 11.0, 12.0]], dtype=np.float32)
    grid = ClothGrid(heights, origin=(5.0, -1.0), resolution=0.5)
    xy = np.array([[5.0, -1.0], [5.25, -1.0], [5.5, -0.75], [6.0, -0.5], [4.9, -1.0], [5.2, 0.0]])
    np.testing.assert_allclose(grid.height_at(xy)[:4], [0.0, 0.5, 6.0, 12.0], atol=1e-6)
    assert np.isnan(grid.height_at(xy)[4:]).all()
    with pytest.raises(ValueError):
        grid.heights[0, 0] = 3.0  # frozen


def test_cloth_heights_are_in_original_z() -> None:
    pts = plane()
    pts[:, 2] += 100.0
    out = cloth_simulation_filter(pts)
    assert np.nanmedian(out.cloth.height_at(pts[:, :2])) == pytest.approx(100.0, abs=0.03)


def test_reference_gravity_stops_a_slow_cloth_after_one_iteration() -> None:
    # 0.2 * 0.3**4 = 0.0016 m < 0.005 m: the released code freezes the cloth under the lowest point.
    pts, _ = hill()
    ref_like = cloth_simulation_filter(pts, CSFConfig(cloth_resolution=0.5, rigidness=6, time_step=0.3))
    assert ref_like.iterations_run == 1
    assert ref_like.ground_mask.mean() < 0.5
    paper = cloth_simulation_filter(
        pts, CSFConfig(cloth_resolution=0.5, rigidness=6, time_step=0.3, gravity_scaling="paper")
    )
    assert paper.ground_mask.mean() > 0.8


def test_warm_start_needs_fewer_iterations_for_the_same_labels() -> None:
    pts, _ = hill()
    config = CSFConfig(warm_start=True)
    first = cloth_simulation_filter(pts, config)
    moved = pts + np.array([0.7, -0.3, 0.0])  # the next frame, in the same (odom) frame
    cold = cloth_simulation_filter(moved, config)
    warm = cloth_simulation_filter(moved, config, warm_start=first.cloth)
    assert warm.iterations_run < cold.iterations_run
    assert np.mean(warm.ground_mask == cold.ground_mask) > 0.95
    T_current_previous = np.eye(4)
    T_current_previous[0, 3] = -2.0  # a robot-centric frame that moved 2 m forward
    shifted = cloth_simulation_filter(
        pts - np.array([2.0, 0.0, 0.0]), config, warm_start=first.cloth, motion=T_current_previous
    )
    assert shifted.iterations_run < cold.iterations_run
    ignored = cloth_simulation_filter(
        moved, config.model_copy(update={"warm_start": False}), warm_start=first.cloth
    )
    np.testing.assert_array_equal(ignored.ground_mask, cold.ground_mask)


def test_slope_smoothing_pins_a_hanging_slope() -> None:
    pts, on_hill = hill(height=1.0, width=6.0)
    plain = cloth_simulation_filter(pts, CSFConfig(rigidness=3))
    smooth = cloth_simulation_filter(pts, CSFConfig(rigidness=3, slope_smooth=True))
    assert smooth.ground_mask[on_hill].mean() > plain.ground_mask[on_hill].mean() + 0.2
    assert smooth.cloth.movable.sum() < plain.cloth.movable.sum()


@pytest.mark.parametrize(
    "config",
    [
        CSFConfig(cloth_resolution=0.5, rigidness=3, time_step=0.65),
        CSFConfig(cloth_resolution=0.5, rigidness=1, time_step=0.65, slope_smooth=True),
        CSFConfig(cloth_resolution=0.25, rigidness=2, time_step=0.5),
    ],
)
def test_agrees_with_the_reference_on_a_synthetic_cloud(config: CSFConfig) -> None:
    pts, _ = hill()
    rng = np.random.default_rng(3)
    pts[:, 2] += rng.normal(0.0, 0.02, len(pts))
    box = (np.abs(pts[:, 0] - 5.0) < 1.0) & (np.abs(pts[:, 1] - 5.0) < 1.5)
    pts[box, 2] += 1.2
    expected = reference_mask(pts, config)
    ours = cloth_simulation_filter(pts, config)
    threshold = 0.99
    assert np.mean(ours.ground_mask == expected) >= threshold


@pytest.mark.parametrize("rigidness", [1, 3])
def test_agrees_with_the_reference_on_the_real_rellis_scan(shared_data, rigidness: int) -> None:
    raw = np.fromfile(shared_data / "real" / "rellis3d" / "000104.bin", dtype=np.float32).reshape(-1, 4)
    pts = raw[np.any(raw[:, :3] != 0, axis=1), :3]
    pts = pts[(np.abs(pts[:, 0]) < 15.0) & (np.abs(pts[:, 1]) < 15.0)]
    config = CSFConfig(cloth_resolution=0.5, rigidness=rigidness, time_step=0.65)
    expected = reference_mask(pts, config)
    ours = cloth_simulation_filter(pts, config)
    threshold = 0.99
    assert np.mean(ours.ground_mask == expected) >= threshold


def test_compiled_fill_matches_the_scanline_and_search_fill() -> None:
    from stack.ground import pointops
    from tests.stack.ground.reference_raster import fill_empty

    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(60):
        ny, nx = rng.integers(1, 25, 2)
        raw = rng.normal(size=(ny, nx))
        raw[rng.random((ny, nx)) < rng.choice([0.05, 0.5, 0.97])] = np.nan
        raw[rng.integers(0, ny), :] = np.nan  # an empty row: the column and breadth-first fallbacks
        raw[:, rng.integers(0, nx)] = np.nan
        if np.isnan(raw).all():
            continue
        filled = pointops.fill(raw)
        assert not np.isnan(filled).any()
        np.testing.assert_array_equal(filled, fill_empty(raw))
        checked += 1
    assert checked > 40


@pytest.mark.parametrize("res", [0.5, 0.25, 0.15, 0.3])
def test_compiled_point_passes_are_bitwise_the_division_arithmetic(res: float) -> None:
    """At power-of-two resolutions the kernels multiply by 1 / res: the result must not change by a bit."""
    from stack.ground import pointops

    rng = np.random.default_rng(int(res * 100))
    xy = rng.uniform(-13.7, 16.1, (6000, 2))
    pts = np.column_stack([xy, rng.normal(0.0, 0.5, 6000)]).astype(np.float32)
    pts[::97, 0] = np.nan
    finite, count, lo, hi = pointops.bounds(pts)
    assert count == int(np.isfinite(pts).all(axis=1).sum())
    origin = (lo[0] - 2 * res, lo[1] - 2 * res)
    shape = (int((hi[1] - lo[1]) / res) + 4, int((hi[0] - lo[0]) / res) + 4)
    x, y, z = (pts[finite, c].astype(np.float64) for c in range(3))

    col = ((x - origin[0]) / res + 0.5).astype(np.intp)
    row = ((y - origin[1]) / res + 0.5).astype(np.intp)
    d = (x - (origin[0] + col * res)) ** 2 + (y - (origin[1] + row * res)) ** 2
    cell = row * shape[1] + col
    order = np.lexsort((np.arange(len(d)), d, cell))  # per cell: nearest first, then the first point
    first = np.r_[True, np.diff(cell[order]) != 0]
    expected = np.full(shape[0] * shape[1], np.nan)
    expected[cell[order][first]] = z[order][first]
    np.testing.assert_array_equal(pointops.raster(pts, finite, origin, res, shape).ravel(), expected)

    heights = rng.normal(0.0, 0.3, shape)
    hac, ground = pointops.classify(pts, finite, heights, origin, res, 0.05)
    dx, dy = x - origin[0], y - origin[1]
    c0, r0 = (dx / res).astype(np.intp), (dy / res).astype(np.intp)
    sx, sy = (dx - c0 * res) / res, (dy - r0 * res) / res
    h = heights.ravel()
    k = r0 * shape[1] + c0
    cloth = (
        h[k] * (1 - sx) * (1 - sy)
        + h[k + shape[1]] * (1 - sx) * sy
        + h[k + shape[1] + 1] * sx * sy
        + h[k + 1] * sx * (1 - sy)
    )
    np.testing.assert_array_equal(hac[finite], (z - cloth).astype(np.float32))
    np.testing.assert_array_equal(ground[finite], np.abs(z - cloth) < 0.05)
    assert np.isnan(hac[~finite]).all() and not ground[~finite].any()
