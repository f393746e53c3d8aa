"""Every solid obstacle and every low crown of every world, seen by the simulated LiDAR and camera from a
grid of poses across the world, must keep 0 cells classified as traversable vegetation; grass must get
some (else the classifier would pass this by classifying nothing)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from stack.core import Pose2D, RobotModel
from stack.core.messages import DepthView
from stack.core.robot import points_in_polygon
from stack.mapping import CostmapConfig, ElevationMapConfig, MappingPipeline
from stack.mapping.vegetation import VegetationConfig
from stack.perception import LidarPerception
from stack.perception.mono.pipeline import MonoPerception, MonoPerceptionConfig
from stack.perception.mono.sparse import stcd_points
from stack.perception.mono.standin import SimulatedDepthModel
from stack.sim.config import SimConfig
from stack.sim.simulator import Simulator
from stack.worlds import BoxObstacle, RockObstacle, TreeObstacle, World, list_worlds, load_world

RES = 0.5  # the real-params map (LiDAR real-params and mono)
GRID_M = 12.0
SUB = (np.arange(5) + 0.5) / 5  # sub-cell samples: a cell holds an obstacle when one of them is in it


def _in_box(xy: np.ndarray, o: BoxObstacle) -> np.ndarray:
    c, s = np.cos(o.yaw), np.sin(o.yaw)
    dx, dy = xy[:, 0] - o.x, xy[:, 1] - o.y
    return (np.abs(c * dx + s * dy) <= 0.5 * o.size[0]) & (np.abs(-s * dx + c * dy) <= 0.5 * o.size[1])


def _footprints(world: World, body_height: float) -> list[tuple[str, str, np.ndarray, object]]:
    """(id, kind, bounding box (xmin, ymin, xmax, ymax), inside(xy (N, 2)) -> (N,) bool) of every obstacle
    that must stay lethal: rocks, cubes, walls, and trees (their crown's base disc when its lowest branch is
    below the body, else the trunk)."""
    out = []
    for o in world.spec.obstacles:
        if isinstance(o, RockObstacle):
            poly = np.asarray(o.footprint, dtype=float)
            box = np.r_[poly.min(axis=0), poly.max(axis=0)]
            out.append((o.id, "rock", box, lambda xy, p=poly: points_in_polygon(xy, p)))
        elif isinstance(o, BoxObstacle):
            r = 0.5 * float(np.hypot(o.size[0], o.size[1]))
            box = np.array([o.x - r, o.y - r, o.x + r, o.y + r])
            out.append((o.id, o.kind, box, lambda xy, o=o: _in_box(xy, o)))
        elif isinstance(o, TreeObstacle):
            low = o.lowest_branch_z - o.ground_z < body_height
            r = o.crown_radius if low else o.trunk_radius
            if r > 0:
                kind = "crown" if low else "trunk"
                box = np.array([o.x - r, o.y - r, o.x + r, o.y + r])
                out.append(
                    (o.id, kind, box, lambda xy, o=o, r=r: np.hypot(xy[:, 0] - o.x, xy[:, 1] - o.y) <= r)
                )
    return out


def _poses(world: World, clearance: float = 2.0) -> list[tuple[float, float]]:
    """Grid poses over the obstacles' extent, at least ``clearance`` m from every obstacle footprint."""
    pts = []
    for o in world.spec.obstacles:
        pts += [tuple(p) for p in o.footprint] if isinstance(o, RockObstacle) else [(o.x, o.y)]
    pts = np.asarray(pts)
    lo, hi = pts.min(axis=0) + 3.0, pts.max(axis=0) - 3.0
    xs = np.arange(lo[0], hi[0] + 1e-9, GRID_M)
    ys = np.arange(lo[1], hi[1] + 1e-9, GRID_M)
    out = []
    for x in xs:
        for y in ys:
            if np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y)) >= clearance:
                out.append((float(x), float(y)))
    return out


@dataclass
class Survey:
    misclassified: dict[str, int] = field(default_factory=dict)
    grass_cells: int = 0
    obstacle_cells: int = 0


