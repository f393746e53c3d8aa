"""Bad world files fail with a WorldFileError that names the file and the field."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from stack.worlds import WorldFileError, load_world, parse_world

WORLDS = Path(__file__).resolve().parents[3] / "settings" / "worlds"


@pytest.fixture(scope="module")
def easy() -> dict:
    return yaml.safe_load((WORLDS / "easy.yaml").read_text())


def _error(data: dict, **kw) -> str:
    with pytest.raises(WorldFileError) as exc:
        parse_world(data, **kw)
    return str(exc.value)


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d["obstacles"][3].__setitem__("size", [1.0, -1.0, 1.0]), "obstacles.3.size (id 'cube_"),
        (lambda d: d["obstacles"][3].__setitem__("x", "far"), "obstacles.3.x"),
        (lambda d: d["obstacles"][3].pop("z"), "obstacles.3.z"),
        (lambda d: d["obstacles"][5].__setitem__("kind", "blob"), "obstacles.5.kind"),
        (lambda d: d["obstacles"][5].pop("kind"), "obstacles.5.kind"),
        (lambda d: d["obstacles"][0].__setitem__("colour", "red"), "obstacles.0.colour"),
        (lambda d: d.pop("terrain"), "terrain: Field required"),
        (lambda d: d["terrain"].__setitem__("extent", [5, 0, 0, 1]), "terrain.extent"),
        (lambda d: d["goals"]["10m"].pop("y"), "goals.10m.y"),
        (lambda d: d["reference_paths"]["10m"].__setitem__("points", [[0, 0]]), "reference_paths.10m.points"),
        (lambda d: d["obstacles"][1].__setitem__("id", d["obstacles"][0]["id"]), "duplicate ids"),
    ],
)
def test_bad_field_is_named(easy, mutate, expected):
    data = copy.deepcopy(easy)
    mutate(data)
    msg = _error(data, path=Path("bad.yaml"))
    assert msg.startswith("bad.yaml: invalid world file")
    assert expected in msg


def test_bad_tree_and_rock_fields_are_named():
    base = {"name": "t", "terrain": {"kind": "flat", "extent": [0, 10, 0, 10]}}
    tree = {"kind": "tree", "id": "t1", "x": 1, "y": 1, "trunk_radius": 0.1, "crown_radius": 2.0}
    msg = _error({**base, "obstacles": [{**tree, "lowest_branch_z": 5.0, "top_z": 4.0}]})
    assert "obstacles.0 (id 't1')" in msg and "top_z must be above lowest_branch_z" in msg
    rock = {"kind": "rock", "id": "r1", "footprint": [[0, 0], [1, 0]], "height_above_ground": 1.0}
    assert "obstacles.0.footprint (id 'r1')" in _error({**base, "obstacles": [rock]})
    rock["footprint"].append([1, 1])
    rock["height_above_ground"] = -1.0
    assert "obstacles.0.height_above_ground" in _error({**base, "obstacles": [rock]})


def test_unreadable_heightfield(tmp_path):
    (tmp_path / "h.npy").write_bytes(b"this is not numpy")
    data = {
        "name": "h",
        "terrain": {"kind": "heightfield", "file": "h.npy", "origin": [0, 0], "resolution": 0.25},
    }
    assert "terrain.file: cannot read heightfield" in _error(data, base_dir=tmp_path)
    assert "terrain.file: cannot read heightfield" in _error(
        {**data, "terrain": {**data["terrain"], "file": "no.npy"}}
    )
    data["terrain"]["resolution"] = 0
    assert "terrain.resolution" in _error(data)


def test_missing_file_bad_yaml_and_unknown_name(tmp_path):
    with pytest.raises(WorldFileError, match="no such world file"):
        load_world(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(WorldFileError, match="not valid YAML"):
        load_world(bad)
    bad.write_text("- a list\n")
    with pytest.raises(WorldFileError, match="mapping at the top level"):
        load_world(bad)
    with pytest.raises(WorldFileError, match="built-in worlds are"):
        load_world("no_such_world")
