"""Occupancy rasterization of footprints: known boxes, circles, polygons, margins, slopes, real worlds."""

from __future__ import annotations

import numpy as np
import pytest

from stack.worlds import collider_footprints, load_world, parse_world, rasterize_colliders

EXTENT = (0.0, 5.0, 0.0, 3.0)


def _world(obstacles=(), grass=(), terrain=None, **kw):
    terrain = terrain or {"kind": "flat", "extent": list(EXTENT)}
    return parse_world(
        {"name": "t", "terrain": terrain, "obstacles": list(obstacles), "grass": list(grass)}, **kw
    )


def _box(x, y, yaw, sx, sy, *, kind="box", oid="b"):
    return {"kind": kind, "id": oid, "x": x, "y": y, "z": 0.5, "yaw": yaw, "size": [sx, sy, 1.0]}


def _centres(grid):
    ny, nx = grid.shape
    return np.meshgrid(
        grid.origin[0] + (np.arange(nx) + 0.5) * grid.resolution,
        grid.origin[1] + (np.arange(ny) + 0.5) * grid.resolution,
    )


def test_axis_aligned_box_center_and_any_coverage():
    w = _world([_box(2.02, 1.03, 0.0, 1.0, 0.6)])  # x in [1.52, 2.52], y in [0.73, 1.33]
    center = rasterize_colliders(w, 0.1, coverage="center")
    anyc = rasterize_colliders(w, 0.1)
    assert center.shape == (30, 50) and center.origin == (0.0, 0.0)
    rows, cols = np.nonzero(center.occupied)
    assert (rows.min(), rows.max(), cols.min(), cols.max(), center.occupied.sum()) == (7, 12, 15, 24, 60)
    rows, cols = np.nonzero(anyc.occupied)
    assert (rows.min(), rows.max(), cols.min(), cols.max(), anyc.occupied.sum()) == (7, 13, 15, 25, 77)


def test_rotated_box_matches_an_independent_test():
    yaw, hx, hy = 0.7, 0.9, 0.35
    w = _world([_box(2.5, 1.5, yaw, 2 * hx, 2 * hy)])
    grid = rasterize_colliders(w, 0.05, coverage="center")
    gx, gy = _centres(grid)
    u = np.cos(yaw) * (gx - 2.5) + np.sin(yaw) * (gy - 1.5)
    v = -np.sin(yaw) * (gx - 2.5) + np.cos(yaw) * (gy - 1.5)
    np.testing.assert_array_equal(grid.occupied, (np.abs(u) <= hx) & (np.abs(v) <= hy))
    # With a margin: every cell centre within 0.3 m of the box.
    grown = rasterize_colliders(w, 0.05, coverage="center", margin=0.3)
    d = np.hypot(np.maximum(np.abs(u) - hx, 0), np.maximum(np.abs(v) - hy, 0))
    np.testing.assert_array_equal(grown.occupied, d <= 0.3)
    # "any" covers "center" and only adds cells that touch the box (within half a cell diagonal of it).
    anyc = rasterize_colliders(w, 0.05)
    assert np.all(anyc.occupied >= grid.occupied)
    assert np.all(d[anyc.occupied] <= 0.05 * np.sqrt(0.5) + 1e-9)
    assert np.all(anyc.occupied[d <= 0.025])


def test_thin_trunk_is_never_lost_between_cell_centres():
    tree = {
        "kind": "tree",
        "id": "t",
        "x": 1.0,
        "y": 1.0,
        "trunk_radius": 0.06,
        "crown_radius": 2.0,
        "lowest_branch_z": 0.4,
        "top_z": 8.0,
    }
    w = _world([tree])
    assert not rasterize_colliders(w, 0.2, coverage="center").occupied.any()
    grid = rasterize_colliders(w, 0.2)
    assert sorted(zip(*np.nonzero(grid.occupied), strict=True)) == [(4, 4), (4, 5), (5, 4), (5, 5)]
    # A tree without its trunk collider is no obstacle; its crown is only marked on request.
    w2 = _world([{**tree, "trunk_collider": False}])
    assert not rasterize_colliders(w2, 0.2).occupied.any()
    crown = rasterize_colliders(w2, 0.1, include=("crown",), coverage="center")
    gx, gy = _centres(crown)
    np.testing.assert_array_equal(crown.occupied, np.hypot(gx - 1.0, gy - 1.0) <= 2.0)


