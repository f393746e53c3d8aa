"""ObstacleGeometry (phantom / obstacle points against the world geometry) and the border width metric."""

from __future__ import annotations

import numpy as np

from app.perf._depth_metrics import border_width_px
from app.perf._phantom_geometry import ObstacleGeometry
from stack.worlds import parse_world


def _world():
    return parse_world(
        {
            "name": "tiny",
            "terrain": {"kind": "flat", "extent": [-20, 20, -20, 20], "height": 0.0},
            "obstacles": [
                {"kind": "box", "id": "b", "x": 5.0, "y": 0.0, "z": 0.5, "size": [1.0, 1.0, 1.0]},
                {
                    "kind": "tree",
                    "id": "t",
                    "x": 0.0,
                    "y": 5.0,
                    "trunk_radius": 0.2,
                    "crown_radius": 2.0,
                    "lowest_branch_z": 2.0,
                    "top_z": 8.0,
                },  # fmt: skip
                {
                    "kind": "rock",
                    "id": "r",
                    "footprint": [[-6, -1], [-4, -1], [-4, 1], [-6, 1]],
                    "height_above_ground": 1.0,
                },  # fmt: skip
            ],
            "grass": [{"id": "g", "x": 0.0, "y": -6.0, "size": [2.0, 2.0], "height": 1.0}],
        }
    )


def test_phantoms_are_elevated_points_in_free_space_of_the_world_geometry():
    geo = ObstacleGeometry(_world())
    pts = np.array(
        [
            [0.0, 0.0, 1.0],  # free space, elevated: phantom
            [5.8, 0.0, 0.6],  # 0.3 m in front of the box face: obstacle point
            [6.2, 0.0, 0.6],  # 0.7 m from it: phantom
            [0.0, 5.0, 4.0],  # inside the crown cone: obstacle
            [0.0, 5.7, 1.0],  # 0.5 m from the trunk surface (r 0.2): phantom (>= 0.5 is free)
            [0.0, 5.4, 1.0],  # 0.2 m from the trunk: obstacle
            [-5.0, 0.0, 1.2],  # just above the rock's top: obstacle
            [-5.0, 0.0, 1.8],  # 0.8 m above it: phantom
            [0.0, -6.0, 0.8],  # inside the grass volume: obstacle
            [0.0, 0.0, 0.2],  # too low: neither
        ]
    )
    ph, ob = geo.classify(pts)
    np.testing.assert_array_equal(ph, [1, 0, 1, 0, 1, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(ob, [0, 1, 0, 1, 0, 1, 1, 0, 1, 0])


def test_border_width_of_a_blurred_step():
    import cv2

    depth = np.full((60, 100), 20.0, np.float32)
    depth[:, 50:] = 5.0
    inv = cv2.GaussianBlur((1.0 / depth).astype(np.float32), (0, 0), 6.0 / 2.563)
    width, n = border_width_px(3.0 * inv + 1.0, depth)
    assert n > 10 and abs(width - 6.0) < 0.3
