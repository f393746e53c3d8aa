"""``offroad-nav serve --source ros2`` in its own OS process, driven over loopback DDS by this process as a
robot would be: the simulator plays the robot (odometry, tf, tf_static, LiDAR clouds; the cloud stream can
be paused), a goal is set over REST, the robot is armed and its deadman renewed.

What the robot receives on ``cmd_vel``: only zero twists while disarmed, non-zero ones once armed, and zero
twists within 200 ms (measured here, on the receive side, from the event to the first twist of the zero run
that follows it) of ``POST /drive/stop``, of its clouds going stale, and of its heartbeat lapsing. The
latched global OccupancyGrid equals the service's own ``GET /costmap`` cell for cell (Nav2's values); the
local one, Nav2's inflated grid, is the REST layer's raw costmap with inflation's costs added.
A goal on ``goal_pose`` is refused while disarmed and starts navigation while armed; ``/status`` shows the
ROS 2 outputs (``ros2.outputs``) and a publisher on a subscribed topic under another type.
"""

from __future__ import annotations

import base64
import os
import subprocess
import sys
import threading
import time
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import yaml

from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
from stack.recording.navigation import NAV2_OCCUPANCY
from stack.ros2 import COMMAND, LATCHED, RELIABLE, SENSOR, Ros2Node, loopback_config, msgs
from stack.ros2.robot_sim import RobotSim
from tests.app.test_live import _free_port, poll
from tests.stack.ros2.conftest import SESSION_DOMAIN

ROOT = Path(__file__).resolve().parents[3]
TOKEN = "ros2-e2e-token-1234"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
#: The issue's bound (s) from a stop condition to the zero twist the robot receives.
STOP_BOUND_S = 0.2
#: How long (s) a zero run must last after a stop before it is measured (a later non-zero twist fails it).
SETTLE_S = 0.6
GOAL = (20.0, 0.0)


class PausableRobot(RobotSim):
    """The simulator robot whose LiDAR can be silenced, noting when its last cloud went."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        self.scans_paused = False
        self.last_scan = -np.inf
        self._scan_lock = threading.Lock()
        super().__init__(*args, **kw)

    def publish_scan(self) -> None:
        with self._scan_lock:
            if self.scans_paused:
                return
            super().publish_scan()
            self.last_scan = time.monotonic()

    def pause_scans(self) -> float:
        """Publish no more clouds; the monotonic time the last one was sent (none is on its way after)."""
        with self._scan_lock:
            self.scans_paused = True
            return self.last_scan

    def resume_scans(self) -> None:
        with self._scan_lock:
            self.scans_paused = False


class Received:
    """Every message of one subscription with its monotonic receive time (a DDS thread appends)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.items: list[tuple[float, Any]] = []

    def __call__(self, msg: Any, mono: float) -> None:
        with self.lock:
            self.items.append((mono, msg))

    def since(self, t: float) -> list[tuple[float, Any]]:
        with self.lock:
            return [(m, msg) for m, msg in self.items if m > t]

    def last(self) -> tuple[float, Any] | None:
        with self.lock:
            return self.items[-1] if self.items else None


