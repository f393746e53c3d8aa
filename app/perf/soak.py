"""Soak test of the console: goals in a loop under 20 /status pollers and 5 costmap subscribers for N minutes.

Starts ``offroad-nav serve`` on loopback in a subprocess (the service as deployed, with a token, a fresh
state file and an empty user presets folder in a temporary directory), then for ``--minutes``: drives the
robot through the world's goals in a loop (each one until it ends or ``--goal-timeout``, then the next),
runs ``--pollers`` open-loop ``GET /status`` clients and ``--subscribers`` ``/ws/costmap`` readers, and
samples the resident memory of the stack process and of the front process. Each subscriber connects from
its own loopback address (127.0.0.2, 127.0.0.3, ...), because the service limits the streams one client
address may hold. Reports the RSS slope of each process (MB/min, least-squares line over the samples, over
the whole run and over its second half, after the warm-up), the errors by kind, and the /status p50 / p99.
Not run in CI: ``--minutes`` sets its length. Loopback only.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import logging
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.perf.api import RawClient, _children, _free_port

log = logging.getLogger(__name__)

TARGETS = {"status_p99_ms": 50.0, "errors": 0, "rss_slope_mb_per_min": 1.0}
#: Final goal states counted in the report (anything else is "other").
GOAL_STATES = ("succeeded", "aborted", "canceled")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--minutes", type=float, default=30.0, help="length of the loaded phase")
    parser.add_argument("--world", default="easy", help="world whose goals are driven in a loop")
    parser.add_argument("--mode", choices=["lidar", "mono"], default="lidar")
    parser.add_argument("--preset", default="sim-tuned")
    parser.add_argument("--pollers", type=int, default=20, help="concurrent GET /status clients")
    parser.add_argument("--poll-hz", type=float, default=2.0, help="rate of each poller (open loop)")
    parser.add_argument("--subscribers", type=int, default=5, help="/ws/costmap readers, one address each")
    parser.add_argument("--sample-s", type=float, default=5.0, help="seconds between two memory samples")
    parser.add_argument(
        "--goal-timeout", type=float, default=240.0, help="a goal still active after this is canceled"
    )
    parser.add_argument("--viewer", action="store_true", help="also run the Viser scene")
    parser.add_argument(
        "--settle", type=float, default=10.0, help="seconds between the service answering and the load"
    )


@dataclass
class SoakLog:
    """What the load side saw; filled concurrently by the tasks of one event loop."""

    latencies_ms: list[float] = field(default_factory=list)
    errors: dict[str, int] = field(default_factory=lambda: {"status": 0, "stream": 0, "goals": 0})
    error_examples: list[str] = field(default_factory=list)
    frames: list[int] = field(default_factory=list)
    goals: list[dict[str, Any]] = field(default_factory=list)
    rss: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    lags_ms: list[float] = field(default_factory=list)

    def error(self, kind: str, what: str) -> None:
        self.errors[kind] += 1
        if len(self.error_examples) < 10:
            self.error_examples.append(f"{kind}: {what}")


def rss_mb(pid: int) -> float | None:
    """Resident set size of ``pid`` in MB (``/proc/PID/status`` VmRSS), None when it cannot be read."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def slope_mb_per_min(samples: list[tuple[float, float]]) -> float | None:
    """Least-squares slope of ``(seconds, MB)`` samples in MB per minute (None under 3 samples)."""
    if len(samples) < 3:
        return None
    t = np.array([s[0] for s in samples]) / 60.0
    m = np.array([s[1] for s in samples])
    if np.ptp(t) <= 0:
        return None
    return float(np.polyfit(t, m, 1)[0])


async def _poller(base: str, k: int, n: int, *, hz: float, deadline: float, out: SoakLog) -> None:
    host, port = base.removeprefix("http://").rsplit(":", 1)
    client = RawClient(host, int(port))
    period = 1.0 / hz
    due = time.perf_counter() + period * k / n
    while True:
        await asyncio.sleep(max(0.0, due - time.perf_counter()))
        due += period
        if time.perf_counter() >= deadline:
            break
        t0 = time.perf_counter()
        try:
            code, _ = await client.get("/status")
            if code != 200:
                raise ValueError(f"HTTP {code}")
        except (OSError, ValueError, asyncio.IncompleteReadError) as err:
            out.error("status", repr(err))
            continue
        out.latencies_ms.append((time.perf_counter() - t0) * 1000.0)
    await client.close()


