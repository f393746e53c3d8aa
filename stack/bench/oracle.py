"""The benchmark's reference paths l*: shortest collision-free paths on the ground-truth map, smoothed.

Deterministic and offline: the world's colliders (and terrain steeper than the robot can climb) are
rasterized at ``resolution`` with every footprint grown by the robot's inscribed radius
(``RobotModel.inscribed_radius``: the robot centre must stay that far from any collider), a 16-connected
Dijkstra (scipy.sparse.csgraph) finds the shortest grid path from the start to the goal, and greedy string
pulling with an exact-resolution segment check straightens it (any-angle result, within about 1 % of the
true shortest path). Each (world, start, goal,
parameters) is computed once and cached as JSON under ``cache_dir()/oracle``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from stack.core.geometry import polyline_length
from stack.core.robot import RobotModel
from stack.worlds import OccupancyGrid, World, rasterize_colliders

log = logging.getLogger(__name__)

#: Bump when the algorithm changes so that cached paths are recomputed.
ORACLE_VERSION = 1

#: Half of the 16 neighbour offsets (di, dj) (the graph is undirected) and the cells each move crosses.
_MOVES: tuple[tuple[tuple[int, int], tuple[tuple[int, int], ...]], ...] = (
    ((0, 1), ()),
    ((1, 0), ()),
    ((1, 1), ((0, 1), (1, 0))),
    ((1, -1), ((0, -1), (1, 0))),
    ((1, 2), ((0, 1), (1, 1))),
    ((2, 1), ((1, 0), (1, 1))),
    ((1, -2), ((0, -1), (1, -1))),
    ((2, -1), ((1, 0), (1, -1))),
)


class OracleConfig(BaseModel):
    """How the reference path is computed (part of the cache key)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    resolution: float = Field(0.1, ge=0.02, le=1.0, description="grid cell size (m)")
    clearance: float | None = Field(
        None, ge=0.0, le=5.0, description="collider growth (m); None: the robot's inscribed radius"
    )
    slope_limit: bool = Field(
        True, description="terrain steeper than the robot's max_slope_deg is impassable"
    )
    smooth: bool = Field(True, description="string-pull the grid path (any-angle shortest path)")

    def resolved(self, robot: RobotModel) -> dict:
        """The parameters in use for ``robot``: clearance and slope limit resolved (the cache key's part)."""
        return {
            "resolution": self.resolution,
            "clearance": robot.inscribed_radius if self.clearance is None else self.clearance,
            "max_slope_deg": robot.max_slope_deg if self.slope_limit else None,
            "smooth": self.smooth,
        }


class OracleError(RuntimeError):
    """No collision-free path from the start to the goal."""


@dataclass(frozen=True)
class OraclePath:
    """A reference path: ``points`` (N, 2) odom metres from the start to the goal, its ``length`` (m),
    the unsmoothed grid path's ``grid_length`` and the cache ``key``."""

    points: np.ndarray
    length: float
    grid_length: float
    key: str

    def as_dict(self) -> dict:
        return {
            "points": np.round(self.points, 4).tolist(),
            "length": self.length,
            "grid_length": self.grid_length,
            "key": self.key,
        }