def test_circle_with_margin():
    tree = {
        "kind": "tree",
        "id": "t",
        "x": 2.03,
        "y": 1.52,
        "trunk_radius": 0.5,
        "crown_radius": 2.0,
        "lowest_branch_z": 0.4,
        "top_z": 8.0,
    }
    grid = rasterize_colliders(_world([tree]), 0.1, coverage="center", margin=0.2)
    gx, gy = _centres(grid)
    np.testing.assert_array_equal(grid.occupied, np.hypot(gx - 2.03, gy - 1.52) <= 0.7)


def test_rock_polygon_in_any_vertex_order():
    rock = {"kind": "rock", "id": "r", "footprint": [[1, 1], [1, 2.6], [3.2, 1]], "height_above_ground": 1.0}
    grid = rasterize_colliders(_world([rock]), 0.1, coverage="center")
    gx, gy = _centres(grid)
    inside = (gx >= 1) & (gy >= 1) & (1.6 * (gx - 1) + 2.2 * (gy - 1) <= 1.6 * 2.2)
    np.testing.assert_array_equal(grid.occupied, inside)


def test_include_selects_kinds_and_grass_is_not_solid():
    grass = {"id": "g", "x": 4.0, "y": 1.5, "size": [1.0, 1.0], "height": 1.5}
    w = _world(
        [_box(1.0, 1.5, 0.0, 0.5, 0.5, kind="cube", oid="c"), _box(2.5, 1.5, 0.0, 0.5, 0.5, kind="wall")],
        grass=[grass],
    )
    solid = rasterize_colliders(w, 0.1)
    assert solid.is_occupied([[1.0, 1.5], [2.5, 1.5], [4.0, 1.5]]).tolist() == [True, True, False]
    only_cubes = rasterize_colliders(w, 0.1, include=("cube",))
    assert only_cubes.is_occupied([[1.0, 1.5], [2.5, 1.5]]).tolist() == [True, False]
    g = rasterize_colliders(w, 0.1, include=("grass",))
    assert g.is_occupied([[1.0, 1.5], [4.0, 1.5], [-10, 0]]).tolist() == [False, True, False]


def test_extent_and_slope_limit(tmp_path):
    # Flat for x < 2, then a 30 degree ramp.
    res = 0.25
    xs = np.arange(17) * res
    h = np.where(xs < 2.0, 0.0, (xs - 2.0) * np.tan(np.radians(30)))
    np.save(tmp_path / "h.npy", np.tile(h, (9, 1)).astype(np.float32))
    terrain = {"kind": "heightfield", "file": "h.npy", "origin": [0, 0], "resolution": res}
    w = _world(terrain=terrain, base_dir=tmp_path)
    grid = rasterize_colliders(w, 0.1, max_slope_deg=20.0)
    assert grid.shape == (20, 40)
    gx, _ = _centres(grid)
    assert not grid.occupied[gx < 1.8].any() and grid.occupied[gx > 2.2].all()
    assert not rasterize_colliders(w, 0.1, max_slope_deg=35.0).occupied.any()
    sub = rasterize_colliders(w, 0.5, extent=(-1.0, 1.0, 0.0, 1.0))
    assert sub.shape == (2, 4) and sub.origin == (-1.0, 0.0)


@pytest.mark.parametrize(("name", "n_colliders"), [("easy", 85), ("medium", 71), ("hard", 79)])
def test_builtin_worlds(name, n_colliders):
    w = load_world(name)
    fps = collider_footprints(w)
    assert len(fps) == n_colliders and len(w.colliders()) == n_colliders
    grid = rasterize_colliders(w, 0.1)
    centroids = np.array([poly.mean(axis=0) for _, poly in fps])
    assert grid.is_occupied(centroids).all()
    free = [(w.spec.start.x, w.spec.start.y)] + [(g.x, g.y) for g in w.spec.goals.values()]
    assert not grid.is_occupied(np.array(free)).any()
