"""MappingPipeline with a stand-in ground filter (flat ground at z = 0) and, when present, the real CSF."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from stack.core.messages import INSCRIBED, LETHAL, UNKNOWN, PointCloud
from stack.core.transforms import Pose3D
from stack.mapping import CostmapConfig, ElevationMapConfig, MappingPipeline


@dataclass
class _Result:
    height_above_cloth: np.ndarray
    ground_mask: np.ndarray
    cloth: object


class FlatGround:
    """Ground filter stand-in: the cloth is the plane z = 0; records the warm starts it receives."""

    def __init__(self) -> None:
        self.warm_starts: list[object] = []

    def __call__(self, points: np.ndarray, config: object, *, warm_start: object = None) -> _Result:
        self.warm_starts.append(warm_start)
        h = points[:, 2].astype(np.float32)
        return _Result(h, h < 0.05, cloth=("cloth", len(self.warm_starts)))


def _scene(center: tuple[float, float], box: tuple[float, float] | None, radius: float = 8.0) -> np.ndarray:
    """Ground points on a disc around ``center`` at 0.1 m spacing plus a 0.4 x 0.4 x 1 m box."""
    g = np.arange(-radius, radius, 0.1)
    gx, gy = np.meshgrid(g + center[0], g + center[1])
    pts = [np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)]
    if box is not None:
        b = np.arange(-0.2, 0.2, 0.05)
        bx, by, bz = np.meshgrid(b + box[0], b + box[1], np.arange(0.0, 1.0, 0.1))
        pts.append(np.stack([bx.ravel(), by.ravel(), bz.ravel()], axis=1))
    pts.append(np.array([[np.nan, 0.0, 0.0], [1e6, 0.0, 5.0]]))  # dropped: NaN and outside the map
    return np.concatenate(pts).astype(np.float32)


def _cloud(points: np.ndarray, t: float) -> PointCloud:
    return PointCloud(t=t, frame="odom", points=points)


def test_box_becomes_lethal_inflated_and_persists_in_the_global_map() -> None:
    flt = FlatGround()
    costmap = CostmapConfig(inflation_radius=1.0, cost_scaling_factor=3.0)
    pipe = MappingPipeline(ElevationMapConfig(resolution=0.15), costmap, None, ground_filter=flt)
    out = pipe.update(_cloud(_scene((0.0, 0.0), (4.0, 1.0)), 0.1), Pose3D())
    assert out.local.data.dtype == np.uint8 and out.local.shape == (200, 200)
    assert out.local.origin == pytest.approx((-15.0, -15.0)) and out.global_.shape == (667, 667)
    ((i, j),) = out.local.world_to_cell([[4.0, 1.0]])
    assert out.local.data[i, j] == LETHAL
    assert set(np.unique(out.local.data).tolist()) == {0, LETHAL, UNKNOWN}  # raw: not inflated
    assert out.obstacle_height[i, j] == pytest.approx(0.9, abs=1e-5)
    edge = int(np.flatnonzero(out.local.data[i] == LETHAL).max())  # easternmost lethal column of the box
    row = out.local_inflated.data[i]
    assert row[edge + 4] == INSCRIBED  # 0.60 m
    assert row[edge + 5] == int(252 * np.exp(-3.0 * 0.15))  # 0.75 m, decay band
    assert row[edge + 6] == int(252 * np.exp(-3.0 * 0.30)) and row[edge + 7] == 0  # 0.90 m; 1.05 m
    ((gi, gj),) = out.global_.world_to_cell([[4.0, 1.0]])
    assert out.global_.data[gi, gj] == LETHAL
    assert out.local.data[0, 0] == UNKNOWN and out.global_.data[0, 0] == UNKNOWN
    assert out.ground_mask.shape == (len(out.points),) and np.isfinite(out.points).all()
    assert set(out.timings) == {"csf", "map", "costmap", "total"}

    # Drive 25 m east: the box leaves the 30 m window but stays in the global costmap.
    out2 = pipe.update(_cloud(_scene((25.0, 0.0), None), 0.2), Pose3D(x=25.0))
    assert flt.warm_starts == [None, ("cloth", 1)]
    assert out2.local.origin == pytest.approx((9.9, -15.0))  # floor(25 / 0.15) - 100 = 66 cells
    assert out2.global_.origin == out.global_.origin
    assert out2.global_.data[gi, gj] == LETHAL
    assert (out2.local.data != LETHAL).all()

    # Come back and see the spot free: the global cell clears (overwrite rule).
    pipe.update(_cloud(_scene((0.0, 0.0), None), 0.3), Pose3D())
    out3 = pipe.update(_cloud(_scene((0.0, 0.0), None), 0.4), Pose3D())
    assert out3.global_.data[gi, gj] == 0


def test_live_threshold_and_inflation_changes() -> None:
    pipe = MappingPipeline(
        ElevationMapConfig(resolution=0.5), CostmapConfig(), None, ground_filter=FlatGround()
    )
    pts = _scene((0.0, 0.0), (3.0, 0.0))
    out = pipe.update(_cloud(pts, 0.0), Pose3D())
    ((i, j),) = out.local.world_to_cell([[3.0, 0.0]])
    assert out.local.data[i, j] == LETHAL
    pipe.set_config(costmap=CostmapConfig(thresholds=[0.5, 1.5], inflation_radius=0.0))
    out = pipe.update(_cloud(pts, 0.1), Pose3D())
    assert out.local.data[i, j] == 126 and out.global_.data.max() == UNKNOWN
    assert (out.local_inflated.data == out.local.data).all()
    kept = pipe.map
    pipe.set_config(elevation=ElevationMapConfig(resolution=0.5, min_points_per_cell=2))
    assert pipe.map is kept and pipe.map.config.min_points_per_cell == 2  # no geometry change: memory kept
    pipe.set_config(elevation=ElevationMapConfig(resolution=0.15))
    out = pipe.update(_cloud(pts, 0.2), Pose3D())
    assert out.local.resolution == 0.15 and out.local.shape == (200, 200)


def test_with_the_real_cloth_simulation_filter() -> None:
    ground = pytest.importorskip("stack.ground")
    pipe = MappingPipeline(ElevationMapConfig(resolution=0.5), CostmapConfig(), ground.CSFConfig())
    out = pipe.update(_cloud(_scene((0.0, 0.0), (3.0, 1.0)), 0.0), Pose3D())
    ((i, j),) = out.local.world_to_cell([[3.0, 1.0]])
    assert out.local.data[i, j] == LETHAL
    known = out.local.data != UNKNOWN
    assert np.count_nonzero(out.local.data[known] == LETHAL) <= 4


def test_footprint_clearing_drops_a_stored_phantom_under_the_robot_not_a_fresh_obstacle() -> None:
    """A stored obstacle the robot now stands on is cleared; one the current cloud sees there is kept.
    'camera' (the default) clears under camera clouds only, 'all' under every cloud."""
    pts = _scene((0.0, 0.0), (2.0, 0.0))
    near = pts[np.hypot(pts[:, 0] - 2.0, pts[:, 1]) < 1.0]  # the box and the ground around it
    far = pts[np.hypot(pts[:, 0] - 2.0, pts[:, 1]) > 2.5]  # a later cloud that does not see the spot
    cases = (
        ("all", "lidar", 0),
        ("off", "lidar", LETHAL),
        ("camera", "lidar", LETHAL),
        ("camera", "mono", 0),
    )
    for mode, source, expected in cases:
        pipe = MappingPipeline(
            ElevationMapConfig(resolution=0.15, footprint_clearing=mode, camera_confirm_updates=1),
            CostmapConfig(),
            None,
            ground_filter=FlatGround(),
        )

        def cloud(p: np.ndarray, t: float, source: str = source) -> PointCloud:
            return PointCloud(t=t, frame="odom", points=p, source=source)

        out = pipe.update(cloud(pts, 0.0), Pose3D())
        ((i, j),) = out.local.world_to_cell([[2.0, 0.0]])
        assert out.local.data[i, j] == LETHAL
        out = pipe.update(cloud(far, 0.1), Pose3D(x=2.3, yaw=0.2))  # the box cell now lies under the robot
        ((i, j),) = out.local.world_to_cell([[2.0, 0.0]])
        assert out.local.data[i, j] == expected, (mode, source)
        ((gi, gj),) = out.global_.world_to_cell([[2.0, 0.0]])
        assert out.global_.data[gi, gj] == expected, (mode, source)
        out = pipe.update(cloud(near, 0.2), Pose3D(x=2.3, yaw=0.2))  # the cloud sees it again: marked
        assert out.local.data[i, j] == LETHAL


def test_lidar_clear_updates_keeps_a_flickering_obstacle_lethal_for_lidar_not_for_camera() -> None:
    """A box seen in one scan and missed by the next (a sparse edge): with lidar_clear_updates=3 a LiDAR
    map keeps it lethal until the third scan in a row without it, in the local and the global costmap; a
    camera cloud clears it at once, and 1 (the paper) clears it at the first scan without it."""
    with_box, without = _scene((0.0, 0.0), (2.0, 1.0)), _scene((0.0, 0.0), None)
    for source, clear_updates, cleared_after in (("lidar", 3, 3), ("lidar", 1, 1), ("mono", 3, 1)):
        pipe = MappingPipeline(
            ElevationMapConfig(resolution=0.15, lidar_clear_updates=clear_updates, camera_confirm_updates=1),
            CostmapConfig(),
            None,
            ground_filter=FlatGround(),
        )
        out = pipe.update(PointCloud(t=0.0, frame="odom", points=with_box, source=source), Pose3D())
        ((i, j),) = out.local.world_to_cell([[2.0, 1.0]])
        assert out.local.data[i, j] == LETHAL
        for k in range(1, 5):
            out = pipe.update(PointCloud(t=0.1 * k, frame="odom", points=without, source=source), Pose3D())
            want = 0 if k >= cleared_after else LETHAL
            assert out.local.data[i, j] == want, (source, clear_updates, k)
            ((gi, gj),) = out.global_.world_to_cell([[2.0, 1.0]])
            assert (out.global_.data[gi, gj] >= INSCRIBED) == (want == LETHAL), (source, clear_updates, k)
        out = pipe.update(PointCloud(t=1.0, frame="odom", points=with_box, source=source), Pose3D())
        assert out.local.data[i, j] == LETHAL  # seen again: marked at once


def test_global_view_range_is_the_camera_distance_for_camera_clouds_and_zero_for_lidar() -> None:
    """Camera cells carry their distance from the robot (no depth view: the robot's position) into the
    global map, once confirmed; a LiDAR scan of the same cell resets it to 0 (trusted)."""
    scene = _scene((0.0, 0.0), (6.0, 1.0))
    pose = Pose3D(x=1.0, y=1.0)
    pipe = MappingPipeline(
        ElevationMapConfig(resolution=0.5, camera_confirm_updates=2),
        CostmapConfig(),
        None,
        ground_filter=FlatGround(),
    )
    out = pipe.update(PointCloud(t=0.0, frame="odom", points=scene, source="mono"), pose)
    ((gi, gj),) = out.global_.world_to_cell([[6.0, 1.0]])
    assert np.isnan(out.global_view_range[gi, gj])  # the box is not confirmed yet: unknown
    ((fi, fj),) = out.global_.world_to_cell([[-3.0, 1.0]])
    assert out.global_view_range[fi, fj] == pytest.approx(np.hypot(-2.75 - 1.0, 1.25 - 1.0))  # free ground
    out = pipe.update(PointCloud(t=0.1, frame="odom", points=scene, source="mono"), pose)
    assert out.global_.data[gi, gj] == LETHAL
    assert out.global_view_range[gi, gj] == pytest.approx(np.hypot(6.25 - 1.0, 1.25 - 1.0))
    out = pipe.update(PointCloud(t=0.2, frame="odom", points=scene, source="lidar"), pose)
    assert out.global_view_range[gi, gj] == 0.0 and out.global_view_range[fi, fj] == 0.0


def test_gaussian_fusion_marks_a_lidar_box_and_clears_it_once_removed() -> None:
    elevation = ElevationMapConfig(resolution=0.15, fusion="gaussian")
    pipe = MappingPipeline(elevation, CostmapConfig(), None, ground_filter=FlatGround())
    out = pipe.update(_cloud(_scene((0.0, 0.0), (4.0, 1.0)), 0.1), Pose3D())
    ((i, j),) = out.local.world_to_cell([[4.0, 1.0]])
    assert out.local.data[i, j] == LETHAL and (out.global_.data == LETHAL).any()
    assert out.obstacle_height[i, j] == pytest.approx(0.9 - 0.03, abs=0.02)  # confident: height - 1 sigma
    out = pipe.update(_cloud(_scene((0.0, 0.0), None), 0.2), Pose3D())  # the box is gone
    assert out.local.data[i, j] == 0 and not (out.local.data == LETHAL).any()


@pytest.mark.parametrize("near_lethal", [True, False])
def test_gaussian_fusion_uncertain_camera_cells_are_unknown_and_lethal_only_near_the_robot(
    near_lethal: bool,
) -> None:
    b = np.arange(-0.2, 0.2, 0.05)
    boxes = []
    for cx in (3.0, 12.0):  # within and beyond the default robot's 3.1 m stopping distance + 1.9 m length
        bx, by, bz = np.meshgrid(b + cx, b, np.arange(0.0, 1.0, 0.1))
        boxes.append(np.stack([bx.ravel(), by.ravel(), bz.ravel()], axis=1))
    cloud = PointCloud(
        t=0.1,
        frame="odom",
        points=np.concatenate(boxes).astype(np.float32),
        source="mono",
        info={"inv_depth_sigma": 0.05},  # a poor fit: range sigma 0.45 m at 3 m
    )
    elevation = ElevationMapConfig(resolution=0.15, fusion="gaussian", footprint_clearing="off")
    pipe = MappingPipeline(
        elevation, CostmapConfig(uncertain_near_lethal=near_lethal), None, ground_filter=FlatGround()
    )
    out = pipe.update(cloud, Pose3D())
    (near, far) = out.local.world_to_cell([[3.0, 0.0], [12.0, 0.0]])
    assert np.isnan(out.obstacle_height[near[0], near[1]]) and np.isnan(out.obstacle_height[far[0], far[1]])
    assert out.local.data[near[0], near[1]] == (LETHAL if near_lethal else UNKNOWN)
    assert out.local.data[far[0], far[1]] == UNKNOWN
    assert not (out.global_.data == LETHAL).any()  # unknown, not lethal, for the global planner


def test_overhang_clearance_drives_under_a_high_crown_not_a_low_one_or_a_hidden_wall() -> None:
    from stack.core.robot import RobotModel

    robot = RobotModel()  # body top 1.2 m above the ground
    g = np.arange(-6.0, 6.0, 0.1)
    gx, gy = np.meshgrid(g, g)
    ground = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    a = np.arange(-0.5, 0.5, 0.1)
    cx, cy = np.meshgrid(a, a)
    disc = np.stack([cx.ravel(), cy.ravel()], axis=1)
    high = np.c_[disc + [3.0, 0.0], np.full(len(disc), robot.body_height + 0.5)]  # branches 1.7 m up
    low = np.c_[disc + [-3.0, 0.0], np.full(len(disc), robot.body_height + 0.1)]  # 1.3 m: 0.1 m over the body
    # the top of a wall whose foot is hidden: high points where no ground shows
    hidden = (np.abs(ground[:, 0]) <= 0.6) & (np.abs(ground[:, 1] - 4.0) <= 0.6)
    wall_top = np.c_[disc + [0.0, 4.0], np.full(len(disc), 2.0)]
    points = np.concatenate([ground[~hidden], high, low, wall_top]).astype(np.float32)

    def lethal_at(clearance: float | None, source: str = "lidar") -> tuple[bool, ...]:
        elevation = ElevationMapConfig(resolution=0.5, overhang_clearance=clearance)
        pipe = MappingPipeline(elevation, CostmapConfig(), None, ground_filter=FlatGround(), robot=robot)
        for k in range(elevation.camera_confirm_updates):  # a camera's obstacle cell needs confirming
            cloud = PointCloud(t=0.1 * (k + 1), frame="odom", points=points, source=source)
            out = pipe.update(cloud, Pose3D())
        cells = out.local.world_to_cell([[3.0, 0.0], [-3.0, 0.0], [0.0, 4.0]])
        return tuple(bool(out.local.data[i, j] == LETHAL) for i, j in cells)

    assert lethal_at(None) == (True, True, True)  # the paper's map keeps every point
    # above 1.5 m the sensor sees under the high crown: driven under; the wall top has no ground under it
    assert lethal_at(0.3) == (False, True, True)
    # a camera cloud keeps every point: its depth error can lift a low crown above the limit
    assert lethal_at(0.3, source="mono") == (True, True, True)
