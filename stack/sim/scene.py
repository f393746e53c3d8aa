"""The ray-cast scene of a world: one Embree triangle mesh plus analytic high-grass volumes.

Triangles carry lookup arrays (class label, obstacle index, outward unit normal), each with one sentinel
entry at the end so that Embree's miss id ``-1`` indexes "nothing" without a branch.
"""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from embreex.mesh_construction import TriangleMesh
from embreex.rtcore_scene import EmbreeScene

from stack.core import SemanticClass
from stack.sim.config import GrassConfig
from stack.sim.grass import GrassVolumes, grass_returns
from stack.sim.meshes import (
    ROCK_SKIRT,
    box_mesh,
    cone_mesh,
    cylinder_mesh,
    flat_terrain_mesh,
    heightfield_mesh,
    rock_mesh,
)
from stack.worlds import BoxObstacle, FlatTerrain, RockObstacle, TreeObstacle, World

logger = logging.getLogger(__name__)

_BOX_LABELS = {"cube": SemanticClass.CUBE, "box": SemanticClass.CUBE, "wall": SemanticClass.WALL}


@dataclass(frozen=True)
class RayHits:
    """Result of a cast of N rays.

    ``distance`` (N,) float32 metres along the unit ray (inf = no hit); ``label`` (N,) uint8 SemanticClass
    (NONE = no hit); ``obstacle_index`` (N,) int32 index in ``world.spec.obstacles`` (-1 = terrain, grass or
    nothing); ``triangle`` (N,) int32 scene triangle (-1 = grass or nothing); ``grass_index`` (N,) int32
    index in ``world.spec.grass`` (-1 = not a grass return).
    """

    distance: np.ndarray
    label: np.ndarray
    obstacle_index: np.ndarray
    triangle: np.ndarray
    grass_index: np.ndarray


_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def _pool(threads: int) -> ThreadPoolExecutor | None:
    """A process-wide pool per thread count (scenes share it, so building many scenes leaks no threads)."""
    if threads <= 1:
        return None
    with _POOLS_LOCK:
        if threads not in _POOLS:
            _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="embree")
        return _POOLS[threads]


