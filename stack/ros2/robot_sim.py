"""The built-in simulator playing a ROS 2 robot over DDS: it subscribes to ``cmd_vel`` and publishes its
sensors on the robot file's topics, as a real robot's drivers would, so the stack can run closed loop
through DDS alone (``source.kind: ros2``) and tests and benchmarks can measure the wire.

Published: the robot state as ``nav_msgs/Odometry`` on ``state_topic`` (when the file names one) and as tf
``odom -> base_link``, the noisy IMU / wheel odometry / GNSS of :mod:`stack.sim.sensors` on the topics the
file names for them, the sensor mounts on ``tf_static`` (latched), LiDAR clouds (``PointCloud2``) and, with
``camera=True``, images with their ``CameraInfo`` (and the true depth when the file names a depth topic).
Header stamps are the robot's clock: the wall clock at the simulated instant, or simulated time published
on ``/clock`` when the DDS configuration says ``use_sim_time``. A ``cmd_vel`` older than ``base_timeout_s``
is not applied (the base controller's own command timeout): the robot stops.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from stack.core import RobotState
from stack.core.robot_file import RobotFile
from stack.recording.observer import mount_transforms
from stack.recording.schemas import T, time_msg
from stack.recording.sensors import (
    encode_frame,
    encode_gnss,
    encode_imu,
    encode_odometry,
    encode_scan,
    state_transform,
    transform_msg,
)
from stack.ros2.binding import Ros2Binding
from stack.ros2.convert import to_idl

log = logging.getLogger(__name__)


class RobotSim:
    """``step(dt)`` advances the simulator under the newest fresh ``cmd_vel`` and publishes what is due;
    :meth:`run` does so in real time until stopped. ``world``: a name, path or ``World``."""

    def __init__(
        self,
        world: Any,
        robot: RobotFile,
        *,
        binding: Ros2Binding | None = None,
        sim_config: Any = None,
        seed: int = 0,
        physics_hz: float = 50.0,
        base_timeout_s: float = 0.5,
        camera: bool = False,
    ) -> None:
        from stack.ros2.binding import ros2_binding
        from stack.sim import Simulator
        from stack.sim.sensors import SimulatedSensors
        from stack.worlds import load_world

        self.robot = robot
        self.sim = Simulator(
            load_world(world) if not hasattr(world, "spec") else world,
            sim_config,
            seed=seed,
            robot=robot.robot,
        )
        self.binding = binding or ros2_binding(robot.dds, "robot_sim")
        self._own_binding = binding is None
        self.use_sim_time = robot.dds.use_sim_time
        self.physics_hz = physics_hz
        self.base_timeout_s = base_timeout_s
        self.camera = camera and robot.camera is not None
        self.sensors = SimulatedSensors(seed=seed)  # IMU, wheel odometry, GNSS (the topics the file names)
        self._t0_wall = time.time()
        self._lock = threading.Lock()
        self._cmd: tuple[float, float, float] | None = None  # v, omega, monotonic receive time
        self.commands_received = 0
        self.published: dict[str, int] = {}
        self._due = {"lidar": 0.0, "camera": 0.0}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._pubs = self._publishers()
        io, ty = robot.ros2, self.binding.types
        twist = "geometry_msgs/msg/TwistStamped" if io.cmd_vel_stamped else "geometry_msgs/msg/Twist"
        self.binding.node.subscribe(io.cmd_vel_topic, ty[twist], self.binding.qos.COMMAND, self._on_cmd)
        self.publish_static()
        self.publish_state(self.sim.state)

    def _publishers(self) -> dict[str, Any]:
        r, ty, q, node = self.robot, self.binding.types, self.binding.qos, self.binding.node
        tf = ty["tf2_msgs/msg/TFMessage"]
        pubs = {
            "/tf": node.publisher("/tf", tf, q.RELIABLE),
            "/tf_static": node.publisher("/tf_static", tf, q.LATCHED),
        }
        if r.state_topic is not None:
            pubs[r.state_topic] = node.publisher(r.state_topic, ty["nav_msgs/msg/Odometry"], q.SENSOR)
        if r.lidar is not None:
            pubs[r.lidar.topic] = node.publisher(r.lidar.topic, ty["sensor_msgs/msg/PointCloud2"], q.SENSOR)
        if self.camera:
            cam, image = r.camera, ty["sensor_msgs/msg/Image"]
            pubs[cam.topic] = node.publisher(cam.topic, image, q.SENSOR)
            if cam.info_topic:
                pubs[cam.info_topic] = node.publisher(
                    cam.info_topic, ty["sensor_msgs/msg/CameraInfo"], q.SENSOR
                )
            if cam.depth_topic:
                pubs[cam.depth_topic] = node.publisher(cam.depth_topic, image, q.SENSOR)
        for part, msg_type in (
            (r.imu, "sensor_msgs/msg/Imu"),
            (r.odometry, "nav_msgs/msg/Odometry"),
            (r.gnss, "sensor_msgs/msg/NavSatFix"),
        ):
            if part is not None and part.topic not in pubs:
                pubs[part.topic] = node.publisher(part.topic, ty[msg_type], q.SENSOR)
        if self.use_sim_time:
            pubs["/clock"] = node.publisher("/clock", ty["rosgraph_msgs/msg/Clock"], q.SENSOR)
        return pubs

    # -- time and commands ------------------------------------------------------------------------
    def stamp(self) -> float:
        """The robot clock now: simulated time (use_sim_time) or the wall clock at the simulated instant."""
        return self.sim.t if self.use_sim_time else self._t0_wall + self.sim.t

    def _on_cmd(self, msg: Any, mono: float) -> None:
        tw = msg.twist if self.robot.ros2.cmd_vel_stamped else msg
        with self._lock:
            self._cmd = (float(tw.linear.x), float(tw.angular.z), mono)
            self.commands_received += 1

    def command(self) -> tuple[float, float]:
        """The (v, omega) applied now: the newest cmd_vel, zero when it is older than ``base_timeout_s``."""
        with self._lock:
            cmd = self._cmd
        if cmd is None or time.monotonic() - cmd[2] > self.base_timeout_s:
            return 0.0, 0.0
        return cmd[0], cmd[1]

    # -- publishing -------------------------------------------------------------------------------
    def _publish(self, topic: str, rosbags_msg: Any) -> None:
        self._pubs[topic].publish(to_idl(rosbags_msg, self.binding.types))
        self.published[topic] = self.published.get(topic, 0) + 1

    def publish_static(self) -> None:
        """The sensor mounts (the simulator's own) on /tf_static."""
        r = self.robot
        mounts = {}
        if r.lidar is not None:
            mounts[r.lidar.frame] = self.sim.T_base_lidar
        if r.camera is not None:
            mounts[r.camera.frame] = self.sim.T_base_camera
        tfs = [replace(tf, t=self.stamp()) for tf in mount_transforms(mounts, r.base_frame)]
        self._publish("/tf_static", T["tf2_msgs/msg/TFMessage"](transforms=[transform_msg(tf) for tf in tfs]))

    def publish_state(self, state: RobotState) -> None:
        """Odometry on the state topic and tf odom -> base_link, stamped now."""
        r, stamped = self.robot, replace(state, t=self.stamp(), frame=self.robot.odom_frame)
        if self.use_sim_time:
            self._publish("/clock", T["rosgraph_msgs/msg/Clock"](clock=time_msg(stamped.t)))
        if r.state_topic is not None:
            odom = encode_odometry(stamped)[0][2]
            self._publish(r.state_topic, replace(odom, child_frame_id=r.base_frame))
        tf = state_transform(stamped, r.base_frame)
        self._publish("/tf", T["tf2_msgs/msg/TFMessage"](transforms=[transform_msg(tf)]))

    def publish_measurements(self, state: RobotState) -> None:
        """The IMU, wheel odometry and GNSS measurements due now, on the topics the robot file names."""
        r, now = self.robot, self.stamp()
        parts = {
            "imu": (r.imu, encode_imu),
            "odom": (r.odometry, encode_odometry),
            "gnss": (r.gnss, encode_gnss),
        }
        for kind, m in self.sensors.observe(state):
            part, encode = parts[kind]
            if part is None:
                continue
            fields = {"t": now, "frame": part.frame}
            if kind == "odom":
                fields.update(frame=r.odom_frame, child_frame=r.base_frame)
            self._publish(part.topic, encode(replace(m, **fields))[0][2])

    def publish_scan(self) -> None:
        """One LiDAR cloud at the current pose."""
        scan = self.sim.lidar_scan()
        lidar = self.robot.lidar
        self._publish(lidar.topic, encode_scan(replace(scan, t=self.stamp(), frame=lidar.frame))[0][2])

    def publish_frame(self) -> None:
        """One camera image (+ CameraInfo, + depth) at the current pose."""
        cam = self.robot.camera
        frame = replace(self.sim.camera_frame(), t=self.stamp(), frame=cam.frame)
        topics = {"": cam.topic, "/camera_info": cam.info_topic, "/depth": cam.depth_topic}
        for suffix, _, msg in encode_frame(replace(frame, labels=None)):
            topic = topics.get(suffix)
            if topic:
                self._publish(topic, msg)

    def step(self, dt: float) -> RobotState:
        """Advance ``dt`` under the current command and publish the state and every sensor now due."""
        v, omega = self.command()
        state = self.sim.step(v, omega, dt)
        self.publish_state(state)
        self.publish_measurements(state)
        sc = self.sim.config
        if self.robot.lidar is not None and self.sim.t + 1e-9 >= self._due["lidar"]:
            self._due["lidar"] = self.sim.t + 1.0 / sc.lidar.rate_hz
            self.publish_scan()
        if self.camera and self.sim.t + 1e-9 >= self._due["camera"]:
            self._due["camera"] = self.sim.t + 1.0 / sc.camera.rate_hz
            self.publish_frame()
        return state

    # -- real time --------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> None:
        """Step in real time at ``physics_hz`` until :meth:`stop` (or ``duration_s`` of simulated time)."""
        period = 1.0 / self.physics_hz
        self._t0_wall = time.time() - self.sim.t  # stamps follow the wall clock from here
        next_t = time.monotonic()
        end = None if duration_s is None else self.sim.t + duration_s
        while not self._stop.is_set() and (end is None or self.sim.t < end - 1e-9):
            self.step(period)
            next_t += period
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def start(self, duration_s: float | None = None) -> None:
        """Run in a daemon thread (for ``duration_s`` of simulated time; None: until :meth:`stop`)."""
        self._stop.clear()
        self._thread = threading.Thread(target=self.run, args=(duration_s,), name="robot-sim", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        """Whether the real-time thread of :meth:`start` is still stepping."""
        return self._thread is not None and self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def close(self) -> None:
        """Stop and leave the DDS domain (when this object created the node)."""
        self.stop()
        if self._own_binding:
            self.binding.node.close()

    def matched(self, topic: str) -> int:
        """How many readers match this robot's publisher of ``topic`` (discovery has paired them)."""
        return self._pubs[topic].matched()

    @property
    def pose(self) -> np.ndarray:
        """(x, y, yaw) of the simulated robot."""
        p = self.sim.state.pose
        return np.array([p.x, p.y, p.yaw])

    def status(self) -> dict[str, Any]:
        """The simulator's ground truth as plain data: simulated time, true pose and speed, the collision
        (obstacle id, time, position; None without one) and the commands received, so a process that only
        talks DDS to the robot can still score the drive as the benchmark does."""
        st, hit = self.sim.state, self.sim.collision
        collision = None
        if hit is not None:
            collision = {
                "obstacle_id": hit.obstacle_id,
                "t": float(hit.t),
                "position": list(map(float, hit.position)),
            }
        return {
            "t": float(self.sim.t),
            "pose": [float(v) for v in self.pose],
            "v": float(st.v),
            "collision": collision,
            "commands_received": self.commands_received,
            "published": dict(self.published),
        }


def write_status(sim: RobotSim, path: Path) -> None:
    """:meth:`RobotSim.status` as JSON in ``path``, replaced atomically (a reader never sees half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(sim.status()))
    os.replace(tmp, path)


def _lidar_size(text: str) -> tuple[int, int]:
    rows, _, cols = text.lower().partition("x")
    return int(rows), int(cols)


def main(argv: list[str] | None = None) -> int:
    """``python -m stack.ros2.robot_sim --robot FILE [--world easy] [--seconds S] [--status FILE]``: play
    the simulator as the robot file's ROS 2 robot in real time (Ctrl-C or SIGTERM stops)."""
    import argparse
    import signal

    from stack.core.robot_file import load_robot_file

    p = argparse.ArgumentParser(prog="python -m stack.ros2.robot_sim", description=main.__doc__)
    p.add_argument("--robot", required=True, help="robot file (topics, frames, dds)")
    p.add_argument("--world", default="easy", help="built-in world name or world file")
    p.add_argument("--seed", type=int, default=0, help="simulator seed")
    p.add_argument("--camera", action="store_true", help="publish camera images too")
    p.add_argument("--seconds", type=float, default=None, help="stop after this much simulated time")
    p.add_argument(
        "--lidar", default=None, metavar="ROWSxCOLUMNS", help="LiDAR size (default: the simulator's 128x512)"
    )
    p.add_argument("--lidar-hz", type=float, default=None, help="LiDAR scan rate (default: the simulator's)")
    p.add_argument(
        "--status",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="keep the ground truth (true pose, collision, commands received) in this file, rewritten every "
        "--status-interval s and at exit",
    )
    p.add_argument("--status-interval", type=float, default=0.2, help="seconds between two status writes")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    sim_config = None
    if args.lidar is not None or args.lidar_hz is not None:
        from stack.sim import SimConfig

        lidar = SimConfig().lidar
        if args.lidar is not None:
            try:
                rows, cols = _lidar_size(args.lidar)
            except ValueError:
                p.error(f"--lidar: expected ROWSxCOLUMNS (e.g. 64x512), got {args.lidar!r}")
            lidar = lidar.model_copy(update={"channels": rows, "columns": cols})
        if args.lidar_hz is not None:
            lidar = lidar.model_copy(update={"rate_hz": args.lidar_hz})
        sim_config = SimConfig(lidar=lidar)
    sim = RobotSim(
        args.world, load_robot_file(args.robot), sim_config=sim_config, seed=args.seed, camera=args.camera
    )
    log.info("robot_sim: playing %s in %s on DDS domain %d", args.robot, args.world, sim.robot.dds.domain_id)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    sim.start(args.seconds)
    try:
        while sim.running and not stop.wait(args.status_interval):
            if args.status is not None:
                write_status(sim, args.status)
    except KeyboardInterrupt:
        pass
    finally:
        sim.close()
        if args.status is not None:
            write_status(sim, args.status)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