async def _subscriber(base: str, token: str, k: int, deadline: float, out: SoakLog) -> None:
    """Reads frames from its own address 127.0.0.(k+2); a dropped stream is an error, then reconnects, and
    so is a stream that stops for 5 s once it has sent its first frame."""
    import websockets

    url = base.replace("http://", "ws://") + f"/ws/costmap?format=png&token={token}"
    out.frames.append(0)
    while time.perf_counter() < deadline:
        try:
            async with websockets.connect(
                url, max_size=2**26, local_addr=(f"127.0.0.{k + 2}", 0), open_timeout=10
            ) as ws:
                while time.perf_counter() < deadline:
                    left = max(0.05, deadline - time.perf_counter())
                    try:
                        msg = await asyncio.wait_for(ws.recv(), timeout=min(left, 5.0))
                    except TimeoutError:
                        if time.perf_counter() < deadline and out.frames[k]:
                            out.error("stream", f"subscriber {k}: no frame for 5 s")
                        continue
                    if json.loads(msg).get("type") == "costmap":
                        out.frames[k] += 1
        except (OSError, websockets.WebSocketException, TimeoutError) as err:
            out.error("stream", f"subscriber {k}: {err!r}")
            await asyncio.sleep(1.0)


async def _goal_loop(
    base: str,
    token: str,
    goals: list[tuple[float, float]],
    *,
    timeout_s: float,
    deadline: float,
    out: SoakLog,
) -> None:
    """Sends the goals in turn, each until it ends (or ``timeout_s``: canceled), until the deadline."""
    auth = {"Authorization": f"Bearer {token}"}
    async with httpx.AsyncClient(base_url=base, headers=auth, timeout=10.0) as client:
        k = 0
        while time.perf_counter() < deadline:
            x, y = goals[k % len(goals)]
            k += 1
            t0 = time.perf_counter()
            try:
                r = await client.post("/goals", json={"x": x, "y": y})
                if r.status_code != 202:
                    out.error("goals", f"POST /goals {r.status_code} {r.text[:200]}")
                    await asyncio.sleep(1.0)
                    continue
                gid = r.json()["id"]
                state = "active"
                while state == "active" and time.perf_counter() < min(deadline, t0 + timeout_s):
                    await asyncio.sleep(1.0)
                    g = await client.get("/goals/current")
                    if g.status_code != 200:
                        out.error("goals", f"GET /goals/current {g.status_code}")
                        continue
                    body = g.json()
                    state = body["state"] if body["id"] == gid else "replaced"
                if state == "active":
                    d = await client.delete("/goals/current")
                    if d.status_code != 200:
                        out.error("goals", f"DELETE /goals/current {d.status_code}")
                    state = "timed out" if time.perf_counter() < deadline else "active at the end"
                out.goals.append(
                    {"x": x, "y": y, "state": state, "s": round(time.perf_counter() - t0, 1)}
                )
            except (httpx.HTTPError, ValueError, KeyError) as err:
                out.error("goals", repr(err))
                await asyncio.sleep(1.0)


async def _sampler(pids: dict[str, list[int]], every: float, deadline: float, out: SoakLog) -> None:
    t0 = time.perf_counter()
    while True:
        now = time.perf_counter()
        for name, ps in pids.items():
            values = [rss_mb(p) for p in ps]
            if values and all(v is not None for v in values):
                out.rss.setdefault(name, []).append((now - t0, float(sum(values))))
        if now >= deadline:
            break
        await asyncio.sleep(min(every, max(0.0, deadline - now)))


async def _lag_probe(deadline: float, out: SoakLog) -> None:
    """This side's own event-loop lag: a /status latency this long is the load generator's."""
    while time.perf_counter() < deadline:
        t0 = time.perf_counter()
        await asyncio.sleep(0.05)
        out.lags_ms.append((time.perf_counter() - t0 - 0.05) * 1000.0)


