"""Console load check: GET /status p99 under concurrent clients, costmap stream rate, stage Hz loaded vs not.

For each scenario (robot at rest, then driving to ``--goal``) starts ``offroad-nav serve`` on loopback in a
subprocess (the service as deployed; the load generator here does not share its interpreter), lets the
stack settle, samples each stage's measured output frequency, then runs ``--clients`` concurrent /status
pollers and one /ws/costmap reader for ``--load-seconds``, samples the frequencies again, and once more
after the load (the drop is taken against the mean of the two unloaded samples, so a drift of the stack
over the test is not counted as the load's). The pollers are a minimal HTTP/1.1 keep-alive client on raw
asyncio streams (``--client httpx`` for httpx): the load generator shares the machine, and the operators'
browsers would not. The 1-minute load average and the CPU shares of the stack process, the front process
and the load generator are recorded (the figures depend on what else the machine runs). Bounded loops,
loopback only.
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
import socket
import subprocess
import sys
import time
from typing import Any

import httpx
import numpy as np

from app.perf._timing import median

COMPARED = ("source", "perception", "mapping", "local_planner", "command")
TARGETS = {"status_p99_ms": 50.0, "ws_hz": 5.0, "max_stage_drop_pct": 10.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", default="easy")
    parser.add_argument("--mode", choices=["lidar", "mono"], default="lidar")
    parser.add_argument("--preset", default="sim-tuned")
    parser.add_argument("--clients", type=int, default=50, help="concurrent /status clients")
    parser.add_argument(
        "--client-hz", type=float, default=2.0, help="polling rate of each client (open loop)"
    )
    parser.add_argument("--load-seconds", type=float, default=8.0, help="duration of the loaded phase")
    parser.add_argument("--settle", type=float, default=8.0, help="seconds to let the stack settle first")
    parser.add_argument(
        "--goal", type=float, nargs=2, default=[30.0, -13.0], help="goal of the driving scenario (odom x y)"
    )
    parser.add_argument(
        "--scenario",
        choices=["both", "rest", "drive"],
        default="both",
        help="robot at rest, driving to --goal, or both (each in its own serve process)",
    )
    parser.add_argument(
        "--in-process-api",
        action="store_true",
        help="serve /status and the stream from the stack's process (the old layout, for comparison)",
    )
    parser.add_argument("--viewer", action="store_true", help="also run the Viser scene")
    parser.add_argument(
        "--client",
        choices=["raw", "httpx"],
        default="raw",
        help="the pollers' HTTP client: raw asyncio keep-alive (cheap) or httpx",
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stage_hz(base: str) -> dict[str, float]:
    stages = httpx.get(f"{base}/status", timeout=10).json()["stages"]
    return {name: float(s["hz"]) for name, s in stages.items()}


def _sample_hz(base: str, n: int = 3, every: float = 1.0) -> dict[str, float]:
    """Median over ``n`` samples of each stage's (already windowed) measured frequency."""
    samples = []
    for k in range(n):
        samples.append(_stage_hz(base))
        if k + 1 < n:
            time.sleep(every)
    return {name: median([s[name] for s in samples]) for name in samples[0]}


class RawClient:
    """One keep-alive HTTP/1.1 connection for ``GET`` (bodies with Content-Length only); reconnects."""

    def __init__(self, host: str, port: int):
        self.host, self.port = host, port
        self._rw: tuple[asyncio.StreamReader, asyncio.StreamWriter] | None = None

    async def get(self, path: str) -> tuple[int, bytes]:
        """(status code, body); raises ``OSError`` / ``ValueError`` on a broken exchange."""
        if self._rw is None:
            self._rw = await asyncio.open_connection(self.host, self.port)
        reader, writer = self._rw
        try:
            writer.write(f"GET {path} HTTP/1.1\r\nHost: {self.host}\r\n\r\n".encode())
            head = await reader.readuntil(b"\r\n\r\n")
            lines = head.split(b"\r\n")
            code = int(lines[0].split()[1])
            length = None
            for line in lines[1:]:
                key, _, value = line.partition(b":")
                if key.strip().lower() == b"content-length":
                    length = int(value)
            if length is None:
                raise ValueError("no Content-Length")
            return code, await reader.readexactly(length)
        except (OSError, ValueError, asyncio.IncompleteReadError):
            await self.close()
            raise

    async def close(self) -> None:
        if self._rw is not None:
            self._rw[1].close()
            self._rw = None


