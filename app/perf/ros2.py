"""ROS 2 live loop: scan -> costmap and scan -> cmd_vel latency over loopback DDS, and the PointCloud2 rate
the service receives without drops.

The service is the real pipeline as ``serve --source ros2`` builds it (``NavStack``'s threaded runner, the
ROS 2 source, ``Ros2Outputs`` as its observer) on the loopback DDS configuration, in this process. The
robot is the simulator in a second process (:class:`stack.ros2.robot_sim.RobotSim`, 128 x 512 clouds by
default) that notes the wall time at which each cloud goes to ``publish``; a DDS watcher in this process
receives the local costmap and ``cmd_vel`` as RViz or a base controller would.

Latency phase (``--seconds`` at ``--hz``; the robot is armed and drives to the easy world's 20 m goal, so
the planners and the gate do their real work):

- scan -> costmap: a map's time is the service's receive time of the cloud it was built from (the source
  stamps every input on arrival; the runner's observer hook sees each map reach the bus), so it belongs to
  the newest cloud published before that time (unambiguous while delivery takes less than a scan period; a
  map whose cloud is older than a period is left out). Its costmap is the OccupancyGrid whose header stamp
  (that same time on the robot's clock) comes first at or after it. Latency: the costmap's receipt by the
  watcher minus the cloud's publish time; also reported: to the service's receipt and to the map on the
  bus. The robot file's ``map_rate_hz`` is raised to 20 so that every map is published.
- scan -> cmd_vel: from the runner's observer hook, the first local plan published on the bus after that
  scan's map, the first gate command after that plan, then the first ``cmd_vel`` twist the watcher receives
  after that command (twists carry no stamp; they go out at ``cmd_rate_hz``, so this includes up to one
  output period). Latency: that twist's receipt minus the cloud's publish time.
- where the time goes: for the same scans, the times from the cloud's publication to the scan and the
  perception cloud reaching the bus (the source's and the perception stage's outputs, keyed by the receipt
  time they carry), and to the local plan and the gate command of the cmd_vel chain; the outputs' share
  (``Ros2Outputs``: map on the bus -> costmap at the watcher, gate command -> its twist) per scan.

Rate sweep (``--sweep`` rates, ``--sweep-count`` clouds each; the robot disarmed and at rest, so the
publisher replays clouds it rendered once instead of ray casting each): clouds sent, clouds the service's
source received (its subscription's count), and the rate actually achieved by the publisher.

The largest rate without drops is the largest rate the publisher *achieved* (it may fall behind the one
asked for on a loaded machine) at which the source received every cloud sent.

JSON: ``{"lidar": [rows, columns], "cloud_bytes", "latency": {"hz", "seconds", "scans", "cloud_bytes",
"costmaps", "scan_to_{receipt,scan,cloud,map,costmap,plan,cmd,cmd_vel}_ms": {"median", "p99", "n"},
"map_to_costmap_ms", "cmd_to_cmd_vel_ms" (the same), "targets", "stages": {name:
{"hz", "latency_ms", "latency_p95_ms"}}}, "sweep": [{"hz", "achieved_hz", "sent", "received"}],
"max_rate_without_drops_hz", "domain_id"}``.
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

# stack.ros2 (and the DDS library) load when the benchmark runs, not whenever the CLI starts

ROOT = Path(__file__).resolve().parents[2]
#: Targets from the issue: scan -> costmap median at 10 Hz.
TARGET_SCAN_TO_COSTMAP_MS = 50.0
#: The goal the robot drives to during the latency phase (long enough for the default duration).
GOAL = ("easy", "20m")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=20.0, help="length of the latency phase (s)")
    parser.add_argument(
        "--warmup", type=float, default=2.0, help="seconds of the latency phase's first clouds left out"
    )
    parser.add_argument("--hz", type=float, default=10.0, help="scan rate of the latency phase")
    parser.add_argument("--lidar", default="128x512", help="cloud size ROWSxCOLUMNS (32 B per point)")
    parser.add_argument(
        "--sweep", default="10,20,30,40", help="comma-separated scan rates of the drop sweep ('' skips it)"
    )
    parser.add_argument("--sweep-count", type=int, default=50, help="clouds published at each sweep rate")
    parser.add_argument(
        "--xyz-only",
        action="store_true",
        help="12-byte xyz points (default: 32-byte points as a driver sends)",
    )
    parser.add_argument("--domain", type=int, default=203, help="DDS domain id (loopback only)")
    parser.add_argument(
        "--switch-interval", type=float, default=0.001, help="Python GIL switch interval (s), serve's default"
    )
    parser.add_argument(
        "--preset", default="lidar-sim-tuned", help="benchmark configuration of the service's pipeline"
    )


# -- the robot process ----------------------------------------------------------------------------------
#: The fields of a 32-byte LiDAR point (an Ouster-style driver's layout; all float32 here).
PADDED_FIELDS = ("x", "y", "z", "intensity", "t", "reflectivity", "ring", "ambient")


def _padded(msg: Any) -> Any:
    """The xyz PointCloud2 ``msg`` with every point widened to :data:`PADDED_FIELDS` (zeros beyond z), so
    the wire carries what a real driver's cloud of the same size would."""
    from stack.recording.schemas import T

    n = int(msg.width) * int(msg.height)
    raw = np.asarray(msg.data, np.uint8).reshape(n, int(msg.point_step))
    xyz = np.ascontiguousarray(raw[:, :12]).view(np.float32)  # x, y, z lead every layout encode_scan writes
    rec = np.zeros((n, len(PADDED_FIELDS)), np.float32)
    rec[:, :3] = xyz
    PF = T["sensor_msgs/msg/PointField"]
    fields = [PF(name=f, offset=4 * i, datatype=7, count=1) for i, f in enumerate(PADDED_FIELDS)]  # FLOAT32
    step = 4 * len(PADDED_FIELDS)
    data = rec.reshape(-1).view(np.uint8)
    return replace(msg, fields=fields, point_step=step, row_step=step * n, data=data)


