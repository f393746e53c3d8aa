"""Scene: labels and obstacle indices of hits, rock and crown geometry, and the paper worlds' scenes."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core import SemanticClass
from stack.sim import Scene
from stack.sim.meshes import rock_mesh
from stack.worlds import load_world


def test_cast_reports_labels_and_obstacle_indices(world_factory) -> None:
    tree = {
        "kind": "tree",
        "id": "fir",
        "x": 0.0,
        "y": 5.0,
        "trunk_radius": 0.2,
        "crown_radius": 1.5,
        "lowest_branch_z": 1.0,
        "top_z": 5.0,
    }
    cube = {"kind": "cube", "id": "c", "x": 5.0, "y": 0.0, "z": 0.5, "size": [1.0, 1.0, 1.0]}
    scene = Scene(world_factory([tree, cube]))
    origins = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.5], [0.0, 0.0, 2.0], [0.0, 0.0, 0.5], [0.0, 0.0, 0.5]])
    dirs = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 1.0, 0], [0, 0, -1.0], [0, 0, 1.0]])
    hits = scene.cast(origins, dirs, 100.0)
    assert hits.label.tolist() == [
        SemanticClass.CUBE,
        SemanticClass.TRUNK,
        SemanticClass.CROWN,
        SemanticClass.TERRAIN,
        SemanticClass.NONE,
    ]
    assert hits.obstacle_index.tolist() == [1, 0, 0, -1, -1]
    np.testing.assert_allclose(hits.distance[:2], [4.5, 4.8], atol=1e-4)
    # crown: a cone of base radius 1.5 at z = 1 and apex at z = 5 -> radius 1.125 at z = 2
    assert hits.distance[2] == pytest.approx(5.0 - 1.125, abs=0.02)
    assert hits.distance[3] == pytest.approx(0.5, abs=1e-5) and np.isinf(hits.distance[4])
    far = scene.cast(origins[:1], dirs[:1], 3.0)  # beyond max_range: no hit
    assert np.isinf(far.distance[0]) and far.label[0] == SemanticClass.NONE


def test_rock_mesh_contains_the_footprint_exactly_at_ground_level() -> None:
    footprint = np.array([[0.0, 0.0], [2.0, -0.5], [3.0, 1.0], [1.0, 2.0]])
    v, f = rock_mesh("r", footprint, 0.2, 1.0)
    at_ground = v[np.isclose(v[:, 2], 0.2)]
    np.testing.assert_allclose(at_ground[:, :2], footprint)
    assert v[:, 2].max() == pytest.approx(1.2) and v[:, 2].min() == pytest.approx(-0.1)
    # closed: every edge is shared by exactly two triangles
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)


@pytest.mark.parametrize("name", ["easy", "medium", "hard"])
def test_paper_world_scenes_label_every_class(name: str) -> None:
    world = load_world(name)
    scene = Scene(world)
    present = set(np.unique(scene.tri_label[:-1]).tolist())
    expected = {"easy": {1, 2, 3}, "medium": {1, 3, 4, 5, 6}, "hard": {1, 3, 4, 5, 6}}[name]
    assert present == expected
    assert scene.grass.count == world.counts()["grass"]
    assert np.all(np.isfinite(scene.tri_normal)) and scene.build_seconds < 30.0
