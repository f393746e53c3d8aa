"""Live: ``offroad-nav serve`` on loopback with the easy world, driven over REST like an operator script.

Goal -> succeeded; LiDAR -> mono -> LiDAR; a CSF rigidness patch shows in /params and in the next mapping
cycle; cancel zeroes the command within 0.5 s (runner clock) and the robot comes to rest; SIGINT exits
cleanly with every stage thread joined and the port freed.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "live-test-token-42"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def poll(fn, timeout: float, every: float = 0.1):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = fn()
        if last:
            return last
        time.sleep(every)
    raise AssertionError(f"condition not met within {timeout} s (last: {last!r})")


@pytest.fixture
def served():
    port = _free_port()
    cmd = [
        sys.executable,
        "-m",
        "app.cli",
        "--log-level",
        "WARNING",
        "serve",
        "--world",
        "easy",
        "--port",
        str(port),
        "--no-viewer",
        "--seed",
        "0",
        "--preset",
        "sim-tuned",
    ]
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        env={**os.environ, "OFFROAD_NAV_TOKEN": TOKEN},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)

    def up():
        try:
            s = client.get("/status").json()
        except httpx.HTTPError:
            assert proc.poll() is None, proc.stdout.read()
            return False
        return s["stages"]["mapping"]["steps"] > 0 and s

    poll(up, timeout=60)
    yield proc, client, port
    client.close()
    if proc.poll() is None:
        proc.kill()
        proc.wait(10)


@pytest.mark.slow
def test_live_console(served):
    proc, client, port = served
    status = lambda: client.get("/status").json()  # noqa: E731

    # a goal, polled until it succeeds
    r = client.post("/goals", json={"x": 5.0, "y": 0.0}, headers=AUTH)
    assert r.status_code == 202
    gid = r.json()["id"]
    goal = poll(lambda: (g := client.get("/goals/current").json())["state"] != "active" and g, timeout=60)
    assert goal["id"] == gid and goal["state"] == "succeeded", goal

    # LiDAR -> mono -> LiDAR, each switch visible in the perception stage
    assert client.put("/mode", json={"perception": "mono"}, headers=AUTH).json()["perception"] == "mono"
    steps = status()["stages"]["perception"]["steps"]
    poll(
        lambda: (p := status()["stages"]["perception"])["mode"] == "mono" and p["steps"] > steps + 1,
        timeout=30,
    )
    assert status()["stages"]["perception"]["state"] == "running"
    client.put("/mode", json={"perception": "lidar"}, headers=AUTH)
    poll(lambda: status()["stages"]["perception"]["mode"] == "lidar", timeout=30)

    # a live CSF patch: in /params at once, then in the next mapping cycle
    r = client.patch("/params", json={"ground.csf.rigidness": 2}, headers=AUTH)
    version = r.json()["version"]
    assert client.get("/params").json()["values"]["ground.csf.rigidness"] == 2
    m = poll(lambda: (s := status()["stages"]["mapping"])["map_config_version"] >= version and s, timeout=30)
    assert m["map_csf"]["ground.csf.rigidness"] == 2

    # cancel stops the robot: a zero command within 0.5 s of runner time, then the robot at rest
    client.post("/goals", json={"x": 25.0, "y": 10.0}, headers=AUTH)
    poll(lambda: (c := status()["command"]) and c["v"] > 0.2, timeout=60)
    t_cancel = status()["t"]
    assert client.delete("/goals/current", headers=AUTH).json()["state"] == "canceled"
    cmd = poll(lambda: (c := status()["command"])["reason"] == "canceled" and c, timeout=10, every=0.02)
    assert cmd["v"] == 0.0 and cmd["t"] - t_cancel <= 0.5
    poll(lambda: abs(status()["robot"]["v"]) < 1e-6, timeout=20)
    assert client.get("/goals/current").json()["state"] == "canceled"

    # clean shutdown on SIGINT: exit 0, threads joined, port free
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert "all stage threads joined" in out
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
