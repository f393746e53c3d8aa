"""Live params and mode survive a restart (the same state file); user presets saved and loaded."""

from __future__ import annotations

import json
from contextlib import contextmanager

from fastapi.testclient import TestClient

from app.api import create_app
from app.service import ServiceSettings
from app.service.state import write_atomic
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.api.conftest import AUTH, TOKEN
from tests.app.fakes import fake_stages


@contextmanager
def service(tmp_path, **kw):
    config = load_preset("sim-tuned", world="easy")
    nav = NavStack(config, world="easy", stages=fake_stages(config))
    settings = ServiceSettings(
        token=TOKEN,
        viewer=False,
        state_file=tmp_path / "state" / "state.json",
        presets_dir=tmp_path / "presets",
        **kw,
    )
    with TestClient(create_app(nav, settings), base_url="http://127.0.0.1:8000") as c:
        yield c, nav


def test_params_and_mode_survive_a_restart(tmp_path):
    with service(tmp_path) as (c, _):
        assert c.patch("/params", json={"ground.csf.rigidness": 2}, headers=AUTH).status_code == 200
        assert c.put("/mode", json={"perception": "mono"}, headers=AUTH).status_code == 200
    saved = json.loads((tmp_path / "state" / "state.json").read_text())
    assert saved["mode"] == "mono" and saved["params"]["ground.csf.rigidness"] == 2
    assert [p.name for p in (tmp_path / "state").iterdir()] == ["state.json"]  # no temporary left
    with service(tmp_path) as (c, nav):
        values = c.get("/params").json()["values"]
        assert values["ground.csf.rigidness"] == 2 and values["perception.mode"] == "mono"
        assert c.get("/mode").json()["perception"] == "mono" and nav.mode == "mono"
    with service(tmp_path, restore_state=False) as (c, _):  # serve --fresh
        assert c.get("/params").json()["values"]["ground.csf.rigidness"] == 6


def test_a_damaged_or_outdated_state_file_never_blocks_the_start(tmp_path):
    path = tmp_path / "state" / "state.json"
    write_atomic(path, "{not json")
    with service(tmp_path) as (c, _):
        assert c.get("/params").json()["values"]["ground.csf.rigidness"] == 6
    state = {
        "preset": "sim-tuned",
        "params": {"ground.csf.rigidness": 3, "gone.key": 1, "runner.planning_hz": -1},
    }
    write_atomic(path, json.dumps(state))
    with service(tmp_path) as (c, _):
        values = c.get("/params").json()["values"]
        assert values["ground.csf.rigidness"] == 3 and values["runner.planning_hz"] == 12.0


def test_user_preset_saved_listed_and_loaded(tmp_path):
    with service(tmp_path) as (c, _):
        c.patch("/params", json={"planning.teb.max_vel_x": 0.7}, headers=AUTH)
        r = c.post("/params/preset/save", json={"name": "field-day"}, headers=AUTH)
        assert r.status_code == 201 and r.json()["preset"] == "field-day"
        assert (tmp_path / "presets" / "field-day.yaml").is_file()
        assert "field-day" in c.get("/params/presets").json()
        c.post("/params/preset", json={"name": "real-params"}, headers=AUTH)
        assert c.get("/params").json()["values"]["planning.teb.max_vel_x"] != 0.7
        r = c.post("/params/preset", json={"name": "field-day"}, headers=AUTH)
        assert r.status_code == 200 and r.json()["values"]["planning.teb.max_vel_x"] == 0.7
        for bad in ("../evil", "sim-tuned", "a b", "", "x" * 65):
            r = c.post("/params/preset/save", json={"name": bad}, headers=AUTH)
            assert r.status_code == 422 and r.json()["field"] == "name", bad
        assert c.post("/params/preset/save", json={"name": "x"}).status_code == 401
    assert sorted(p.name for p in (tmp_path / "presets").iterdir()) == ["field-day.yaml"]