def cache_dir() -> Path:
    """``$OFFROAD_NAV_CACHE`` or ``~/.cache/offroad-nav``."""
    env = os.environ.get("OFFROAD_NAV_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "offroad-nav"


def world_digest(world: World) -> str:
    """SHA-256 of the world's content (its validated spec and terrain heights), independent of its path."""
    h = hashlib.sha256(world.spec.model_dump_json().encode())
    if world.heights is not None:
        h.update(np.ascontiguousarray(world.heights, dtype=np.float32).tobytes())
    return h.hexdigest()


def oracle_key(world: World, start_xy, goal_xy, config: OracleConfig, robot: RobotModel) -> str:
    """The cache key of one reference path."""
    payload = {
        "v": ORACLE_VERSION,
        "world": world_digest(world),
        "start": [round(float(v), 4) for v in start_xy],
        "goal": [round(float(v), 4) for v in goal_xy],
        "config": config.resolved(robot),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:24]


def oracle_grid(world: World, config: OracleConfig, robot: RobotModel) -> OccupancyGrid:
    """Blocked cells for ``robot``'s centre: colliders grown by the clearance, plus too-steep terrain."""
    p = config.resolved(robot)
    return rasterize_colliders(
        world,
        config.resolution,
        margin=p["clearance"],
        coverage="center",
        max_slope_deg=p["max_slope_deg"],
    )


def _nearest_free(blocked: np.ndarray, ij: tuple[int, int]) -> tuple[int, int]:
    if not blocked[ij]:
        return ij
    _, (ii, jj) = ndimage.distance_transform_edt(blocked, return_indices=True)
    return int(ii[ij]), int(jj[ij])


def grid_shortest_path(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """Shortest 16-connected path of cells (K, 2) (i, j) from ``start`` to ``goal`` avoiding ``blocked``
    (ny, nx); edge cost = Euclidean step length in cells. Raises ``OracleError`` when none exists."""
    ny, nx = blocked.shape
    free = ~blocked
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, costs = [], [], []
    for (di, dj), crossed in _MOVES:
        ok = np.zeros_like(free)
        i0, i1 = 0, ny - di
        j0, j1 = max(0, -dj), nx - max(0, dj)
        ok[i0:i1, j0:j1] = free[i0:i1, j0:j1] & free[i0 + di : i1 + di, j0 + dj : j1 + dj]
        for ci, cj in crossed:
            ok[i0:i1, j0:j1] &= free[i0 + ci : i1 + ci, j0 + cj : j1 + cj]
        src = idx[ok]
        rows.append(src)
        cols.append(src + di * nx + dj)
        costs.append(np.full(len(src), np.hypot(di, dj)))
    graph = coo_matrix(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(ny * nx, ny * nx)
    ).tocsr()
    s, g = int(idx[start]), int(idx[goal])
    dist, pred = dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        raise OracleError("no collision-free path from the start to the goal")
    path = [g]
    while path[-1] != s:
        path.append(int(pred[path[-1]]))
    cells = np.array(path[::-1])
    return np.stack([cells // nx, cells % nx], axis=1)


def segment_free(grid: OccupancyGrid, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the segment a-b crosses no blocked cell (sampled every quarter cell; outside the grid is
    blocked)."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.25 * grid.resolution))) + 1)
    pts = a[None] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None]
    ij = grid.world_to_cell(pts)
    ny, nx = grid.shape
    inside = (ij[:, 0] >= 0) & (ij[:, 0] < ny) & (ij[:, 1] >= 0) & (ij[:, 1] < nx)
    return bool(inside.all() and not grid.occupied[ij[:, 0], ij[:, 1]].any())


def string_pull(grid: OccupancyGrid, points: np.ndarray) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex jump to the farthest later vertex in straight sight."""
    pts = np.asarray(points, dtype=float)
    if len(pts) <= 2:
        return pts
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        # farthest visible vertex, scanning from the far end (sight is not monotonic along the path)
        j = len(pts) - 1
        while j > i + 1 and not segment_free(grid, pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)


def compute_oracle_path(
    world: World,
    goal_xy,
    *,
    start_xy=None,
    config: OracleConfig | None = None,
    robot: RobotModel | None = None,
) -> OraclePath:
    """The reference path of ``robot`` (default ``RobotModel()``) from ``start_xy`` (default the world's
    start) to ``goal_xy``, not cached."""
    config = config or OracleConfig()
    robot = robot if robot is not None else RobotModel()
    s = world.spec.start
    start = np.array(start_xy if start_xy is not None else (s.x, s.y), dtype=float)
    goal = np.asarray(goal_xy, dtype=float)
    grid = oracle_grid(world, config, robot)
    blocked = grid.occupied
    ny, nx = blocked.shape
    cells = grid.world_to_cell(np.stack([start, goal]))
    if not ((cells[:, 0] >= 0) & (cells[:, 0] < ny) & (cells[:, 1] >= 0) & (cells[:, 1] < nx)).all():
        raise OracleError("start or goal outside the world")
    si = _nearest_free(blocked, (int(cells[0, 0]), int(cells[0, 1])))
    gi = _nearest_free(blocked, (int(cells[1, 0]), int(cells[1, 1])))
    path_cells = grid_shortest_path(blocked, si, gi)
    pts = grid.cell_to_world(path_cells)
    # end exactly on the start and the goal when they are free (they snap to the nearest free cell otherwise)
    if not blocked[si] or si == (int(cells[0, 0]), int(cells[0, 1])):
        pts[0] = start
    if gi == (int(cells[1, 0]), int(cells[1, 1])):
        pts[-1] = goal
    grid_len = polyline_length(pts)
    if config.smooth:
        pts = string_pull(grid, pts)
    key = oracle_key(world, start, goal, config, robot)
    return OraclePath(points=pts, length=polyline_length(pts), grid_length=grid_len, key=key)


def oracle_path(
    world: World,
    goal_xy,
    *,
    start_xy=None,
    config: OracleConfig | None = None,
    robot: RobotModel | None = None,
    cache: Path | bool = True,
) -> OraclePath:
    """:func:`compute_oracle_path`, cached on disk (``cache``: True = :func:`cache_dir`, a folder, or False).

    A cache file is trusted only if its key matches (world content, start, goal, parameters, version).
    """
    config = config or OracleConfig()
    robot = robot if robot is not None else RobotModel()
    s = world.spec.start
    start = np.array(start_xy if start_xy is not None else (s.x, s.y), dtype=float)
    key = oracle_key(world, start, goal_xy, config, robot)
    path = None
    if cache is not False:
        folder = (cache_dir() if cache is True else Path(cache)) / "oracle"
        path = folder / f"{key}.json"
        if path.exists():
            try:
                data = json.loads(path.read_text())
                if data.get("key") == key:
                    return OraclePath(
                        np.asarray(data["points"], dtype=float), data["length"], data["grid_length"], key
                    )
            except (OSError, ValueError, KeyError):
                log.warning("oracle cache %s unreadable: recomputing", path)
    result = compute_oracle_path(world, goal_xy, start_xy=start, config=config, robot=robot)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(result.as_dict()))
        tmp.replace(path)  # atomic: parallel workers never read half a file
    return result
