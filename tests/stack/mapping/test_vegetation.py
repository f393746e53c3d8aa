"""The vegetation classifiers on synthetic volumes: LiDAR penetrability, excess green, scatter, vetoes."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.messages import LETHAL, UNKNOWN, CameraIntrinsics, DepthView, PointCloud
from stack.core.transforms import Pose3D
from stack.mapping import CostmapConfig, ElevationMapConfig, MappingPipeline
from stack.mapping.vegetation import (
    EVIDENCE,
    VegetationConfig,
    VegetationMap,
    classify,
    with_vegetation_costs,
)
from stack.mapping.vegetation_evidence import (
    WindowGeometry,
    excess_green,
    green_counts,
    lidar_evidence,
    point_moments,
    scatter_saliency,
)
from stack.sim.camera import ALBEDO

GEOM = WindowGeometry(k0=(0, 0), n=20, resolution=0.5)
_FAR = WindowGeometry(k0=(0, 0), n=40, resolution=0.5)


def test_excess_green_of_the_simulator_colours():
    exg = {cls.name: float(excess_green(np.array(rgb) * 255.0)) for cls, rgb in ALBEDO.items()}
    assert exg["GRASS"] == pytest.approx(0.50, abs=0.01)
    assert exg["CROWN"] == pytest.approx(0.64, abs=0.01)
    assert exg["CROWN"] > exg["GRASS"]  # colour alone would pass a crown before grass
    for solid in ("TERRAIN", "ROCK", "TRUNK", "CUBE", "WALL"):
        assert exg[solid] < 0.1
    assert excess_green(np.zeros(3)) == 0.0  # black: no chromaticity, no NaN


def _rays_to(origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
    return np.asarray(targets, dtype=np.float64) - origin


def test_lidar_counts_rays_that_pass_through_a_cell_and_end_behind_it():
    origin = np.array([0.25, 5.25, 0.65])
    # cell (row 10, col 10) spans x 5.0-5.5, y 5.0-5.5; 30 returns inside its volume at 0.4-0.9 m
    rng = np.random.default_rng(0)
    inside = np.column_stack(
        [rng.uniform(5.05, 5.45, 30), rng.uniform(5.05, 5.45, 30), rng.uniform(0.4, 0.9, 30)]
    )
    # 20 level rays at 0.65 m (one voxel: 0.65-0.9 m above the band's bottom at 0.15 m, occupied) through
    # the cell, ending on something at x = 8.0
    behind = np.column_stack([np.full(20, 8.0), np.linspace(5.1, 5.4, 20), np.full(20, 0.65)])
    points = np.vstack([inside, behind])
    above = points[:, 2].copy()  # flat ground at z = 0
    ground = np.zeros((20, 20))
    hits, crossings = lidar_evidence(points, above, origin, GEOM, ground, band_bottom=0.15)
    assert hits[10, 10] == 30
    assert crossings[10, 10] == 20
    assert hits[10, 16] == 20 and crossings[10, 16] == 0  # the end cell is not crossed
    # the same rays at 1.3 m pass over the occupied voxels (the highest return is 0.9 m): no crossing
    over = behind.copy()
    over[:, 2] = 1.3
    origin_high = np.array([0.25, 5.25, 1.3])
    pts2 = np.vstack([inside, over])
    _, crossings2 = lidar_evidence(pts2, pts2[:, 2], origin_high, GEOM, ground, band_bottom=0.15)
    assert crossings2[10, 10] == 0


def test_lidar_solid_face_stops_every_ray():
    origin = np.array([0.25, 5.25, 1.0])
    # a wall face at x = 5.1 from 0 to 1.5 m over y 5.0-5.5: every ray ends on it
    y, z = np.meshgrid(np.linspace(5.05, 5.45, 8), np.linspace(0.2, 1.5, 10))
    face = np.column_stack([np.full(y.size, 5.1), y.ravel(), z.ravel()])
    hits, crossings = lidar_evidence(face, face[:, 2], origin, GEOM, np.zeros((20, 20)), band_bottom=0.15)
    assert hits[10, 10] == len(face)
    assert crossings.sum() == 0


def test_scatter_separates_a_volume_from_a_surface_and_a_pole():
    rng = np.random.default_rng(1)
    cube = np.column_stack(
        [rng.uniform(5.0, 5.5, 400), rng.uniform(5.0, 5.5, 400), rng.uniform(0.2, 0.7, 400)]
    )
    plane = cube.copy()
    plane[:, 0] = 5.0 + 0.5 * (plane[:, 2] - 0.2)  # a sloped rock face
    pole = np.column_stack([np.full(400, 5.25), np.full(400, 5.25), rng.uniform(0.2, 2.0, 400)])
    for pts, lo, hi in ((cube, 0.5, 1.0), (plane, 0.0, 0.01), (pole, 0.0, 0.01)):
        s = scatter_saliency(point_moments(pts, pts[:, 2], GEOM, band_bottom=0.15), 3)
        assert lo <= s[10, 10] <= hi
        assert np.isnan(s[0, 0])  # no points: no figure


def _camera_view(rgb_value: tuple[int, int, int]) -> tuple[DepthView, np.ndarray]:
    """A camera at (0, 5.25, 1) looking along +x, a uniform image, and points in cell (10, 10)."""
    K = CameraIntrinsics(fx=100.0, fy=100.0, cx=50.0, cy=40.0, width=100, height=80)
    R = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical axes in odom
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (0.0, 5.25, 1.0)
    rgb = np.empty((80, 100, 3), dtype=np.uint8)
    rgb[:] = rgb_value
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(5.0, 5.5, 50), rng.uniform(5.05, 5.45, 50), rng.uniform(0.3, 1.4, 50)])
    return DepthView(np.full((80, 100), 5.0, np.float32), K, T, rgb), pts


@pytest.mark.parametrize(("cls", "green"), [("GRASS", True), ("CROWN", True), ("ROCK", False)])
def test_camera_green_counts_read_the_points_pixels(cls, green):
    from stack.core.messages import SemanticClass

    colour = tuple(int(255 * c) for c in ALBEDO[SemanticClass[cls]])
    view, pts = _camera_view(colour)
    ev = green_counts(
        pts, pts[:, 2], view, GEOM, band_bottom=0.15, min_excess_green=0.25, max_height=2.5, tall_radius=2.0
    )
    assert ev["coloured"][10, 10] == len(pts)
    assert ev["green"][10, 10] == (len(pts) if green else 0)
    # 5 m away the space 2.5 m up, 2 m nearer (at 3 m, 1.5 m above the camera) is above the image's top
    assert ev["verified"][10, 10] == 0
    far, far_pts = _camera_view(colour)
    far_pts[:, 0] += 10.0  # 15 m away: the tall part's place is in view
    ev = green_counts(
        far_pts,
        far_pts[:, 2],
        far,
        _FAR,
        band_bottom=0.15,
        min_excess_green=0.25,
        max_height=2.5,
        tall_radius=2.0,
    )
    assert ev["verified"].sum() == len(far_pts)
    assert ev["verified_green"].sum() == (len(far_pts) if green else 0)


def _evidence(shape=(20, 20)) -> dict[str, np.ndarray]:
    return {k: np.zeros(shape) for k in EVIDENCE}


def _volume_moments(ev: dict[str, np.ndarray], cells, n: int = 60, *, flat: bool = False) -> None:
    """Fill ``ev``'s moments of ``cells`` with points filling the cell's volume (or on a plane)."""
    rng = np.random.default_rng(3)
    for i, j in cells:
        x0, y0 = j * 0.5, i * 0.5
        pts = np.column_stack(
            [rng.uniform(x0, x0 + 0.5, n), rng.uniform(y0, y0 + 0.5, n), rng.uniform(0.2, 1.2, n)]
        )
        if flat:
            pts[:, 0] = x0 + 0.25
        m = point_moments(pts, pts[:, 2], GEOM, band_bottom=0.15)
        for k in m:
            ev[k] += m[k]


def test_classify_grass_patch_with_a_rock_inside_and_a_crown_beside():
    cfg = VegetationConfig()
    heights = np.full((20, 20), np.nan)
    patch = [(i, j) for i in range(4, 12) for j in range(4, 12)]
    ev = _evidence()
    for i, j in patch:
        heights[i, j] = 1.4
        ev["hits"][i, j], ev["crossings"][i, j] = 30.0, 30.0  # half the rays pass
    _volume_moments(ev, patch)
    # a rock at (7, 7): rays stop on it, its points lie on its surface
    ev["crossings"][7, 7] = 0.0
    for k in ("n", "sx", "sy", "sz", "sxx", "syy", "szz", "sxy", "sxz", "syz"):
        ev[k][7, 7] = 0.0
    _volume_moments(ev, [(7, 7)], flat=True)
    # a crown at (10, 16), 6 m tall, its skirt at (10, 14) as low as grass and as penetrable
    heights[10, 16], heights[10, 14] = 6.0, 1.0
    ev["hits"][10, 14], ev["crossings"][10, 14] = 30.0, 30.0
    _volume_moments(ev, [(10, 14)])
    veg = classify(heights, 0.5, cfg, ev)
    assert not veg[7, 7]  # the rock stays an obstacle ...
    for di, dj in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        assert not veg[7 + di, 7 + dj]  # ... and so do the mixed cells at its edge (solid_radius 0.5 m)
    assert veg[4, 4] and veg[11, 11] and veg[5, 9]
    assert not veg[10, 14] and not veg[10, 16]  # within tall_radius of the crown's tall part
    assert not veg[np.isnan(heights)].any()


def test_classify_needs_scatter_as_well_as_green():
    cfg = VegetationConfig(camera_vegetation=True)
    heights = np.full((20, 20), np.nan)
    heights[10, 10] = heights[10, 12] = 1.2
    ev = _evidence()
    for j in (10, 12):
        for k in ("coloured", "green", "verified", "verified_green"):
            ev[k][10, j] = 60.0  # all green (a crown is greener than grass)
    _volume_moments(ev, [(10, 10)])
    _volume_moments(ev, [(10, 12)], flat=True)  # a green surface: a crown's cone seen by a camera
    veg = classify(heights, 0.5, cfg, ev)
    assert veg[10, 10] and not veg[10, 12]
    assert not classify(heights, 0.5, VegetationConfig(), ev).any()  # by default the camera only vetoes
    ev["green"][10, 10] = ev["verified_green"][10, 10] = 30.0  # half green: a rock behind grass
    assert not classify(heights, 0.5, cfg, ev)[10, 10]
    ev["green"][10, 10] = ev["verified_green"][10, 10] = 60.0
    ev["verified"][10, 10] = ev["verified_green"][10, 10] = 0.0  # green, but a tall top could be unseen
    assert not classify(heights, 0.5, cfg, ev)[10, 10]


def test_vegetation_map_forgets_with_memory():
    vmap = VegetationMap(0.5, 40, (-10, -10))
    geom = WindowGeometry(k0=(-5, -5), n=20, resolution=0.5)
    one = np.zeros((20, 20), dtype=np.float32)
    one[3, 4] = 10.0
    vmap.add(geom, 0.5, {"hits": one})
    vmap.add(geom, 0.5, {"hits": one, "crossings": one})
    local = vmap.local(geom)
    assert local["hits"][3, 4] == pytest.approx(15.0)
    assert local["crossings"][3, 4] == pytest.approx(10.0)
    assert local["hits"].sum() == pytest.approx(15.0)
    with pytest.raises(KeyError, match="bogus"):
        vmap.add(geom, 0.5, {"bogus": one})


def test_vegetation_costs_keep_unknown():
    raw = np.array([[0, 254, 255]], dtype=np.uint8)
    veg = np.array([[True, True, True]])
    assert with_vegetation_costs(raw, veg, 100).tolist() == [[100, 254, 255]]


def _flat_filter(points, _cfg, *, warm_start=None):
    class R:
        height_above_cloth = points[:, 2].astype(np.float32)
        ground_mask = points[:, 2] < 0.15
        cloth = None

    return R()


def _grass_scan(rng: np.random.Generator, sensor: np.ndarray, *, solid_at: tuple[float, float] | None = None):
    """LiDAR-like returns of a 2 x 2 m grass box (x 4-6, y -1-1, 1.2 m high) on flat ground at z = 0:
    rays from ``sensor`` terminate inside it at a rate of 1.2 /m or reach the ground; a solid 0.5 m cube at
    ``solid_at`` stops every ray that meets it."""
    az = np.linspace(-0.6, 0.6, 240)
    el = np.linspace(-0.35, 0.05, 40)
    A, E = np.meshgrid(az, el)
    d = np.column_stack(
        [np.cos(E.ravel()) * np.cos(A.ravel()), np.cos(E.ravel()) * np.sin(A.ravel()), np.sin(E.ravel())]
    )
    t_ground = np.where(d[:, 2] < 0, -sensor[2] / np.minimum(d[:, 2], -1e-9), 30.0)
    t_end = np.minimum(t_ground, 30.0)
    # entry into the box (slab test on x, y, z in [0, 1.2])
    lo = np.array([4.0, -1.0, 0.0])
    hi = np.array([6.0, 1.0, 1.2])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - sensor) / d, (hi - sensor) / d
    t_in = np.nanmax(np.minimum(t1, t2), axis=1)
    t_out = np.nanmin(np.maximum(t1, t2), axis=1)
    enters = (t_in < t_out) & (t_in < t_end) & (t_out > 0)
    draw = np.maximum(t_in, 0) + rng.exponential(1 / 1.2, len(d))
    t = np.where(enters & (draw < np.minimum(t_out, t_end)), draw, t_end)
    if solid_at is not None:
        c = np.array([*solid_at, 0.25])
        with np.errstate(divide="ignore", invalid="ignore"):
            s1, s2 = (c - 0.25 - sensor) / d, (c + 0.25 - sensor) / d
        s_in = np.nanmax(np.minimum(s1, s2), axis=1)
        s_out = np.nanmin(np.maximum(s1, s2), axis=1)
        hit = (s_in < s_out) & (s_in > 0)
        t = np.where(hit & (s_in < t), s_in, t)
    keep = t < 29.0
    return sensor + d[keep] * t[keep, None]


def _pipeline(cost: int | None) -> MappingPipeline:
    return MappingPipeline(
        ElevationMapConfig(length=20.0, resolution=0.5),
        CostmapConfig(vegetation_cost=cost),
        ground_filter=_flat_filter,
    )


@pytest.mark.parametrize("solid", [False, True])
def test_pipeline_costs_a_grass_box_but_not_a_rock_inside_it(solid):
    rng = np.random.default_rng(4)
    pose = Pose3D(0.0, 0.0, 0.46, 0.0, 0.0, 0.0)
    sensor = np.array([0.0, 0.0, 1.0])
    on, off = _pipeline(100), _pipeline(None)
    for _ in range(3):
        pts = _grass_scan(rng, sensor, solid_at=(4.75, 0.25) if solid else None).astype(np.float32)
        cloud = PointCloud(t=0.0, frame="odom", points=pts, source="lidar", sensor_origin=sensor)
        out_on, out_off = on.update(cloud, pose), off.update(cloud, pose)
    cell = out_on.local.world_to_cell(np.array([[4.25, -0.75]]))[0]
    assert out_off.local.data[cell[0], cell[1]] == LETHAL  # today's behaviour: grass is lethal
    assert out_on.local.data[cell[0], cell[1]] == 100
    gcell = out_on.global_.world_to_cell(np.array([[4.25, -0.75]]))[0]
    assert out_on.global_.data[gcell[0], gcell[1]] == 100
    rock = out_on.local.world_to_cell(np.array([[4.75, 0.25]]))[0]
    if solid:
        assert out_on.local.data[rock[0], rock[1]] == LETHAL
    lethal_off = out_off.local.data == LETHAL
    assert (out_on.local.data[~lethal_off] == out_off.local.data[~lethal_off]).all()
    assert out_on.local.data[out_off.local.data == UNKNOWN].tolist() == [UNKNOWN] * int(
        (out_off.local.data == UNKNOWN).sum()
    )