def _timed_sim_class():
    from stack.recording.schemas import header
    from stack.ros2.robot_sim import RobotSim

    class TimedRobotSim(RobotSim):
        """RobotSim noting (header stamp, wall time at publish) of every cloud; ``cached``: publish the
        first rendered clouds again, restamped, instead of ray casting (a robot at rest sees the same)."""

        def __init__(self, *args: Any, cached: bool = False, padded: bool = True, **kwargs: Any) -> None:
            self.padded = padded
            self.clouds: list[tuple[float, float]] = []
            self._cache: list[Any] = []
            self.cloud_bytes: list[int] = []
            self._cached = cached
            super().__init__(*args, **kwargs)

        def prerender(self, n: int = 4) -> None:
            """Render ``n`` clouds at the current pose for the cached mode (before the clock starts)."""
            while len(self._cache) < n:
                self._cache.append(self._render())

        def _render(self) -> Any:
            from stack.recording.sensors import encode_scan

            scan = replace(self.sim.lidar_scan(), t=self.stamp(), frame=self.robot.lidar.frame)
            msg = encode_scan(scan)[0][2]
            return _padded(msg) if self.padded else msg

        def publish_scan(self) -> None:
            lidar = self.robot.lidar
            if self._cached:
                msg = self._cache[len(self.clouds) % len(self._cache)]
                msg = replace(msg, header=header(self.stamp(), lidar.frame))
            else:
                msg = self._render()
            self.clouds.append((self.stamp(), time.time()))
            self.cloud_bytes.append(len(msg.data))
            self._publish(lidar.topic, msg)

    return TimedRobotSim


