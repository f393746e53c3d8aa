"""The EKF: tracking, outlier rejection, timeouts, the IMU mount, late data, 2D mode, map -> odom."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from stack.core import Pose3D, rpy_to_matrix
from stack.localization import (
    EKF,
    EKFConfig,
    GnssFix,
    ImuMeasurement,
    LocalTangentPlane,
    Mount,
    SensorConfig,
    load_ekf_config,
    map_to_odom,
)

from ._helpers import pose_odometry, twist_odometry

F, T = False, True
XY_YAW = [T, T, F, F, F, T] + [F] * 9
XY = [T, T] + [F] * 13
V_WZ = [F] * 6 + [T, F, F, F, F, T] + [F] * 3


def _cv_track(ekf: EKF, speed: float, heading: float, seconds: float, rng: np.random.Generator) -> None:
    for k in range(int(seconds * 10)):
        t = 0.1 * k
        x, y = speed * t * np.cos(heading), speed * t * np.sin(heading)
        noisy = rng.normal(0.0, 0.05, 2)
        ekf.add("pose0", pose_odometry(t, x + noisy[0], y + noisy[1], heading, var=0.05**2))
        ekf.step(t)


def test_constant_velocity_track_is_tracked():
    cfg = EKFConfig(two_d_mode=True, sensors={"pose0": SensorConfig(kind="odometry", config=XY_YAW)})
    ekf = EKF(cfg)
    speed, heading = 1.5, np.radians(30.0)
    _cv_track(ekf, speed, heading, 20.0, np.random.default_rng(0))
    s = ekf.step(20.0)
    assert s.x[6] == pytest.approx(speed, abs=0.1)  # body-frame forward speed, never measured directly
    assert abs(s.x[7]) < 0.1
    np.testing.assert_allclose(s.x[:2], [30.0 * np.cos(heading), 30.0 * np.sin(heading)], atol=0.3)
    assert s.x[2] == 0.0 and s.x[3] == 0.0  # 2D mode
    assert ekf.status["pose0"].fused == 199 and ekf.status["pose0"].rejected == 0


def _gnss_setup(threshold: float) -> tuple[EKF, LocalTangentPlane]:
    cfg = EKFConfig(
        two_d_mode=True,
        sensors={
            "odom0": SensorConfig(kind="odometry", config=V_WZ),
            "gps0": SensorConfig(kind="gnss", config=XY, pose_rejection_threshold=threshold),
        },
    )
    cfg.navsat.yaw_source = "filter"
    return EKF(cfg), LocalTangentPlane(48.71, 2.21, 100.0)


def _drive_with_gnss(ekf: EKF, ltp: LocalTangentPlane, outlier_at: int | None) -> list[float]:
    errors = []
    for k in range(200):  # 20 s at 1 m/s along +x, fixes at 5 Hz
        t = 0.1 * k
        ekf.add("odom0", twist_odometry(t, 1.0, 0.0))
        if k % 2 == 0:
            e = t + (25.0 if k == outlier_at else 0.0)
            lat, lon, alt = ltp.to_geodetic(np.array([e, 0.0, 0.0]))
            ekf.add("gps0", GnssFix(t, float(lat), float(lon), float(alt), cov=np.eye(3) * 0.25))
        errors.append(abs(ekf.step(t).x[0] - t))
    return errors


def test_outlier_gnss_fix_is_rejected():
    ekf, ltp = _gnss_setup(threshold=5.0)
    errors = _drive_with_gnss(ekf, ltp, outlier_at=120)
    assert ekf.status["gps0"].rejected == 1
    assert max(errors) < 0.2
    assert any(e.kind == "rejected" and e.sensor == "gps0" for e in ekf.events)
    # without the gate, the same fix drags the estimate metres away
    ekf2, _ = _gnss_setup(threshold=1e9)
    assert max(_drive_with_gnss(ekf2, ltp, outlier_at=120)) > 2.0


def test_stopped_sensor_is_timed_out_and_reported():
    cfg = EKFConfig(
        two_d_mode=True,
        sensors={
            "odom0": SensorConfig(kind="odometry", config=V_WZ, timeout=0.5),
            "pose0": SensorConfig(kind="odometry", config=XY_YAW, timeout=0.5),
        },
    )
    ekf = EKF(cfg)
    for k in range(50):
        t = 0.1 * k
        ekf.add("odom0", twist_odometry(t, 1.0, 0.0))
        if t < 2.0:  # pose source stops at 2 s
            ekf.add("pose0", pose_odometry(t, t, 0.0, 0.0))
        ekf.step(t)
    assert ekf.status["pose0"].timed_out and not ekf.status["odom0"].timed_out
    (event,) = [e for e in ekf.events if e.kind == "timeout"]
    assert event.sensor == "pose0" and 2.4 < event.t < 2.7
    assert ekf.report()["pose0"]["timeouts"] == 1
    ekf.add("pose0", pose_odometry(5.0, 5.0, 0.0, 0.0))
    ekf.step(5.0)
    assert not ekf.status["pose0"].timed_out and ekf.events[-1].kind == "recovered"


def test_orientation_and_gravity_through_the_imu_mount():
    mount = Mount(xyz=(0.0, -0.3, 0.52), rpy=(np.pi / 2, 0.0, -np.pi / 2))  # the Husky bag's mount
    imu_cfg = SensorConfig(kind="imu", config=[F] * 3 + [T] * 3 + [F] * 3 + [T] * 3 + [T] * 3, mount=mount)
    ekf = EKF(EKFConfig(sensors={"imu0": imu_cfg}))
    R_bi = mount.rotation()
    true_rpy = (0.05, -0.1, 2.0)
    R_wb = rpy_to_matrix(*true_rpy)
    R_wi = R_wb @ R_bi
    w_body = np.array([0.0, 0.0, 0.3])
    f_body = R_wb.T @ np.array([0.0, 0.0, 9.80665]) + np.array(
        [0.4, 0.0, 0.0]
    )  # specific force: gravity + 0.4 fwd
    for k in range(30):
        ekf.add(
            "imu0",
            ImuMeasurement(
                t=0.01 * k,
                orientation=Rotation.from_matrix(R_wi).as_quat(),
                angular_velocity=R_bi.T @ w_body,
                linear_acceleration=R_bi.T @ f_body,
                orientation_cov=np.eye(3) * 1e-4,
                angular_velocity_cov=np.eye(3) * 1e-4,
                linear_acceleration_cov=np.eye(3) * 1e-3,
            ),
        )
    x = ekf.step(0.29).x
    np.testing.assert_allclose(x[3:6], true_rpy, atol=0.02)
    np.testing.assert_allclose(x[9:12], w_body, atol=0.02)
    np.testing.assert_allclose(x[12:15], [0.4, 0.0, 0.0], atol=0.05)  # gravity removed, in base_link


def _stream() -> list[tuple[float, str, object]]:
    rng = np.random.default_rng(3)
    items = []
    for k in range(100):
        t = 0.1 * k
        items.append((t, "odom0", twist_odometry(t, 1.0, 0.2)))
        if k % 5 == 2:
            items.append((t + 0.01, "pose0", pose_odometry(t + 0.01, *rng.normal(0, 0.01, 3), var=1.0)))
    return items


def _run(items: list, lag: float) -> tuple[EKF, np.ndarray]:
    cfg = EKFConfig(
        two_d_mode=True,
        history_length=2.0,
        sensors={"odom0": SensorConfig(config=V_WZ), "pose0": SensorConfig(config=XY_YAW)},
    )
    ekf = EKF(cfg)
    arrivals = sorted(items, key=lambda it: it[0] + (lag if it[1] == "pose0" else 0.0))
    for arrival, sensor, meas in arrivals:  # step at every arrival: pose0 messages reach the filter late
        ekf.step(arrival + (lag if sensor == "pose0" else 0.0) - 1e-6)
        ekf.add(sensor, meas)
    return ekf, ekf.step(20.0).x


def test_late_measurements_are_refiltered_in_time_order():
    items = _stream()
    ekf_late, x_late = _run(items, lag=0.35)
    _, x_ref = _run(items, lag=0.0)
    assert ekf_late.status["pose0"].late_refiltered > 10
    np.testing.assert_allclose(x_late, x_ref, atol=1e-9)


def test_late_measurement_beyond_history_is_dropped_and_reported():
    cfg = EKFConfig(two_d_mode=True, history_length=0.5, sensors={"odom0": SensorConfig(config=V_WZ)})
    ekf = EKF(cfg)
    for k in range(30):
        ekf.add("odom0", twist_odometry(0.1 * k, 1.0, 0.0))
        ekf.step(0.1 * k)
    ekf.add("odom0", twist_odometry(1.0, 5.0, 0.0))
    ekf.step(3.0)
    assert ekf.status["odom0"].late_dropped == 1 and ekf.events[-1].kind == "late_dropped"


def test_map_to_odom_composes():
    odom = Pose3D(2.0, 1.0, 0.0, 0.0, 0.0, 0.3)
    T_map_odom = Pose3D(10.0, -4.0, 0.0, 0.0, 0.0, 1.1)
    map_pose = T_map_odom.compose(odom)
    got = map_to_odom(map_pose, odom)
    np.testing.assert_allclose([got.x, got.y, got.yaw], [10.0, -4.0, 1.1], atol=1e-9)


def test_config_yaml_and_validation(tmp_path):
    path = tmp_path / "ekf.yaml"
    path.write_text(
        "frequency: 25\nsensors:\n  imu0: {kind: imu, config: [" + ", ".join(["false"] * 15) + "]}\n"
    )
    cfg = load_ekf_config(path)
    assert cfg.frequency == 25 and cfg.sensors["imu0"].kind == "imu"
    with pytest.raises(ValidationError):
        SensorConfig(config=[True] * 14)
    with pytest.raises(ValidationError):
        EKFConfig(frequncy=3)
    with pytest.raises(KeyError):
        EKF(cfg).add("nope", twist_odometry(0.0, 0.0, 0.0))
