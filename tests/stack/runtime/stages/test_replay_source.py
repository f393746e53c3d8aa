"""The replay source: a simulator drive recorded through the observer hook replays to the same costmaps;
bad recordings are reported and the stages keep running; the end is reported and loops."""

from __future__ import annotations

import numpy as np
import pytest

from stack.bench.protocol import stack_config
from stack.config import apply_params
from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
from stack.recording.observer import RecordingObserver, mount_transforms
from stack.runtime import SetGoal, SteppedRunner, build_stages
from stack.runtime.observer import RunnerObserver
from stack.runtime.stages.replay_source import ReplaySource, replay_config
from tests.stack.replay.bags import TS2, cloud, header, write_ros2

DRIVE_S = 1.6
GOAL = (10.0, 0.0)


class _Outputs(RunnerObserver):
    """The maps (local inflated and global costs) and commands a run publishes, by runner time."""

    def __init__(self) -> None:
        self.maps: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.cmds: list[tuple[float, float, float]] = []

    def on_publish(self, topic, value, t):
        if topic == "map":
            self.maps.append((t, value.local_inflated.data.copy(), value.global_.data.copy()))
        elif topic == "cmd":
            self.cmds.append((t, value.v, value.omega))


def _config(name="lidar-real-params"):
    return apply_params(stack_config(name, "easy"), {"planning.teb.max_planning_time": 5.0})


def _replay(config, path, t_max, seed=0, **kw):
    stages = build_stages(replay_config(config, str(path), rate=0.0, **kw), seed=seed)
    runner = SteppedRunner(stages, stages[0].config)
    out = _Outputs()
    runner.add_observer(out)
    runner.submit("mission", SetGoal("g", *GOAL))
    result = runner.run_until(None, t_max)
    return stages[0], out, result


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A short stepped-runner simulator drive on the easy world (a coarse LiDAR keeps it fast), recorded
    with the observer hook, and what its stages published."""
    from stack.sim import SimConfig
    from stack.sim.config import LidarConfig

    path = tmp_path_factory.mktemp("drive") / "drive.mcap"
    config = _config()
    sim = SimConfig(threads=1, lidar=LidarConfig(channels=32, columns=256))
    stages = build_stages(config, world="easy", seed=3, sim_config=sim)
    runner = SteppedRunner(stages, config)
    robot = load_robot_file(SIM_ROBOT_FILE)
    rec = RecordingObserver(path, static=mount_transforms(robot.extrinsics()))
    out = _Outputs()
    runner.add_observer(rec)
    runner.add_observer(out)
    runner.submit("mission", SetGoal("g", *GOAL))
    runner.run_until(None, DRIVE_S)
    rec.close()
    return path, out


def test_a_mono_drive_replays_exactly_with_the_depth_its_stand_in_read(tmp_path):
    """Mono: the recorded depth and labels images go back onto the frames, so the simulated depth stand-in
    (seeded as in the recording) gives the same costmaps and the very same commands."""
    from stack.sim import SimConfig

    path = tmp_path / "mono.mcap"
    config = _config("mono-stcd")
    stages = build_stages(config, world="easy", seed=5, sim_config=SimConfig(threads=1))
    runner = SteppedRunner(stages, config)
    rec = RecordingObserver(path, static=mount_transforms(load_robot_file(SIM_ROBOT_FILE).extrinsics()))
    live = _Outputs()
    runner.add_observer(rec)
    runner.add_observer(live)
    runner.submit("mission", SetGoal("g", *GOAL))
    runner.run_until(None, 0.8)
    rec.close()
    source, replayed, result = _replay(config, path, 0.8, seed=5)
    assert not result.errors and source.info()["published"]["frame"] >= 8
    assert len(live.maps) >= 3 and len(replayed.maps) == len(live.maps)
    for (t0, loc0, glob0), (t1, loc1, glob1) in zip(live.maps, replayed.maps, strict=True):
        assert t0 == t1
        np.testing.assert_array_equal(loc1, loc0)
        np.testing.assert_array_equal(glob1, glob0)
    assert replayed.cmds == live.cmds and any(c[1] > 0.1 for c in live.cmds)
    assert any((m[1] == 254).any() for m in live.maps)  # obstacles were mapped: the comparison has teeth
    # (without the depth images the stand-in raises on every frame and no map at all is made)


def _recorded_raw_costs(path, topic):
    """(log time s, uint8 costs) of a costmap topic's lossless twin, read with rosbags (an independent
    reader of what the recorder wrote)."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic + "/raw_costs"]
        for conn, t_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            out.append((t_ns * 1e-9, np.asarray(msg.data, np.uint8).reshape(msg.height, msg.width)))
    return out