class Deadman:
    """Renews the service's heartbeat every ``period_s`` from a thread; ``last_sent`` is the monotonic time
    the newest renewal request left (the deadman counts from its receipt, which is later)."""

    def __init__(self, url: str, period_s: float = 0.25) -> None:
        self.client = httpx.Client(base_url=url, timeout=5, headers=AUTH)
        self.period_s = period_s
        self.last_sent = -np.inf
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="deadman", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            sent = time.monotonic()
            r = self.client.post("/drive/heartbeat")
            if not r.is_success:
                self.error = f"POST /drive/heartbeat: {r.status_code} {r.text}"
                return
            self.last_sent = sent
            self._stop.wait(self.period_s)

    def stop(self) -> float:
        """Stop renewing; the monotonic time the last renewal was sent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(10)
            self._thread = None
        assert self.error is None, self.error
        return self.last_sent

    def close(self) -> None:
        self.stop()
        self.client.close()


class Drive:
    """The running service, the robot and what the robot receives."""

    def __init__(self, proc: subprocess.Popen, client: httpx.Client, robot: PausableRobot, url: str) -> None:
        self.proc, self.client, self.robot = proc, client, robot
        self.twists, self.local, self.global_ = Received(), Received(), Received()
        node = robot.binding.node
        node.subscribe("/cmd_vel", msgs.Twist, COMMAND, self.twists)
        node.subscribe("/local_costmap/costmap", msgs.OccupancyGrid, LATCHED, self.local)
        node.subscribe("/global_costmap/costmap", msgs.OccupancyGrid, LATCHED, self.global_)
        self.goal_pose = node.publisher("/goal_pose", msgs.PoseStamped, RELIABLE)
        self.deadman = Deadman(url)
        self.latencies: dict[str, float] = {}

    def status(self) -> dict[str, Any]:
        return self.client.get("/status").json()

    def post(self, path: str, **kw: Any) -> httpx.Response:
        r = self.client.post(path, headers=AUTH, **kw)
        assert r.status_code < 300, (path, r.status_code, r.text)
        return r

    def reason_shows(self, reason: str) -> None:
        """Wait for ``/status`` to give ``reason`` for the zero command (a stage stalled for a moment on a
        loaded machine names itself instead while it lasts)."""
        poll(lambda: self.status()["command"]["reason"] == reason, timeout=15)

    def moving_since(self, t: float, timeout: float = 30.0) -> None:
        """Wait for a non-zero twist received after monotonic ``t``."""
        poll(lambda: any(_moving(m) for _, m in self.twists.since(t)), timeout=timeout)

    def stop_latency(self, event: float, *, timeout: float = 15.0) -> float:
        """Seconds from monotonic ``event`` to the first twist received after it from which on every twist
        is zero, once that zero run has lasted ``SETTLE_S`` (a robot already stopped for another reason at
        the event counts from the first twist after it)."""

        def settled() -> float | None:
            got = self.twists.since(event)
            moving = [m for m, msg in got if _moving(msg)]
            start = max(moving, default=event)
            zeros = [m for m, _ in got if m > start]
            if not zeros or zeros[-1] - zeros[0] < SETTLE_S:
                return None
            return zeros[0] - event

        first = poll(lambda: (lat := settled()) is not None and (lat,), timeout=timeout)[0]
        return float(first)

    def runner_start(self, samples: int = 5) -> float:
        """The monotonic instant the service's runner clock started (its time is monotonic since then), at
        most late by the freshest of ``samples`` ``/status`` snapshots' age (the front serves a snapshot)."""
        starts = []
        for _ in range(samples):
            runner_now = self.status()["t"]
            starts.append(time.monotonic() - runner_now)  # >= the start: the snapshot is older than now
            time.sleep(0.03)
        return min(starts)

    def final_costmap(self, received: Received, layer: str) -> tuple[dict[str, Any], Any, float]:
        """(REST raw costmap of ``layer``, the OccupancyGrid received last, REST stamp minus header stamp
        on one clock: :meth:`runner_start`'s error) while no new map is made
        (clouds paused): once the newest map is older than the outputs' costmap period and a grid arrived
        after it was made, that grid is the newest map's."""
        period = 1.0 / self.robot.robot.ros2.map_rate_hz

        def final() -> tuple | None:
            body = self.client.get("/costmap", params={"layer": layer, "format": "raw"}).json()
            made = body["stamp"] + self.runner_start()  # monotonic, this process's clock
            last = received.last()
            if last is None or last[0] < made or time.monotonic() < made + period + 0.5:
                return None
            again = self.client.get("/costmap", params={"layer": layer, "format": "raw"}).json()
            assert again["stamp"] == body["stamp"], "a new map while the clouds are paused"
            grid = last[1]
            header = grid.header.stamp.sec + grid.header.stamp.nanosec * 1e-9
            return body, grid, made + (time.time() - time.monotonic()) - header

        return poll(final, timeout=15.0, every=0.2)


def _moving(twist: Any) -> bool:
    return abs(twist.linear.x) > 1e-6 or abs(twist.angular.z) > 1e-6


def _cells(body: dict[str, Any]) -> np.ndarray:
    raw = np.frombuffer(zlib.decompress(base64.b64decode(body["data"])), np.uint8)
    return raw.reshape(body["height"], body["width"])


