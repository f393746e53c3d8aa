"""POST /sim/reset opens built-in worlds and world files under the configured folders only."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.service import ServiceSettings
from stack.worlds.loader import WORLDS_DIR
from tests.app.api.conftest import AUTH, TOKEN, poll

SECRET = "secret_line_that_must_not_be_echoed"


@pytest.fixture
def worlds(tmp_path) -> Path:
    folder = tmp_path / "worlds"
    folder.mkdir()
    (folder / "mine.yaml").write_text((WORLDS_DIR / "easy.yaml").read_text())
    (folder / "broken.yaml").write_text(f"{SECRET}: [1, 2\n  {SECRET}: {{\n")
    (folder / "invalid.yaml").write_text(f"name: x\nterrain: {SECRET}\n")
    (folder / "sub").mkdir()
    (folder / "link.yaml").symlink_to(tmp_path / "outside.yaml")
    (tmp_path / "outside.yaml").write_text((WORLDS_DIR / "easy.yaml").read_text())
    return folder


@pytest.fixture
def wclient(nav, worlds):
    settings = ServiceSettings(token=TOKEN, viewer=False, port=8000, worlds_dirs=[worlds])
    with TestClient(create_app(nav, settings), base_url="http://127.0.0.1:8000") as c:
        yield c


def test_a_file_under_the_worlds_folder_loads(wclient, nav, worlds):
    r = wclient.post("/sim/reset", json={"world": "mine.yaml"}, headers=AUTH)
    assert r.status_code == 202, r.text
    source = next(s for s in nav.stages if s.name == "source")
    poll(lambda: source.resets)
    assert source.resets[-1].world.path == worlds / "mine.yaml"
    assert (
        wclient.post("/sim/reset", json={"world": str(worlds / "mine.yaml")}, headers=AUTH).status_code == 202
    )
    assert wclient.post("/sim/reset", json={"world": "medium"}, headers=AUTH).status_code == 202


@pytest.mark.parametrize(
    "world",
    [
        "sub",  # a directory
        "/dev/zero",  # a device file, never read
        "/etc/hostname",  # outside the folders
        "../outside.yaml",  # "..": outside once resolved
        "sub/../../outside.yaml",
        "link.yaml",  # a link pointing outside
        "broken.yaml",  # not YAML: the error must not quote it
        "invalid.yaml",  # not a world: same
        "nope.yaml",
        "atlantis",
    ],
)
def test_other_paths_are_refused_naming_the_world(wclient, nav, world):
    r = wclient.post("/sim/reset", json={"world": world}, headers=AUTH)
    assert r.status_code == 422, r.text
    body = r.json()
    assert repr(world) in body["detail"] and SECRET not in r.text
    assert nav.world_name == "easy"


def test_without_a_folder_only_built_in_worlds(client, worlds):
    r = client.post("/sim/reset", json={"world": str(worlds / "mine.yaml")}, headers=AUTH)
    assert r.status_code == 422 and "worlds folder" in r.json()["detail"]
    if os.path.exists("/dev/zero"):
        assert client.post("/sim/reset", json={"world": "/dev/zero"}, headers=AUTH).status_code == 422