def test_a_recorded_drive_replays_to_the_same_costmaps_cell_for_cell(drive):
    path, live = drive
    source, replayed, result = _replay(_config(), path, DRIVE_S)
    assert not result.errors
    assert len(live.maps) >= 8 and len(replayed.maps) == len(live.maps)
    recorded_local = _recorded_raw_costs(path, "/costmap/local")
    recorded_global = _recorded_raw_costs(path, "/costmap/global")
    assert len(recorded_local) == len(live.maps)
    for (t0, loc0, glob0), (t1, loc1, glob1), (tr, loc_r), (_, glob_r) in zip(
        live.maps, replayed.maps, recorded_local, recorded_global, strict=True
    ):
        assert t0 == t1 and tr == pytest.approx(t0, abs=1e-9)
        np.testing.assert_array_equal(loc1, loc0)
        np.testing.assert_array_equal(glob1, glob0)
        np.testing.assert_array_equal(loc1, loc_r)  # the file's raw costs are the live ones, losslessly
        np.testing.assert_array_equal(glob1, glob_r)
    assert any((m[1] == 254).any() for m in live.maps)  # obstacles were mapped: the comparison has teeth
    # open loop on the recorded states: the same commands, up to the quaternion round trip of the pose
    assert [c[0] for c in replayed.cmds] == [c[0] for c in live.cmds]
    np.testing.assert_allclose(np.array(replayed.cmds), np.array(live.cmds), rtol=0, atol=1e-9)
    assert any(c[1] > 0.1 for c in live.cmds)
    info = source.info()
    assert info["ended"] and info["report"]["issues"] == {} and info["published"]["scan"] > 10


def test_a_truncated_recording_is_reported_and_the_stages_run_on_what_is_valid(drive, tmp_path):
    path, live = drive
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    source, replayed, result = _replay(_config(), cut, DRIVE_S)
    assert not result.errors
    info = source.info()
    assert info["report"]["truncated"] and info["ended"]
    assert any(k.startswith("truncated") for k in info["report"]["issues"])
    assert 0 < len(replayed.maps) < len(live.maps)
    for (t0, loc0, _), (t1, loc1, _) in zip(live.maps, replayed.maps, strict=False):
        assert t0 == t1
        np.testing.assert_array_equal(loc1, loc0)


