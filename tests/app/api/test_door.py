"""The door of the in-process app (the front process wraps its app in the same layers): the token before
the body, the body limit, the WebSocket Origin check, the stream's clamped rate and subscriber bound,
protected reads and what the OpenAPI document says about them."""

from __future__ import annotations

import asyncio
import time

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.api import create_app
from app.service import ServiceSettings
from tests.app.api.conftest import AUTH, TOKEN, poll

MiB = 1 << 20


def _asgi_post(
    app, path: str, headers: list[tuple[bytes, bytes]], chunks: int, chunk: bytes
) -> tuple[int, int]:
    """POST ``chunks`` x ``chunk`` straight into the ASGI app; (status, body bytes the app pulled)."""
    pulled = 0
    sent = iter(range(chunks))
    status: list[int] = []

    async def receive() -> dict:
        nonlocal pulled
        i = next(sent, None)
        if i is None:
            return {"type": "http.disconnect"}
        pulled += len(chunk)
        return {"type": "http.request", "body": chunk, "more_body": i < chunks - 1}

    async def send(msg: dict) -> None:
        if msg["type"] == "http.response.start":
            status.append(msg["status"])

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "query_string": b"",
        "root_path": "",
        "headers": [(b"host", b"127.0.0.1:8000"), (b"content-type", b"application/json"), *headers],
        "client": ("127.0.0.1", 5000),
        "server": ("127.0.0.1", 8000),
    }
    asyncio.run(app(scope, receive, send))
    return status[0], pulled


def test_a_command_without_the_token_is_refused_before_its_body_is_read(nav):
    app = create_app(nav, ServiceSettings(token=TOKEN, viewer=False), manage_stack=False)
    status, pulled = _asgi_post(app, "/goals", [], chunks=8, chunk=b" " * MiB)
    assert status == 401 and pulled == 0


def test_a_body_over_the_limit_is_refused_while_it_streams(nav):
    app = create_app(nav, ServiceSettings(token=TOKEN, viewer=False), manage_stack=False)
    auth = [(b"authorization", f"Bearer {TOKEN}".encode())]
    status, pulled = _asgi_post(app, "/goals", auth, chunks=64, chunk=b" " * (256 << 10))  # chunked, 16 MiB
    assert status == 413 and pulled <= MiB + (256 << 10)


def test_a_declared_length_over_the_limit_is_refused_unread(client):
    r = client.post(
        "/goals", content=b"{}" + b" " * (2 * MiB), headers={**AUTH, "Content-Type": "application/json"}
    )
    assert r.status_code == 413 and "body" in r.json()["detail"]
    small = ServiceSettings(token=TOKEN, viewer=False, max_body_bytes=4096)
    assert small.max_body_bytes == 4096  # configurable; the CLI's --max-body


@pytest.mark.parametrize("rate", ["nan", "inf", "-3", "1e308", "x"])
def test_stream_rate_is_clamped_and_nan_safe(client, rate):
    with client.websocket_connect(f"/ws/costmap?rate={rate}") as ws:
        ws.receive_json()
        t0 = time.monotonic()
        n = 0
        while time.monotonic() - t0 < 0.5:
            ws.receive_json()
            n += 1
    # nan / inf / -3 / x fall back to ws_hz (10 Hz), 1e308 clamps to 30 Hz: never unthrottled
    assert n <= 0.5 * 30 + 3


def test_websocket_from_another_origin_is_refused(client):
    with (
        pytest.raises(WebSocketDisconnect) as err,
        client.websocket_connect("/ws/costmap", headers={"Origin": "http://evil.example"}) as ws,
    ):
        ws.receive_json()
    assert err.value.code == 1008
    with client.websocket_connect("/ws/costmap", headers={"Origin": "http://127.0.0.1:8000"}) as ws:
        assert ws.receive_json()["type"] == "costmap"  # same origin as the Host header


def test_streams_per_client_are_bounded(nav):
    settings = ServiceSettings(token=TOKEN, viewer=False, max_streams_per_client=2)
    with TestClient(create_app(nav, settings)) as c:
        with c.websocket_connect("/ws/costmap") as a, c.websocket_connect("/ws/costmap") as b:
            a.receive_json(), b.receive_json()
            with pytest.raises(WebSocketDisconnect) as err, c.websocket_connect("/ws/costmap") as third:
                third.receive_json()
            assert err.value.code == 1013
        with c.websocket_connect("/ws/costmap") as again:  # released when a stream ends
            assert again.receive_json()["type"] == "costmap"


def test_reads_are_protected_by_default_beyond_loopback():
    assert ServiceSettings(host="127.0.0.1").protect_reads is False
    assert ServiceSettings(host="localhost").protect_reads is False
    assert ServiceSettings(host="0.0.0.0").protect_reads is True
    assert ServiceSettings(host="192.168.1.20").protect_reads is True
    assert ServiceSettings(host="0.0.0.0", protect_reads=False).protect_reads is False  # --open-reads
    assert ServiceSettings(host="127.0.0.1", protect_reads=True).protect_reads is True  # --protect-reads


def _security(spec: dict, path: str, method: str) -> bool:
    return bool(spec["paths"][path][method].get("security"))


def test_openapi_says_which_operations_need_the_token(nav):
    for protect in (False, True):
        settings = ServiceSettings(token=TOKEN, viewer=False, protect_reads=protect)
        with TestClient(create_app(nav, settings)) as c:
            spec = c.get("/openapi.json", headers=AUTH).json()
            assert _security(spec, "/goals", "post") and _security(spec, "/params", "patch")
            assert _security(spec, "/goals/current", "delete")
            for path in ("/status", "/params", "/costmap", "/goals/current", "/worlds"):
                assert _security(spec, path, "get") is protect
            # what the spec says is what the door does
            assert c.get("/params").status_code == (401 if protect else 200)
            assert c.get("/docs").status_code == 200 and c.get("/").status_code == 200


def test_session_cookie_opens_reads_and_the_view_but_never_commands(nav):
    settings = ServiceSettings(token=TOKEN, viewer=False, host="0.0.0.0")  # reads protected
    with TestClient(create_app(nav, settings), base_url="http://127.0.0.1:8000") as c:
        assert c.get("/status").status_code == 401
        assert c.post("/session").status_code == 401
        r = c.post("/session", headers=AUTH)
        assert r.status_code == 204 and "HttpOnly" in r.headers["set-cookie"]
        assert "SameSite=Strict" in r.headers["set-cookie"] and TOKEN not in r.headers["set-cookie"]
        assert c.get("/status").status_code == 200  # the cookie now rides along
        assert c.post("/goals", json={"x": 1.0, "y": 0.0}).status_code == 401  # commands need the header
        with pytest.raises(WebSocketDisconnect), c.websocket_connect("/ws/costmap") as ws:
            ws.receive_json()
        cookie = {"Cookie": r.headers["set-cookie"].split(";")[0]}  # the browser sends it on the upgrade
        with c.websocket_connect("/ws/costmap", headers=cookie) as ws:
            assert poll(lambda: ws.receive_json()["type"] == "costmap")


def test_status_carries_the_plain_http_warning(nav):
    settings = ServiceSettings(token=TOKEN, viewer=False, host="0.0.0.0")
    with TestClient(create_app(nav, settings)) as c:
        service = c.get("/status", headers=AUTH).json()["service"]
        assert service["tls"] is False and "plain HTTP" in service["warning"]
    with TestClient(create_app(nav, ServiceSettings(token=TOKEN, viewer=False))) as c:
        assert c.get("/status").json()["service"]["warning"] is None  # loopback