def _same_geometry(body: dict[str, Any], grid: Any) -> None:
    info = grid.info
    assert (info.width, info.height) == (body["width"], body["height"])
    assert info.resolution == pytest.approx(body["resolution"], abs=1e-6)
    assert (info.origin.position.x, info.origin.position.y) == pytest.approx(tuple(body["origin"]), abs=1e-6)
    assert grid.header.frame_id == body["frame"]


@pytest.fixture(scope="module")
def drive(tmp_path_factory) -> Iterator[Drive]:
    from stack.sim import SimConfig
    from stack.sim.config import LidarConfig

    tmp = tmp_path_factory.mktemp("serve_ros2")
    robot = load_robot_file(SIM_ROBOT_FILE)
    robot = robot.model_copy(
        update={
            "dds": loopback_config(SESSION_DOMAIN),
            "ros2": robot.ros2.model_copy(update={"goal_input": True}),
        }
    )
    path = tmp / "robot.yaml"
    path.write_text(yaml.safe_dump(robot.model_dump(mode="json")))
    port = _free_port()
    cmd = [
        sys.executable,
        "-m",
        "app.cli",
        "--log-level",
        "WARNING",
        "serve",
        "--source",
        "ros2",
        "--robot",
        str(path),
        "--port",
        str(port),
        "--no-viewer",
        "--preset",
        "sim-tuned",
        "--fresh",
        "--state-file",
        str(tmp / "state.json"),
        "--presets-dir",
        str(tmp / "presets"),
    ]
    log = (tmp / "serve.log").open("w")
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env={**os.environ, "OFFROAD_NAV_TOKEN": TOKEN}, stdout=log, stderr=subprocess.STDOUT
    )
    light = SimConfig(threads=1, lidar=LidarConfig(channels=16, columns=256))
    sim = PausableRobot("easy", load_robot_file(path), sim_config=light)
    url = f"http://127.0.0.1:{port}"
    client = httpx.Client(base_url=url, timeout=10)
    d = Drive(proc, client, sim, url)
    try:
        sim.start()

        def up() -> bool:
            try:
                s = client.get("/status").json()
            except httpx.HTTPError:
                assert proc.poll() is None, (tmp / "serve.log").read_text()
                return False
            return s["stages"]["mapping"]["steps"] > 0

        poll(up, timeout=90, every=0.2)
        yield d
    finally:
        d.deadman.close()
        client.close()
        sim.close()
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)
        log.close()


def _goal_active(d: Drive, x: float, y: float) -> Callable[[], bool]:
    def check() -> bool:
        g = d.status()["goal"]
        return g is not None and g["state"] == "active" and (g["x"], g["y"]) == pytest.approx((x, y))

    return check


def test_goal_pose_is_refused_while_disarmed(drive):
    d = drive
    assert d.status()["drive"]["armed"] is False
    poll(lambda: d.goal_pose.matched() > 0, timeout=10)
    before = d.status()["ros2"]["outputs"]["goal_input"]
    msg = msgs.PoseStamped(header=msgs.Header(frame_id="odom"), pose=msgs.Pose(position=msgs.Point(x=7.0)))
    d.goal_pose.publish(msg)
    after = poll(
        lambda: (g := d.status()["ros2"]["outputs"]["goal_input"])["rejected"] > before["rejected"] and g,
        timeout=10,
    )
    assert after["accepted"] == before["accepted"]
    assert "not armed" in after["last_rejection"]
    goal = d.status()["goal"]
    assert goal is None or (goal["x"], goal["y"]) != pytest.approx((7.0, 0.0))


