"""Replay of the real Husky bag (robot_localization's test1.bag) and the message converters."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
import pytest

from stack.localization import EKF, GnssFix, ImuMeasurement, OdometryMeasurement, load_ekf_config, run_filter
from stack.replay import BagReplay, image_to_frame, pointcloud2_to_scan

ROOT = Path(__file__).resolve().parents[3]
BAG = "real/rosbag/robot_localization_test1.bag"
#: robot_localization's own result for this bag and setup
#: (test_ekf_localization_node_bag1.test, tolerance 1.05 m).
RL_FINAL = np.array([-40.0454, -76.9988, -2.6974])


def _stamp(t: float) -> NS:
    return NS(stamp=NS(sec=int(t), nanosec=int(round((t - int(t)) * 1e9))), frame_id="/sensor")


def test_bag_is_read_with_original_stamps(shared_data):
    msgs = list(BagReplay(shared_data / BAG, topics=["/fix", "/husky_velocity_controller/odom"]))
    fixes = [m.item for m in msgs if m.topic == "/fix"]
    odom = [m.item for m in msgs if m.topic != "/fix"]
    assert len(fixes) == 989 and len(odom) == 3952
    assert all(isinstance(f, GnssFix) for f in fixes) and all(
        isinstance(o, OdometryMeasurement) for o in odom
    )
    assert fixes[0].latitude == pytest.approx(42.3758, abs=1e-3) and fixes[0].cov[0, 0] == pytest.approx(0.81)
    assert odom[0].child_frame == "base_link" and odom[0].twist.shape == (6,)
    # header stamps, not receive times: close to, but not equal to, the bag's arrival times
    lags = np.array([m.arrival - m.item.t for m in msgs])
    assert np.all(np.abs(lags) < 0.5) and np.any(lags != 0.0)


def test_real_bag_replays_to_robot_localizations_final_pose(shared_data):
    cfg = load_ekf_config(ROOT / "settings/localization/husky_test1_odom.yaml")
    topic_to_sensor = {s.topic: name for name, s in cfg.sensors.items()}
    replay = BagReplay(shared_data / BAG, topics=list(topic_to_sensor))
    ekf = EKF(cfg)
    track = run_filter(((m.arrival, topic_to_sensor[m.topic], m.item) for m in replay), ekf)
    assert len(track) > 395 * 29  # 30 Hz over the 395 s drive
    final = track[-1].x
    assert np.all(np.isfinite(final))
    # plausible: within 3 m of robot_localization's own final estimate (~87 m from the start)
    assert np.linalg.norm(final[:3] - RL_FINAL) < 3.0
    report = ekf.report()
    assert report["imu0"]["rejected"] == 0 and report["odom0"]["timeouts"] == 0
    assert report["imu0"]["fused"] > 3 * 11800


def test_pointcloud2_and_image_conversion():
    pts = np.array([[1.0, 2.0, 3.0, 0.5], [np.nan, 0.0, 0.0, 0.0], [4.0, 5.0, 6.0, 0.1]], dtype="<f4")
    fields = [NS(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyzi")]
    msg = NS(header=_stamp(12.25), fields=fields, is_bigendian=False, point_step=16, width=3, height=1,
             data=np.frombuffer(pts.tobytes(), dtype=np.uint8))  # fmt: skip
    scan = pointcloud2_to_scan(msg)
    assert scan.t == pytest.approx(12.25) and scan.frame == "sensor"
    np.testing.assert_array_equal(scan.points, [[1, 2, 3], [4, 5, 6]])
    bgr = np.zeros((2, 3, 3), np.uint8)
    bgr[..., 0] = 200  # blue in BGR
    img = NS(header=_stamp(1.0), height=2, width=3, encoding="bgr8", step=9, data=bgr.reshape(-1))
    frame = image_to_frame(img)
    assert frame.rgb.shape == (2, 3, 3) and frame.rgb[0, 0, 2] == 200 and frame.rgb[0, 0, 0] == 0


def test_imu_without_orientation_is_marked():
    from stack.replay import imu_from_ros

    v = NS(x=0.0, y=0.0, z=9.8)
    msg = NS(header=_stamp(3.0), orientation=NS(x=0.0, y=0.0, z=0.0, w=1.0),
             orientation_covariance=np.array([-1.0] + [0.0] * 8), angular_velocity=v,
             angular_velocity_covariance=np.zeros(9), linear_acceleration=v,
             linear_acceleration_covariance=np.zeros(9))  # fmt: skip
    m = imu_from_ros(msg)
    assert isinstance(m, ImuMeasurement) and m.orientation is None and m.linear_acceleration[2] == 9.8