def _odom(t, x):
    T = TS2.types
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.46),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=1.0, y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
    )
    return T["nav_msgs/msg/Odometry"](
        header=header(t, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def _wall(n=2000, seed=0):
    """A wall 4 m ahead of the LiDAR and some ground."""
    rng = np.random.default_rng(seed)
    wall = np.column_stack([np.full(n, 4.0), rng.uniform(-2, 2, n), rng.uniform(-0.5, 1.0, n)])
    ground = np.column_stack([rng.uniform(0.5, 8, n), rng.uniform(-4, 4, n), np.full(n, -1.0)])
    return np.vstack([wall, ground]).astype(np.float32)


def test_bad_messages_are_counted_by_topic_and_the_valid_scans_still_map(tmp_path):
    """A PointCloud2 without x/y/z, a scan in a frame nobody knows and stamps out of order: each reported
    with its topic, the valid scans mapped."""
    PC2, ODOM = "sensor_msgs/msg/PointCloud2", "nav_msgs/msg/Odometry"
    msgs = []
    for k in range(21):
        msgs.append(("/ground_truth/odom", ODOM, 0.05 * k, _odom(0.05 * k, 0.0)))
    for k in range(1, 10):
        t = 0.1 * k
        if k == 3:
            msgs.append(("/lidar/points", PC2, t, cloud(t, _wall(), names=("a", "b", "c"))))
        elif k == 5:
            stray = cloud(t, _wall())
            stray.header.frame_id = "mystery"
            msgs.append(("/lidar/points", PC2, t, stray))
        else:
            c = cloud(t, _wall(seed=k))
            c.header.frame_id = "lidar"
            msgs.append(("/lidar/points", PC2, t, c))
    bag = write_ros2(tmp_path / "bad", msgs)
    source, out, result = _replay(_config(), bag, 1.5)
    assert not result.errors
    issues = source.info()["report"]["issues"]
    assert issues.get("no_xyz:/lidar/points") == 1
    assert issues.get("missing_transform:/lidar/points") == 1
    assert source.info()["published"]["scan"] == 7
    assert len(out.maps) >= 5 and (out.maps[-1][1] == 254).any()  # the wall is in the map


def test_the_end_is_reported_and_loop_starts_over(tmp_path):
    ODOM = "nav_msgs/msg/Odometry"
    msgs = [("/ground_truth/odom", ODOM, 0.1 * k, _odom(0.1 * k, 0.1 * k)) for k in range(6)]
    bag = write_ros2(tmp_path / "short", msgs)
    config = replay_config(_config(), str(bag), rate=0.0, loop=True)
    source = ReplaySource(config, load_robot_file(SIM_ROBOT_FILE))
    runner = SteppedRunner([source], config)
    runner.run_until(None, 2.0)
    info = source.info()
    assert info["laps"] >= 2 and info["published"]["truth_state"] >= 6 * info["laps"]
    state = runner.bus.latest("truth_state")
    assert runner.t - runner.bus["truth_state"].latest().stamp < 0.1  # still fresh: looping
    assert 0.0 <= state.pose.x <= 0.5
    once = ReplaySource(replay_config(_config(), str(bag), rate=0.0), load_robot_file(SIM_ROBOT_FILE))
    r2 = SteppedRunner([once], once.config)
    r2.run_until(None, 2.0)
    assert once.info()["ended"] and once.info()["laps"] == 0 and once.info()["published"]["truth_state"] == 6


def test_a_preset_switch_keeps_the_replay_and_its_robot(tmp_path):
    from stack.config import load_preset
    from stack.core.robot_file import ROBOTS_DIR
    from stack.runtime import NavStack

    msgs = [
        ("/husky_velocity_controller/odom", "nav_msgs/msg/Odometry", 0.1 * k, _odom(0.1 * k, 0.0))
        for k in range(3)
    ]
    bag = write_ros2(tmp_path / "husky", msgs)
    husky = str(ROBOTS_DIR / "husky_rl_test1.yaml")
    config = replay_config(load_preset("real-params"), str(bag), robot=husky)
    nav = NavStack(config, world="replay:husky", runner="stepped")
    new = nav.use_preset("sim-tuned")
    assert new.name == "sim-tuned" and new.source == config.source and new.robot == config.robot
    assert new.planning.teb.max_vel_x == load_robot_file(husky).robot.max_vel_forward  # lowered to the robot


def _slam_robot_file(tmp_path):
    """The simulator's robot file with a SLAM map points topic for the camera."""
    import yaml

    data = yaml.safe_load(SIM_ROBOT_FILE.read_text())
    data["camera"]["map_points_topic"] = "/slam/points"
    path = tmp_path / "sim_slam.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_slam_map_points_are_projected_into_each_frame_through_the_tf_tree(tmp_path):
    """External sparse depth: map points in odom reach the image through the frame's pose, points already
    in the optical frame project as they are, points older than map_points_max_age_s are not used."""
    from tests.stack.replay.bags import image

    PC2, ODOM, IMG = "sensor_msgs/msg/PointCloud2", "nav_msgs/msg/Odometry", "sensor_msgs/msg/Image"
    rng = np.random.default_rng(4)
    wall = np.column_stack([np.full(40, 5.0), rng.uniform(-2, 2, 40), rng.uniform(0.0, 1.5, 40)])
    behind = np.array([[-3.0, 0.0, 0.5]])  # behind the camera: never projected
    in_cam = np.column_stack([rng.uniform(-1, 1, 30), rng.uniform(-0.5, 0.5, 30), rng.uniform(2, 9, 30)])
    pix = rng.integers(0, 255, (360, 640, 3), dtype=np.uint8)
    msgs = [("/ground_truth/odom", ODOM, 0.05 * k, _odom(0.05 * k, 0.0)) for k in range(50)]
    odom_pts = cloud(0.05, np.vstack([wall, behind]).astype(np.float32), dtype="<f8")
    odom_pts.header.frame_id = "odom"
    cam_pts = cloud(0.55, in_cam.astype(np.float32), dtype="<f8")
    cam_pts.header.frame_id = "camera_optical"
    msgs += [("/slam/points", PC2, 0.05, odom_pts), ("/slam/points", PC2, 0.55, cam_pts)]
    msgs += [("/camera/image", IMG, t, image(t, pix, "rgb8", "camera_optical")) for t in (0.3, 0.8, 2.4)]
    bag = write_ros2(tmp_path / "slam", msgs)

    frames = []

    class _Frames(RunnerObserver):
        def on_publish(self, topic, value, t):
            if topic == "frame":
                frames.append(value)

    config = replay_config(_config("mono-stcd"), str(bag), rate=0.0, robot=str(_slam_robot_file(tmp_path)))
    source = ReplaySource(config, load_robot_file(config.source.robot))
    runner = SteppedRunner([source], config)
    runner.add_observer(_Frames())
    runner.run_until(None, 2.6)
    assert len(frames) == 3
    k = frames[0].intrinsics
    # camera at base (0, 0, 0.46) + mount (0.85, 0, 0.30): optical x = -y, y = -(z - 0.76), z = x - 0.85
    depth = wall[:, 0] - 0.85
    u = k.fx * -wall[:, 1] / depth + k.cx
    v = k.fy * -(wall[:, 2] - 0.76) / depth + k.cy
    seen = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    first = frames[0].sparse
    assert first is not None and first.source == "slam" and len(first.depth) == seen.sum() >= 10
    np.testing.assert_allclose(first.depth, depth[seen], atol=1e-6)
    np.testing.assert_allclose(first.uv, np.column_stack([u, v])[seen], atol=1e-4)
    second = frames[1].sparse
    u2 = k.fx * in_cam[:, 0] / in_cam[:, 2] + k.cx
    v2 = k.fy * in_cam[:, 1] / in_cam[:, 2] + k.cy
    seen2 = (u2 >= 0) & (u2 < k.width) & (v2 >= 0) & (v2 < k.height)
    np.testing.assert_allclose(second.depth, in_cam[seen2, 2], atol=1e-9)
    assert frames[2].sparse is None and source.info()["skipped"]["stale_map_points"] == 1


def test_mono_with_external_sparse_depth_fits_on_the_frames_slam_points():
    """``sparse_source: external`` hands the frame's SLAM points to the fit (no ground-truth depth read)."""
    from stack.core import CameraFrame, CameraIntrinsics, SparseDepthPoints
    from stack.runtime.stages.perception import PerceptionStage

    config = apply_params(_config("mono-stcd"), {"perception.mono.sparse_source": "external"})
    stage = PerceptionStage(config)
    pts = SparseDepthPoints(t=1.0, uv=np.array([[10.0, 20.0]]), depth=np.array([3.0]), source="slam")
    k = CameraIntrinsics(fx=100.0, fy=100.0, cx=32.0, cy=24.0, width=64, height=48)
    rgb = np.zeros((48, 64, 3), np.uint8)
    depth = np.full((48, 64), 2.0, np.float32)  # a simulator's true depth: external must not read it
    assert stage._sparse(CameraFrame(1.0, "cam", rgb, k, depth=depth, sparse=pts)) is pts
    assert stage._sparse(CameraFrame(1.0, "cam", rgb, k, depth=depth)) is None


def test_a_threaded_recording_replays_to_the_same_goal_outcome(tmp_path):
    """``serve --record``: the threaded runner (which scan each stage took depends on timing) records a drive
    to a goal; replayed open loop with the same goal, the mission ends the same way, at the recorded pose."""
    import time

    from stack.runtime import NavStack
    from stack.sim import SimConfig
    from stack.sim.config import LidarConfig

    path, goal = tmp_path / "served.mcap", (6.0, 0.0)
    config = _config()
    sim = SimConfig(threads=1, lidar=LidarConfig(channels=32, columns=256))
    nav = NavStack(config, world="easy", seed=2, sim_config=sim)
    rec = RecordingObserver(path, static=mount_transforms(load_robot_file(SIM_ROBOT_FILE).extrinsics()))
    nav.runner.add_observer(rec)
    nav.start()
    try:
        nav.set_goal(*goal)
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            live = nav.latest("goal")
            if live is not None and live.state != "active":
                break
            time.sleep(0.2)
        time.sleep(0.5)  # the last states after the outcome reach the recording too
    finally:
        nav.stop()
        rec.close()
    assert live is not None and live.state == "succeeded", live

    stages = build_stages(replay_config(config, str(path), rate=0.0), seed=2)
    runner = SteppedRunner(stages, stages[0].config)
    runner.submit("mission", SetGoal("g", *goal))
    runner.run_until(lambda r: stages[0].ended, t_max=300.0)
    replayed = runner.bus.latest("goal")
    assert replayed is not None and replayed.state == live.state
    final = runner.bus.latest("state").pose
    assert np.hypot(final.x - goal[0], final.y - goal[1]) <= replayed.tolerance + 0.5
