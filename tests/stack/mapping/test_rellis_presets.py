"""The real RELLIS-3D scan through LiDAR perception and ``MappingPipeline`` with each preset (the
all-terrain preset, whose cloth adapts, and the paper's): ground-class points stay out of lethal cells,
obstacle-class points in them.

Fractions are over the points inside the local map window (30 m), the only cells one scan can set; the
robot is the RELLIS Warthog at rest on its assumed mount (its robot file)."""

from __future__ import annotations

import numpy as np

from stack.config import apply_params, load_preset
from stack.core import LidarScan, Pose3D
from stack.core.robot_file import ROBOTS_DIR, load_robot_file
from tests.rellis import RELLIS_GROUND, RELLIS_OBSTACLE, cell_values, read_scan

LETHAL, INSCRIBED = 254, 253


def rellis_through_pipeline(root, preset: str, params: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(costs of the cells under the window's points in the global costmap, ground-class mask, obstacle-class
    mask), all over the points of the cloud inside the local map window."""
    from stack.mapping import MappingPipeline
    from stack.perception import LidarPerception
    from stack.runtime.stages.replay_source import replay_config

    warthog = ROBOTS_DIR / "warthog_rellis.yaml"
    config = replay_config(
        apply_params(load_preset(preset), params), "rellis.mcap", rate=0.0, robot=str(warthog)
    )
    rf = load_robot_file(warthog)
    raw, labels = read_scan(root)
    keep = ~np.all(raw[:, :3] == 0, axis=1)
    pose = Pose3D(0.0, 0.0, rf.robot.base_height)
    T = pose.matrix() @ rf.lidar.extrinsic.as_matrix()
    scan = LidarScan(0.1, rf.lidar.frame, raw[keep, :3].copy(), labels[keep], Pose3D.from_matrix(T))
    cloud = LidarPerception(config.perception.lidar, robot=config.robot).process(scan, T, robot_pose=pose)
    pipe = MappingPipeline(
        config.mapping.elevation, config.mapping.costmap, config.ground.csf, robot=config.robot
    )
    out = pipe.update(cloud, pose)
    points, cls = np.asarray(cloud.points), np.asarray(cloud.labels)
    window = cell_values(out.local, points) >= 0
    costs = cell_values(out.global_, points[window])
    return costs, np.isin(cls[window], RELLIS_GROUND), np.isin(cls[window], RELLIS_OBSTACLE)


def test_the_all_terrain_preset_meets_the_rellis_targets(shared_data) -> None:
    root = shared_data / "real" / "rellis3d"
    costs, ground, obstacle = rellis_through_pipeline(root, "all-terrain", {})
    assert np.mean(costs[ground] == LETHAL) <= 0.05  # 4.2 % measured
    assert np.mean(costs[obstacle] == LETHAL) >= 0.90  # 90.5 % measured
    # the paper's real-params, whose cloth does not adapt, puts more of the ground in lethal cells
    fixed, ground, _ = rellis_through_pipeline(root, "real-params", {})
    assert np.mean(fixed[ground] == LETHAL) > 0.05  # 5.9 % measured


def test_sim_tuned_with_the_adaptive_cloth_frees_the_rellis_ground(shared_data) -> None:
    root = shared_data / "real" / "rellis3d"
    fixed, ground, obstacle = rellis_through_pipeline(root, "sim-tuned", {})
    assert np.mean(fixed[ground] == LETHAL) > 0.9  # the flat-terrain cloth: 94 % of the ground is lethal
    costs, ground, obstacle = rellis_through_pipeline(root, "sim-tuned", {"ground.csf.adaptive": True})
    assert np.mean(costs[ground] == LETHAL) <= 0.05  # 0.7 % measured
    # On 0.15 m cells, 22 % of the obstacle-class points (trunk feet, bush edges) lie in cells where nothing
    # stands 0.3 m above the labelled ground, so no filter puts more than 78 % in lethal cells (67 %
    # measured); the cells the robot's centre cannot enter (lethal or inscribed) hold 98 % of them.
    assert np.mean(costs[obstacle] == LETHAL) >= 0.6
    assert np.mean(costs[obstacle] >= INSCRIBED) >= 0.90
