from __future__ import annotations

import numpy as np
import pytest

from stack.mapping.cell_stats import cell_stats


def _numpy_cell_stats(xy, h, g, res, k0, start, n, max_h):  # noqa: PLR0917
    """The numpy passes (floor, bounds, bincount, maximum.at) the compiled kernel replaces."""
    j = np.floor(xy[:, 0].astype(np.float64) / res) - k0[0]
    i = np.floor(xy[:, 1].astype(np.float64) / res) - k0[1]
    ok = (j >= 0) & (j < n) & (i >= 0) & (i < n) & np.isfinite(h) & np.isfinite(g)
    if max_h is not None:
        ok &= h <= max_h
    row = (i[ok].astype(np.int64) + start[0]) % n
    col = (j[ok].astype(np.int64) + start[1]) % n
    flat = row * n + col
    hmax = np.full(n * n, -np.inf, dtype=np.float32)
    np.maximum.at(hmax, flat, h[ok])
    counts = np.bincount(flat, minlength=n * n)
    gsum = np.bincount(flat, weights=g[ok], minlength=n * n)
    return int(ok.sum()), counts, hmax, gsum


@pytest.mark.parametrize("max_h", [None, 0.3])
@pytest.mark.parametrize("xy_dtype", [np.float32, np.float64])
def test_cell_stats_equal_the_numpy_passes_bit_for_bit(max_h, xy_dtype):
    rng = np.random.default_rng(7)
    n, res, k0, start = 23, 0.15, (-11, 4), (5, 17)
    pts = rng.uniform(-3.0, 6.0, (4000, 3)).astype(xy_dtype)
    pts[rng.random(len(pts)) < 0.03, 0] = np.nan
    pts[rng.random(len(pts)) < 0.03, 1] = np.inf
    h = rng.normal(0.1, 0.3, len(pts)).astype(np.float32)
    h[:50] = np.float32(0.3)  # on the bound, compared in float32
    h[50:100] = rng.choice(np.array([0.0, -0.0], np.float32), 50)  # ties of signed zeros
    h[rng.random(len(pts)) < 0.02] = np.nan
    g = rng.normal(-0.5, 0.2, len(pts)).astype(np.float32)
    g[rng.random(len(pts)) < 0.02] = np.inf
    xy = pts[:, :2]  # a strided view, as the mapping pipeline passes it
    got = cell_stats(xy, h, g, resolution=res, window_index=k0, start_index=start, n=n, max_height=max_h)
    ref = _numpy_cell_stats(xy, h, g, res, k0, start, n, max_h)
    assert got[0] == ref[0] > 300
    for a, b in zip(got[1:], ref[1:], strict=True):
        assert a.dtype == b.dtype
        assert a.tobytes() == b.tobytes()  # bit for bit, signed zeros included


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_crop_to_window_equals_the_numpy_mask(dtype):
    from stack.mapping.cell_stats import crop_to_window

    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.0, 9.0, (5000, 3)).astype(dtype)
    pts[:40, 0] = dtype(0.3)  # on the lower bound, which is not a float32 number
    pts[rng.random(len(pts)) < 0.02, 0] = np.nan
    pts[rng.random(len(pts)) < 0.02, 2] = np.inf
    origin, length = (0.3, 1.05), 6.15
    x, y = pts[:, 0], pts[:, 1]
    ox, oy = origin
    keep = (x >= ox) & (x < ox + length) & (y >= oy) & (y < oy + length) & np.isfinite(pts[:, 2])
    got = crop_to_window(pts, origin, length)
    assert 1000 < keep.sum() < len(pts)
    assert got.dtype == pts.dtype and np.array_equal(got, pts[keep])
    inside = pts[keep]
    assert crop_to_window(inside, origin, length) is inside
