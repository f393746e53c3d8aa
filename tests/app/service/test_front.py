"""The front process: /status and the costmap stream from snapshots, every other request forwarded."""

from __future__ import annotations

import asyncio
import json
import os
import threading
import time

import httpx
import pytest

from app.service import Service, ServiceSettings, priority
from app.service.front import Snapshots
from stack.config import load_preset
from stack.runtime import NavStack
from tests.app.api.conftest import poll
from tests.app.fakes import fake_stages

TOKEN = "front-token-1234"
BASE_NICE = os.getpriority(os.PRIO_PROCESS, 0) if hasattr(os, "getpriority") else 0
COMPUTE_NICE = min(19, BASE_NICE + 1)  # small: this test process's reniced threads stay so
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _service(**kw) -> Service:
    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config))
    return Service(nav, ServiceSettings(port=0, viewer=False, token=TOKEN, **kw))


def test_snapshot_frame_merges_the_newest_image_and_overlay():
    snaps = Snapshots()
    assert snaps.frame("local", "png") is None
    snaps.apply(("image", "local", "png", 7, b'{"type":"costmap","version":7,"png":"AA=="}'))
    snaps.apply(("overlay", b'{"robot":{"x":1.5},"goal":null}'))
    version, text = snaps.frame("local", "png")
    assert version == 7
    merged = {"type": "costmap", "version": 7, "png": "AA==", "robot": {"x": 1.5}, "goal": None}
    assert json.loads(text) == merged
    snaps.apply(("overlay", b'{"robot":{"x":2.0},"goal":null}'))
    assert json.loads(snaps.frame("local", "png")[1])["robot"]["x"] == 2.0  # overlay fresh, image kept
    assert snaps.frame("global", "raw") is None


@pytest.fixture(scope="module")
def front():
    svc = _service(compute_nice=COMPUTE_NICE)
    svc.start()
    yield svc
    svc.stop()


def test_status_from_the_front_matches_the_stack(front):
    assert front.port != front.backend_port
    s = poll(lambda: (j := httpx.get(f"{front.url}/status").json())["stages"]["source"]["hz"] > 0 and j)
    assert set(s["stages"]) == {"source", "mapping", "mission", "local_planner", "command"}
    assert s["world"] == "easy" and s["mode"] == "lidar"
    t0 = s["t"]
    assert poll(lambda: httpx.get(f"{front.url}/status").json()["t"] > t0)  # snapshots keep coming


@pytest.mark.skipif(not priority.supported(), reason="per-thread priorities need Linux /proc")
def test_stage_threads_run_below_the_api(front):
    def nice(tid: int) -> int:
        return os.getpriority(os.PRIO_PROCESS, tid)

    threads = {t.name: t.native_id for t in threading.enumerate()}
    stages = [tid for name, tid in threads.items() if name.startswith("stage-")]
    assert stages and all(nice(tid) == COMPUTE_NICE for tid in stages)
    assert nice(threads["uvicorn"]) == BASE_NICE and nice(threads["publisher"]) == BASE_NICE
    assert nice(threads["front-requests"]) == BASE_NICE  # where a stop from the front arrives
    assert nice(front._front.pid) == BASE_NICE  # the front process: the operator's port


def test_other_requests_are_forwarded_unchanged(front):
    url = front.url
    assert httpx.patch(f"{url}/params", json={"ground.csf.rigidness": 2}).status_code == 401
    bad = httpx.patch(f"{url}/params", json={"ground.csf.rigidness": 99}, headers=AUTH)
    assert bad.status_code == 422 and bad.json()["field"] == "ground.csf.rigidness"
    ok = httpx.patch(f"{url}/params", json={"ground.csf.rigidness": 2}, headers=AUTH)
    assert ok.status_code == 200
    assert httpx.get(f"{url}/params").json()["values"]["ground.csf.rigidness"] == 2
    r = httpx.get(f"{url}/costmap", params={"layer": "global", "format": "png"})
    assert r.headers["content-type"] == "image/png" and r.headers["x-costmap-resolution"] == "0.5"
    assert httpx.get(f"{url}/").status_code == 200 and "/goals" in httpx.get(f"{url}/openapi.json").text
    # a cross-origin /status goes through the stack's CORS policy
    cors = httpx.get(f"{url}/status", headers={"Origin": "http://evil.example"})
    assert cors.status_code == 200 and "access-control-allow-origin" not in cors.headers


