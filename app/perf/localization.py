"""Localization: the real Husky bag through the EKF (with and without GPS) and the EKF in the simulator.

Bag: robot_localization's test1.bag, wheel-odometry velocity + IMU (orientation, rates, gravity-free
acceleration, mount from the MANIFEST) at 30 Hz; then + GPS via the navsat transform. Simulator: the medium
world, the robot driven along the 30 m goal's reference route by pure pursuit on the robot model, sensors
from ``stack.sim.sensors``; position RMSE of the odom-frame (no GNSS) and map-frame (GNSS) instances.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from app.commands.replay import fixes_enu, plot_tracks
from stack.localization import EKF, NavSatTransform, load_ekf_config, map_to_odom
from stack.replay import replay_through_ekf

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT.parent / "shared/data/real/rosbag/robot_localization_test1.bag"
RL_REFERENCE_FINAL = (
    -40.0454,
    -76.9988,
    -2.6974,
)  # robot_localization's test for this bag (tolerance 1.05 m)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bag", default=str(BAG), help="the Husky test1.bag")
    parser.add_argument("--plot-dir", default=None, help="write PNGs here (e.g. docs/results/localization)")
    parser.add_argument("--skip-bag", action="store_true")
    parser.add_argument("--skip-sim", action="store_true")
    parser.add_argument("--seeds", type=int, default=3, help="simulator runs (seeds 0..n-1)")


def _heading_offset(track_xy: np.ndarray, track_t: np.ndarray, enu: np.ndarray, fix_t: np.ndarray) -> float:
    """ENU heading minus world heading of the first 15 m of travel (rad): the IMU yaw's misalignment."""
    k = int(np.argmax(np.linalg.norm(enu[:, :2] - enu[0, :2], axis=1) > 15.0))
    j0, j1 = np.searchsorted(track_t, fix_t[0]), np.searchsorted(track_t, fix_t[k])
    d_world = track_xy[min(j1, len(track_xy) - 1)] - track_xy[min(j0, len(track_xy) - 1)]
    d_enu = enu[k, :2] - enu[0, :2]
    return math.atan2(d_enu[1], d_enu[0]) - math.atan2(d_world[1], d_world[0])


def run_bag(bag: Path, plot_dir: Path | None) -> dict:
    cfg = load_ekf_config(ROOT / "settings/localization/husky_test1_odom.yaml")
    odom = replay_through_ekf(bag, cfg)
    X = np.array([s.x for s in odom.track])
    T = np.array([s.t for s in odom.track])
    fix_t = np.array([f.t for f in odom.fixes])
    enu = fixes_enu(odom.fixes)
    offset = _heading_offset(X[:, :2], T, enu, fix_t)
    # the odom track in ENU: anchored at the first fix, rotated by the measured heading offset
    nav = NavSatTransform(cfg.navsat.model_copy(update={"yaw_offset": float(offset)}))
    j0 = int(np.searchsorted(T, fix_t[0]))
    nav.initialize(odom.fixes[0], X[j0, :3], X[j0, 5], X[j0, 5])
    odom_enu = nav.world_to_enu(X[:, :3])
    out = {
        "odom_final_xyz": X[-1, :3].round(3).tolist(),
        "odom_vs_robot_localization_m": float(np.linalg.norm(X[-1, :3] - RL_REFERENCE_FINAL)),
        "imu_heading_offset_deg": math.degrees(offset),
        "odom_final_to_last_fix_m": float(np.linalg.norm(odom_enu[-1, :2] - enu[-1, :2])),
        "odom_report": odom.ekf.report(),
    }
    gcfg = load_ekf_config(ROOT / "settings/localization/husky_test1_gps.yaml")
    gcfg.navsat.yaw_offset = float(offset)
    gps = replay_through_ekf(bag, gcfg)
    G = np.array([s.x for s in gps.track])
    last = np.array([gps.ekf.navsat.to_world(f) for f in gps.fixes[-5:]])
    genu = gps.ekf.navsat.world_to_enu(G[:, :3])
    out |= {
        "gps_final_xyz": G[-1, :3].round(3).tolist(),
        "gps_final_to_last_fix_m": float(np.linalg.norm(G[-1, :2] - last[-1, :2])),
        "gps_final_to_mean_last5_fixes_m": float(np.linalg.norm(G[-1, :2] - last[:, :2].mean(axis=0))),
        "gps_report": gps.ekf.report(),
    }
    if plot_dir is not None:
        plot_tracks(
            plot_dir / "husky_bag_odom_imu.png",
            enu,
            {"EKF odom+IMU (ENU, heading aligned on the first 15 m)": odom_enu[:, :2]},
            title="test1.bag: wheel-odometry velocity + IMU, 30 Hz",
            note=f"final (odom frame) {np.round(X[-1, :3], 2)} m; robot_localization: {RL_REFERENCE_FINAL}",
        )
        plot_tracks(
            plot_dir / "husky_bag_gps.png",
            enu,
            {"EKF odom+IMU": odom_enu[:, :2], "EKF odom+IMU+GPS": genu[:, :2]},
            title="test1.bag: + GPS through the navsat transform",
            note=f"final fused position to last fix: {out['gps_final_to_last_fix_m']:.2f} m",
        )
    return out