def play(spec_json: str) -> None:
    """The robot process: wait for the service's cloud reader, run the simulator for ``seconds`` of real
    time, write the clouds' (stamp, publish wall time) to ``out``. ``spec_json``: the keys of
    :func:`_robot_process`."""
    from stack.core.robot_file import load_robot_file
    from stack.sim import SimConfig
    from stack.sim.config import LidarConfig

    spec = json.loads(spec_json)
    rows, cols = spec["lidar"]
    hz = float(spec["hz"])
    sim_config = SimConfig(lidar=LidarConfig(channels=rows, columns=cols, rate_hz=hz))
    physics_hz = hz * max(1, int(np.ceil(50.0 / hz)))  # a multiple of the scan rate: clouds on time
    sim = _timed_sim_class()(
        "easy",
        load_robot_file(spec["robot"]),
        sim_config=sim_config,
        physics_hz=physics_hz,
        cached=spec["cached"],
        padded=spec["padded"],
    )
    try:
        if spec["cached"]:
            sim.prerender()
        topic = sim.robot.lidar.topic
        end = time.monotonic() + 30.0
        while sim.matched(topic) == 0 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.3)
        sim.run(spec["seconds"])
        time.sleep(0.5)  # the last fragments reach the reader before the participant goes
    finally:
        sim.close()
    Path(spec["out"]).write_text(json.dumps({"clouds": sim.clouds, "bytes": sim.cloud_bytes}))


def _robot_process(
    robot: Path,
    out: Path,
    *,
    lidar: tuple[int, int],
    hz: float,
    seconds: float,
    cached: bool,
    padded: bool,
) -> subprocess.Popen:
    """The robot process of :func:`play` (``cached``: replay its first clouds)."""
    spec = {"robot": str(robot), "out": str(out), "lidar": list(lidar), "hz": hz, "seconds": seconds}
    spec.update(cached=cached, padded=padded)
    code = f"from app.perf.ros2 import play; play({json.dumps(json.dumps(spec))})"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", code], env=env)


def _clouds(out: Path) -> list[tuple[float, float]]:
    return [tuple(c) for c in json.loads(out.read_text())["clouds"]]