def test_stream_sends_image_and_overlay_and_switches_format(front):
    import websockets

    async def read() -> tuple[dict, dict]:
        ws_url = front.url.replace("http://", "ws://") + "/ws/costmap?rate=20"
        async with websockets.connect(ws_url, max_size=2**24) as ws:
            first = json.loads(await ws.recv())
            await ws.send(json.dumps({"format": "raw", "layer": "global"}))
            for _ in range(100):
                m = json.loads(await ws.recv())
                if m["format"] == "raw":
                    return first, m
            raise AssertionError("no raw frame after switching")

    first, raw = asyncio.run(asyncio.wait_for(read(), 30))
    assert first["type"] == "costmap" and first["format"] == "png" and first["layer"] == "local"
    assert {"png", "robot", "band", "global_path", "goal", "cmd", "mode"} <= set(first)
    assert raw["layer"] == "global" and "data" in raw and raw["width"] == 40 and raw["robot"] is not None


def test_stop_and_heartbeat_go_to_the_stack_over_the_pipe(front):
    nav, url = front.nav, front.url
    assert httpx.post(f"{url}/drive/stop").status_code == 401
    httpx.post(f"{url}/goals", json={"x": 9.0, "y": 0.0}, headers=AUTH)
    poll(lambda: (cmd := nav.latest("cmd")) is not None and cmd.v > 0.5)
    t0 = time.monotonic()
    r = httpx.post(f"{url}/drive/stop", headers=AUTH)
    assert r.status_code == 200 and r.json() == {"armed": False, "reason": "operator_stop"}
    poll(lambda: nav.latest("cmd").v == 0.0 and not nav.drive_status()["armed"], every=0.005)
    assert time.monotonic() - t0 < 1.0
    before = nav.bus["heartbeat"].version
    assert httpx.post(f"{url}/drive/heartbeat", headers=AUTH).status_code == 204
    poll(lambda: nav.bus["heartbeat"].version > before)
    assert httpx.post(f"{url}/drive/arm", headers=AUTH).status_code == 202  # forwarded to the FastAPI app
    poll(lambda: nav.drive_status()["armed"])
    httpx.delete(f"{url}/goals/current", headers=AUTH)


class _Actions:
    def __init__(self) -> None:
        self.calls: list[str] = []

    def stop(self) -> None:
        self.calls.append("stop")

    def heartbeat(self) -> None:
        self.calls.append("heartbeat")


def test_the_publisher_runs_the_fronts_drive_messages_as_they_arrive():
    from multiprocessing import Pipe

    from app.service.publisher import SnapshotPublisher

    here, there = Pipe()
    actions = _Actions()
    pub = SnapshotPublisher(here, None, None, actions, hz=0.2)  # type: ignore[arg-type]
    pub.start()
    try:
        there.send(("drive", "stop"))
        there.send(("drive", "heartbeat"))
        poll(lambda: actions.calls == ["stop", "heartbeat"], timeout=2.0)  # long before the first 5 s round
    finally:
        pub.stop()


def test_protected_reads_and_shutdown_frees_the_port():
    import websockets

    svc = _service(protect_reads=True)
    svc.start()
    try:
        assert httpx.get(f"{svc.url}/status").status_code == 401
        assert httpx.get(f"{svc.url}/status", headers=AUTH).status_code == 200

        async def stream(query: str) -> str:
            ws_url = svc.url.replace("http://", "ws://") + "/ws/costmap" + query
            async with websockets.connect(ws_url, max_size=2**24) as ws:
                return json.loads(await ws.recv())["type"]

        with pytest.raises(websockets.InvalidStatus, match="403"):  # closed before the handshake
            asyncio.run(asyncio.wait_for(stream(""), 20))
        assert asyncio.run(asyncio.wait_for(stream(f"?token={TOKEN}"), 20)) == "costmap"
        front_proc, port = svc._front, svc.port
    finally:
        svc.stop()
    assert front_proc.poll() is not None  # the front process exited
    with httpx.Client() as c, pytest.raises(httpx.ConnectError):
        c.get(f"http://127.0.0.1:{port}/status", timeout=2)