def _cpu_s(pid: int) -> float:
    """CPU seconds (user + system) used so far by process ``pid`` (0 when it cannot be read)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def _children(pid: int) -> list[int]:
    """Direct child processes of ``pid`` (Linux ``/proc``; empty elsewhere)."""
    out = []
    with contextlib.suppress(OSError):
        for name in os.listdir("/proc"):
            if not name.isdigit():
                continue
            with contextlib.suppress(OSError, ValueError, IndexError):
                with open(f"/proc/{name}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(name))
    return out


class CpuShare:
    """Percent of one core each named process used between ``start()`` and ``stop()``."""

    def __init__(self, pids: dict[str, list[int]]):
        self.pids = pids
        self._t0 = 0.0
        self._c0: dict[str, float] = {}

    def _now(self) -> dict[str, float]:
        return {name: sum(_cpu_s(p) for p in pids) for name, pids in self.pids.items()}

    def start(self) -> None:
        self._t0, self._c0 = time.perf_counter(), self._now()

    def stop(self) -> dict[str, float]:
        dt = max(time.perf_counter() - self._t0, 1e-9)
        c1 = self._now()
        return {name: round(100.0 * (c1[name] - self._c0[name]) / dt, 1) for name in self.pids}


async def _load(
    base: str, clients: int, client_hz: float, seconds: float, client_kind: str = "raw"
) -> tuple[list[float], int, float, int, list[float]]:
    """``clients`` pollers at ``client_hz`` each (open loop, staggered) + one stream reader for ``seconds``:
    (latencies ms, errors, ws Hz, ws frames, this side's loop lags ms)."""
    ws_url = base.replace("http://", "ws://") + "/ws/costmap?rate=10"
    deadline = time.perf_counter() + seconds
    latencies: list[float] = []
    errors = 0

    host, port = base.removeprefix("http://").rsplit(":", 1)

    async def poller(client: httpx.AsyncClient, k: int) -> None:
        nonlocal errors
        raw = RawClient(host, int(port)) if client_kind == "raw" else None
        period = 1.0 / client_hz
        due = time.perf_counter() + period * k / clients
        for _ in range(100_000):  # bounded; the deadline ends it first
            await asyncio.sleep(max(0.0, due - time.perf_counter()))
            due += period
            if time.perf_counter() >= deadline:
                break
            t0 = time.perf_counter()
            try:
                if raw is not None:
                    code, _ = await raw.get("/status")
                    if code != 200:
                        raise ValueError(f"HTTP {code}")
                else:
                    r = await client.get(f"{base}/status")
                    r.raise_for_status()
            except (httpx.HTTPError, OSError, ValueError, asyncio.IncompleteReadError):
                errors += 1
                continue
            latencies.append((time.perf_counter() - t0) * 1000.0)
        if raw is not None:
            await raw.close()

    async def stream() -> tuple[float, int]:
        import websockets

        frames, t_first, t_last = 0, None, None
        async with websockets.connect(ws_url, max_size=2**26) as ws:
            while time.perf_counter() < deadline:
                try:
                    msg = await asyncio.wait_for(ws.recv(), timeout=max(0.05, deadline - time.perf_counter()))
                except TimeoutError:
                    break
                if json.loads(msg).get("type") == "costmap":
                    t_last = time.perf_counter()
                    t_first = t_first or t_last
                    frames += 1
        hz = (frames - 1) / (t_last - t_first) if frames > 1 and t_last > t_first else 0.0
        return hz, frames

    lags: list[float] = []

    async def lag_probe() -> None:
        """This side's own event-loop lag: a latency this long is the load generator's, not the server's."""
        while time.perf_counter() < deadline:
            t0 = time.perf_counter()
            await asyncio.sleep(0.01)
            lags.append((time.perf_counter() - t0 - 0.01) * 1000.0)

    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(timeout=10.0, limits=limits) as client:
        results = await asyncio.gather(stream(), lag_probe(), *[poller(client, k) for k in range(clients)])
    ws_hz, ws_frames = results[0]
    return latencies, errors, ws_hz, ws_frames, lags


def _serve_command(args: argparse.Namespace, port: int, vport: int) -> list[str]:
    """The ``offroad-nav serve`` command line of one scenario, on loopback ports ``port`` / ``vport``."""
    cmd = [
        sys.executable,
        "-m",
        "app.cli",
        "--log-level",
        "WARNING",
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--viser-port",
        str(vport),
        "--world",
        args.world,
        "--mode",
        args.mode,
        "--preset",
        args.preset,
    ]
    if not args.viewer:
        cmd.append("--no-viewer")
    if args.in_process_api:
        cmd.append("--in-process-api")
    return cmd


def _wait_ready(proc: subprocess.Popen, base: str) -> None:
    """Wait (up to 120 s) until ``/status`` answers 200; an exited process is an error."""
    for _ in range(600):
        try:
            if httpx.get(f"{base}/status", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise RuntimeError(f"serve exited with {proc.returncode}")
        time.sleep(0.2)


def _measure(
    args: argparse.Namespace, proc: subprocess.Popen, base: str, token: str, goal: list | None
) -> dict[str, Any]:
    """Settle (driving to ``goal`` when given), sample the stage rates, load the API, sample again."""
    auth = {"Authorization": f"Bearer {token}"}
    if goal is not None:
        httpx.post(f"{base}/goals", json={"x": goal[0], "y": goal[1]}, headers=auth, timeout=5)
    time.sleep(args.settle)
    cpu = CpuShare({"stack": [proc.pid], "front": _children(proc.pid), "load_generator": [os.getpid()]})
    cpu.start()
    m: dict[str, Any] = {"unloaded_before": _sample_hz(base)}
    m["cpu_unloaded"] = cpu.stop()
    m["load_before"] = os.getloadavg()[0]
    cpu.start()
    m["latencies"], m["errors"], m["ws_hz"], m["ws_frames"], m["lags"] = asyncio.run(
        _load(base, args.clients, args.client_hz, args.load_seconds, args.client)
    )
    m["cpu_loaded"] = cpu.stop()
    m["load_after"] = os.getloadavg()[0]
    m["loaded"] = _sample_hz(base, n=1)
    time.sleep(3.5)  # the stages' rate window (3 s) forgets the loaded phase
    m["unloaded_after"] = _sample_hz(base)
    m["goal_state"] = httpx.get(f"{base}/goals/current", timeout=5).json().get("state") if goal else None
    return m


def _stage_rates(before: dict, after: dict, loaded: dict) -> dict[str, dict]:
    """Per stage: the unloaded rate (mean of before and after), the loaded rate and the drop (%)."""
    stages = {}
    for name, ub in before.items():
        ua, lo = after.get(name, 0.0), loaded.get(name, 0.0)
        u = 0.5 * (ub + ua)
        drop = 100.0 * (u - lo) / u if min(ub, ua) > 0.5 else None
        stages[name] = {
            "unloaded_hz": round(u, 2),
            "unloaded_before_hz": round(ub, 2),
            "unloaded_after_hz": round(ua, 2),
            "loaded_hz": round(lo, 2),
            "drop_pct": None if drop is None else round(drop, 1),
        }
    return stages


def _scenario(args: argparse.Namespace, goal: list[float] | None) -> dict[str, Any]:
    """One serve process: settle (driving to ``goal`` when given), sample stage Hz, load it, sample again."""
    port, vport = _free_port(), _free_port()
    token = secrets.token_urlsafe(12)
    env = {**os.environ, "OFFROAD_NAV_TOKEN": token}
    proc = subprocess.Popen(
        _serve_command(args, port, vport), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    base = f"http://127.0.0.1:{port}"
    try:
        _wait_ready(proc, base)
        m = _measure(args, proc, base, token, goal)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
    stages = _stage_rates(m["unloaded_before"], m["unloaded_after"], m["loaded"])
    latencies, errors, ws_hz, ws_frames = m["latencies"], m["errors"], m["ws_hz"], m["ws_frames"]
    client_lag = np.asarray(m["lags"] or [0.0])
    goal_state, load_before, load_after = m["goal_state"], m["load_before"], m["load_after"]
    cpu_unloaded, cpu_loaded = m["cpu_unloaded"], m["cpu_loaded"]
    drops = [stages[n]["drop_pct"] for n in COMPARED if n in stages and stages[n]["drop_pct"] is not None]
    lat = np.asarray(latencies) if latencies else np.asarray([np.nan])
    result = {
        "goal": goal,
        "goal_state_after": goal_state,
        "requests": len(latencies),
        "errors": errors,
        "status_p50_ms": round(float(np.percentile(lat, 50)), 2),
        "status_p99_ms": round(float(np.percentile(lat, 99)), 2),
        "status_max_ms": round(float(np.max(lat)), 2),
        "ws_hz": round(ws_hz, 2),
        "ws_frames": ws_frames,
        "stages": stages,
        "max_stage_drop_pct": max(drops) if drops else None,
        "load_avg_1min": [round(load_before, 2), round(load_after, 2)],
        "cpu_pct_unloaded": cpu_unloaded,
        "cpu_pct_loaded": cpu_loaded,
        "client_loop_lag_p99_ms": round(float(np.percentile(client_lag, 99)), 2),
        "client_loop_lag_max_ms": round(float(np.max(client_lag)), 2),
    }
    result["meets"] = {
        "status_p99_ms": result["status_p99_ms"] < TARGETS["status_p99_ms"],
        "ws_hz": result["ws_hz"] >= TARGETS["ws_hz"],
        "max_stage_drop_pct": result["max_stage_drop_pct"] is not None
        and result["max_stage_drop_pct"] <= TARGETS["max_stage_drop_pct"],
    }
    return result


def run(args: argparse.Namespace) -> dict[str, Any]:
    logging.getLogger("httpx").setLevel(logging.WARNING)  # one INFO line per request would load this side
    scenarios: dict[str, list[float] | None] = {}
    if args.scenario in ("both", "rest"):
        scenarios["at_rest"] = None
    if args.scenario in ("both", "drive"):
        scenarios["driving"] = list(args.goal)
    results = {name: _scenario(args, goal) for name, goal in scenarios.items()}
    return {
        "mode": args.mode,
        "world": args.world,
        "api": "in-process" if args.in_process_api else "front process",
        "client": args.client,
        "clients": args.clients,
        "client_hz": args.client_hz,
        "scenarios": results,
        "meets_all": all(all(r["meets"].values()) for r in results.values()),
        "targets": TARGETS,
        "cpu_count": os.cpu_count(),
    }


def format_text(result: dict[str, Any]) -> str:
    lines = [
        f"{result['mode']} in {result['world']}, API {result['api']}, {result['clients']} /status clients "
        f"at {result['client_hz']} Hz each ({result.get('client', 'httpx')} client), "
        f"{result['cpu_count']} CPUs"
    ]
    for name, r in result["scenarios"].items():
        ok = {k: "ok" if v else "MISS" for k, v in r["meets"].items()}
        where = "robot at rest" if r["goal"] is None else f"driving to {r['goal']} ({r['goal_state_after']})"
        if r["goal"] is not None and r["goal_state_after"] != "active":
            where += " - the goal ended during the test: loaded stage Hz are not comparable"
        lines += [
            f"[{name}] {where}; load average {r['load_avg_1min'][0]} -> {r['load_avg_1min'][1]}",
            f"  GET /status: p50 {r['status_p50_ms']} ms, p99 {r['status_p99_ms']} ms (target < 50: "
            f"{ok['status_p99_ms']}), max {r['status_max_ms']} ms, {r['requests']} requests, "
            f"{r['errors']} errors",
            f"  load generator's own loop lag: p99 {r['client_loop_lag_p99_ms']} ms, "
            f"max {r['client_loop_lag_max_ms']} ms",
            f"  /ws/costmap: {r['ws_hz']} Hz over {r['ws_frames']} frames (target >= 5: {ok['ws_hz']})",
            "  CPU % of a core unloaded -> loaded: "
            + ", ".join(
                f"{k} {r['cpu_pct_unloaded'].get(k)} -> {v}" for k, v in r.get("cpu_pct_loaded", {}).items()
            ),
            f"  stage output Hz unloaded (before / after) -> loaded (max drop {r['max_stage_drop_pct']} %, "
            f"target <= 10: {ok['max_stage_drop_pct']}):",
        ]
        for stage, s in r["stages"].items():
            lines.append(
                f"    {stage:15s} {s['unloaded_hz']:7.2f} ({s['unloaded_before_hz']:.2f} / "
                f"{s['unloaded_after_hz']:.2f}) -> {s['loaded_hz']:7.2f}  ({s['drop_pct']} %)"
            )
    return "\n".join(lines)