def _route(name: str = "medium", goal: str = "30m") -> tuple[object, np.ndarray]:
    from stack.worlds import load_world

    world = load_world(name)
    pts = np.array(world.spec.reference_paths[goal].points, dtype=float)
    g = world.spec.goals[goal]
    pts[0], pts[-1] = (world.spec.start.x, world.spec.start.y), (g.x, g.y)
    return world, pts


def run_sim(seed: int, plot_dir: Path | None = None) -> dict:
    """Drive the robot model along the route, fuse the simulated sensors, compare with ground truth."""
    from stack.core import RobotModel, RobotState
    from stack.sim import DriveConfig, terrain_pose
    from stack.sim.robot import PlanarState, advance
    from stack.sim.sensors import SimulatedSensors

    world, route = _route()
    drive, robot = DriveConfig(), RobotModel()
    sensors = SimulatedSensors(seed=seed)
    odom_ekf = EKF(load_ekf_config(ROOT / "settings/localization/sim_odom.yaml"))
    map_ekf = EKF(load_ekf_config(ROOT / "settings/localization/sim_gnss.yaml"))
    dt, v_ref, lookahead = 0.02, 1.0, 1.5
    s = PlanarState(route[0, 0], route[0, 1], math.atan2(*(route[1] - route[0])[::-1]))
    seg, t, next_tick = 0, 0.0, 0.0
    truth, est_odom, est_map = [], [], []
    while t < 300.0:
        p = np.array([s.x, s.y])
        while seg < len(route) - 2 and np.linalg.norm(route[seg + 1] - p) < lookahead:
            seg += 1
        target = route[seg + 1]
        if seg == len(route) - 2 and np.linalg.norm(target - p) < 0.3:
            break
        alpha = math.atan2(target[1] - s.y, target[0] - s.x) - s.yaw
        alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
        omega = 2.0 * v_ref * math.sin(alpha) / lookahead
        v = v_ref * max(0.2, math.cos(alpha))
        s = advance(s, v, omega, dt, drive)
        t += dt
        tp = terrain_pose(world, s.x, s.y, s.yaw, robot)
        state = RobotState(t, tp.pose, s.v, s.omega)
        for name, meas in sensors.observe(state):
            if name in odom_ekf.config.sensors:  # the odom-frame instance gets no GNSS
                odom_ekf.add(name, meas)
            map_ekf.add(name, meas)
        if t >= next_tick:
            next_tick += 1.0 / 30.0
            truth.append((state.pose.x, state.pose.y))
            est_odom.append(odom_ekf.step(t).x[:2])
            est_map.append(map_ekf.step(t).x[:2])
    truth, est_odom, est_map = np.array(truth), np.array(est_odom), np.array(est_map)
    err_map = np.linalg.norm(est_map - truth, axis=1)
    err_odom = np.linalg.norm(est_odom - truth, axis=1)
    length = float(np.sum(np.linalg.norm(np.diff(truth, axis=0), axis=1)))
    m2o = map_to_odom(map_ekf.state.pose, odom_ekf.state.pose)
    if plot_dir is not None:
        plot_tracks(
            plot_dir / f"sim_medium_30m_seed{seed}.png",
            truth,
            {"EKF odom (no GNSS)": est_odom, "EKF map (GNSS)": est_map},
            title=f"medium world, 30 m goal route, seed {seed}",
            fixes_label="ground truth",
            note=f"RMSE GNSS {np.sqrt(np.mean(err_map**2)):.3f} m; final drift w/o GNSS {err_odom[-1]:.2f} m",
        )
    return {
        "seed": seed,
        "path_length_m": length,
        "duration_s": t,
        "rmse_gnss_m": float(np.sqrt(np.mean(err_map**2))),
        "max_err_gnss_m": float(err_map.max()),
        "rmse_no_gnss_m": float(np.sqrt(np.mean(err_odom**2))),
        "final_drift_no_gnss_m": float(err_odom[-1]),
        "drift_per_100m_pct": float(100.0 * err_odom[-1] / max(length, 1e-9)),
        "map_to_odom": [m2o.x, m2o.y, m2o.yaw],
        "gnss_rejected": map_ekf.status["gnss"].rejected,
    }


