"""The map-quality figures on a synthetic costmap and world: a known false lethal cell, a known missed
obstacle, unknown cells counted as missed, the seen window, the cell lattice and the observer's records."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

import stack.bench.episode as episode_module
from stack.bench import EpisodeHooks, EpisodeSpec, Protocol, deterministic_line, run_episode
from stack.bench.map_quality import (
    MapCounts,
    MapQuality,
    WorldTruth,
    count_errors,
    frame_hits,
    pooled,
    solid_hits,
)
from stack.core.messages import (
    FREE,
    LETHAL,
    UNKNOWN,
    CameraFrame,
    CameraIntrinsics,
    Costmap,
    LidarScan,
    SemanticClass,
)
from stack.core.transforms import Pose3D
from stack.runtime.observer import RunnerObserver
from stack.worlds import parse_world
from tests.stack.bench.test_episode import flat_ground

RES = 0.5


def _world():
    """A flat world with one 1 x 1 m cube (x 4..5, y 4..5) and one grass patch (x 10..12, y 4..5)."""
    return parse_world(
        {
            "name": "t",
            "terrain": {"kind": "flat", "extent": [0.0, 20.0, 0.0, 20.0]},
            "obstacles": [
                {"kind": "cube", "id": "c", "x": 4.5, "y": 4.5, "z": 0.5, "yaw": 0.0, "size": [1, 1, 1]}
            ],
            "grass": [{"id": "g", "x": 11.0, "y": 4.5, "yaw": 0.0, "size": [2.0, 1.0], "height": 0.8}],
        }
    )


def _costmap(origin=(0.0, 0.0), t=1.0):
    return Costmap(t=t, frame="odom", data=np.full((40, 40), FREE, np.uint8), resolution=RES, origin=origin)


def _cell(c: Costmap, x: float, y: float) -> tuple[int, int]:
    i, j = c.world_to_cell(np.array([[x, y]]))[0]
    return int(i), int(j)


def _set(c: Costmap, x: float, y: float, value: int) -> None:
    c.data[_cell(c, x, y)] = value


def test_false_lethal_and_missed_counts_on_a_known_map():
    world = _world()
    c = _costmap()
    for x, y in ((4.25, 4.25), (4.75, 4.25), (4.75, 4.75)):  # three of the cube's four cells are lethal
        _set(c, x, y, LETHAL)
    _set(c, 5.75, 4.25, LETHAL)  # 0.5 m beside the cube: its square touches the 0.5 m band, not false
    _set(c, 6.25, 4.25, LETHAL)  # square 1.0 m from the cube: false
    _set(c, 15.25, 15.25, LETHAL)  # far from everything: false
    _set(c, 11.25, 4.25, LETHAL)  # grass is a world obstacle: not false
    _set(c, 4.25, 4.75, UNKNOWN)  # the fourth cube cell is unknown: missed if seen
    truth = WorldTruth.for_costmap(world, c)
    hits = np.array([[4.3, 4.3], [4.4, 4.2], [4.8, 4.3], [4.2, 4.9], [4.7, 4.8]])
    counts = count_errors(c, truth, hits)
    assert counts == MapCounts(lethal=7, false_lethal=2, seen_obstacle=4, missed_obstacle=1)
    assert counts.false_lethal_frac == pytest.approx(2 / 7)
    assert counts.missed_obstacle_frac == pytest.approx(0.25)


def test_unseen_and_off_footprint_cells_are_not_obstacle_cells():
    world = _world()
    c = _costmap()
    truth = WorldTruth.for_costmap(world, c)
    # no hit in three cube cells (not seen: not counted); a hit just outside the cube's face (range noise
    # across the x = 4 boundary) is in a cell the footprint only touches; a hit outside the map is ignored
    hits = np.array([[4.1, 4.1], [3.98, 4.6], [30.0, 4.5]])
    counts = count_errors(c, truth, hits)
    assert counts == MapCounts(lethal=0, false_lethal=0, seen_obstacle=1, missed_obstacle=1)
    assert counts.false_lethal_frac is None


def test_the_truth_follows_the_costmap_lattice():
    world = _world()
    c = _costmap(origin=(0.25, 0.25))  # cell centres on the cube's edges: 3 x 3 cells overlap it
    truth = WorldTruth.for_costmap(world, c)
    assert not truth.fits(_costmap())
    assert truth.fits(_costmap(origin=(-9.75, 0.75)))
    for x in (3.5, 4.0, 4.5, 5.0):  # the cell at 3.5 (x 3.25..3.75) is 0.25 m from the cube: not false
        _set(c, x, 4.5, LETHAL)
    counts = count_errors(c, truth, np.array([[x, 4.5] for x in (3.6, 4.0, 4.5, 5.0)]))
    assert counts == MapCounts(lethal=4, false_lethal=0, seen_obstacle=3, missed_obstacle=0)
    _set(c, 6.5, 4.5, LETHAL)  # x 6.25..6.75: 1.25 m from the cube
    assert count_errors(c, truth, np.zeros((0, 2))).false_lethal == 1


def test_solid_hits_keep_labelled_solid_points_above_the_height():
    world = _world()
    pts = np.array([[4.5, 4.0, 0.2], [4.5, 4.0, 0.5], [11.0, 4.5, 0.6], [4.5, 4.0, 0.9]])
    labels = np.array([SemanticClass.CUBE, SemanticClass.CUBE, SemanticClass.GRASS, SemanticClass.TERRAIN])
    xy = solid_hits(pts, labels, world, min_height=0.4)
    np.testing.assert_allclose(xy, [[4.5, 4.0]])
    assert solid_hits(pts, None, world, min_height=0.4).shape == (0, 2)


def _scan(t: float, xy: list[tuple[float, float]]) -> LidarScan:
    pts = np.array([[x, y, 0.6] for x, y in xy], np.float32).reshape(-1, 3)
    return LidarScan(
        t=t,
        frame="lidar",
        points=pts,
        labels=np.full(len(pts), SemanticClass.CUBE, np.uint8),
        sensor_pose=Pose3D(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    )


def test_observer_samples_maps_against_recent_hits():
    world = _world()
    obs = MapQuality(world, sensor="lidar", lethal_height=0.3, sample_dt=1.0, seen_window_s=2.0)
    obs.on_publish("frame", None, 0.0)  # the other sensor's messages are ignored
    obs.on_publish("scan", _scan(0.0, [(4.25, 4.25)]), 0.0)
    obs.on_publish("scan", _scan(2.5, [(4.75, 4.25)]), 2.5)
    obs.on_publish("scan", _scan(3.1, [(4.75, 4.75)]), 3.1)  # newer than the map's cloud: not yet due
    c = _costmap(t=3.0)
    _set(c, 4.75, 4.25, LETHAL)
    obs.on_publish("map", SimpleNamespace(local=c), 3.05)
    obs.on_publish("map", SimpleNamespace(local=c), 3.5)  # within sample_dt of the last sample: skipped
    # the 0.0 s hit is older than the 2 s window, the 3.1 s one newer than the map: one seen cell, lethal
    assert obs.samples == 1 and obs.counts == MapCounts(1, 0, 1, 0)
    c2 = _costmap(t=4.0)
    obs.on_publish("map", SimpleNamespace(local=c2), 4.05)  # the same obstacle, now free: two missed
    rec = obs.record()
    assert rec["samples"] == 2
    assert (rec["seen_obstacle_cells"], rec["missed_obstacle_cells"]) == (3, 2)
    assert rec["missed_obstacle_frac"] == pytest.approx(2 / 3, abs=1e-4)
    assert pooled([rec, {}, rec]) == MapCounts(2, 0, 6, 4)


def test_camera_hits_are_the_true_depth_of_solid_pixels_within_range():
    world = _world()
    k = CameraIntrinsics(width=40, height=20, fx=20.0, fy=20.0, cx=20.0, cy=10.0)
    # optical frame at (0, 4.5, 1) looking along +x: optical x = -y, optical y = -z, optical z = +x
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[:3, 3] = (0.0, 4.5, 1.0)
    labels = np.full((20, 40), SemanticClass.CUBE, np.uint8)
    labels[:, :10] = SemanticClass.TERRAIN  # not a solid: never a hit
    frame = CameraFrame(
        t=0.0,
        frame="cam",
        rgb=np.zeros((20, 40, 3), np.uint8),
        intrinsics=k,
        depth=np.full((20, 40), 4.0, np.float32),
        labels=labels,
        sensor_pose=Pose3D.from_matrix(T),
    )
    xy = frame_hits(frame, world, min_height=1.0, max_depth=20.0)
    # stride 2: columns 10..38 (15) of the rows above the optical centre (v = 0..8, 5 rows)
    assert len(xy) == 15 * 5
    np.testing.assert_allclose(xy[:, 0], 4.0, atol=1e-5)
    assert frame_hits(frame, world, min_height=1.0, max_depth=3.5).shape == (0, 2)  # beyond the range


class _Inert(RunnerObserver):
    """Stands in for MapQuality: sees nothing, records nothing."""

    def __init__(self, *args, **kwargs) -> None:
        pass

    def record(self) -> dict:
        return {}


def test_the_observer_leaves_the_episode_unchanged(tmp_path, monkeypatch):
    monkeypatch.setenv("OFFROAD_NAV_CACHE", str(tmp_path / "cache"))
    data = {
        "name": "tiny",
        "terrain": {"kind": "flat", "extent": [-4.0, 10.0, -6.0, 6.0]},
        "obstacles": [{"kind": "cube", "id": "cube_side", "x": 3.0, "y": 1.5, "z": 0.5, "size": [1, 1, 1]}],
        "goals": {"g": {"x": 6.0, "y": 0.0}},
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    spec = EpisodeSpec("mono-stcd", str(path), "g", 0, 3)
    protocol = Protocol(timeout_factor=0.0, timeout_margin_s=4.0)  # a short run
    hooks = EpisodeHooks(ground_filter=flat_ground)
    seen = run_episode(spec, protocol=protocol, hooks=hooks)
    monkeypatch.setattr(episode_module, "MapQuality", _Inert)
    blind = run_episode(spec, protocol=protocol, hooks=hooks)
    assert seen.map_quality["samples"] >= 3 and seen.map_quality["lethal_cells"] > 0
    assert blind.map_quality == {}
    a, b = (json.loads(deterministic_line(r.to_json())) for r in (seen, blind))
    a.pop("map_quality"), b.pop("map_quality")
    assert a == b