def _cloud_bytes(out: Path) -> float:
    """Median bytes of the ``data`` of the clouds a robot process published (the lower median: one cloud's
    size, whole points, since the clouds' sizes vary with the returns)."""
    sizes = sorted(json.loads(out.read_text())["bytes"])
    return float(sizes[(len(sizes) - 1) // 2]) if sizes else float("nan")


# -- the service side -----------------------------------------------------------------------------------
class _Chain:
    """Runner observer: when each scan, perception cloud, map, local plan and gate command reached the bus
    (monotonic s); scans, clouds and maps keyed by the time they carry (runner s: the cloud's receipt)."""

    def __init__(self) -> None:
        from stack.runtime.observer import RunnerObserver

        self.lock = threading.Lock()
        self.maps: list[tuple[float, float]] = []  # (costmap runner time, mono published)
        self.scans: dict[float, float] = {}  # scan runner time -> mono published
        self.clouds: dict[float, float] = {}  # cloud runner time -> mono published
        self.plans: list[float] = []
        self.cmds: list[float] = []
        chain = self

        class Observer(RunnerObserver):
            def on_publish(self, topic: str, value: Any, t: float) -> None:  # noqa: ARG002
                mono = time.monotonic()
                with chain.lock:
                    if topic == "scan":
                        chain.scans.setdefault(float(value.t), mono)
                    elif topic == "cloud":
                        chain.clouds.setdefault(float(value.t), mono)
                    elif topic == "map" and value.output.local_inflated is not None:
                        chain.maps.append((float(value.output.local_inflated.t), mono))
                    elif topic == "local_plan":
                        chain.plans.append(mono)
                    elif topic == "cmd":
                        chain.cmds.append(mono)

        self.observer = Observer()


class _Watcher:
    """A DDS participant receiving the local costmap (stamp, wall, mono) and cmd_vel (mono) as RViz or a
    base controller would."""

    def __init__(self, robot: Any) -> None:
        from stack.ros2 import COMMAND, LATCHED, Ros2Node, msgs

        self.node = Ros2Node(robot.dds, name="perf_ros2_watcher")
        self.lock = threading.Lock()
        self.costmaps: list[tuple[float, float, float]] = []
        self.twists: list[float] = []
        self.node.subscribe(robot.ros2.local_costmap_topic, msgs.OccupancyGrid, LATCHED, self._on_costmap)
        self.node.subscribe(robot.ros2.cmd_vel_topic, msgs.Twist, COMMAND, self._on_twist)

    def _on_costmap(self, msg: Any, mono: float) -> None:
        from stack.ros2.node import to_seconds

        with self.lock:
            self.costmaps.append((to_seconds(msg.header.stamp), time.time(), mono))

    def _on_twist(self, msg: Any, mono: float) -> None:  # noqa: ARG002
        with self.lock:
            self.twists.append(mono)


def _stats(values: list[float]) -> dict[str, float | int]:
    a = np.asarray(values, float)
    if not a.size:
        return {"median": float("nan"), "p99": float("nan"), "n": 0}
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "n": int(a.size)}


def _after(times: list[float], t: float) -> float | None:
    """The first of the sorted ``times`` at or after ``t``."""
    i = bisect.bisect_left(times, t)
    return times[i] if i < len(times) else None


def latencies(
    clouds: list[tuple[float, float]],
    costmaps: list[tuple[float, float, float]],
    *,
    maps: list[tuple[float, float]],
    plans: list[float],
    cmds: list[float],
    twists: list[float],
    period: float,
    wall_minus_mono: float,
    wall_of_runner: float,
    scans: dict[float, float] | None = None,
    bus_clouds: dict[float, float] | None = None,
) -> dict[str, list[float]]:
    """Milliseconds from each matched scan's publication to: ``receipt`` (the service's DDS reader),
    ``scan`` and ``cloud`` (the source's scan and the perception cloud on the runner's bus, for the scans
    found in ``scans`` / ``bus_clouds``: runner time -> bus mono), ``map`` (its map on the runner's bus),
    ``costmap`` (the watcher's receipt), and for each scan with a ``cmd_vel`` (see the module docstring)
    also ``plan`` and ``cmd`` (its local plan and gate command on the bus).

    ``clouds``: (stamp, publish wall); ``maps``: (costmap runner time = the cloud's receipt, bus mono);
    ``costmaps``: (header stamp, receipt wall, receipt mono); ``plans`` / ``cmds`` / ``twists``: sorted mono
    times; ``wall_minus_mono``: wall - monotonic clock; ``wall_of_runner``: wall time at runner time 0.
    A map's cloud is the newest published before the map's receipt time (none when that is over a period
    earlier); its costmap is the first whose header stamp lies at or after that receipt time and before
    the next map's (the outputs stamp a little late, never early)."""
    pub = sorted(w for _, w in clouds)
    keys = ("receipt", "scan", "cloud", "map", "costmap", "plan", "cmd", "cmd_vel")
    out: dict[str, list[float]] = {k: [] for k in keys}
    received = sorted((wall_of_runner + t, mono, t) for t, mono in maps)
    stamps = sorted(costmaps)
    for k, (rx, bus, t_map) in enumerate(received):
        i = bisect.bisect_right(pub, rx) - 1
        if i < 0 or rx - pub[i] > period:
            continue
        nxt = received[k + 1] if k + 1 < len(received) else (np.inf, np.inf, None)
        j = bisect.bisect_left(stamps, (rx - 1e-3,))
        if j == len(stamps) or stamps[j][0] >= nxt[0]:
            continue  # not published (the outputs' map rate) or not received

        def ms(mono: float, i: int = i) -> float:
            return (mono + wall_minus_mono - pub[i]) * 1000.0

        out["receipt"].append((rx - pub[i]) * 1000.0)
        for key, seen in (("scan", scans), ("cloud", bus_clouds)):
            if seen is not None and t_map in seen:
                out[key].append(ms(seen[t_map]))
        out["map"].append(ms(bus))
        out["costmap"].append((stamps[j][1] - pub[i]) * 1000.0)
        plan = _after(plans, bus)
        if plan is None or plan > nxt[1]:
            continue  # the next map came first: this scan's map drove no plan of its own
        cmd = _after(cmds, plan)
        twist = None if cmd is None else _after(twists, cmd)
        if twist is not None:
            out["plan"].append(ms(plan))
            out["cmd"].append(ms(cmd))
            out["cmd_vel"].append(ms(twist))
    return out


def _robot_file(tmp: Path, domain: int) -> Path:
    import yaml

    from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
    from stack.ros2.config import loopback_config

    robot = load_robot_file(SIM_ROBOT_FILE)
    ros2 = robot.ros2.model_copy(update={"map_rate_hz": 20.0})  # every map, not 2 a second
    robot = robot.model_copy(update={"dds": loopback_config(domain), "ros2": ros2})
    path = tmp / "robot.yaml"
    path.write_text(yaml.safe_dump(robot.model_dump(mode="json")))
    return path


def _wait(cond, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise RuntimeError(f"perf ros2: timed out waiting for {what}")
        time.sleep(0.05)


def _heartbeat(nav: Any, stop: threading.Event) -> None:
    """The console's deadman renewal, every 0.25 s until ``stop``."""
    while not stop.wait(0.25):
        nav.heartbeat()


class _Rig:
    """The service (pipeline, outputs, observer) and the DDS watcher on the loopback domain."""

    def __init__(self, args: argparse.Namespace, tmp: Path) -> None:
        from stack.bench.protocol import stack_config
        from stack.core.robot_file import load_robot_file
        from stack.ros2.outputs import Ros2Outputs
        from stack.runtime import NavStack
        from stack.runtime.stages.ros2_source import ros2_config

        rows, _, cols = args.lidar.lower().partition("x")
        self.args, self.tmp, self.lidar = args, tmp, (int(rows), int(cols))
        self.robot_path = _robot_file(tmp, args.domain)
        robot = load_robot_file(self.robot_path)
        self.topic = robot.lidar.topic
        nav = NavStack(ros2_config(stack_config(args.preset, "easy"), str(self.robot_path)), world="ros2")
        self.nav = nav
        self.outputs = Ros2Outputs(  # as serve --source ros2 wires them
            robot,
            stats=nav.runner.stats,
            goals=lambda x, y, frame: nav.set_goal(x, y, frame=frame),
            goal_gate=lambda: None if nav.drive_status()["armed"] else "robot not armed",
        )
        self.chain = _Chain()
        nav.runner.add_observer(self.outputs)
        nav.runner.add_observer(self.chain.observer)
        self.watcher = _Watcher(robot)

    def start(self) -> None:
        self.nav.start()
        self.outputs.start()

    def close(self) -> None:
        self.watcher.node.close()
        self.outputs.close()
        self.nav.stop()

    def _robot(self, name: str, hz: float, seconds: float, *, cached: bool) -> tuple[subprocess.Popen, Path]:
        out = self.tmp / f"{name}.json"
        proc = _robot_process(
            self.robot_path, out, lidar=self.lidar, hz=hz, seconds=seconds, cached=cached,
            padded=not self.args.xyz_only,
        )  # fmt: skip
        return proc, out

    def latency_phase(self) -> dict:
        """Drive to the goal for ``--seconds`` at ``--hz``; the latencies of the module docstring."""
        from stack.worlds import load_world

        args, nav = self.args, self.nav
        proc, out = self._robot("latency", args.hz, args.seconds, cached=False)
        beats = threading.Event()
        stages: dict[str, dict[str, Any]] = {}
        try:
            _wait(lambda: nav.latest("map") is not None or proc.poll() is not None, 60.0, "a first costmap")
            if proc.poll() is not None:
                raise RuntimeError(f"perf ros2: the robot process exited ({proc.returncode})")
            nav.arm()
            threading.Thread(target=_heartbeat, args=(nav, beats), name="perf-heartbeat", daemon=True).start()
            g = load_world(GOAL[0]).spec.goals[GOAL[1]]
            nav.set_goal(float(g.x), float(g.y))
            t0 = time.monotonic()
            while proc.poll() is None and time.monotonic() < t0 + args.seconds + 90.0:
                if time.monotonic() < t0 + 0.8 * args.seconds:  # windowed rates, while the clouds come
                    stages = nav.runner.stats()
                time.sleep(0.5)
        finally:
            beats.set()
            _end(proc)
        nav.cancel_goal("perf: latency phase over")
        nav.stop_robot("perf: latency phase over")
        time.sleep(0.3)
        clouds = _clouds(out)
        clouds = [c for c in clouds if c[1] >= clouds[0][1] + args.warmup] if clouds else clouds
        chain, watcher = self.chain, self.watcher
        with chain.lock, watcher.lock:
            maps, plans, cmds = list(chain.maps), sorted(chain.plans), sorted(chain.cmds)
            scans, bus_clouds = dict(chain.scans), dict(chain.clouds)
            costmaps, twists = list(watcher.costmaps), sorted(watcher.twists)
        lat = latencies(
            clouds, costmaps, maps=maps, plans=plans, cmds=cmds, twists=twists, period=1.0 / args.hz,
            wall_minus_mono=time.time() - time.monotonic(), wall_of_runner=time.time() - nav.runner.now(),
            scans=scans, bus_clouds=bus_clouds,
        )  # fmt: skip
        return {
            "hz": args.hz,
            "seconds": args.seconds,
            "scans": len(clouds),
            "cloud_bytes": _cloud_bytes(out),
            "costmaps": len(costmaps),
            **{f"scan_to_{k}_ms": _stats(v) for k, v in lat.items()},
            # the outputs' own share, per scan (the lists are aligned): the map on the bus to its
            # costmap at the watcher, the gate's command on the bus to the cmd_vel twist after it
            "map_to_costmap_ms": _stats([c - m for c, m in zip(lat["costmap"], lat["map"], strict=True)]),
            "cmd_to_cmd_vel_ms": _stats([v - c for v, c in zip(lat["cmd_vel"], lat["cmd"], strict=True)]),
            "targets": {"scan_to_costmap_median_ms": TARGET_SCAN_TO_COSTMAP_MS},
            "stages": {
                name: {k: st.get(k) for k in ("hz", "latency_ms", "latency_p95_ms")}
                for name, st in stages.items()
            },
        }

    def sweep_phase(self) -> list[dict]:
        """``--sweep-count`` replayed clouds at each ``--sweep`` rate: sent, received, achieved rate."""
        args, source = self.args, self.nav.stages[0]
        rows = []
        for k, hz in enumerate(float(r) for r in args.sweep.split(",") if r.strip()):
            before = source.topics()[self.topic]["received"]
            proc, out = self._robot(f"sweep{k}", hz, args.sweep_count / hz, cached=True)
            try:
                proc.wait(timeout=args.sweep_count / hz + 90.0)
            finally:
                _end(proc)
            time.sleep(0.3)
            walls = [w for _, w in _clouds(out)]
            achieved = (len(walls) - 1) / (walls[-1] - walls[0]) if len(walls) > 1 else float("nan")
            received = source.topics()[self.topic]["received"] - before
            rows.append({"hz": hz, "achieved_hz": achieved, "sent": len(walls), "received": received})
        return rows


def _end(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(5)


def run(args: argparse.Namespace) -> dict:
    switch = sys.getswitchinterval()
    sys.setswitchinterval(args.switch_interval)  # as serve sets it for its stage threads
    with tempfile.TemporaryDirectory(prefix="perf-ros2-") as d:
        rig = _Rig(args, Path(d))
        try:
            rig.start()
            latency = rig.latency_phase()
            sweep = rig.sweep_phase()
        finally:
            rig.close()
            sys.setswitchinterval(switch)
    clean = [r["achieved_hz"] for r in sweep if r["sent"] > 1 and r["received"] >= r["sent"]]
    rows, cols = rig.lidar
    return {
        "domain_id": args.domain,
        "lidar": [rows, cols],
        "cloud_bytes": latency["cloud_bytes"],
        "latency": latency,
        "sweep": sweep,
        "max_rate_without_drops_hz": round(max(clean), 1) if clean else None,
    }


def format_text(result: dict) -> str:
    lat = result["latency"]
    rows, cols = result["lidar"]
    r, bus = lat["scan_to_receipt_ms"], lat["scan_to_map_ms"]
    c, m = lat["scan_to_costmap_ms"], lat["scan_to_cmd_vel_ms"]
    target = lat["targets"]["scan_to_costmap_median_ms"]
    lines = [
        f"ROS 2 loop on loopback DDS, {rows} x {cols} scans ({result['cloud_bytes'] / 1e6:.2f} MB clouds), "
        f"{lat['hz']:g} Hz for {lat['seconds']:g} s: {lat['scans']} scans, {lat['costmaps']} costmaps",
        f"  scan -> receipt  median {r['median']:7.1f} ms  p99 {r['p99']:7.1f} ms  (n={r['n']})"
        "   (the service's DDS reader)",
        f"  scan -> map      median {bus['median']:7.1f} ms  p99 {bus['p99']:7.1f} ms  (n={bus['n']})"
        "   (the map on the runner's bus)",
        f"  scan -> costmap  median {c['median']:7.1f} ms  p99 {c['p99']:7.1f} ms  (n={c['n']})"
        f"   target median <= {target:g} ms: {'met' if c['median'] <= target else 'NOT met'}",
        f"  scan -> cmd_vel  median {m['median']:7.1f} ms  p99 {m['p99']:7.1f} ms  (n={m['n']})",
    ]
    if "scan_to_scan_ms" in lat:  # where the time goes: each step's median, from the scan's publication
        med = {k: lat[f"scan_to_{k}_ms"]["median"] for k in ("receipt", "scan", "cloud", "map", "costmap")}
        chain = {k: lat[f"scan_to_{k}_ms"]["median"] for k in ("plan", "cmd", "cmd_vel")}
        lines.append(
            "  medians from the scan (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in med.items())
            + "; " + ", ".join(f"{k} {v:.1f}" for k, v in chain.items())
            + "  (receipt: DDS reader; scan / cloud / map / plan / cmd: on the runner's bus)"
        )  # fmt: skip
        mc, cc = lat["map_to_costmap_ms"], lat["cmd_to_cmd_vel_ms"]
        lines.append(
            f"  the outputs' share: map -> costmap median {mc['median']:.1f} ms p99 {mc['p99']:.1f} ms, "
            f"gate cmd -> cmd_vel median {cc['median']:.1f} ms p99 {cc['p99']:.1f} ms"
        )
    stages = ", ".join(
        f"{name} {st['latency_ms']:.0f}"
        for name, st in lat["stages"].items()
        if st.get("latency_ms") is not None
    )
    lines.append(f"  stage step latency (ms, runner's median): {stages}")
    if result["sweep"]:
        lines.append("PointCloud2 rate sweep (robot at rest, clouds replayed):")
        for r in result["sweep"]:
            lines.append(
                f"  {r['hz']:5.1f} Hz (achieved {r['achieved_hz']:5.1f}): {r['received']} of {r['sent']} "
                f"received{'' if r['received'] >= r['sent'] else '  DROPS'}"
                f"{'  (the publisher fell behind)' if r['achieved_hz'] < 0.95 * r['hz'] else ''}"
            )
        best = result["max_rate_without_drops_hz"]
        lines.append(f"  largest rate without drops (achieved): {'none' if best is None else f'{best:g} Hz'}")
    return "\n".join(lines)