def soak(
    base: str,
    token: str,
    pids: dict[str, list[int]],
    goals: list[tuple[float, float]],
    *,
    seconds: float,
    pollers: int = 20,
    poll_hz: float = 2.0,
    subscribers: int = 5,
    sample_s: float = 5.0,
    goal_timeout_s: float = 240.0,
) -> dict[str, Any]:
    """Load the service at ``base`` for ``seconds`` and summarise (the keys of ``run``'s ``result``
    except the service's own); ``pids`` names the processes whose memory is sampled."""
    out = SoakLog()
    load_before = os.getloadavg()

    async def main() -> None:
        deadline = time.perf_counter() + seconds
        await asyncio.gather(
            _sampler(pids, sample_s, deadline, out),
            _lag_probe(deadline, out),
            _goal_loop(base, token, goals, timeout_s=goal_timeout_s, deadline=deadline, out=out),
            *[_poller(base, k, pollers, hz=poll_hz, deadline=deadline, out=out) for k in range(pollers)],
            *[_subscriber(base, token, k, deadline, out) for k in range(subscribers)],
        )

    asyncio.run(main())
    return _summary(out, seconds, load_before, os.getloadavg())


def _summary(out: SoakLog, seconds: float, load_before: tuple, load_after: tuple) -> dict[str, Any]:
    lat = np.asarray(out.latencies_ms) if out.latencies_ms else np.asarray([np.nan])
    lags = np.asarray(out.lags_ms or [0.0])
    rss: dict[str, Any] = {}
    for name, samples in out.rss.items():
        half = [s for s in samples if s[0] >= samples[-1][0] / 2]
        rss[name] = {
            "first_mb": round(samples[0][1], 1),
            "last_mb": round(samples[-1][1], 1),
            "max_mb": round(max(s[1] for s in samples), 1),
            "samples": len(samples),
            "slope_mb_per_min": _round(slope_mb_per_min(samples), 3),
            "slope_second_half_mb_per_min": _round(slope_mb_per_min(half), 3),
        }
    outcomes = {s: 0 for s in (*GOAL_STATES, "timed out", "active at the end", "other")}
    for g in out.goals:
        outcomes[g["state"] if g["state"] in outcomes else "other"] += 1
    return {
        "seconds": round(seconds, 1),
        "requests": len(out.latencies_ms),
        "status_p50_ms": _round(float(np.percentile(lat, 50)), 2),
        "status_p99_ms": _round(float(np.percentile(lat, 99)), 2),
        "status_max_ms": _round(float(np.max(lat)), 2),
        "errors": sum(out.errors.values()),
        "errors_by_kind": dict(out.errors),
        "error_examples": out.error_examples,
        "stream_frames": list(out.frames),
        "stream_hz": [round(f / seconds, 2) for f in out.frames],
        "goals": len(out.goals),
        "goal_outcomes": outcomes,
        "rss": rss,
        "load_avg": [round(v, 2) for v in load_before] + [round(v, 2) for v in load_after],
        "cpu_count": os.cpu_count(),
        "client_loop_lag_p99_ms": round(float(np.percentile(lags, 99)), 2),
    }


def _round(value: float | None, digits: int) -> float | None:
    return None if value is None or not np.isfinite(value) else round(value, digits)


def _serve(args: argparse.Namespace, workdir: Path) -> tuple[subprocess.Popen, str, str]:
    """Start ``offroad-nav serve`` on a free loopback port; (process, base URL, token) once it answers."""
    port, vport = _free_port(), _free_port()
    token = secrets.token_urlsafe(18)
    cmd = [
        sys.executable, "-m", "app.cli", "--log-level", "WARNING", "serve",
        "--host", "127.0.0.1", "--port", str(port), "--viser-port", str(vport),
        "--world", args.world, "--mode", args.mode, "--preset", args.preset,
        "--state-file", str(workdir / "state.json"), "--fresh", "--presets-dir", str(workdir / "presets"),
    ]  # fmt: skip
    if not args.viewer:
        cmd.append("--no-viewer")
    env = {**os.environ, "OFFROAD_NAV_TOKEN": token}  # never on the command line
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    for _ in range(600):  # up to 120 s for the stack to start
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(f"{base}/status", timeout=1).status_code == 200:
                return proc, base, token
        if proc.poll() is not None:
            raise RuntimeError(f"serve exited with {proc.returncode}")
        time.sleep(0.2)
    _stop(proc)
    raise RuntimeError("serve did not answer within 120 s")


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(10)


