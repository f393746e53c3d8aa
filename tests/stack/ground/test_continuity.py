"""Continuity pinning (``ground.csf.continuity_slope_deg``): a soft cloth left hanging under the far edge of a
ramp is raised onto the ground that continues the settled ground, and nothing that stands more steeply above
the ground beside it (a rock, a floating branch) is."""

from __future__ import annotations

import numpy as np
import pytest

from stack.ground import CSFConfig
from stack.ground.csf import cloth_simulation_filter
from stack.ground.slope_smoothing import lowest_per_particle, pin_continuous_ground

CREST_X = 8.0  # the ramp starts here and rises to TOP
TOP = 1.5


def _ramp(slope_deg: float, spacing: float = 0.1, ring_every: float | None = None) -> np.ndarray:
    """Flat ground, then a ramp of ``slope_deg`` up to a plateau ``TOP`` high, seen from below: the plateau
    beyond the crest has no points (0.6 m of it shows). ``ring_every``: keep only strips of points across
    the ramp every that many metres (a LiDAR's rings far away)."""
    x = np.arange(0.0, 20.0, spacing)
    y = np.arange(-8.0, 8.0, spacing)
    X, Y = (a.ravel() for a in np.meshgrid(x, y))
    tan = np.tan(np.radians(slope_deg))
    keep = X <= CREST_X + TOP / tan + 0.6
    if ring_every is not None:
        keep &= (X < CREST_X) | (np.mod(X - CREST_X, ring_every) < spacing)
    return np.c_[X, Y, np.clip((X - CREST_X) * tan, 0.0, TOP)][keep]


def _box(cx: float, cy: float, h: float, size: float = 1.0, spacing: float = 0.1) -> np.ndarray:
    """The face towards -x and the top of a ``size`` box ``h`` high (what a sensor at -x sees)."""
    u = np.arange(-size / 2, size / 2, spacing)
    U, Z = np.meshgrid(u, np.arange(0.0, h, spacing))
    face = np.c_[np.full(U.size, cx - size / 2), cy + U.ravel(), Z.ravel()]
    A, B = np.meshgrid(u, u)
    return np.vstack([face, np.c_[cx + A.ravel(), cy + B.ravel(), np.full(A.size, h)]])


def _soft(continuity: float | None) -> CSFConfig:
    return CSFConfig(
        cloth_resolution=0.5, rigidness=1, time_step=0.65, slope_smooth=True, slope_smooth_step=0.15,
        continuity_slope_deg=continuity,
    )  # fmt: skip


@pytest.mark.parametrize(("slope", "rings"), [(20.0, None), (28.0, None), (20.0, 0.9)])
def test_the_far_edge_of_a_ramp_is_ground_and_a_rock_beside_it_stays_an_obstacle(slope, rings):
    ramp = _ramp(slope, ring_every=rings)
    rock = _box(4.0, 3.0, 0.5)
    pts = np.vstack([ramp, rock])
    on_ramp = np.arange(len(pts)) < len(ramp)
    is_rock = ~on_ramp & (pts[:, 2] >= 0.3)
    hanging = cloth_simulation_filter(pts, _soft(None))
    pinned = cloth_simulation_filter(pts, _soft(30.0))
    # without the pinning the soft cloth stays under the crest: ramp points stand a lethal 0.3 m above it
    assert (hanging.height_above_cloth[on_ramp] > 0.3).sum() > 100
    assert (pinned.height_above_cloth[on_ramp] > 0.3).sum() == 0
    assert np.mean(pinned.height_above_cloth[is_rock] > 0.3) >= 0.9


def test_points_floating_above_the_ground_beside_them_are_not_pinned():
    # a low branch 0.5 m above flat ground seen all around it: steeper than 30 deg from the ground beside it
    x, y = np.meshgrid(np.arange(0.0, 10.0, 0.1), np.arange(-5.0, 5.0, 0.1))
    ground = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    branch = ground[(np.abs(ground[:, 0] - 5.0) < 1.0) & (np.abs(ground[:, 1]) < 1.0)] + [0.0, 0.0, 0.5]
    ground = ground[~((np.abs(ground[:, 0] - 5.0) < 1.0) & (np.abs(ground[:, 1]) < 1.0))]
    pts = np.vstack([ground, branch])
    r = cloth_simulation_filter(pts, _soft(30.0))
    assert np.all(r.height_above_cloth[len(ground) :] > 0.3)


def _lowest(z: list[float], x: list[float]) -> np.ndarray:
    """(3, 1, n) lowest points on one row of particles: heights ``z`` at positions ``x`` (y = 0)."""
    z = np.array([z], dtype=float)
    return np.stack([z, np.array([x], dtype=float), np.where(np.isnan(z), np.nan, 0.0)])


def test_a_chain_needs_a_settled_start_and_links_no_steeper_than_the_limit():
    # 0.2 m over 0.5 m = 21.8 deg per link, then 0.5 m over 0.5 m = 45 deg
    lowest = _lowest([0.0, 0.2, 0.4, 0.9], [0.0, 0.5, 1.0, 1.5])
    heights = np.zeros((1, 4))
    movable = np.array([[False, True, True, True]])
    terrain = lowest[0].copy()
    assert pin_continuous_ground(heights, movable, lowest, terrain, 30.0) == 2
    np.testing.assert_array_equal(heights, [[0.0, 0.2, 0.4, 0.0]])
    np.testing.assert_array_equal(movable, [[False, False, False, True]])
    # nothing settled: nothing is pinned
    heights, movable = np.zeros((1, 4)), np.ones((1, 4), bool)
    assert pin_continuous_ground(heights, movable, lowest, terrain, 30.0) == 0
    # the slope is measured between the points, not the particles: 0.3 m over 0.3 m is 45 deg
    lowest = _lowest([0.0, 0.3], [0.1, 0.4])
    heights, movable = np.zeros((1, 2)), np.array([[False, True]])
    assert pin_continuous_ground(heights, movable, lowest, lowest[0].copy(), 30.0) == 0


def test_a_gap_without_points_is_bridged_and_follows_its_raised_neighbour():
    lowest = _lowest([0.0, np.nan, 0.4], [0.0, np.nan, 1.0])
    heights, movable = np.zeros((1, 3)), np.array([[False, True, True]])
    terrain = np.array([[0.0, 0.3, 0.4]])
    assert pin_continuous_ground(heights, movable, lowest, terrain, 30.0) == 2
    np.testing.assert_array_equal(heights, [[0.0, 0.3, 0.4]])


def test_lowest_per_particle_takes_the_lowest_point_nearest_each_particle():
    pts = np.array([[0.1, 0.1, 2.0], [-0.2, 0.2, 1.0], [0.6, 0.0, 5.0], [np.nan, 0.0, -9.0]])
    finite = np.isfinite(pts).all(axis=1)
    z, x, y = lowest_per_particle(pts, finite, (0.0, 0.0), 0.5, (2, 3))
    assert (z[0, 0], x[0, 0], y[0, 0]) == (1.0, -0.2, 0.2) and z[0, 1] == 5.0
    assert np.isnan(z[1]).all() and np.isnan(z[0, 2])
