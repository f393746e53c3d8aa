"""Playback of recordings written by rosbags: PointCloud2 layouts, images, undistortion, the tf tree, and bad
recordings (each reported with its topic and time, playback going on)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stack.core import CameraFrame
from stack.replay import (
    BagReplay,
    DepthImage,
    Playback,
    PlaybackConfig,
    StampedTransform,
    TransformError,
    TransformTree,
    decode_compressed_image,
    decode_image,
)
from tests.stack.replay.bags import TS2, cloud, header, image, write_ros1, write_ros2

PC2 = "sensor_msgs/msg/PointCloud2"
IMG = "sensor_msgs/msg/Image"


def _pts(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-20, 20, size=(n, 3))


def test_pointcloud2_layouts_round_trip(tmp_path):
    p = _pts(12)
    organised = p.copy()
    organised[[1, 5], 0] = np.nan  # an organised cloud marks no-return cells with NaN
    organised[7] = 0.0  # some drivers mark them with the origin
    inten = np.arange(12, dtype=np.float32)
    msgs = [
        ("/a", PC2, 0.1, cloud(0.1, p, point_step=32, intensity=inten)),  # padded step, intensity
        ("/b", PC2, 0.2, cloud(0.2, p, dtype="<f8")),  # float64 coordinates
        ("/c", PC2, 0.3, cloud(0.3, organised, height=4, row_pad=5)),  # 4 x 3, padded rows
        ("/d", PC2, 0.4, cloud(0.4, p, dtype=">f4")),  # big-endian
    ]
    out = {m.topic: m.item for m in Playback(write_ros2(tmp_path / "bag", msgs))}
    np.testing.assert_array_equal(out["/a"].scan.points, p.astype(np.float32))
    np.testing.assert_array_equal(out["/a"].intensity, inten)
    np.testing.assert_array_equal(out["/b"].scan.points, p.astype(np.float32))
    assert out["/b"].intensity is None and out["/b"].scan.t == pytest.approx(0.2)
    keep = np.ones(12, bool)
    keep[[1, 5, 7]] = False
    np.testing.assert_array_equal(out["/c"].scan.points, organised[keep].astype(np.float32))
    assert (out["/c"].dropped_nonfinite, out["/c"].dropped_zero) == (2, 1)
    np.testing.assert_array_equal(out["/d"].scan.points, p.astype(np.float32))
    # the same cloud from a ROS 1 bag
    bag1 = write_ros1(tmp_path / "c.bag", [("/a", PC2, 0.1, cloud(0.1, p, point_step=20, ros1=True))])
    (m,) = list(Playback(bag1))
    np.testing.assert_array_equal(m.item.scan.points, p.astype(np.float32))


def test_images_of_every_encoding():
    rgb = np.random.default_rng(1).integers(0, 256, (3, 5, 3)).astype(np.uint8)
    assert np.array_equal(decode_image(image(1.0, rgb, "rgb8")).rgb, rgb)
    assert np.array_equal(decode_image(image(1.0, rgb[:, :, ::-1], "bgr8")).rgb, rgb)
    mono = decode_image(image(1.0, rgb[:, :, 0], "mono8")).rgb
    assert mono.shape == (3, 5, 3) and np.array_equal(mono[:, :, 2], rgb[:, :, 0])
    mm = np.array([[0, 1500, 65535]], dtype="<u2")
    d16 = decode_image(image(1.0, mm, "16UC1"))
    assert isinstance(d16, DepthImage) and np.isnan(d16.depth[0, 0])
    np.testing.assert_allclose(d16.depth[0, 1:], [1.5, 65.535], rtol=1e-6)
    d32 = decode_image(image(1.0, np.array([[2.5, np.inf, -1.0]], "<f4"), "32FC1"))
    assert d32.depth[0, 0] == 2.5 and np.isnan(d32.depth[0, 1:]).all()
    CI = TS2.types["sensor_msgs/msg/CompressedImage"]
    png = CI(
        header=header(2.0, "cam"), format="png", data=np.frombuffer(cv2.imencode(".png", rgb)[1], np.uint8)
    )
    assert np.array_equal(decode_compressed_image(png).rgb, rgb[:, :, ::-1])  # imencode took rgb as BGR
    flat = np.full((16, 16, 3), (10, 120, 240), np.uint8)
    jpg = CI(
        header=header(2.0, "cam"),
        format="rgb8; jpeg compressed bgr8",
        data=np.frombuffer(cv2.imencode(".jpg", flat[:, :, ::-1])[1], np.uint8),
    )
    assert np.abs(decode_compressed_image(jpg).rgb.astype(int) - flat).max() <= 3
    dpng = CI(
        header=header(2.0, "cam"),
        format="16UC1; png",
        data=np.frombuffer(cv2.imencode(".png", mm)[1], np.uint8),
    )
    np.testing.assert_allclose(decode_compressed_image(dpng).depth[0, 1:], [1.5, 65.535], rtol=1e-6)


def test_camera_info_undistorts_with_one_map_per_calibration(tmp_path):
    w, h = 160, 120
    K = np.array([[100.0, 0, 80], [0, 100, 60], [0, 0, 1]])
    D = np.array([-0.3, 0.1, 0.001, 0.002, 0.0])
    X = np.array([[0.5, 0.35, 1.0]])  # a point near the corner, where distortion is large
    uv_d = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K, D)[0].reshape(2)
    uv_p = (K @ X[0])[:2] / X[0, 2]
    assert np.linalg.norm(uv_d - uv_p) > 5.0
    img = np.zeros((h, w, 3), np.uint8)
    cv2.circle(img, tuple(int(round(c)) for c in uv_d), 2, (255, 255, 255), -1)
    info = TS2.types["sensor_msgs/msg/CameraInfo"](
        header=header(0.0, "cam"),
        height=h,
        width=w,
        distortion_model="plumb_bob",
        d=D,
        k=K.reshape(-1),
        r=np.eye(3).reshape(-1),
        p=np.hstack([K, np.zeros((3, 1))]).reshape(-1),
        binning_x=0,
        binning_y=0,
        roi=TS2.types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        ),
    )
    msgs = [("/cam/info", "sensor_msgs/msg/CameraInfo", 0.0, info)]
    msgs += [("/cam/image", IMG, 0.1 * (k + 1), image(0.1 * (k + 1), img, "rgb8")) for k in range(3)]
    pb = Playback(write_ros2(tmp_path / "cam", msgs))
    frames = [m.item for m in pb if isinstance(m.item, CameraFrame)]
    assert len(frames) == 3 and pb.undistorter.builds == 1
    ys, xs = np.nonzero(frames[0].rgb[:, :, 0] > 100)
    assert np.hypot(xs.mean() - uv_p[0], ys.mean() - uv_p[1]) < 1.0
    assert frames[0].intrinsics.fx == 100.0


def _tf(t, parent, child, xyz, yaw, *, static=False):
    return StampedTransform(
        t, parent, child, np.array(xyz, float), np.array([0, 0, np.sin(yaw / 2), np.cos(yaw / 2)]), static
    )


def test_tf_tree_interpolates_and_names_what_is_missing():
    tree = TransformTree(buffer_s=10.0)
    tree.add(_tf(0.0, "base_link", "os1", (1.0, 0.0, 0.5), np.pi / 2, static=True))
    tree.add(_tf(1.0, "odom", "base_link", (2.0, 0.0, 0.0), np.pi / 2))
    tree.add(_tf(0.0, "odom", "base_link", (0.0, 0.0, 0.0), 0.0))  # out of order on purpose
    tree.add(_tf(0.0, "map", "odom", (10.0, 0.0, 0.0), 0.0, static=True))
    # t = 0.5: base_link at (1, 0, 0), yaw 45 deg (SLERP halfway); os1 is 1 m ahead and 0.5 m up of it
    T = tree.lookup("odom", "os1", 0.5)
    c = np.cos(np.pi / 4)
    np.testing.assert_allclose(T[:3, 3], [1.0 + c, c, 0.5], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3] @ [1, 0, 0], [-c, c, 0], atol=1e-12)  # yaw 45 + 90 deg
    np.testing.assert_allclose(tree.lookup("map", "os1", 0.5)[:3, 3], [11.0 + c, c, 0.5], atol=1e-12)
    # and the inverse direction
    np.testing.assert_allclose(tree.lookup("os1", "odom", 0.5) @ T, np.eye(4), atol=1e-12)
    with pytest.raises(
        TransformError,
        match=r"'base_link' -> 'map' at t=2\.500000 s: edge 'odom' -> 'base_link' .*\[0\.000000, 1\.000000\]",
    ):
        tree.lookup("map", "base_link", 2.5)
    with pytest.raises(TransformError, match="'camera' is not in the tree"):
        tree.lookup("odom", "camera", 0.5)
    tree.add(_tf(0.0, "world", "gps", (0, 0, 0), 0.0, static=True))
    with pytest.raises(TransformError, match="two trees"):
        tree.lookup("gps", "os1", 0.5)


def test_stamps_out_of_order_late_and_gaps_are_reported_and_ordered(tmp_path, caplog):
    p = _pts(4)
    stamps = [0.0, 0.1, 0.2, 0.15, 0.3, 0.4, 0.5, 0.6, 0.7, 4.0, 4.1, 0.05, 4.2]  # 0.15 reordered, 0.05 late
    msgs = [("/pts", PC2, 0.1 * k, cloud(s, p)) for k, s in enumerate(stamps)]
    pb = Playback(write_ros2(tmp_path / "order", msgs), config=PlaybackConfig(reorder_window_s=0.3))
    out = [m.stamp for m in pb]
    assert out == pytest.approx(sorted(s for s in stamps if s != 0.05))
    rep = pb.report
    assert rep.count("out_of_order", "/pts") == 1 and rep.count("late", "/pts") == 1
    assert rep.count("gap", "/pts") == 1
    gap = next(i for i in rep.issues if i.kind == "gap")
    assert gap.stamp == pytest.approx(0.7) and "3.300 s" in gap.reason
    assert "/pts at t=0.050000 s" in caplog.text


def test_bad_messages_are_reported_and_the_rest_plays(tmp_path):
    p = _pts(5)
    msgs = [
        ("/pts", PC2, 0.1, cloud(0.1, p)),
        ("/pts", PC2, 0.2, cloud(0.2, p, names=("a", "b", "c"))),  # no x/y/z
        ("/cam", IMG, 0.25, image(0.25, np.zeros((2, 2, 2), np.uint8), "yuv422")),
        ("/cam", IMG, 0.3, image(0.3, np.zeros((2, 2, 3), np.uint8), "rgb8")),
        ("/chat", "std_msgs/msg/String", 0.3, TS2.types["std_msgs/msg/String"](data="hi")),
        ("/pts", PC2, 0.4, cloud(0.4, p)),
    ]
    pb = Playback(write_ros2(tmp_path / "bad", msgs))
    out = [(m.topic, m.stamp) for m in pb]
    assert out == [("/pts", pytest.approx(0.1)), ("/cam", pytest.approx(0.3)), ("/pts", pytest.approx(0.4))]
    kinds = {i.kind: i for i in pb.report.issues}
    assert "without x/y/z" in kinds["no_xyz"].reason and kinds["no_xyz"].stamp == pytest.approx(0.2)
    assert "'yuv422'" in kinds["unknown_encoding"].reason and kinds["unknown_encoding"].topic == "/cam"
    assert kinds["unsupported_type"].topic == "/chat"


def test_truncated_recordings_are_reported_not_raised(tmp_path):
    msgs = [("/pts", PC2, 0.1 * k, cloud(0.1 * k, _pts(200, k))) for k in range(1, 30)]
    msgs1 = [("/pts", PC2, 0.1 * k, cloud(0.1 * k, _pts(200, k), ros1=True)) for k in range(1, 30)]
    bag1 = write_ros1(tmp_path / "a.bag", msgs1)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(bag1.read_bytes()[: bag1.stat().st_size // 2])
    pb = Playback(cut)
    assert list(pb) == [] and pb.report.count("truncated") == 1 and "cut.bag" in pb.report.truncated
    folder = write_ros2(tmp_path / "r2", msgs)
    (mcap,) = folder.glob("*.mcap")
    cut2 = tmp_path / "cut.mcap"
    cut2.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 2 // 3])
    pb = Playback(cut2)
    got = list(pb)
    assert pb.report.count("truncated") == 1
    for m, k in zip(got, range(1, 30), strict=False):  # whatever comes back is the start, intact
        np.testing.assert_array_equal(m.item.scan.points, _pts(200, k).astype(np.float32))


def test_husky_bag_plays_imu_odometry_and_fixes_in_stamp_order(shared_data):
    bag = shared_data / "real/rosbag/robot_localization_test1.bag"
    topics = ["/fix", "/husky_velocity_controller/odom"]
    pb = Playback(bag, topics=topics)
    got = list(pb)
    stamps = [m.stamp for m in got]
    assert stamps == sorted(stamps) and pb.report.count("late") == 0
    ref = sorted(BagReplay(bag, topics=topics), key=lambda m: m.item.t)
    assert len(got) == len(ref) == 989 + 3952
    for a, b in zip(got, ref, strict=True):
        assert a.topic == b.topic and a.item.t == b.item.t
    fix = next(m.item for m in got if m.topic == "/fix")
    assert fix.latitude == pytest.approx(42.3758, abs=1e-3) and fix.cov[0, 0] == pytest.approx(0.81)


def test_rellis_scan_and_its_camera_transform_play_back(shared_data, tmp_path):
    """The real Ouster OS1-64 scan (2048 columns of 64 rings, x y z intensity, no-return points at the
    origin) as an organised PointCloud2 with its os1 -> camera transform on tf_static."""
    import yaml

    root = shared_data / "real/rellis3d"
    raw = np.fromfile(root / "000104.bin", dtype="<f4").reshape(-1, 4)
    tf_yaml = yaml.safe_load((root / "transforms.yaml").read_text())["os1_cloud_node-pylon_camera_node"]
    q, t = tf_yaml["q"], tf_yaml["t"]
    T = TS2.types
    tfm = T["geometry_msgs/msg/TransformStamped"](
        header=header(0.0, "os1"),
        child_frame_id="pylon_camera",
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=t["x"], y=t["y"], z=t["z"]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q["x"], y=q["y"], z=q["z"], w=q["w"]),
        ),
    )
    msgs = [
        ("/tf_static", "tf2_msgs/msg/TFMessage", 0.0, T["tf2_msgs/msg/TFMessage"](transforms=[tfm])),
        ("/os1/points", PC2, 0.1, cloud(0.1, raw[:, :3], height=2048, intensity=raw[:, 3])),
    ]
    pb = Playback(write_ros2(tmp_path / "rellis", msgs))
    (scan,) = [m.item for m in pb if m.topic == "/os1/points"]
    valid = ~np.all(raw[:, :3] == 0, axis=1)
    assert len(scan.scan.points) == 77_708 and scan.dropped_zero == 53_364
    np.testing.assert_array_equal(scan.scan.points, raw[valid, :3])
    np.testing.assert_array_equal(scan.intensity, raw[valid, 3])
    M = pb.tf.lookup("os1", "pylon_camera", 0.1)  # static: any time
    qn = np.array([q["x"], q["y"], q["z"], q["w"]]) / np.linalg.norm([q["x"], q["y"], q["z"], q["w"]])
    from scipy.spatial.transform import Rotation

    np.testing.assert_allclose(M[:3, :3], Rotation.from_quat(qn).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(M[:3, 3], [t["x"], t["y"], t["z"]])
