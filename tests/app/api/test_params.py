"""/mode, /params, /params/preset through TestClient."""

from __future__ import annotations

from tests.app.api.conftest import AUTH, poll


def test_mode_switch(client, nav):
    assert client.get("/mode").json()["perception"] == "lidar"
    r = client.put("/mode", json={"perception": "mono"}, headers=AUTH)
    assert r.status_code == 200 and r.json()["perception"] == "mono"
    assert client.get("/mode").json()["perception"] == "mono"
    assert nav.config.perception.mode == "mono"
    r = client.put("/mode", json={"perception": "sonar"}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "perception"
    assert client.put("/mode", json={"perception": "lidar"}).status_code == 401


def test_params_patch_is_live_and_atomic(client, nav):
    p = client.get("/params").json()
    assert p["preset"] == "sim-tuned" and p["values"]["ground.csf.rigidness"] == 6
    v0 = p["version"]
    r = client.patch("/params", json={"ground.csf.rigidness": 2, "runner.planning_hz": 10}, headers=AUTH)
    assert r.status_code == 200
    assert r.json()["values"]["ground.csf.rigidness"] == 2 and r.json()["version"] == v0 + 1
    assert client.get("/params").json()["values"]["runner.planning_hz"] == 10
    # the next mapping cycle uses it (the fake mapper records what it mapped with)
    poll(lambda: nav.latest("map").params["ground.csf.rigidness"] == 2)
    # one bad key: nothing applied, 422 naming it
    r = client.patch("/params", json={"runner.planning_hz": 11, "ground.csf.stiffness": 1}, headers=AUTH)
    assert r.status_code == 422
    assert r.json()["field"] == "ground.csf.stiffness" and "ground.csf.stiffness" in r.json()["detail"]
    assert client.get("/params").json()["values"]["runner.planning_hz"] == 10
    r = client.patch("/params", json={"runner.planning_hz": 0}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "runner.planning_hz"
    r = client.patch("/params", json={"perception.mode": "radar"}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "perception.mode"
    r = client.patch("/params", json=[1, 2], headers=AUTH)
    assert r.status_code == 422
    assert client.patch("/params", json={"ground.csf.rigidness": 3}).status_code == 401


def test_params_schema(client):
    schema = {t["key"]: t for t in client.get("/params/schema").json()}
    assert schema["perception.mode"]["choices"] == ["lidar", "mono"]
    assert schema["safety.cmd_timeout_s"]["le"] == 5.0
    assert schema["runner.planning_hz"]["description"]


def test_presets(client):
    assert {"sim-tuned", "real-params"} <= set(client.get("/params/presets").json())
    client.put("/mode", json={"perception": "mono"}, headers=AUTH)
    r = client.post("/params/preset", json={"name": "real-params"}, headers=AUTH)
    assert r.status_code == 200
    j = r.json()
    assert j["preset"] == "real-params" and j["values"]["ground.csf.cloth_resolution"] == 0.5
    assert j["values"]["perception.mode"] == "mono"  # the operator's toggle survives a preset
    r = client.post("/params/preset", json={"name": "nope"}, headers=AUTH)
    assert r.status_code == 404 and "name" in r.json()["detail"]
    r = client.post("/params/preset", json={}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "name"
    assert client.post("/params/preset", json={"name": "sim-tuned"}).status_code == 401


def test_section_key_is_422_naming_it_and_siblings_keep_their_values(client):
    before = client.get("/params").json()["values"]
    r = client.patch("/params", json={"planning.teb": {"max_vel_x": 4}}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "planning.teb"
    assert client.get("/params").json()["values"] == before


def test_strict_param_values(client):
    for bad in ("2", True):
        r = client.patch("/params", json={"ground.csf.rigidness": bad}, headers=AUTH)
        assert r.status_code == 422 and r.json()["field"] == "ground.csf.rigidness"


def test_schema_shows_exclusive_bounds(client):
    schema = {t["key"]: t for t in client.get("/params/schema").json()}
    assert schema["safety.cmd_timeout_s"]["ge"] == 0.0 and schema["safety.cmd_timeout_s"]["exclusive_min"]
    assert not schema["runner.planning_hz"]["exclusive_min"]
    body = client.get("/openapi.json").json()["paths"]["/params"]["patch"]["requestBody"]
    props = body["content"]["application/json"]["schema"]["properties"]
    assert (
        props["safety.cmd_timeout_s"]["exclusiveMinimum"] == 0.0
        and "minimum" not in props["safety.cmd_timeout_s"]
    )
    assert props["runner.planning_hz"]["minimum"] == 1.0


def test_missing_model_path_is_refused_atomically(client, tmp_path):
    before = client.get("/params").json()["values"]
    r = client.patch(
        "/params",
        json={"perception.mono.model_path": str(tmp_path / "nope"), "runner.planning_hz": 9.0},
        headers=AUTH,
    )
    assert r.status_code == 422 and r.json()["field"] == "perception.mono.model_path"
    assert client.get("/params").json()["values"] == before


def test_map_budget_is_422_naming_both_keys(client):
    r = client.patch(
        "/params",
        json={"mapping.costmap.global_length": 1000.0, "mapping.elevation.resolution": 0.02},
        headers=AUTH,
    )
    assert r.status_code == 422
    fields = {e["field"] for e in r.json()["errors"]}
    assert fields == {"mapping.costmap.global_length", "mapping.elevation.resolution"}
