"""The live service under CPU pressure: ``offroad-nav serve`` (threaded stages, the simulator in real time,
the front process) drives the easy world's 10 m goal with one busy process per core beside it, then again
without them after a simulation reset. Under load the stack degrades instead of failing: the goal is
reached, never aborted (a "no path" on a map that fell behind is a wait), within twice the unloaded time.

The service runs as the README advises for a computer shared with other normal-priority work (compute
threads at nice 0). "Unloaded time" is measured in the same test on the same machine and service, so a
slow CI machine moves both runs; the loaded run goes first (cold caches, the harder case) and the unloaded
one after a reset.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time

import httpx
import pytest

from stack.worlds import load_world
from tests.app.test_live import AUTH, ROOT, TOKEN, _free_port, poll

log = logging.getLogger(__name__)

#: The busy processes end on their own after this many seconds, whatever happens to the test.
BUSY_LIMIT_S = 150.0
#: Wall seconds a drive may take before the test gives up on it (the goal takes about 10 s unloaded).
DRIVE_LIMIT_S = 90.0
BUSY_LOOP = "import time\nend = time.monotonic() + {limit}\nwhile time.monotonic() < end:\n    pass\n"


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _drive(client: httpx.Client, x: float, y: float) -> tuple[dict, list[dict]]:
    """Send the goal, poll ``/status`` until it is no longer active; the final goal and the polled
    status samples (health, stage rates, command)."""
    r = client.post("/goals", json={"x": x, "y": y, "frame": "map"}, headers=AUTH)
    assert r.status_code == 202, r.text
    gid = r.json()["id"]
    samples: list[dict] = []
    deadline = time.monotonic() + DRIVE_LIMIT_S
    while time.monotonic() < deadline:
        s = client.get("/status").json()
        samples.append(s)
        goal = s["goal"]
        if goal is not None and goal["id"] == gid and goal["state"] != "active":
            return goal, samples
        time.sleep(0.25)
    last = samples[-1]["goal"]
    raise AssertionError(f"goal still active after {DRIVE_LIMIT_S} s: {last}; {_summary(samples)}")


def _rates(samples: list[dict]) -> dict[str, tuple[float, float]]:
    """Per stage: the median achieved step rate over the drive and the expected rate (Hz)."""
    out = {}
    for name in samples[-1]["stages"]:
        got = sorted(
            s["stages"][name]["achieved_hz"] for s in samples if s["stages"][name]["achieved_hz"] is not None
        )
        want = [s["stages"][name]["expected_hz"] for s in samples if s["stages"][name]["expected_hz"]]
        if got:
            out[name] = (got[len(got) // 2], want[-1])
    return out


def _summary(samples: list[dict]) -> str:
    """The achieved / expected stage rates, the stages behind and the command reasons seen while driving."""
    rates = _rates(samples)
    behind = sorted({n for s in samples for n in s["health"]["behind"]})
    reasons = sorted({s["command"]["reason"] for s in samples if s["command"] and s["command"]["reason"]})
    hz = {n: f"{a:.1f}/{e:.1f}" for n, (a, e) in rates.items()}
    return f"achieved/expected Hz {hz}; behind {behind}; command reasons {reasons}"


def _wait_at_start(client: httpx.Client, start: tuple[float, float]) -> None:
    """After a reset: the robot back at the start, at rest, and a few maps built there."""

    def ready():
        s = client.get("/status").json()
        r = s["robot"]
        return r is not None and abs(r["x"] - start[0]) + abs(r["y"] - start[1]) < 0.5 and s

    steps = poll(ready, timeout=30)["stages"]["mapping"]["steps"]
    poll(lambda: client.get("/status").json()["stages"]["mapping"]["steps"] > steps + 5, timeout=30)


@pytest.mark.slow
@pytest.mark.pressure
def test_goal_reached_under_cpu_pressure(tmp_path):
    world = load_world("easy")
    goal = world.spec.goals["10m"]
    port = _free_port()
    cmd = [sys.executable, "-m", "app.cli", "--log-level", "WARNING", "serve", "--world", "easy"]
    cmd += ["--port", str(port), "--no-viewer", "--seed", "0", "--preset", "sim-tuned"]
    cmd += ["--state-file", str(tmp_path / "state.json")]
    # The compute threads at serve's default nice 10 yield to every normal-priority process by design
    # (about a tenth of a core beside each busy one): a computer shared with other work runs them at 0.
    env = {**os.environ, "OFFROAD_NAV_TOKEN": TOKEN, "OFFROAD_NAV_COMPUTE_NICE": "0"}
    service = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
    busy: list[subprocess.Popen] = []
    try:

        def up():
            try:
                s = client.get("/status").json()
            except httpx.HTTPError:
                assert service.poll() is None, service.stdout.read().decode()
                return False
            return s["stages"]["mapping"]["steps"] > 5 and s

        start = poll(up, timeout=180)["robot"]
        start = (start["x"], start["y"])
        loop = BUSY_LOOP.format(limit=BUSY_LIMIT_S)
        busy = [subprocess.Popen([sys.executable, "-c", loop]) for _ in range(_cores())]
        time.sleep(1.0)  # the load is on before the goal
        loaded, loaded_samples = _drive(client, goal.x, goal.y)
        for p in busy:
            p.kill()
            p.wait(10)
        busy = []

        assert client.post("/sim/reset", json={}, headers=AUTH).status_code == 202
        _wait_at_start(client, start)
        unloaded, _ = _drive(client, goal.x, goal.y)
    finally:
        for p in busy:
            p.kill()
            p.wait(10)
        client.close()
        service.kill()
        service.wait(10)

    loaded_s = loaded["t_end"] - loaded["t_start"]
    unloaded_s = unloaded["t_end"] - unloaded["t_start"]
    summary = _summary(loaded_samples)
    log.warning(
        "under %d busy processes: %.1f s (unloaded %.1f s); %s", _cores(), loaded_s, unloaded_s, summary
    )
    assert unloaded["state"] == "succeeded", unloaded
    assert loaded["state"] == "succeeded", (loaded, summary)  # never aborted, for staleness or otherwise
    assert loaded_s <= 2.0 * unloaded_s, (loaded_s, unloaded_s, summary)
