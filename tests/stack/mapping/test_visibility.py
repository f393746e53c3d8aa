"""See-through clearing: a camera view clears stored obstacles it looks through, never occluded ones."""

from __future__ import annotations

import numpy as np

from stack.core.messages import CameraIntrinsics, PointCloud
from stack.core.transforms import Pose3D
from stack.mapping import (
    CostmapConfig,
    DepthView,
    ElevationMap,
    ElevationMapConfig,
    MappingPipeline,
    clear_seen_through,
    ground_hidden,
)

K = CameraIntrinsics()
CAM_X, CAM_Z = 0.85, 0.76
# optical frame (x right, y down, z forward) -> odom, camera looking along +x
T = np.eye(4)
T[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
T[:3, 3] = [CAM_X, 0.0, CAM_Z]


def flat_ground_depth() -> np.ndarray:
    """z-depth of flat ground z = 0 seen from the camera (inf above the horizon)."""
    v = np.arange(K.height, dtype=np.float64)[:, None] - K.cy + 0.5
    d = np.where(v > 0, CAM_Z * K.fy / np.where(v > 0, v, 1.0), np.inf)
    return np.broadcast_to(d, (K.height, K.width)).astype(np.float32).copy()


def map_with_phantom(height: float = 0.35) -> ElevationMap:
    emap = ElevationMap(ElevationMapConfig(length=10.0, resolution=0.5), center=(0.0, 0.0))
    # a phantom in the camera's ground blind zone, 1.5-2.0 m ahead of base_link, observed at t = 1
    emap.update(np.array([[1.75, 0.25]]), np.array([height]), np.array([0.0]), 1.0)
    return emap


def cell_height(emap: ElevationMap, x: float, y: float) -> float:
    i, j = emap.cell_of(np.array([[x, y]]))[0]
    return float(emap.layer("obstacle_height")[i, j])


def test_phantom_in_blind_zone_is_cleared_by_a_view_through_it():
    emap = map_with_phantom()
    n = clear_seen_through(emap, DepthView(flat_ground_depth(), K, T), 2.0, min_height=0.3)
    assert n == 1
    assert cell_height(emap, 1.75, 0.25) == 0.0


def test_occluded_obstacle_is_kept():
    emap = map_with_phantom()
    near_wall = np.full((K.height, K.width), 0.4, np.float32)  # something right in front of the lens
    assert clear_seen_through(emap, DepthView(near_wall, K, T), 2.0, min_height=0.3) == 0
    assert cell_height(emap, 1.75, 0.25) > 0.3


def test_cells_updated_now_out_of_view_or_low_are_kept():
    emap = map_with_phantom()
    view = DepthView(flat_ground_depth(), K, T)
    assert clear_seen_through(emap, view, 1.0, min_height=0.3) == 0  # updated by this very scan
    assert clear_seen_through(emap, view, 2.0, min_height=0.4) == 0  # below the obstacle threshold
    behind = map_with_phantom()
    behind.update(np.array([[-2.0, 0.0]]), np.array([0.5]), np.array([0.0]), 1.0)
    clear_seen_through(behind, view, 2.0, min_height=0.3)
    assert cell_height(behind, -2.0, 0.0) == 0.5  # behind the camera: no evidence, memory kept
    no_depth = DepthView(np.full((K.height, K.width), np.inf, np.float32), K, T)
    assert clear_seen_through(map_with_phantom(), no_depth, 2.0, min_height=0.3) == 0


def test_pipeline_clears_a_remembered_phantom_from_a_mono_cloud_view():
    pipe = MappingPipeline(
        ElevationMapConfig(length=10.0, resolution=0.5, camera_confirm_updates=1),
        CostmapConfig(thresholds=[0.3]),
        None,
        ground_filter=_flat_filter,
    )
    pose = Pose3D(0.0, 0.0, 0.46)
    ground = np.array([[x, y, 0.0] for x in np.arange(2.2, 4.0, 0.2) for y in np.arange(-1.0, 1.0, 0.2)])
    phantom = np.array([[1.75, 0.25, 0.35]])
    first = pipe.update(
        PointCloud(1.0, "odom", np.vstack([ground, phantom]).astype(np.float32), "mono"), pose
    )
    i, j = pipe.map.cell_of(np.array([[1.75, 0.25]]))[0]
    assert first.local.data[i, j] == 254
    view = DepthView(flat_ground_depth(), K, T)
    second = pipe.update(PointCloud(2.0, "odom", ground.astype(np.float32), "mono", depth_view=view), pose)
    assert second.local.data[i, j] == 0
    kept = MappingPipeline(
        ElevationMapConfig(length=10.0, resolution=0.5, clear_seen_through=False, camera_confirm_updates=1),
        CostmapConfig(thresholds=[0.3]),
        None,
        ground_filter=_flat_filter,
    )
    kept.update(PointCloud(1.0, "odom", np.vstack([ground, phantom]).astype(np.float32), "mono"), pose)
    again = kept.update(PointCloud(2.0, "odom", ground.astype(np.float32), "mono", depth_view=view), pose)
    assert again.local.data[i, j] == 254


class _Result:
    def __init__(self, pts):
        self.height_above_cloth = pts[:, 2].astype(np.float32)
        self.ground_mask = np.abs(pts[:, 2]) < 0.05
        self.cloth = None


def _flat_filter(points, config, *, warm_start=None):
    """Ground at z = 0 (stands in for CSF)."""
    return _Result(np.asarray(points))


def _cloud(t, pts, source):
    return PointCloud(t, "odom", np.asarray(pts, np.float32), source)


def test_camera_obstacles_need_consecutive_confirmation_lidar_does_not():
    ground = [[x, y, 0.0] for x in np.arange(2.2, 4.0, 0.2) for y in np.arange(-1.0, 1.0, 0.2)]
    box = [[3.1, 0.1, 0.6]]
    pose = Pose3D(0.0, 0.0, 0.46)

    def pipe():
        return MappingPipeline(
            ElevationMapConfig(length=10.0, resolution=0.5, camera_confirm_updates=3),
            CostmapConfig(thresholds=[0.3]),
            None,
            ground_filter=_flat_filter,
        )

    lidar, mono = pipe(), pipe()
    i, j = lidar.update(_cloud(0.0, ground, "lidar"), pose) and lidar.map.cell_of(np.array([[3.1, 0.1]]))[0]
    assert lidar.update(_cloud(1.0, ground + box, "lidar"), pose).local.data[i, j] == 254
    costs = [mono.update(_cloud(t, ground + box, "mono"), pose).local.data[i, j] for t in (1.0, 2.0, 3.0)]
    assert costs == [255, 255, 254]  # unknown until the third consecutive sighting
    # a phantom that moves with the camera lands in a new cell each time: never confirmed
    moving = pipe()
    for k, x in enumerate((2.25, 2.75, 3.25, 3.75)):
        out = moving.update(_cloud(float(k), ground + [[x, -0.4, 0.5]], "mono"), pose)
    assert not (out.local.data == 254).any()
    # a sighting below the threshold breaks the streak
    again = pipe()
    for t, pts in ((1.0, box), (2.0, box), (3.0, [[3.1, 0.1, 0.1]]), (4.0, box)):
        out = again.update(_cloud(t, ground + pts, "mono"), pose)
    assert out.local.data[i, j] == 255


def test_ground_hidden_marks_the_blind_zone_in_front_of_the_camera():
    view = DepthView(flat_ground_depth(), K, T)
    # bottom image row reaches the ground 0.76 / ((360 - 168.5) / 266.16) = 1.06 m ahead of the lens
    pts = np.array([[1.5, 0.0, 0.3], [1.85, 0.0, 0.3], [2.1, 0.0, 0.3], [5.0, 1.0, 0.3], [0.0, 0.0, 0.3]])
    hidden = ground_hidden(view, pts, np.zeros(len(pts)))
    assert hidden.tolist() == [True, True, False, False, True]


def _blind_phantom_run(drop: bool) -> tuple[int, int]:
    """Three mono updates with a bottom-row phantom 1.2 m ahead of base_link and a tall trunk face there."""
    pipe = MappingPipeline(
        ElevationMapConfig(length=10.0, resolution=0.5, camera_drop_blind_points=drop),
        CostmapConfig(thresholds=[0.3]),
        None,
        ground_filter=_flat_filter,
    )
    pose = Pose3D(0.0, 0.0, 0.46)
    ground = [[x, y, 0.0] for x in np.arange(2.2, 4.0, 0.2) for y in np.arange(-1.0, 1.0, 0.2)]
    phantom = [[1.25, 0.25, 0.35]]  # below the camera, over ground the camera cannot see
    trunk = [[1.25, -0.75, z] for z in (0.9, 1.2, 1.5)]  # above the camera's height: a real surface
    view = DepthView(flat_ground_depth(), K, T)
    for t in (1.0, 2.0, 3.0):
        pts = np.asarray(ground + phantom + trunk, np.float32)
        out = pipe.update(PointCloud(t, "odom", pts, "mono", depth_view=view), pose)
    i, j = pipe.map.cell_of(np.array([[1.25, 0.25]]))[0]
    ti, tj = pipe.map.cell_of(np.array([[1.25, -0.75]]))[0]
    return int(out.local.data[i, j]), int(out.local.data[ti, tj])


def test_camera_points_over_hidden_ground_do_not_make_obstacles_tall_surfaces_do():
    phantom, trunk = _blind_phantom_run(drop=True)
    assert phantom == 255  # never a measurement: the cell stays unknown, not lethal
    assert trunk == 254
    phantom_off, _ = _blind_phantom_run(drop=False)
    assert phantom_off == 254  # the former behaviour: confirmed phantom in front of the robot


def test_compiled_ground_hidden_equals_the_numpy_formula():
    view = DepthView(flat_ground_depth(), K, T)
    rng = np.random.default_rng(8)
    pts = (rng.uniform(-1.0, 4.0, (20000, 3)) * [1.0, 1.0, 0.3]).astype(np.float32)
    ground = rng.uniform(-0.2, 0.2, len(pts))
    Tf = np.asarray(T, dtype=np.float32)
    r, t = Tf[:3, :3], Tf[:3, 3]
    dx, dy, dz = pts[:, 0] - t[0], pts[:, 1] - t[1], ground.astype(np.float32) - t[2]
    z = dx * r[0, 2] + dy * r[1, 2] + dz * r[2, 2]
    y = dx * r[0, 1] + dy * r[1, 1] + dz * r[2, 1]
    ref = (z <= 1e-6) | (K.fy * y >= (view.depth.shape[0] - K.cy) * z)
    got = ground_hidden(view, pts, ground)
    assert 0.05 < ref.mean() < 0.95
    assert np.array_equal(got, ref)
