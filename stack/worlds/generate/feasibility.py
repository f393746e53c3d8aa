"""Feasibility of a world for the robot: an SE(2) lattice search with the footprint polygon.

The robot (a convex footprint polygon, by default the 1.9 x 1.2 m rectangle centred on base_link) is
blocked by the world's colliders, by the tree crowns whose lowest branch is below the top of its body (the
body would run into the branches; higher crowns are driven under) and by terrain it cannot stand on (the
plane through its four wheel contacts tilts more than ``max_slope_deg``, the simulator's refusal). The
search runs on a (heading, row, column) lattice (``stack.worlds.generate.lattice``): forward straight moves
and arcs, rotation in place only where the circumscribed disc is free, reversing only when allowed.

Collision maps are precomputed per yaw bin: the obstacle grid (cells whose square an obstacle touches) is
dilated by the footprint swept over the bin's yaw interval and grown by half a cell, so a pose anywhere in
its cell and its bin is covered. The check is therefore conservative by up to about one cell; a disc check
(the robot's inscribed circle) is not a substitute, since it accepts turns the footprint cannot make.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.signal import fftconvolve
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from stack.core.robot import RobotModel
from stack.worlds.generate.lattice import HEADING_ANGLES, N_HEADINGS, Primitive, build_primitives
from stack.worlds.loader import World
from stack.worlds.rasterize import rasterize_colliders
from stack.worlds.schema import TreeObstacle

log = logging.getLogger(__name__)


class FeasibilityConfig(BaseModel):
    """The robot and the lattice of the feasibility search (default: the default ``RobotModel``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    robot: RobotModel = Field(
        default_factory=RobotModel,
        description="the robot searched for: footprint, wheel contacts, base and body height, slope limit",
    )
    resolution: float = Field(0.2, ge=0.05, le=1.0, description="lattice cell size (m)")
    yaw_bins: int = Field(32, ge=8, le=128, multiple_of=2, description="yaw bins of the collision maps")
    min_turn_radius: float = Field(1.0, ge=0.0, le=20.0, description="smallest forward arc radius (m)")
    allow_reverse: bool = Field(False, description="whether the robot may drive backwards")
    margin: float = Field(0.0, ge=0.0, le=2.0, description="extra clearance around the footprint (m)")
    goal_tolerance: float = Field(
        1.0, gt=0.0, le=5.0, description="a goal is reached when the robot centre is this close (m)"
    )


@dataclass(frozen=True)
class FeasibilityResult:
    """Whether each goal can be reached from the start (``reachable``), the lattice size and the time."""

    reachable: dict[str, bool]
    start_free: bool
    states: int
    edges: int
    seconds: float

    @property
    def feasible(self) -> bool:
        return self.start_free and all(self.reachable.values())


def _footprint_kernel(poly: np.ndarray, yaws: np.ndarray, res: float, grow: float) -> np.ndarray:
    """Boolean kernel (2r+1, 2r+1), centre = robot cell: offsets whose cell square touches the polygon grown
    by ``grow`` at any of ``yaws`` (separating-axis test of a convex polygon against an axis-aligned
    square). With an obstacle grid of the cells an obstacle touches, a robot at a cell centre whose
    footprint meets an obstacle is always caught."""
    reach = float(np.max(np.linalg.norm(poly, axis=1))) + grow + res
    r = math.ceil(reach / res)
    off = np.arange(-r, r + 1) * res
    px, py = np.meshgrid(off, off)  # px: column offset (x), py: row offset (y)
    s = 0.5 * res
    out = np.zeros(px.shape, dtype=bool)
    for yaw in yaws:
        c, sn = math.cos(yaw), math.sin(yaw)
        p = poly @ np.array([[c, sn], [-sn, c]])
        hit = np.ones(px.shape, dtype=bool)
        hit &= (px + s >= p[:, 0].min() - grow) & (px - s <= p[:, 0].max() + grow)
        hit &= (py + s >= p[:, 1].min() - grow) & (py - s <= p[:, 1].max() + grow)
        e = np.roll(p, -1, axis=0) - p
        normals = np.stack([-e[:, 1], e[:, 0]], axis=1)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        for nrm in normals:
            proj = p @ nrm
            centre = px * nrm[0] + py * nrm[1]
            half = s * (abs(nrm[0]) + abs(nrm[1]))
            hit &= (centre + half >= proj.min() - grow) & (centre - half <= proj.max() + grow)
        out |= hit
    return out


def _disc_kernel(radius: float, res: float) -> np.ndarray:
    """Offsets whose cell square touches a disc of ``radius``."""
    r = math.ceil((radius + res) / res)
    off = np.arange(-r, r + 1) * res
    px, py = np.meshgrid(off, off)
    qx = np.maximum(np.abs(px) - 0.5 * res, 0.0)
    qy = np.maximum(np.abs(py) - 0.5 * res, 0.0)
    return qx * qx + qy * qy <= radius * radius


def _dilate(obstacles: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Cells c with an obstacle at c + d for some kernel offset d; outside the grid counts as obstacle.
    (A correlation by FFT: counts, so the threshold at one half is exact.)"""
    r = kernel.shape[0] // 2
    padded = np.pad(obstacles, r, constant_values=True).astype(np.float32)
    hits = fftconvolve(padded, kernel[::-1, ::-1].astype(np.float32), mode="same")
    return hits[r:-r, r:-r] > 0.5


def _tilt_deg(world: World, xs: np.ndarray, ys: np.ndarray, yaw: float, cfg: FeasibilityConfig) -> np.ndarray:
    """Tilt (deg) of the least-squares plane through the four wheel contacts at every (x, y) with ``yaw``,
    placed as the simulator places the robot (``stack.sim.robot.terrain_pose``: two fixed-point passes
    moving the contact centre to the foot of base_link along the plane's normal)."""
    c, s = math.cos(yaw), math.sin(yaw)
    wheels = [tuple(w) for w in cfg.robot.wheel_offsets]
    wheel_x, wheel_y = 0.5 * cfg.robot.wheel_base, 0.5 * cfg.robot.track_width
    cx, cy = xs, ys
    for _ in range(2):
        h = [world.ground_height(cx + c * u - s * v, cy + s * u + c * v) for u, v in wheels]
        b = (h[0] + h[1] - h[2] - h[3]) / (4.0 * wheel_x)
        cc = (h[0] - h[1] + h[2] - h[3]) / (4.0 * wheel_y)
        pitch = np.arctan(-b)
        roll = np.arcsin(cc / np.sqrt(1.0 + b * b + cc * cc))
        nbx, nby = np.sin(pitch) * np.cos(roll), -np.sin(roll)
        cx = xs - cfg.robot.base_height * (c * nbx - s * nby)
        cy = ys - cfg.robot.base_height * (s * nbx + c * nby)
    return np.degrees(np.arctan(np.hypot(b, cc)))


def blocking_worlds(world: World, body_height: float) -> tuple[World, World]:
    """Two copies of ``world``: one whose obstacles are its colliders, one with only the trees whose
    lowest branch is below ``body_height`` above their ground (their crowns block the body)."""
    low = [
        o
        for o in world.spec.obstacles
        if isinstance(o, TreeObstacle) and o.lowest_branch_z - o.ground_z < body_height
    ]
    spec = world.spec.model_copy(update={"obstacles": list(world.colliders()), "grass": []})
    crowns = world.spec.model_copy(update={"obstacles": low, "grass": []})
    return World(spec=spec, path=world.path, heights=world.heights), World(
        spec=crowns, path=world.path, heights=world.heights
    )


@dataclass(frozen=True)
class CollisionMaps:
    """Per yaw bin, the cells where the robot centre may stand (``free`` (bins, ny, nx)); ``disc_free``
    (ny, nx): where the circumscribed disc is free (rotation in place); grid ``origin`` (lower-left corner of
    cell (0, 0)) and ``resolution``."""

    free: np.ndarray
    disc_free: np.ndarray
    origin: tuple[float, float]
    resolution: float

    def bin_of(self, yaw: np.ndarray | float) -> np.ndarray:
        k = self.free.shape[0]
        return np.round(np.asarray(yaw) / (2 * math.pi / k)).astype(int) % k


def collision_maps(world: World, cfg: FeasibilityConfig) -> CollisionMaps:
    """The footprint collision maps of ``world`` on a grid whose cell centres include the start pose."""
    res = cfg.resolution
    xmin, xmax, ymin, ymax = world.extent()
    st = world.spec.start
    # cell centres on the start: origin = start - (k + 1/2) res
    ox = st.x - res * (math.floor((st.x - xmin) / res) + 0.5)
    oy = st.y - res * (math.floor((st.y - ymin) / res) + 0.5)
    nx = max(1, math.floor((xmax - ox) / res))
    ny = max(1, math.floor((ymax - oy) / res))
    extent = (ox, ox + nx * res, oy, oy + ny * res)
    solids, crowns = blocking_worlds(world, cfg.robot.body_height)
    occ = rasterize_colliders(solids, res, extent=extent).occupied
    if crowns.spec.obstacles:
        occ = occ | rasterize_colliders(crowns, res, extent=extent, include=("crown",)).occupied
    poly = cfg.robot.polygon
    k = cfg.yaw_bins
    width = 2 * math.pi / k
    xs = ox + (np.arange(nx) + 0.5) * res
    ys = oy + (np.arange(ny) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    steep = np.zeros((k // 2, ny, nx), dtype=bool)
    if world.heights is not None:  # the contact plane's tilt repeats every half turn
        for b in range(k // 2):
            steep[b] = _tilt_deg(world, gx, gy, b * width, cfg) > cfg.robot.max_slope_deg
    free = np.empty((k, ny, nx), dtype=bool)
    for b in range(k):
        yaws = b * width + np.linspace(-0.5 * width, 0.5 * width, 5)
        free[b] = ~(_dilate(occ, _footprint_kernel(poly, yaws, res, cfg.margin)) | steep[b % (k // 2)])
    disc = _dilate(occ, _disc_kernel(cfg.robot.circumscribed_radius + cfg.margin, res))
    disc_free = ~disc & free.all(axis=0)  # standing in every yaw there: also on gentle enough terrain
    return CollisionMaps(free=free, disc_free=disc_free, origin=(ox, oy), resolution=res)


def _shift(a: np.ndarray, di: int, dj: int) -> np.ndarray:
    """out[i, j] = a[i + di, j + dj], False outside."""
    ny, nx = a.shape
    out = np.zeros_like(a)
    i0, i1 = max(0, -di), min(ny, ny - di)
    j0, j1 = max(0, -dj), min(nx, nx - dj)
    if i0 < i1 and j0 < j1:
        out[i0:i1, j0:j1] = a[i0 + di : i1 + di, j0 + dj : j1 + dj]
    return out


def _sample_cells(p: Primitive, maps: CollisionMaps) -> list[tuple[int, int, int]]:
    """(di, dj, yaw bin) to check for primitive ``p``: for every sampled pose, the cells at the corners of
    the cell square its position falls in (all four unless it is on a cell centre), so that a pose between
    cell centres is covered by the footprints at the centres around it."""
    out: dict[tuple[int, int, int], None] = {}
    bins = maps.bin_of(p.samples[:, 2]).tolist()
    for (x, y, _), b in zip(p.samples, bins, strict=True):
        xs = {math.floor(x + 1e-9), math.ceil(x - 1e-9)}
        ys = {math.floor(y + 1e-9), math.ceil(y - 1e-9)}
        for dj in xs:
            for di in ys:
                out[(di, dj, b)] = None
    return list(out)


def _valid_starts(maps: CollisionMaps, p: Primitive) -> np.ndarray:
    """Cells from which primitive ``p`` runs free: every sampled pose free in its yaw bin."""
    if p.kind == "rotate":
        return maps.disc_free.copy()
    ok = np.ones(maps.free.shape[1:], dtype=bool)
    for di, dj, b in _sample_cells(p, maps):
        ok &= _shift(maps.free[b], di, dj)
    return ok


def lattice_reachable(
    maps: CollisionMaps, primitives: tuple[tuple[Primitive, ...], ...], start: tuple[int, int, int]
) -> tuple[np.ndarray, int, int]:
    """Boolean (headings, ny, nx): the lattice states reachable from ``start`` (heading, i, j), the number
    of states and edges."""
    _, ny, nx = maps.free.shape
    n_cells = ny * nx
    rows, cols = [], []
    for h in range(N_HEADINGS):
        for p in primitives[h]:
            ok = _valid_starts(maps, p)
            di, dj = p.delta
            # starts whose end cell leaves the grid
            ok[max(0, ny - di) :] = False
            ok[: max(0, -di)] = False
            ok[:, max(0, nx - dj) :] = False
            ok[:, : max(0, -dj)] = False
            src = np.flatnonzero(ok)
            rows.append(src + h * n_cells)
            cols.append(src + (p.end * n_cells + di * nx + dj))
    src = np.concatenate(rows)
    dst = np.concatenate(cols)
    n = N_HEADINGS * n_cells
    graph = csr_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(n, n))
    h0, i0, j0 = start
    order = breadth_first_order(graph, h0 * n_cells + i0 * nx + j0, directed=True, return_predecessors=False)
    reached = np.zeros(n, dtype=bool)
    reached[order] = True
    return reached.reshape(N_HEADINGS, ny, nx), n, len(src)


@dataclass(frozen=True)
class Reachability:
    """The cells the robot centre can reach from the start in some heading (``reached`` (ny, nx)), on the
    grid of ``maps``; ``start_free`` False when the start pose itself collides."""

    maps: CollisionMaps
    reached: np.ndarray
    start_free: bool
    states: int
    edges: int

    def reaches(self, x: float, y: float, tolerance: float) -> bool:
        """Whether a reached cell centre lies within ``tolerance`` m of (x, y)."""
        res = self.maps.resolution
        ny, nx = self.reached.shape
        j0 = max(0, math.floor((x - tolerance - self.maps.origin[0]) / res))
        j1 = min(nx, math.ceil((x + tolerance - self.maps.origin[0]) / res) + 1)
        i0 = max(0, math.floor((y - tolerance - self.maps.origin[1]) / res))
        i1 = min(ny, math.ceil((y + tolerance - self.maps.origin[1]) / res) + 1)
        if i0 >= i1 or j0 >= j1:
            return False
        xs = self.maps.origin[0] + (np.arange(j0, j1) + 0.5) * res
        ys = self.maps.origin[1] + (np.arange(i0, i1) + 0.5) * res
        near = (xs[None, :] - x) ** 2 + (ys[:, None] - y) ** 2 <= tolerance**2
        return bool((self.reached[i0:i1, j0:j1] & near).any())

    def stands(self, x: float, y: float) -> bool:
        """Whether the robot can stand at (x, y) in every heading (its circumscribed disc is free there)."""
        res = self.maps.resolution
        i = round((y - self.maps.origin[1]) / res - 0.5)
        j = round((x - self.maps.origin[0]) / res - 0.5)
        ny, nx = self.reached.shape
        return bool(0 <= i < ny and 0 <= j < nx and self.maps.disc_free[i, j])


def reachability(world: World, config: FeasibilityConfig | None = None) -> Reachability:
    """Every cell the robot can drive to from the world's start (the SE(2) lattice search)."""
    cfg = config or FeasibilityConfig()
    maps = collision_maps(world, cfg)
    res = cfg.resolution
    st = world.spec.start
    i0 = round((st.y - maps.origin[1]) / res - 0.5)
    j0 = round((st.x - maps.origin[0]) / res - 0.5)
    h0 = int(np.argmin(np.abs((HEADING_ANGLES - st.yaw + math.pi) % (2 * math.pi) - math.pi)))
    _, ny, nx = maps.free.shape
    start_free = bool(0 <= i0 < ny and 0 <= j0 < nx and maps.free[maps.bin_of(HEADING_ANGLES[h0]), i0, j0])
    if not start_free:
        return Reachability(maps, np.zeros((ny, nx), dtype=bool), False, 0, 0)
    prims = build_primitives(res, min_turn_radius=cfg.min_turn_radius, allow_reverse=cfg.allow_reverse)
    reached, n_states, n_edges = lattice_reachable(maps, prims, (h0, i0, j0))
    return Reachability(maps, reached.any(axis=0), True, n_states, n_edges)


def check_feasible(
    world: World,
    config: FeasibilityConfig | None = None,
    *,
    goals: dict[str, tuple[float, float]] | None = None,
) -> FeasibilityResult:
    """Whether the robot can drive from the world's start to each goal (default: the world's goals)."""
    t0 = time.perf_counter()
    cfg = config or FeasibilityConfig()
    goals = goals if goals is not None else {k: (g.x, g.y) for k, g in world.spec.goals.items()}
    reach = reachability(world, cfg)
    out = {
        name: reach.start_free and reach.reaches(x, y, cfg.goal_tolerance) for name, (x, y) in goals.items()
    }
    dt = time.perf_counter() - t0
    log.debug("feasibility of %s: %s in %.2f s (%d states, %d edges)", world.name, out, dt, reach.states,
              reach.edges)  # fmt: skip
    return FeasibilityResult(out, reach.start_free, reach.states, reach.edges, dt)
