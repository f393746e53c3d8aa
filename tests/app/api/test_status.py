"""/status, /costmap, /ws/costmap, /sim/reset, /worlds, CORS, docs and the page."""

from __future__ import annotations

import base64
import io
import zlib

import numpy as np
from PIL import Image

from tests.app.api.conftest import AUTH, poll


def test_status_reports_stages_robot_and_inputs(client):
    s = poll(lambda: (j := client.get("/status").json())["stages"]["source"]["hz"] > 0 and j)
    assert set(s["stages"]) == {"source", "mapping", "mission", "local_planner", "command"}
    src = s["stages"]["source"]
    assert src["state"] == "running" and src["latency_ms"] is not None and src["rate_hz"] == 50.0
    assert s["robot"]["x"] == 0.0 and s["mode"] == "lidar" and s["world"] == "easy"
    assert s["inputs"]["state"]["stale"] is False and s["inputs"]["state"]["timeout_s"] == 0.5
    assert s["inputs"]["local_plan"]["stale"] is True  # no goal: no plan
    assert s["command"]["v"] == 0.0 and s["command"]["reason"] == "idle"
    assert s["depth_model"] == "standin"  # no perception stage here: the config's choice


def test_costmap_png_and_raw(client):
    poll(lambda: client.get("/costmap").status_code == 200)
    r = client.get("/costmap", params={"layer": "local", "format": "png"})
    assert r.headers["content-type"] == "image/png"
    assert r.headers["x-costmap-resolution"] == "0.5" and r.headers["x-costmap-origin"] == "-10.0,-7.5"
    img = np.asarray(Image.open(io.BytesIO(r.content)))
    assert img.shape == (30, 40, 4)
    assert (img[29 - 11, 21, :3] == (20, 20, 20)).all()  # lethal block, north-up image
    raw = client.get("/costmap", params={"layer": "global", "format": "raw"}).json()
    data = np.frombuffer(zlib.decompress(base64.b64decode(raw["data"])), np.uint8).reshape(
        raw["height"], raw["width"]
    )
    assert data[11, 21] == 254 and data[0, 0] == 255 and data[5, 5] == 0
    assert raw["resolution"] == 0.5 and raw["origin"] == [-10.0, -7.5] and raw["frame"] == "odom"
    r = client.get("/costmap", params={"layer": "middle"})
    assert r.status_code == 422 and r.json()["field"] == "layer"
    r = client.get("/costmap", params={"format": "jpeg"})
    assert r.status_code == 422 and r.json()["field"] == "format"


def test_costmap_stream(client):
    client.post("/goals", json={"x": 5.0, "y": 0.0}, headers=AUTH)
    with client.websocket_connect("/ws/costmap?rate=20") as ws:
        f1 = ws.receive_json()
        assert f1["type"] == "costmap" and f1["width"] == 40 and f1["height"] == 30
        assert Image.open(io.BytesIO(base64.b64decode(f1["png"]))).size == (40, 30)
        assert f1["robot"] is not None and f1["goal"]["x"] == 5.0
        ws.send_json({"format": "raw", "layer": "global"})
        f = ws.receive_json()
        while f["format"] != "raw":
            f = ws.receive_json()
        assert f["layer"] == "global" and "data" in f
        versions = [ws.receive_json()["version"] for _ in range(6)]
        assert versions == sorted(versions) and versions[-1] > f1["version"]  # newer maps keep coming


def test_sim_reset_and_worlds(client, nav):
    w = client.get("/worlds").json()
    assert {"easy", "medium", "hard"} <= set(w["worlds"]) and w["current"] == "easy"
    r = client.post("/sim/reset", json={"world": "atlantis"}, headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"].startswith("world:")
    r = client.post("/sim/reset", json={"seed": -3}, headers=AUTH)
    assert r.status_code == 422 and r.json()["field"] == "seed"
    assert client.post("/sim/reset", json={"world": "hard"}).status_code == 401
    r = client.post("/sim/reset", json={"world": "hard", "seed": 4}, headers=AUTH)
    assert r.status_code == 202
    source = nav.stages[0]
    poll(lambda: source.resets)
    assert source.resets[0].world.name == "hard" and source.resets[0].seed == 4
    assert client.get("/worlds").json()["current"] == "hard"
    # the preset is reloaded with the hard world's overrides
    assert client.get("/params").json()["values"]["ground.csf.rigidness"] == 1


def test_cors_only_for_the_console_origin(client):
    pre = {"Access-Control-Request-Method": "PATCH", "Access-Control-Request-Headers": "authorization"}
    ok = client.options("/params", headers={"Origin": "http://127.0.0.1:8000", **pre})
    assert ok.headers.get("access-control-allow-origin") == "http://127.0.0.1:8000"
    evil = client.options("/params", headers={"Origin": "http://evil.example", **pre})
    assert "access-control-allow-origin" not in evil.headers


def test_docs_and_page(client):
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    assert {"/goals", "/goals/current", "/missions", "/mode", "/params", "/status", "/costmap"} <= set(
        spec["paths"]
    )
    page = client.get("/")
    assert page.status_code == 200 and "<canvas" in page.text
    assert client.get("/console").json()["ws_path"] == "/ws/costmap"


def test_protected_reads_need_the_token(nav):
    from fastapi.testclient import TestClient

    from app.api import create_app
    from app.service import ServiceSettings
    from tests.app.api.conftest import TOKEN

    settings = ServiceSettings(token=TOKEN, viewer=False, protect_reads=True)
    with TestClient(create_app(nav, settings)) as c:
        assert c.get("/status").status_code == 401
        assert c.get("/params").status_code == 401
        assert c.get("/status", headers=AUTH).status_code == 200
        with c.websocket_connect(f"/ws/costmap?token={TOKEN}") as ws:
            assert poll(lambda: ws.receive_json()["type"] == "costmap")
