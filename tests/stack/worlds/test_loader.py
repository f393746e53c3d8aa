"""Built-in world files: load, validate, counts from the paper's data, terrain sampling."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from stack.worlds import FlatTerrain, list_worlds, load_world, parse_world

WORLDS = Path(__file__).resolve().parents[3] / "settings" / "worlds"


def test_list_worlds_is_exactly_the_builtin_three():
    assert list_worlds() == ["easy", "hard", "medium"]


def test_easy_counts():
    w = load_world("easy")
    c = w.counts()
    assert (c.get("cube"), c.get("wall"), c.get("tree", 0), c.get("rock", 0), c["grass"]) == (81, 4, 0, 0, 0)
    assert isinstance(w.spec.terrain, FlatTerrain) and w.heights is None
    assert all(o.size == (1.0, 1.0, 1.0) for o in w.spec.obstacles if o.kind == "cube")
    assert all(rp.reliable for rp in w.spec.reference_paths.values())


def test_medium_counts():
    c = load_world("medium").counts()
    assert (c["tree"], c["trees_with_trunk"], c["rock"], c["wall"], c.get("cube", 0)) == (74, 42, 25, 4, 0)


def test_hard_counts_and_heightfield():
    w = load_world("hard")
    c = w.counts()
    assert (c["tree"], c["rock"], c["wall"], c["grass"]) == (43, 32, 4, 17)
    assert w.heights.shape == (166, 225) and w.heights.dtype == np.float32
    assert w.heights.min() == pytest.approx(-1.5, abs=0.01) and w.heights.max() == pytest.approx(
        1.5, abs=0.01
    )
    # 1.35 x 1.35 m or 3.2 x 1.35 m patches, 0.9-2.1 m above the (sloped) local ground.
    assert all(0.8 <= g.height <= 2.6 and min(g.size) == pytest.approx(1.35, abs=0.01) for g in w.spec.grass)
    assert sorted({round(max(g.size), 1) for g in w.spec.grass}) == [1.3, 3.2]


@pytest.mark.parametrize("name", ["easy", "medium", "hard"])
def test_paper_goals_and_start(name):
    w = load_world(name)
    assert (w.spec.start.x, w.spec.start.y, w.spec.start.yaw) == (0.0, 0.0, 0.0)
    goals = {k: (g.x, g.y) for k, g in w.spec.goals.items()}
    assert goals == {"10m": (10.73, -6.22), "20m": (20.48, 13.22), "30m": (30.95, -13.47)}
    assert set(w.spec.reference_paths) == set(goals)


def test_load_by_path_equals_load_by_name():
    assert load_world(WORLDS / "medium.yaml").spec == load_world("medium").spec


def test_ground_height_is_exact_on_the_samples_and_bilinear_between():
    w = load_world("hard")
    t = w.spec.terrain
    ny, nx = w.heights.shape
    i, j = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x = t.origin[0] + j * t.resolution
    y = t.origin[1] + i * t.resolution
    np.testing.assert_array_equal(w.ground_height(x, y), w.heights)
    # Midpoint of a cell = mean of its four corners; clamped outside the grid.
    mid = w.ground_height(t.origin[0] + 10.5 * t.resolution, t.origin[1] + 20.5 * t.resolution)
    assert mid == pytest.approx(w.heights[20:22, 10:12].mean(), abs=1e-6)
    assert w.ground_height(t.origin[0] - 5.0, t.origin[1] - 5.0) == pytest.approx(w.heights[0, 0])


def test_flat_ground_height_and_slope():
    w = parse_world({"name": "f", "terrain": {"kind": "flat", "extent": [0, 1, 0, 1], "height": 0.3}})
    np.testing.assert_array_equal(w.ground_height([0.1, 5.0], [0.2, -3.0]), [0.3, 0.3])
    assert w.ground_slope_deg(0.5, 0.5) == 0.0


def test_ground_slope_of_a_tilted_heightfield(tmp_path):
    ny, nx, res = 5, 6, 0.5
    xs = np.arange(nx) * res
    np.save(tmp_path / "h.npy", np.tile(0.5 * xs, (ny, 1)).astype(np.float32))  # dz/dx = 0.5
    w = parse_world(
        {
            "name": "tilt",
            "terrain": {"kind": "heightfield", "file": "h.npy", "origin": [0, 0], "resolution": res},
        },
        base_dir=tmp_path,
    )
    assert w.extent() == (0.0, 2.5, 0.0, 2.0)
    assert w.ground_slope_deg(1.2, 0.7) == pytest.approx(np.degrees(np.arctan(0.5)), abs=1e-6)
    assert w.ground_height(1.2, 0.7) == pytest.approx(0.6, abs=1e-6)


def test_example_world_and_readme_example_validate():
    ex = load_world(WORLDS / "examples" / "clearing.yaml")
    assert ex.counts() == {
        "cube": 1,
        "box": 1,
        "tree": 1,
        "rock": 1,
        "wall": 1,
        "trees_with_trunk": 1,
        "grass": 1,
    }
    block = re.search(r"```yaml\n(.*?)```", (WORLDS / "README.md").read_text(), re.S).group(1)
    w = parse_world(yaml.safe_load(block))
    assert w.counts()["rock"] == 1 and set(w.spec.goals) == {"far"}
