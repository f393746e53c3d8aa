"""`offroad-nav replay BAG --stack`: the real RELLIS-3D scan and frame, written into a ROS 2 bag with their
tf_static, replayed through the whole pipeline equal what MappingPipeline makes of the same arrays."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import yaml

from app.cli import main
from stack.core import LidarScan, Pose3D
from stack.core.robot_file import ROBOTS_DIR, load_robot_file
from tests.rellis import RELLIS_GROUND, RELLIS_OBSTACLE, cell_values
from tests.stack.replay.bags import TS2, header, write_ros2

WARTHOG = ROBOTS_DIR / "warthog_rellis.yaml"
T = TS2.types


def _transform(parent, child, M):
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(M[:3, :3]).as_quat()
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(0.0, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=M[0, 3], y=M[1, 3], z=M[2, 3]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )


def _cloud(t, raw, labels, frame):
    """An organised (64 x 2048) PointCloud2: float32 x y z intensity + uint8 label, 17-byte points."""
    dt = np.dtype({"names": ["x", "y", "z", "intensity", "label"], "formats": ["<f4"] * 4 + ["u1"]})
    rec = np.zeros(len(raw), dtype=dt)
    for i, n in enumerate(("x", "y", "z", "intensity")):
        rec[n] = raw[:, i]
    rec["label"] = labels
    PF = T["sensor_msgs/msg/PointField"]
    fields = [
        PF(name=n, offset=dt.fields[n][1], datatype=2 if n == "label" else 7, count=1) for n in dt.names
    ]
    return T["sensor_msgs/msg/PointCloud2"](
        header=header(t, frame),
        height=64,
        width=len(raw) // 64,
        fields=fields,
        is_bigendian=False,
        point_step=dt.itemsize,
        row_step=dt.itemsize * (len(raw) // 64),
        data=np.frombuffer(rec.tobytes(), np.uint8),
        is_dense=False,
    )


def _odom(t, z):
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=z),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return T["nav_msgs/msg/Odometry"](
        header=header(t, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
        ),
    )


def _camera_info(t, frame, k, w, h):
    fx, fy, cx, cy = k
    K = np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1.0])
    return T["sensor_msgs/msg/CameraInfo"](
        header=header(t, frame),
        height=h,
        width=w,
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=K,
        r=np.eye(3).reshape(-1),
        p=np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1.0, 0]),
        binning_x=0,
        binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        ),
    )


@pytest.fixture(scope="module")
def rellis_bag(tmp_path_factory):
    from tests.conftest import SHARED_DATA

    root = SHARED_DATA / "real/rellis3d"
    if not root.is_dir():
        pytest.skip(f"RELLIS-3D sample not found at {root}")
    raw = np.fromfile(root / "000104.bin", dtype="<f4").reshape(-1, 4)
    labels = (np.fromfile(root / "000104.label", dtype=np.uint32) & 0xFFFF).astype(np.uint8)
    tf = yaml.safe_load((root / "transforms.yaml").read_text())["os1_cloud_node-pylon_camera_node"]
    from scipy.spatial.transform import Rotation

    q = np.array([tf["q"][k] for k in "xyzw"])
    T_os1_cam = np.eye(4)
    T_os1_cam[:3, :3] = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()
    T_os1_cam[:3, 3] = [tf["t"][k] for k in "xyz"]
    rf = load_robot_file(WARTHOG)
    fx, fy, cx, cy = (float(v) for v in (root / "camera_info.txt").read_text().split())
    rgb = cv2.cvtColor(cv2.imread(str(next(root.glob("frame*.jpg")))), cv2.COLOR_BGR2RGB)
    h, w = rgb.shape[:2]
    image = T["sensor_msgs/msg/Image"](
        header=header(0.1, rf.camera.frame),
        height=h,
        width=w,
        encoding="rgb8",
        is_bigendian=0,
        step=w * 3,
        data=np.frombuffer(rgb.tobytes(), np.uint8),
    )
    static = T["tf2_msgs/msg/TFMessage"](
        transforms=[
            _transform("base_link", rf.lidar.frame, rf.lidar.extrinsic.as_matrix()),
            _transform(rf.lidar.frame, rf.camera.frame, T_os1_cam),
        ]
    )
    msgs = [("/tf_static", "tf2_msgs/msg/TFMessage", 0.0, static)]
    msgs += [
        (rf.state_topic, "nav_msgs/msg/Odometry", 0.05 * k, _odom(0.05 * k, rf.robot.base_height))
        for k in range(2)
    ]
    msgs += [
        (
            rf.camera.info_topic,
            "sensor_msgs/msg/CameraInfo",
            0.1,
            _camera_info(0.1, rf.camera.frame, (fx, fy, cx, cy), w, h),
        ),
        (rf.camera.topic, "sensor_msgs/msg/Image", 0.1, image),
        (rf.lidar.topic, "sensor_msgs/msg/PointCloud2", 0.1, _cloud(0.1, raw, labels, rf.lidar.frame)),
    ]
    msgs += [
        (rf.state_topic, "nav_msgs/msg/Odometry", 0.05 * k, _odom(0.05 * k, rf.robot.base_height))
        for k in range(2, 21)
    ]
    bag = write_ros2(tmp_path_factory.mktemp("rellis") / "rellis", msgs)
    return bag, raw, labels


def _direct(bag, raw, labels):
    """Perception + MappingPipeline fed the arrays directly (the scan in os1 at the mount, robot at rest),
    with the preset ``replay --stack`` defaults to."""
    from stack.config import load_preset
    from stack.mapping import MappingPipeline
    from stack.perception import LidarPerception
    from stack.runtime.stages.replay_source import replay_config

    c = replay_config(load_preset("all-terrain"), str(bag), rate=0.0, robot=str(WARTHOG))
    rf = load_robot_file(WARTHOG)
    pose = Pose3D(0.0, 0.0, rf.robot.base_height)
    keep = ~np.all(raw[:, :3] == 0, axis=1)
    T_odom_os1 = pose.matrix() @ rf.lidar.extrinsic.as_matrix()
    scan = LidarScan(0.1, rf.lidar.frame, raw[keep, :3].copy(), labels[keep], Pose3D.from_matrix(T_odom_os1))
    cloud = LidarPerception(c.perception.lidar, robot=c.robot).process(
        scan, scan.sensor_pose.matrix(), robot_pose=pose
    )
    pipe = MappingPipeline(c.mapping.elevation, c.mapping.costmap, c.ground.csf, robot=c.robot)
    return cloud, pipe.update(cloud, pose)


def test_rellis_replayed_with_stack_equals_the_pipeline_fed_directly(rellis_bag, tmp_path, capsys):
    bag, raw, labels = rellis_bag
    out = tmp_path / "out"
    assert main(["replay", str(bag), "--stack", "--out", str(out), "--robot", str(WARTHOG)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["published"]["scan"] == 1 and summary["published"]["frame"] == 1
    assert summary["source"]["report"]["issues"] == {}
    assert summary["maps"] >= 1 and (out / "topview.png").stat().st_size > 10_000
    got = np.load(out / "costmaps" / "000000.npz")
    cloud, ref = _direct(bag, raw, labels)
    np.testing.assert_array_equal(got["local"], ref.local_inflated.data)
    np.testing.assert_array_equal(got["global_"], ref.global_.data)
    np.testing.assert_array_equal(got["global_origin"], np.asarray(ref.global_.origin))
    # the labels travelled through the bag: over the points inside the local map window (the cells one scan
    # sets), the all-terrain preset (the default) keeps ground-class points out of lethal cells and puts
    # obstacle-class points in them (4.2 % and 90.5 % measured)
    points = np.asarray(cloud.points)
    window = cell_values(ref.local, points) >= 0
    lethal = cell_values(ref.global_, points[window]) == 254
    cls = np.asarray(cloud.labels)[window]
    assert np.mean(lethal[np.isin(cls, RELLIS_GROUND)]) <= 0.05
    assert np.mean(lethal[np.isin(cls, RELLIS_OBSTACLE)]) >= 0.90


def test_the_replayed_rellis_scan_keeps_its_points_labels_and_mount(rellis_bag):
    from stack.config import load_preset
    from stack.runtime import SteppedRunner
    from stack.runtime.stages.replay_source import ReplaySource, replay_config

    bag, raw, labels = rellis_bag
    config = replay_config(load_preset("real-params"), str(bag), rate=0.0, robot=str(WARTHOG))
    rf = load_robot_file(WARTHOG)
    source = ReplaySource(config, rf)
    runner = SteppedRunner([source], config)
    runner.run_until(None, 0.2)
    scan, frame = runner.bus.latest("scan"), runner.bus.latest("frame")
    keep = ~np.all(raw[:, :3] == 0, axis=1)
    np.testing.assert_array_equal(scan.points, raw[keep, :3])
    np.testing.assert_array_equal(scan.labels, labels[keep])
    pose = Pose3D(0.0, 0.0, rf.robot.base_height)
    np.testing.assert_allclose(
        scan.sensor_pose.matrix(), pose.matrix() @ rf.lidar.extrinsic.as_matrix(), atol=1e-7
    )
    # the camera's pose comes from the recorded tree: base -> os1 (tf_static) -> pylon_camera (RELLIS)
    np.testing.assert_allclose(
        frame.sensor_pose.matrix(), pose.matrix() @ rf.camera.extrinsic.as_matrix(), atol=1e-4
    )
    assert frame.intrinsics.fx == pytest.approx(2813.643275) and frame.rgb.shape == (1200, 1920, 3)


def test_replay_stack_user_errors_are_one_line_exit_2(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "none.mcap"), "--stack", "--out", str(tmp_path / "o")]) == 2
    assert "no such recording" in capsys.readouterr().err
    bad = tmp_path / "robot.yaml"
    bad.write_text("name: x\nlidar: {topic: /p}\n")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording")
    assert main(["replay", str(junk), "--stack", "--out", str(tmp_path / "o")]) == 2
    assert "not a readable" in capsys.readouterr().err
    assert main(["replay", str(junk), "--out", str(tmp_path / "o.csv")]) == 2
    assert "--ekf" in capsys.readouterr().err


def test_serve_source_errors_are_one_line_exit_2(tmp_path, capsys):
    import sys

    interval = sys.getswitchinterval()
    try:
        assert main(["serve", "--source", "bogus", "--no-viewer"]) == 2
        assert "expected sim, replay:PATH or ros2" in capsys.readouterr().err
        assert main(["serve", "--source", f"replay:{tmp_path / 'none.mcap'}", "--no-viewer"]) == 2
        assert "no such recording" in capsys.readouterr().err
        rec = tmp_path / "r.mcap"
        rec.write_bytes(b"")
        bad = tmp_path / "robot.yaml"
        bad.write_text("name: x\nlidar: {topic: /p}\n")
        assert main(["serve", "--source", f"replay:{rec}", "--robot", str(bad), "--no-viewer"]) == 2
        assert "lidar.frame" in capsys.readouterr().err
        assert main(["serve", "--source", "ros2", "--no-viewer"]) == 2
        assert "--source ros2 needs --robot" in capsys.readouterr().err
        assert main(["serve", "--source", "ros2", "--robot", str(bad), "--no-viewer"]) == 2
        assert "lidar.frame" in capsys.readouterr().err
    finally:
        sys.setswitchinterval(interval)