def test_drive_over_dds_arm_stop_stale_scans_heartbeat_and_costmaps(drive):
    d = drive
    # disarmed, with a goal: the robot receives only zero twists
    t_goal = time.monotonic()
    d.post("/goals", json={"x": GOAL[0], "y": GOAL[1]})
    poll(_goal_active(d, *GOAL), timeout=10)
    poll(lambda: d.status()["stages"]["local_planner"]["steps"] > 0, timeout=30)
    poll(lambda: len(d.twists.since(t_goal)) >= 20, timeout=10)
    assert not any(_moving(m) for _, m in d.twists.since(t_goal - 5.0))
    d.reason_shows("disarmed")

    # armed, heartbeat renewed: non-zero twists
    t_arm = time.monotonic()
    d.post("/drive/arm")
    d.deadman.start()
    d.moving_since(t_arm)

    # (a) the operator's stop
    t_stop = time.monotonic()
    d.post("/drive/stop")
    d.latencies["stop"] = d.stop_latency(t_stop)
    assert d.status()["drive"]["reason"] == "operator_stop"

    # re-armed; (b) the clouds stop: stale once the newest cloud is older than the perception timeout
    t_arm = time.monotonic()
    d.post("/drive/arm")
    d.moving_since(t_arm)
    timeout = d.status()["inputs"]["cloud"]["timeout_s"]
    event = d.robot.pause_scans() + timeout
    d.latencies["stale_scans"] = d.stop_latency(event)
    d.reason_shows("stale_perception")

    # no cloud, no new map: the latched grids received are the service's newest costmaps
    body, grid, diff = d.final_costmap(d.global_, "global")
    _same_geometry(body, grid)
    assert -0.02 < diff < 0.25  # the same instant (+ the freshest /status snapshot's age)
    np.testing.assert_array_equal(grid.data, NAV2_OCCUPANCY[_cells(body)].reshape(-1))
    d.latencies["global_costmap_stamp_offset"] = diff
    body, grid, diff = d.final_costmap(d.local, "local")
    _same_geometry(body, grid)
    assert -0.02 < diff < 0.25
    # the REST layer is the raw local costmap, the topic Nav2's inflated one: inflation only raises a cost
    raw, sent = _cells(body), grid.data.reshape(body["height"], body["width"])
    known = raw != 255
    assert np.all(sent[known] >= NAV2_OCCUPANCY[raw[known]])
    assert np.all(sent[raw == 254] == 100)
    assert (raw == 254).any()

    # (c) clouds again: moving; the heartbeat lapses
    t_resume = time.monotonic()
    d.robot.resume_scans()
    d.moving_since(t_resume)
    last_beat = d.deadman.stop()
    hb_timeout = d.status()["drive"]["heartbeat_timeout_s"]
    event = last_beat + hb_timeout
    d.latencies["heartbeat_lapse"] = d.stop_latency(event)
    drive_state = d.status()["drive"]
    assert (drive_state["armed"], drive_state["reason"]) == (False, "heartbeat_lapsed")

    print(f"stop latencies (s, receive side): {d.latencies}")  # the measurement, shown with -s
    for what in ("stop", "stale_scans", "heartbeat_lapse"):
        assert d.latencies[what] <= STOP_BOUND_S, (what, d.latencies)

    outputs = d.status()["ros2"]["outputs"]
    assert outputs["published"]["cmd"] > 50 and outputs["published"]["global_costmap"] >= 1
    assert outputs["failures"] == {}


def test_goal_pose_starts_navigation_while_armed(drive):
    d = drive
    t_arm = time.monotonic()
    d.post("/drive/arm")
    d.deadman.start()
    poll(lambda: d.status()["drive"]["armed"], timeout=10)  # the gate applies the arm on its next tick
    before = d.status()["ros2"]["outputs"]["goal_input"]
    msg = msgs.PoseStamped(
        header=msgs.Header(frame_id="odom"), pose=msgs.Pose(position=msgs.Point(x=15.0, y=2.0))
    )
    d.goal_pose.publish(msg)
    poll(_goal_active(d, 15.0, 2.0), timeout=10)
    after = d.status()["ros2"]["outputs"]["goal_input"]
    assert after["rejected"] == before["rejected"], after
    assert after["accepted"] == before["accepted"] + 1
    d.moving_since(t_arm)
    d.post("/drive/stop")
    d.deadman.stop()


def test_a_foreign_type_on_a_subscribed_topic_shows_in_status(drive):
    node = Ros2Node(loopback_config(SESSION_DOMAIN), name="foreign")
    try:
        node.publisher("/ground_truth/odom", msgs.Image, SENSOR)  # the state topic, under another type
        found = poll(lambda: drive.status()["stages"]["source"]["type_mismatches"], timeout=15)
        assert {
            "topic": "/ground_truth/odom",
            "ours": "nav_msgs/msg/Odometry",
            "theirs": "sensor_msgs/msg/Image",
        } in found
    finally:
        node.close()
