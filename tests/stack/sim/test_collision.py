"""Footprint collision: the collider set's cached edge normals give the plain separating-axis answers."""

from __future__ import annotations

import numpy as np

from stack.sim.collision import ColliderSet, polygons_overlap, rectangle_circle_overlap


def _reference_first_overlap(colliders: ColliderSet, pose: tuple[float, float, float], half, z_range):
    """The overlap test with every polygon's axes recomputed, collider by collider."""
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    rect = np.array([[-half[0], -half[1]], [half[0], -half[1]], [half[0], half[1]], [-half[0], half[1]]])
    rect = rect @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    for k, poly in enumerate(colliders.polygons):
        if colliders.zmax[k] <= z_range[0] or colliders.zmin[k] >= z_range[1]:
            continue
        if poly is None:
            centre = np.array([x, y])
            hit = rectangle_circle_overlap(centre, yaw, half, colliders.centres[k], colliders.radius[k])
        else:
            hit = polygons_overlap(rect, poly)
        if hit:
            return colliders.ids[k]
    return None


def test_first_overlap_matches_the_uncached_separating_axis_test(world_factory) -> None:
    obstacles = [
        {"kind": "cube", "id": "box", "x": 2.0, "y": 0.0, "z": 0.5, "size": [1.0, 2.0, 1.0], "yaw": 0.4},
        {"kind": "wall", "id": "wall", "x": -3.0, "y": 2.0, "z": 1.0, "size": [4.0, 0.3, 2.0], "yaw": -0.2},
        {
            "kind": "rock",
            "id": "rock",
            "footprint": [[0.0, -4.0], [1.5, -4.5], [2.0, -3.0], [0.5, -2.5]],
            "height_above_ground": 0.8,
        },
        {
            "kind": "tree",
            "id": "tree",
            "x": -1.0,
            "y": -2.0,
            "trunk_radius": 0.25,
            "crown_radius": 1.0,
            "lowest_branch_z": 1.5,
            "top_z": 5.0,
        },
    ]
    colliders = ColliderSet(world_factory(obstacles))
    assert colliders.axes[colliders.ids.index("tree")] is None
    rng = np.random.default_rng(2)
    half, z_range = (0.95, 0.6), (0.02, 0.8)
    seen = set()
    poses = np.c_[rng.uniform(-6, 5, 3000), rng.uniform(-6, 4, 3000), rng.uniform(-4, 4, 3000)]
    for x, y, yaw in poses.tolist():
        got = colliders.first_overlap(x, y, yaw, half, z_range)
        assert got == _reference_first_overlap(colliders, (x, y, yaw), half, z_range)
        seen.add(got)
    assert seen == {None, "box", "wall", "rock", "tree"}