def rotate_directions(soa: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotate directions stored as (3, N) float32 by R (3x3) into a C-contiguous (N, 3) float32 array.

    (Written column by column: numpy's (N, 3) @ (3, 3) matmul is an order of magnitude slower.)
    """
    out = np.empty((soa.shape[1], 3), dtype=np.float32)
    Rf = np.asarray(R, dtype=np.float32)
    tmp = np.empty(soa.shape[1], dtype=np.float32)
    for i in range(3):
        col = out[:, i]
        np.multiply(soa[0], Rf[i, 0], out=tmp)
        tmp += soa[1] * Rf[i, 1]
        tmp += soa[2] * Rf[i, 2]
        col[:] = tmp
    return out


def _outward_normals(v: np.ndarray, f: np.ndarray, *, up: bool) -> np.ndarray:
    """Unit normals of triangles, oriented up (terrain) or away from the vertices' centroid (solids)."""
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(p1 - p0, p2 - p0)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    ref = n[:, 2] if up else np.sum(n * ((p0 + p1 + p2) / 3.0 - v.mean(axis=0)), axis=1)
    return n * np.where(ref < 0.0, -1.0, 1.0)[:, None]


class Scene:
    """Triangle scene of a world (terrain, boxes, walls, trunks, crowns, rocks) plus grass volumes."""

    def __init__(self, world: World, grass: GrassConfig | None = None, *, threads: int = 2) -> None:
        t0 = time.perf_counter()
        self.threads = max(1, int(threads))
        self._pool = _pool(self.threads)
        self.world = world
        grass = grass or GrassConfig()
        parts: list[tuple[np.ndarray, np.ndarray, int, int, bool]] = []  # v, f, label, obstacle index, up
        terrain = world.spec.terrain
        if isinstance(terrain, FlatTerrain):
            v, f = flat_terrain_mesh(terrain.extent, terrain.height)
        else:
            v, f = heightfield_mesh(world.heights, terrain.origin, terrain.resolution)
        parts.append((v, f, SemanticClass.TERRAIN, -1, True))
        for k, o in enumerate(world.spec.obstacles):
            if isinstance(o, BoxObstacle):
                parts.append((*box_mesh((o.x, o.y, o.z), o.size, o.yaw), _BOX_LABELS[o.kind], k, False))
            elif isinstance(o, TreeObstacle):
                if o.trunk_radius > 0.0:
                    top = min(o.top_z, o.lowest_branch_z + 0.3)
                    mesh = cylinder_mesh(o.x, o.y, o.trunk_radius, o.ground_z - ROCK_SKIRT, top)
                    parts.append((*mesh, SemanticClass.TRUNK, k, False))
                crown = cone_mesh(o.x, o.y, o.crown_radius, o.lowest_branch_z, o.top_z)
                parts.append((*crown, SemanticClass.CROWN, k, False))
            elif isinstance(o, RockObstacle):
                mesh = rock_mesh(o.id, np.asarray(o.footprint), o.ground_z, o.height_above_ground)
                parts.append((*mesh, SemanticClass.ROCK, k, False))
        verts, faces, labels, obstacles, normals = [], [], [], [], []
        offset = 0
        for v, f, label, index, up in parts:
            verts.append(v)
            faces.append(f + offset)
            offset += len(v)
            labels.append(np.full(len(f), int(label), dtype=np.uint8))
            obstacles.append(np.full(len(f), index, dtype=np.int32))
            normals.append(_outward_normals(v, f, up=up))
        self.vertices = np.ascontiguousarray(np.concatenate(verts), dtype=np.float32)
        self.faces = np.ascontiguousarray(np.concatenate(faces), dtype=np.int32)
        #: Per-triangle lookups with a sentinel last entry (index -1 = miss).
        self.tri_label = np.concatenate([*labels, [SemanticClass.NONE]]).astype(np.uint8)
        self.tri_obstacle = np.concatenate([*obstacles, [-1]]).astype(np.int32)
        self.tri_normal = np.concatenate([*normals, np.zeros((1, 3))]).astype(np.float32)
        #: Triangle planes n . x = c as separate float32 columns (nx, ny, nz, c), for analytic re-hits.
        plane_c = np.sum(self.tri_normal[:-1] * self.vertices[self.faces[:, 0]], axis=1)
        self.tri_plane = tuple(
            np.ascontiguousarray(a, dtype=np.float32) for a in (*self.tri_normal.T, np.r_[plane_c, 0.0])
        )
        self._embree = EmbreeScene()
        self._mesh = TriangleMesh(self._embree, self.vertices, self.faces)
        self.grass = GrassVolumes.from_patches(
            world.spec.grass, world.ground_height, bottom_margin=grass.bottom_margin
        )
        self.build_seconds = time.perf_counter() - t0
        logger.debug("scene %s: %d triangles in %.3f s", world.name, len(self.faces), self.build_seconds)

    def solid_cast(
        self, origins: np.ndarray, dirs: np.ndarray, max_range: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Closest triangle hits (no grass): ``(distance (N,) float32, inf = none; triangle (N,) int32, -1 =
        none)`` for C-contiguous float32 ``origins`` and ``dirs`` (N, 3). Embree runs split over the thread
        pool (embreex releases the GIL while tracing)."""
        n = len(dirs)
        tfar = np.full(n, max_range, dtype=np.float32)
        tri = np.empty(n, dtype=np.int32)

        def work(a: int, b: int) -> None:
            res = self._embree.run(origins[a:b], dirs[a:b], dists=tfar[a:b], output=1)
            tri[a:b] = res["primID"]
            tfar[a:b] = res["tfar"]

        # several chunks per thread balance the load (e.g. the sky half of an image is cheaper than the rest)
        bounds = np.linspace(0, n, 4 * self.threads + 1).astype(int)
        if self._pool is None or n < 4096:
            work(0, n)
        else:
            for f in [self._pool.submit(work, a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]:
                f.result()
        tfar[tri < 0] = np.inf
        return tfar, tri

    def plane_distance(self, origin: np.ndarray, dirs_soa: np.ndarray, tri: np.ndarray) -> np.ndarray:
        """Distance (M,) float32 along unit rays from ``origin`` (3,) with directions ``dirs_soa`` (3, M) to
        the planes of triangles ``tri`` (M,) (which the rays are known to hit)."""
        nx, ny, nz, c = self.tri_plane
        o = np.asarray(origin, dtype=np.float32)
        num = np.take(c - (nx * o[0] + ny * o[1] + nz * o[2]), tri)  # per triangle first: T << M
        den = np.take(nx, tri) * dirs_soa[0]
        den += np.take(ny, tri) * dirs_soa[1]
        den += np.take(nz, tri) * dirs_soa[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            num /= den
        return num

    @property
    def n_triangles(self) -> int:
        return len(self.faces)

    def cast(
        self,
        origins: np.ndarray,
        dirs: np.ndarray,
        max_range: float = 1000.0,
        *,
        grass_rate: float = 0.0,
        rng: np.random.Generator | None = None,
        grass_rays: list[np.ndarray] | None = None,
    ) -> RayHits:
        """Closest hits of rays ``origins`` ((3,) shared or (N, 3)) + t * ``dirs`` ((N, 3) unit vectors).

        ``grass_rate`` (per metre) makes grass volumes return rays at random depths (0: grass is
        transparent); the draws come from ``rng`` (a fresh seed-0 generator when None). ``grass_rays[g]``
        optionally lists the rays that may meet grass box ``g`` (sensors derive it from their pattern).
        """
        d = np.ascontiguousarray(dirs, dtype=np.float32)
        n = len(d)
        o = np.asarray(origins, dtype=np.float32)
        shared = o.ndim == 1
        if n == 0:
            empty = np.zeros(0, dtype=np.int32)
            return RayHits(np.zeros(0, np.float32), np.zeros(0, np.uint8), empty, empty, empty)
        if shared:
            o_full = np.empty((n, 3), dtype=np.float32)
            o_full[:] = o
        else:
            o_full = np.ascontiguousarray(o, dtype=np.float32)
        dist, tri = self.solid_cast(o_full, d, max_range)
        return self.finish(
            dist,
            tri,
            o if shared else o_full,
            d,
            max_range,
            grass_rate=grass_rate,
            rng=rng,
            grass_rays=grass_rays,
        )

    def finish(
        self,
        dist: np.ndarray,
        tri: np.ndarray,
        origins: np.ndarray,
        dirs: np.ndarray,
        max_range: float,
        *,
        grass_rate: float = 0.0,
        rng: np.random.Generator | None = None,
        grass_rays: list[np.ndarray] | None = None,
    ) -> RayHits:
        """Add grass returns to solid hits (``solid_cast`` output, modified in place) and look up labels."""
        n = len(dist)
        shared = np.ndim(origins) == 1
        grass_index = np.full(n, -1, dtype=np.int32)
        if grass_rate > 0.0 and self.grass.count:
            limit = np.minimum(dist, np.float32(max_range))
            g_dist, grass_index = grass_returns(
                self.grass,
                np.asarray(origins, dtype=float) if shared else origins,
                dirs,
                limit,
                rate=grass_rate,
                rng=rng if rng is not None else np.random.default_rng(0),
                candidates=grass_rays,
            )
            in_grass = grass_index >= 0
            dist[in_grass] = g_dist[in_grass]
            tri = np.where(in_grass, -1, tri).astype(np.int32)
        label = np.take(self.tri_label, tri)
        if grass_rate > 0.0:
            label[grass_index >= 0] = SemanticClass.GRASS
        return RayHits(dist, label, np.take(self.tri_obstacle, tri), tri, grass_index)
