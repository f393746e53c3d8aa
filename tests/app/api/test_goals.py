"""/goals and /missions through TestClient."""

from __future__ import annotations

import pytest

from tests.app.api.conftest import AUTH, poll


def test_goal_lifecycle_succeeds(client):
    assert client.get("/goals/current").status_code == 404
    r = client.post("/goals", json={"x": 3.0, "y": 0.0}, headers=AUTH)
    assert r.status_code == 202
    gid = r.json()["id"]
    g = client.get("/goals/current").json()
    assert g["id"] == gid and g["state"] == "active" and g["frame"] == "odom"
    done = poll(lambda: (j := client.get("/goals/current").json())["state"] == "succeeded" and j)
    assert done["id"] == gid and done["distance_remaining"] <= done["tolerance"]
    assert done["recoveries"] == 0 and done["reason"] == ""


def test_cancel_stops_the_robot(client, nav):
    client.post("/goals", json={"x": 9.5, "y": 0.0, "frame": "map", "tolerance": 0.5}, headers=AUTH)
    poll(lambda: (s := client.get("/status").json())["robot"] and s["robot"]["v"] > 0.5)
    r = client.delete("/goals/current", headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "canceled"
    poll(lambda: client.get("/status").json()["robot"]["v"] == 0.0)
    g = poll(lambda: (j := client.get("/goals/current").json())["state"] == "canceled" and j)
    assert g["reason"] == "canceled by operator"
    assert nav.latest("cmd").v == 0.0


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"y": 1.0}, "x"),
        ({"x": "far", "y": 1.0}, "x"),
        ({"x": 1.0, "y": 1.0, "frame": "gps"}, "frame"),
        ({"x": 1.0, "y": 1.0, "tolerance": -1}, "tolerance"),
        ({"x": 1.0, "y": 1.0, "speed": 3}, "speed"),
        ({"x": 1e9, "y": 1.0}, "x"),
    ],
)
def test_goal_validation_names_the_field(client, body, field):
    r = client.post("/goals", json=body, headers=AUTH)
    assert r.status_code == 422
    j = r.json()
    assert j["field"] == field and field in j["detail"]


def test_goal_endpoints_need_the_token(client):
    assert client.post("/goals", json={"x": 1.0, "y": 1.0}).status_code == 401
    bad = {"Authorization": "Bearer nope"}
    r = client.post("/goals", json={"x": 1.0, "y": 1.0}, headers=bad)
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert client.delete("/goals/current").status_code == 401
    assert client.delete("/goals/current", headers=AUTH).status_code == 404  # authorised, but no goal


def test_mission_runs_in_order(client):
    r = client.post(
        "/missions", json={"waypoints": [{"x": 1.5, "y": 0.0}, {"x": 1.5, "y": 1.5}]}, headers=AUTH
    )
    assert r.status_code == 202
    mid = r.json()["id"]
    m = client.get(f"/missions/{mid}").json()
    assert m["state"] == "active" and m["waypoints"] == [[1.5, 0.0], [1.5, 1.5]]
    done = poll(
        lambda: (j := client.get(f"/missions/{mid}").json())["state"] == "succeeded" and j, timeout=20
    )
    assert done["index"] == 1 and len(done["goal_ids"]) == 2
    assert client.get("/goals/current").json()["mission_id"] == mid


def test_mission_cancel_and_errors(client):
    mid = client.post("/missions", json={"waypoints": [{"x": 9, "y": 0}], "loop": True}, headers=AUTH).json()[
        "id"
    ]
    assert client.delete(f"/missions/{mid}").status_code == 401
    r = client.delete(f"/missions/{mid}", headers=AUTH)
    assert r.status_code == 200 and r.json()["state"] == "canceled"
    poll(lambda: client.get(f"/missions/{mid}").json()["state"] == "canceled")
    assert client.get("/missions/nope").status_code == 404
    assert "nope" in client.get("/missions/nope").json()["detail"]
    assert client.delete("/missions/nope", headers=AUTH).status_code == 404
    r = client.post("/missions", json={"waypoints": []}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "waypoints"
    r = client.post("/missions", json={"waypoints": [{"x": 1}]}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "waypoints.0.y"
    assert client.post("/missions", json={"waypoints": [{"x": 1, "y": 2}]}).status_code == 401


@pytest.mark.parametrize(
    ("content", "field"),
    [
        ('{"x": NaN, "y": 0}', "x"),
        ('{"x": 0, "y": Infinity}', "y"),
        ('{"x": 500, "y": 500}', "x"),
        ('{"x": 10000, "y": -10000}', "x"),
        ('{"x": false, "y": 0}', "x"),
        ('{"x": "5", "y": 0}', "x"),
        ('{"x": 1, "y": 1, "tolerance": "0.5"}', "tolerance"),
        ('{"x": 1, "y": 1, "frame": 3}', "frame"),
    ],
)
def test_bad_goals_get_422_and_leave_the_goal_endpoints_working(client, content, field):
    headers = {**AUTH, "Content-Type": "application/json"}
    r = client.post("/goals", content=content, headers=headers)
    assert r.status_code == 422, r.text
    j = r.json()
    assert j["field"] == field and j["errors"][0]["field"] == field and field in j["detail"]
    assert client.get("/goals/current").status_code == 404
    assert client.delete("/goals/current", headers=AUTH).status_code == 404


def test_out_of_map_waypoint_gets_422_naming_it(client):
    body = {"waypoints": [{"x": 1.0, "y": 0.0}, {"x": 1.0, "y": 900.0}]}
    r = client.post("/missions", json=body, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "waypoints.1.y"
    r = client.post("/missions", json={"waypoints": [{"x": True, "y": 0.0}]}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "waypoints.0.x"
    assert client.get("/missions").json() == {"missions": []}