def run(args: argparse.Namespace) -> dict:
    plot_dir = Path(args.plot_dir) if args.plot_dir else None
    out: dict = {}
    if not args.skip_bag and Path(args.bag).exists():
        out["bag"] = run_bag(Path(args.bag), plot_dir)
    if not args.skip_sim:
        runs = [run_sim(k, plot_dir if k == 0 else None) for k in range(args.seeds)]
        out["sim"] = {
            "runs": runs,
            "median_rmse_gnss_m": float(np.median([r["rmse_gnss_m"] for r in runs])),
            "median_final_drift_no_gnss_m": float(np.median([r["final_drift_no_gnss_m"] for r in runs])),
        }
    return out


def format_text(result: dict) -> str:
    lines = []
    if "bag" in result:
        b = result["bag"]
        lines += [
            "Husky test1.bag, odom velocity + IMU, 30 Hz:",
            f"  final position (odom) {b['odom_final_xyz']} m; robot_localization: {list(RL_REFERENCE_FINAL)}"
            f" -> {b['odom_vs_robot_localization_m']:.2f} m apart",
            f"  IMU heading vs GPS course (first 15 m): {b['imu_heading_offset_deg']:.1f} deg;"
            f" final to last fix (ENU-aligned): {b['odom_final_to_last_fix_m']:.1f} m",
            f"  + GPS: final {b['gps_final_xyz']} m; to last fix {b['gps_final_to_last_fix_m']:.2f} m,"
            f" to mean of last 5 {b['gps_final_to_mean_last5_fixes_m']:.2f} m;"
            f" GPS fused {b['gps_report']['gps0']['fused']} rejected {b['gps_report']['gps0']['rejected']}",
        ]
    if "sim" in result:
        s = result["sim"]
        lines.append("Simulator, medium world, 30 m goal route:")
        for r in s["runs"]:
            lines.append(
                f"  seed {r['seed']}: {r['path_length_m']:.1f} m in {r['duration_s']:.0f} s; RMSE with GNSS "
                f"{r['rmse_gnss_m']:.3f} m (max {r['max_err_gnss_m']:.2f}); without: RMSE "
                f"{r['rmse_no_gnss_m']:.2f} m, final drift {r['final_drift_no_gnss_m']:.2f} m "
                f"({r['drift_per_100m_pct']:.1f} % of distance)"
            )
        lines.append(
            f"  median RMSE with GNSS {s['median_rmse_gnss_m']:.3f} m (target <= 0.3);"
            f" median final drift without {s['median_final_drift_no_gnss_m']:.2f} m"
        )
    return "\n".join(lines)
