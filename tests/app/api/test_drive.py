"""/drive: arming, the operator's stop and the deadman through TestClient (fake stages, threaded)."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.service import ServiceSettings
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.api.conftest import AUTH, TOKEN, poll
from tests.app.fakes import fake_stages


def _armed_nav(heartbeat_timeout_s: float | None = None) -> NavStack:
    config = load_preset("sim-tuned", world="easy")
    safety = config.safety.model_copy(
        update={"require_arm": True, "heartbeat_timeout_s": heartbeat_timeout_s}
    )
    config = config.model_copy(update={"safety": safety})
    return NavStack(config, world="easy", stages=fake_stages(config))


@pytest.fixture
def armed_client() -> Iterator[TestClient]:
    settings = ServiceSettings(token=TOKEN, viewer=False, port=8000)
    app = create_app(_armed_nav(heartbeat_timeout_s=0.6), settings)
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        yield c


def _status(client: TestClient) -> dict:
    return client.get("/status").json()


def _renew(client: TestClient) -> bool:
    """One heartbeat, as the console sends it; True when the service took it."""
    return client.post("/drive/heartbeat", headers=AUTH).status_code == 204


def test_drive_commands_need_the_token(client):
    for path in ("/drive/arm", "/drive/stop", "/drive/heartbeat"):
        assert client.post(path).status_code == 401
        r = client.post(path, headers={"Authorization": "Bearer nope"})
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    # a session cookie is no command credential either
    client.post("/session", headers=AUTH)
    assert client.cookies and client.post("/drive/stop").status_code == 401
    assert _status(client)["drive"]["armed"] is True  # nothing got through


@pytest.mark.parametrize(("body", "field"), [({"force": True}, "force"), ([1], "body"), ("x", "body")])
def test_arm_refuses_bad_bodies_naming_the_field(client, body, field):
    r = client.post("/drive/arm", json=body, headers=AUTH)
    assert r.status_code == 422
    assert r.json()["field"] == field and field in r.json()["detail"]


def test_the_simulator_starts_armed_and_a_stop_disarms_it(client, nav):
    drive = client.get("/drive").json()
    assert (drive["required"], drive["armed"], drive["heartbeat_timeout_s"]) == (False, True, None)
    client.post("/goals", json={"x": 9.0, "y": 0.0}, headers=AUTH)
    poll(lambda: (s := _status(client))["robot"] and s["robot"]["v"] > 0.5)
    r = client.post("/drive/stop", headers=AUTH)
    assert r.status_code == 200 and r.json() == {"armed": False, "reason": "operator_stop"}
    assert nav.latest("cmd").v == 0.0  # zero at once, before the gate's next tick
    poll(lambda: _status(client)["drive"]["reason"] == "operator_stop")
    time.sleep(0.2)
    s = _status(client)
    assert s["robot"]["v"] == 0.0 and s["command"]["reason"] == "disarmed" and s["goal"]["state"] == "active"
    assert client.post("/drive/arm", headers=AUTH).status_code == 202
    poll(lambda: _status(client)["robot"]["v"] > 0.5)  # arming resumes the goal


def test_arm_moves_stop_zeroes_and_a_lapsed_heartbeat_disarms(armed_client):
    c = armed_client
    drive = c.get("/drive").json()
    assert drive == {
        "required": True,
        "armed": False,
        "reason": "not_armed",
        "heartbeat_age_s": None,
        "heartbeat_timeout_s": 0.6,
    }
    c.post("/goals", json={"x": 9.0, "y": 0.0}, headers=AUTH)
    time.sleep(0.3)
    s = _status(c)
    assert s["robot"]["v"] == 0.0 and s["command"]["reason"] == "disarmed"
    r = c.post("/drive/arm", json={}, headers=AUTH)
    assert r.status_code == 202 and r.json()["armed"] is True
    # a console renews the deadman while the robot speeds up (that can take longer than 0.6 s when loaded)
    poll(lambda: _renew(c) and _status(c)["robot"]["v"] > 0.5)
    # renewed in time, the robot keeps driving past the deadman's timeout
    for _ in range(8):
        assert _renew(c)
        time.sleep(0.1)
    s = _status(c)
    # still moving (v > 0.2: a slow stage on a loaded machine halves the speed, it does not stop the robot)
    assert s["drive"]["armed"] and s["robot"]["v"] > 0.2, (s["drive"], s["robot"], s["command"])
    assert s["drive"]["heartbeat_age_s"] < 0.6
    # the stop needs no body parsing: a body the door would otherwise refuse does not hold it back
    junk = b"x" * (2 << 20)
    r = c.post("/drive/stop", content=junk, headers={**AUTH, "content-type": "text/plain"})
    assert r.status_code == 200
    poll(lambda: (d := _status(c)["drive"])["reason"] == "operator_stop" and not d["armed"])
    assert c.post("/drive/heartbeat", headers=AUTH).status_code == 204
    time.sleep(0.2)
    assert _status(c)["robot"]["v"] == 0.0  # a heartbeat does not re-arm
    c.post("/drive/arm", headers=AUTH)
    poll(lambda: _renew(c) and _status(c)["robot"]["v"] > 0.5)
    # no more heartbeats: the deadman lapses, the robot stops and is disarmed
    s = poll(lambda: (j := _status(c))["drive"]["reason"] == "heartbeat_lapsed" and j, timeout=5.0)
    assert not s["drive"]["armed"] and s["drive"]["heartbeat_age_s"] > 0.6
    poll(lambda: (j := _status(c))["robot"]["v"] == 0.0 and j["command"]["reason"] == "heartbeat_lapsed")