def run(args: argparse.Namespace) -> dict[str, Any]:
    from stack.worlds import load_world

    logging.getLogger("httpx").setLevel(logging.WARNING)  # one INFO line per request would load this side
    world = load_world(args.world)
    goals = [(g.x, g.y) for g in world.spec.goals.values()] + [(world.spec.start.x, world.spec.start.y)]
    with tempfile.TemporaryDirectory(prefix="offroad-nav-soak-") as tmp:
        proc, base, token = _serve(args, Path(tmp))
        try:
            time.sleep(args.settle)  # the stages' first cycles (imports, first maps) are not the soak's
            pids = {"stack": [proc.pid], "front": _children(proc.pid)}
            result = soak(
                base,
                token,
                pids,
                goals,
                seconds=args.minutes * 60.0,
                pollers=args.pollers,
                poll_hz=args.poll_hz,
                subscribers=args.subscribers,
                sample_s=args.sample_s,
                goal_timeout_s=args.goal_timeout,
            )
            result["service_alive"] = proc.poll() is None
        finally:
            _stop(proc)
    result.update(
        world=args.world,
        mode=args.mode,
        preset=args.preset,
        pollers=args.pollers,
        poll_hz=args.poll_hz,
        subscribers=args.subscribers,
        targets=TARGETS,
    )
    slopes = [r["slope_second_half_mb_per_min"] for r in result["rss"].values()]
    result["meets"] = {
        "status_p99_ms": result["status_p99_ms"] is not None
        and result["status_p99_ms"] < TARGETS["status_p99_ms"],
        "errors": result["errors"] == TARGETS["errors"] and result["service_alive"],
        "rss_slope_mb_per_min": bool(slopes)
        and all(s is not None and s < TARGETS["rss_slope_mb_per_min"] for s in slopes),
    }
    return result


def format_text(result: dict[str, Any]) -> str:
    ok = {k: "ok" if v else "MISS" for k, v in result.get("meets", {}).items()}
    la = result["load_avg"]
    lines = [
        f"{result.get('mode')} in {result.get('world')} for {result['seconds'] / 60:.1f} min: "
        f"{result.get('pollers')} /status pollers at {result.get('poll_hz')} Hz, "
        f"{result.get('subscribers')} costmap subscribers; {result['cpu_count']} CPUs, load average "
        f"(1/5/15 min) {la[0]}/{la[1]}/{la[2]} before, {la[3]}/{la[4]}/{la[5]} after",
        f"GET /status: p50 {result['status_p50_ms']} ms, p99 {result['status_p99_ms']} ms "
        f"(target < 50: {ok.get('status_p99_ms', '-')}), max {result['status_max_ms']} ms, "
        f"{result['requests']} requests; load generator's loop lag p99 {result['client_loop_lag_p99_ms']} ms",
        f"errors: {result['errors']} {result['errors_by_kind']} (target 0: {ok.get('errors', '-')}); "
        f"service alive at the end: {result.get('service_alive')}",
        f"stream: frames per subscriber {result['stream_frames']} ({result['stream_hz']} Hz)",
        f"goals: {result['goals']} {result['goal_outcomes']}",
        f"RSS slope target < {TARGETS['rss_slope_mb_per_min']} MB/min over the second half: "
        f"{ok.get('rss_slope_mb_per_min', '-')}",
    ]
    for name, r in result["rss"].items():
        lines.append(
            f"  {name:6s} RSS {r['first_mb']} -> {r['last_mb']} MB (max {r['max_mb']}, {r['samples']} "
            f"samples): slope {r['slope_mb_per_min']} MB/min, second half {r['slope_second_half_mb_per_min']}"
        )
    lines += [f"  {e}" for e in result["error_examples"]]
    return "\n".join(lines)