def _check(survey: Survey, pipe: MappingPipeline, veg: np.ndarray, shapes) -> None:
    """Count the obstacle cells of the local window and those of them classified as vegetation."""
    ox, oy = pipe.map.origin
    n = pipe.map.n
    sx, sy = (a.ravel() for a in np.meshgrid(SUB, SUB))
    held_any = np.zeros((n, n), dtype=bool)
    for oid, kind, box, inside in shapes:
        j0, i0 = max(int((box[0] - ox) // RES), 0), max(int((box[1] - oy) // RES), 0)
        j1, i1 = min(int((box[2] - ox) // RES) + 1, n), min(int((box[3] - oy) // RES) + 1, n)
        if j0 >= j1 or i0 >= i1:
            continue
        jj, ii = (a.ravel() for a in np.meshgrid(np.arange(j0, j1), np.arange(i0, i1)))
        xy = np.column_stack(
            [(ox + (jj[:, None] + sx[None]) * RES).ravel(), (oy + (ii[:, None] + sy[None]) * RES).ravel()]
        )
        held = inside(xy).reshape(len(jj), -1).any(axis=1)
        held_any[ii[held], jj[held]] = True
        survey.obstacle_cells += int(np.count_nonzero(held))
        bad = int(np.count_nonzero(veg[ii[held], jj[held]]))
        if bad:
            survey.misclassified[f"{kind} {oid}"] = survey.misclassified.get(f"{kind} {oid}", 0) + bad
    survey.grass_cells += int(np.count_nonzero(veg & ~held_any))


def _survey(name: str, mode: str, *, camera_vegetation: bool = False) -> Survey:
    world = load_world(name)
    robot = RobotModel()
    sim = Simulator(world, SimConfig(), seed=3, robot=robot)
    shapes = _footprints(world, robot.body_height)
    survey = Survey()
    veg = VegetationConfig(camera_vegetation=camera_vegetation)
    cost = CostmapConfig(vegetation_cost=100, vegetation=veg)
    for x, y in _poses(world):
        for yaw in (0.0, np.pi / 2, np.pi, 3 * np.pi / 2) if mode == "mono" else (0.0,):
            sim.reset(Pose2D(x, y, yaw))
            pose = sim.state.pose
            pipe = MappingPipeline(ElevationMapConfig(resolution=RES), cost, robot=robot)
            out = None
            if mode == "lidar":
                for _ in range(2):
                    T = sim.T_odom_base @ sim.T_base_lidar
                    cloud = LidarPerception(robot=robot).process(sim.lidar_scan(), T, robot_pose=pose)
                    out = pipe.update(cloud, pose)
            else:
                mono = MonoPerception(MonoPerceptionConfig(), SimulatedDepthModel())
                T = sim.T_odom_base @ sim.T_base_camera
                for _ in range(3):
                    frame = sim.camera_frame()
                    cloud = mono.process(frame, stcd_points(frame), T)
                    if mono.last_depth is not None:
                        view = DepthView(mono.last_depth, frame.intrinsics, T, frame.rgb)
                        out = pipe.update(cloud.with_depth_view(view), pose)
            if out is not None:
                _check(survey, pipe, out.vegetation, shapes)
    return survey


@pytest.mark.slow
@pytest.mark.parametrize("name", list_worlds())
def test_no_obstacle_cell_becomes_vegetation_for_the_lidar(name):
    survey = _survey(name, "lidar")
    assert survey.obstacle_cells > 0
    assert survey.misclassified == {}
    if name == "hard":  # the world with high grass
        assert survey.grass_cells > 0


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="camera_vegetation: cells of low crowns seen close (green, scattered, their top above the "
    "image), of rocks and of a wall edge become vegetation; by default the camera only vetoes",
)
def test_no_obstacle_cell_becomes_vegetation_for_the_camera():
    survey = _survey("hard", "mono", camera_vegetation=True)
    assert survey.misclassified == {}
