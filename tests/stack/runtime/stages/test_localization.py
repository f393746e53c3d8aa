"""The localization stage: truth pass-through, the EKF in the loop, gating, staleness and the stop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stack.config import apply_params, load_preset
from stack.core import Pose3D, RobotState
from stack.localization import GnssFix
from stack.runtime import SetGoal, SteppedRunner, build_stages
from stack.runtime.mailbox import Sample
from stack.runtime.stage import Inputs
from stack.runtime.stages.command import CommandGate
from stack.runtime.stages.localization import LocalizationStage, goal_in_odom
from stack.sim.sensors import SimSensorsConfig, SimulatedSensors

ROOT = Path(__file__).resolve().parents[4]


def _config(kind: str = "ekf", **params):
    return apply_params(load_preset("real-params", world="easy"), {"localization.kind": kind, **params})


def _inputs(t: float, values: dict, fresh: tuple[str, ...] | None = None) -> Inputs:
    samples = {k: Sample(v, t, 0) for k, v in values.items() if v is not None}
    return Inputs(samples, t, frozenset(values if fresh is None else fresh))


def _drive(stage: LocalizationStage, seconds: float, *, gnss_until=np.inf, outlier_every=0, v_max=1.0):
    """A curving drive at 50 Hz through the simulated sensors; returns (truth, odom, map) xy tracks."""
    sensors = SimulatedSensors(SimSensorsConfig(gnss_sigma=0.9, gnss_rate=2.5), seed=3)
    stage.setup()
    x = y = yaw = v = w = 0.0
    truth, odom, mapped, n_fix = [], [], [], 0
    for k in range(int(seconds * 50)):
        t = k / 50
        v, w = min(v_max, t / 2), 0.1 * min(1.0, t / 2)  # from rest, as the robot starts
        state = RobotState(t, Pose3D(x, y, 0.0, 0.0, 0.0, yaw), v, w)
        values = {"truth_state": state}
        for name, meas in sensors.observe(state):
            m = meas
            if name == "gnss":
                if t >= gnss_until:
                    continue
                n_fix += 1
                if outlier_every and n_fix % outlier_every == 0:
                    m = GnssFix(m.t, m.latitude + 2e-4, m.longitude, m.altitude, cov=m.cov)  # 22 m north
            values[name] = m
        out = stage.step(_inputs(t, values), t)
        truth.append((x, y))
        odom.append((out["state"].pose.x, out["state"].pose.y))
        mapped.append((out["map_state"].pose.x, out["map_state"].pose.y))
        x, y, yaw = x + v * np.cos(yaw) / 50, y + v * np.sin(yaw) / 50, yaw + w / 50
    return np.array(truth), np.array(odom), np.array(mapped), out


def test_truth_mode_publishes_the_source_state_itself():
    stage = LocalizationStage(_config("truth"))
    stage.setup()
    s = RobotState(1.0, Pose3D(1, 2, 0, 0, 0, 0.3), 0.5, 0.1)
    assert stage.step(_inputs(1.0, {"truth_state": s}), 1.0)["state"] is s
    assert stage.step(_inputs(1.1, {"truth_state": s}, fresh=()), 1.1) is None  # not new: nothing


def test_ekf_tracks_a_drive_and_gnss_outage_keeps_odom_continuous():
    stage = LocalizationStage(_config())
    truth, odom, mapped, out = _drive(stage, 20.0, gnss_until=14.0)
    err = np.linalg.norm(mapped - truth, axis=1)
    assert float(np.sqrt(np.mean(err[: 14 * 50] ** 2))) < 0.5
    # GNSS lost for the last 6 s: the odom estimate never jumps (steps bounded by the 1 m/s speed), the map
    # estimate coasts on odometry + IMU and the filter stays healthy (those still arrive)
    assert np.max(np.linalg.norm(np.diff(odom, axis=0), axis=1)) < 1.5 / 50
    assert err[-1] < 1.0 and not out["localization"].diverged


def test_outlier_fixes_are_gated():
    stage = LocalizationStage(_config())
    truth, _, mapped, out = _drive(stage, 10.0, outlier_every=4)
    err = np.linalg.norm(mapped - truth, axis=1)
    assert err.max() < 1.5  # a 22 m jump in every fourth fix never pulls the estimate
    rejected = stage.filters[1].ekf.status["gnss"].rejected
    assert rejected >= 5 and not out["localization"].diverged


def test_persistent_gating_failures_diverge_and_stop_the_robot():
    stage = LocalizationStage(_config(**{"localization.max_rejections": 3}))
    _, _, _, out = _drive(stage, 10.0, outlier_every=1)  # every fix 22 m off: the filter is lost
    health = out["localization"]
    assert health.diverged and "gnss rejected by gating" in health.reason
    gate = CommandGate(_config())
    gate.setup()
    cmd = gate.step(_inputs(10.0, {"localization": health}), 10.0)["cmd"]
    assert (cmd.v, cmd.omega, cmd.reason) == (0.0, 0.0, "localization_diverged")


def test_no_measurements_is_stale():
    stage = LocalizationStage(_config())
    stage.setup()
    s = RobotState(0.0, Pose3D(), 0.0, 0.0)
    out = stage.step(_inputs(0.0, {"truth_state": s}), 0.0)
    assert not out["localization"].diverged
    out = stage.step(_inputs(2.0, {"truth_state": s}, fresh=()), 2.0)
    assert out["localization"].diverged and "stale" in out["localization"].reason


def test_map_goal_is_brought_into_odom():
    m2o = Pose3D(1.0, -2.0, 0.0, 0.0, 0.0, np.pi / 2)
    assert goal_in_odom(3.0, 4.0, "odom", m2o) == (3.0, 4.0)
    assert goal_in_odom(3.0, 4.0, "map", None) == (3.0, 4.0)
    x, y = goal_in_odom(1.0, 0.0, "map", m2o)  # odom: map turned +90 deg at (1, -2)
    assert (x, y) == pytest.approx((2.0, 0.0), abs=1e-9)


def test_ekf_in_the_loop_drives_the_easy_world_and_status_names_divergence():
    cfg = _config()
    stages = build_stages(cfg, world="easy", seed=1)
    runner = SteppedRunner(stages, cfg)
    runner.submit("mission", SetGoal("g", 6.0, 0.0, frame="map"))
    runner.run_for(6.0)
    truth, est = runner.bus.latest("truth_state"), runner.bus.latest("map_state")
    assert truth.pose.x > 1.0  # driving on the estimate
    assert np.hypot(truth.pose.x - est.pose.x, truth.pose.y - est.pose.y) < 1.0
    assert runner.bus.latest("state").frame == "odom" and runner.bus.latest("map_odom") is not None


def _bag_prefix(src: Path, dst: Path, seconds: float) -> Path:
    """The first ``seconds`` of a ROS 1 bag, copied message for message."""
    from rosbags.rosbag1 import Reader, Writer

    with Reader(src) as reader, Writer(dst) as writer:
        conns = {
            c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest)
            for c in reader.connections
        }
        end = reader.start_time + round(seconds * 1e9)
        for conn, stamp, raw in reader.messages():
            if stamp <= end:
                writer.write(conns[conn.id], stamp, raw)
    return dst


def test_the_husky_bag_through_the_localization_stage_ends_where_the_offline_replay_does(
    shared_data, tmp_path
):
    """robot_localization's test1.bag (first 60 s) replayed through the source and the localization stage in
    the loop, and through ``offroad-nav replay``'s offline filter: the map filter's final position in ENU and
    the odom filter's final pose relative to its start agree."""
    from stack.core.robot_file import ROBOTS_DIR, load_robot_file
    from stack.localization.loop import resolve_filter
    from stack.replay.reader import replay_through_ekf
    from stack.runtime.observer import RunnerObserver
    from stack.runtime.stages.replay_source import ReplaySource, replay_config

    bag = _bag_prefix(shared_data / "real/rosbag/robot_localization_test1.bag", tmp_path / "h.bag", 60.0)
    husky = str(ROBOTS_DIR / "husky_rl_test1.yaml")
    loop = {"kind": "ekf", "odom_filter": "husky_test1_odom", "map_filter": "husky_test1_gps"}
    config = apply_params(
        replay_config(load_preset("real-params"), str(bag), rate=0.0, robot=husky),
        {f"localization.{k}": v for k, v in loop.items()},
    )
    source, stage = ReplaySource(config, load_robot_file(husky)), LocalizationStage(config)
    runner = SteppedRunner([source, stage], config)
    starts = []

    class _FirstState(RunnerObserver):
        def on_publish(self, topic, value, t):
            if topic == "state" and not starts:
                starts.append(value)

    runner.add_observer(_FirstState())
    result = runner.run_until(lambda r: source.ended, t_max=200.0)
    assert not result.errors and stage.info()["reason"] is None
    offline_map = replay_through_ekf(bag, resolve_filter("husky_test1_gps"))
    offline_odom = replay_through_ekf(bag, resolve_filter("husky_test1_odom"))

    def at(track, t):  # the offline track (30 Hz) interpolated to recording time t
        times = np.array([f.t for f in track])
        return np.array([np.interp(t, times, [f.x[i] for f in track]) for i in range(3)])

    s0 = source._s0  # the recording time of runner time 0
    map_state = runner.bus.latest("map_state")
    p = map_state.pose
    in_loop = stage.filters[1].ekf.navsat.world_to_enu(np.array([p.x, p.y, p.z]))
    offline = offline_map.ekf.navsat.world_to_enu(at(offline_map.track, s0 + map_state.t))
    assert np.linalg.norm(in_loop[:2] - offline[:2]) < 0.02
    state = runner.bus.latest("state")
    # the offline filter starts at the origin, the loop's at the first wheel odometry pose; both take their
    # heading from the IMU's absolute yaw, so the displacements compare in the frame itself
    moved = np.array([state.pose.x - starts[0].pose.x, state.pose.y - starts[0].pose.y])
    odom_final = at(offline_odom.track, s0 + state.t)
    assert np.linalg.norm(moved - odom_final[:2]) < 0.02, (moved, odom_final, starts[0].pose)
    assert np.linalg.norm(odom_final[:2]) > 10.0  # the robot drove: the comparison has teeth
