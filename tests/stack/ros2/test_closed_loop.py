"""Closed loop over DDS alone: the simulator plays the robot in its own OS process (``python -m
stack.ros2.robot_sim``: it subscribes to ``cmd_vel`` and publishes odometry, tf and 32 x 512 clouds on
loopback DDS), and the service's pipeline runs in this process as ``serve --source ros2`` builds it (the
threaded runner under ``NavStack`` with the ROS 2 outputs as its observer). The operator arms the robot,
keeps renewing the heartbeat and sets the easy world's 10 m goal; the drive succeeds as in the benchmark:
the goal reached, the simulator's true pose (read from its status file, never from DDS) within the success
radius, no collision."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from stack.bench.protocol import Protocol, stack_config
from stack.config import apply_params
from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
from stack.ros2.outputs import Ros2Outputs
from stack.runtime import NavStack
from stack.runtime.stages.ros2_source import ros2_config
from stack.worlds import load_world

ROOT = Path(__file__).resolve().parents[3]
#: Wall-clock budget of the drive (s): generous, the machine may be loaded; the drive itself takes ~15 s.
DRIVE_DEADLINE_S = 150.0
#: The simulator's LiDAR: a quarter of the 128 x 512 default keeps the simulator process (ray casting)
#: and the pipeline in real time on a loaded 2-core machine; the drive is scored the same way.
LIDAR = "32x512"
#: Seconds one step may run before its stage counts as stalled (the default's 0.5 s is a robot's).
STALL_MIN_S = 3.0
#: The deadman in force (s); the test renews it every 0.25 s (the default with arming: 1 s).
HEARTBEAT_TIMEOUT_S = 5.0


def _poll(cond, timeout: float, what: str, proc: subprocess.Popen | None = None, state=lambda: ""):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the simulator process exited ({proc.returncode}) waiting for {what}")
        value = cond()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}; {state()}")


def _state(nav: NavStack, status_file: Path) -> str:
    """What a failed wait reports: the robot's truth, the goal, the drive, the last command, the inputs."""
    source = next(s for s in nav.stages if s.name == "source")
    rates = {topic: (t["rate_hz"], t["stale"]) for topic, t in source.topics().items()}
    cmd = nav.latest("cmd")
    return (
        f"simulator {_read_status(status_file)}; goal {nav.current_goal()}; drive {nav.drive_status()}; "
        f"cmd {cmd}; inputs (rate Hz, stale) {rates}"
    )


def _read_status(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


@pytest.fixture
def robot_path(tmp_path, dds_config):
    robot = load_robot_file(SIM_ROBOT_FILE).model_copy(update={"dds": dds_config})
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(robot.model_dump(mode="json")))
    return path


@pytest.fixture
def robot_process(robot_path, tmp_path):
    """The simulator as a ROS 2 robot in its own process; yields (process, status file)."""
    status = tmp_path / "sim_status.json"
    log = (tmp_path / "robot_sim.log").open("w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "stack.ros2.robot_sim", "--robot", str(robot_path), "--world", "easy"]
        + ["--lidar", LIDAR, "--status", str(status), "--status-interval", "0.1"],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        yield proc, status
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
        log.close()


@pytest.mark.slow
def test_the_service_drives_the_simulator_process_to_the_10m_goal_over_dds(robot_path, robot_process):
    proc, status_file = robot_process
    world = load_world("easy")
    g = world.spec.goals["10m"]
    goal = (float(g.x), float(g.y))
    # a step starved of CPU for 0.5 s stalls its stage, a heartbeat thread starved for 1 s lapses the
    # deadman, and either stops the robot (as it should on a robot); on a loaded test machine that is the
    # machine, not the loop under test (the two-process e2e tests time those stops): both are widened
    config = apply_params(
        stack_config("lidar-sim-tuned", "easy"),
        {"safety.stall_min_s": STALL_MIN_S, "safety.heartbeat_timeout_s": HEARTBEAT_TIMEOUT_S},
    )
    config = ros2_config(config, str(robot_path))
    nav = NavStack(config, world="ros2")
    outputs = Ros2Outputs(  # as `serve --source ros2` wires them
        load_robot_file(robot_path),
        stats=nav.runner.stats,
        goals=lambda x, y, frame: nav.set_goal(x, y, frame=frame),
        goal_gate=lambda: None if nav.drive_status()["armed"] else "robot not armed",
    )
    nav.runner.add_observer(outputs)
    stop_heartbeat = threading.Event()

    def heartbeat() -> None:  # the console's deadman renewal
        while not stop_heartbeat.wait(0.25):
            nav.heartbeat()

    beats = threading.Thread(target=heartbeat, name="test-heartbeat", daemon=True)
    try:
        nav.start()
        outputs.start()
        _poll(lambda: nav.latest("map") is not None, 60, "a costmap from the robot's clouds", proc)
        assert nav.drive_status()["armed"] is False  # a live robot waits for the operator
        # zero twists while disarmed (the status file is rewritten every 0.1 s: wait for one that has them)
        start = _poll(
            lambda: (s := _read_status(status_file)) is not None and s["commands_received"] > 0 and s,
            20,
            "the simulator to report the zero twists it received",
            proc,
        )
        assert math.dist(start["pose"][:2], (0.0, 0.0)) < 0.05  # and it has not moved

        nav.arm()
        beats.start()
        gid = nav.set_goal(*goal)
        ended = _poll(
            lambda: (
                ((s := _read_status(status_file)) is not None and s["collision"] is not None)
                or ((cur := nav.current_goal()) is not None and cur.id == gid and cur.state != "active")
            ),
            DRIVE_DEADLINE_S,
            "the goal to end",
            proc,
            state=lambda: _state(nav, status_file),
        )
        assert ended
        cur = nav.current_goal()
        # the benchmark's settle: the gate now holds zero; the robot comes to rest
        _poll(
            lambda: (s := _read_status(status_file)) is not None and abs(s["v"]) < Protocol().stop_speed,
            10,
            "the robot to stop",
            proc,
        )
        final = _read_status(status_file)
        assert final["collision"] is None, final["collision"]
        assert cur.id == gid and cur.state == "succeeded", cur
        assert math.dist(final["pose"][:2], goal) <= Protocol().success_radius, (final["pose"], goal)
        assert math.dist(final["pose"][:2], (0.0, 0.0)) > 10.0  # the robot itself drove there
        drive = nav.drive_status()
        assert drive["armed"] is True and drive["heartbeat_timeout_s"] == HEARTBEAT_TIMEOUT_S  # renewed
    finally:
        stop_heartbeat.set()
        outputs.close()
        nav.stop()
