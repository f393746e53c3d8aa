"""High grass as a penetrable volume: analytic ray/box slab tests and random returns inside the volume.

A ray that travels inside a grass box terminates there at a constant rate per metre (a Poisson process),
so returns scatter through the volume and some rays pass through to the ground behind. Boxes are treated
independently; for disjoint boxes the minimum of per-box exponential draws is exactly the first event of
the process along the ray.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from stack.worlds import GrassPatch

#: Corner pairs of a box's 12 edges, corners ordered as :meth:`GrassVolumes.corners` (index 4 sx + 2 sy
#: + sz).
BOX_EDGES = np.array([(a, a | bit) for bit in (1, 2, 4) for a in range(8) if not a & bit])


@dataclass(frozen=True)
class GrassVolumes:
    """Oriented grass boxes: ``centre`` (G, 3), ``half`` (G, 3) half sizes, ``cos``/``sin`` (G,) of yaw."""

    centre: np.ndarray
    half: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    @property
    def count(self) -> int:
        return len(self.centre)

    @classmethod
    def from_patches(cls, patches: list[GrassPatch], ground_height, *, bottom_margin: float) -> GrassVolumes:
        """Boxes from world patches; the bottom goes ``bottom_margin`` below the lowest ground under each
        patch (``ground_height(x, y)`` vectorised), the top is ``ground_z + height``."""
        centre, half, cos, sin = [], [], [], []
        for g in patches:
            c, s = np.cos(g.yaw), np.sin(g.yaw)
            hx, hy = 0.5 * g.size[0], 0.5 * g.size[1]
            u = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
            gx, gy = np.meshgrid(u * hx, u * hy)
            px = g.x + c * gx - s * gy
            py = g.y + s * gx + c * gy
            bottom = min(float(np.min(ground_height(px, py))), g.ground_z) - bottom_margin
            top = g.ground_z + g.height
            centre.append((g.x, g.y, 0.5 * (bottom + top)))
            half.append((hx, hy, 0.5 * (top - bottom)))
            cos.append(c)
            sin.append(s)
        shape = (len(patches), 3)
        return cls(
            centre=np.asarray(centre, dtype=float).reshape(shape),
            half=np.asarray(half, dtype=float).reshape(shape),
            cos=np.asarray(cos, dtype=float),
            sin=np.asarray(sin, dtype=float),
        )

    def to_box(self, g: int, v: np.ndarray, *, point: bool = True) -> np.ndarray:
        """Odom vectors ``v`` (..., 3) in box ``g``'s axes: points relative to its centre (``point``) or
        directions (rotation only)."""
        c, s = self.cos[g], self.sin[g]
        rel = v - self.centre[g] if point else v
        x, y = rel[..., 0], rel[..., 1]
        return np.stack([c * x + s * y, -s * x + c * y, rel[..., 2]], -1)

    def slab(self, g: int, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Entry and exit ray parameters (N,) of box ``g`` (entry > exit when the ray misses it)."""
        o = self.to_box(g, origins)
        d = self.to_box(g, dirs, point=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (-self.half[g] - o) * inv
            t2 = (self.half[g] - o) * inv
        t_in = np.nanmax(np.fmin(t1, t2), axis=1)
        t_out = np.nanmin(np.fmax(t1, t2), axis=1)
        return t_in, t_out

    def distance_to(self, g: int, point: np.ndarray) -> float:
        """Euclidean distance from ``point`` (3,) odom to box ``g`` (0 inside it)."""
        local = self.to_box(g, np.asarray(point, dtype=float))
        return float(np.linalg.norm(np.maximum(np.abs(local) - self.half[g], 0.0)))

    def corners(self, g: int) -> np.ndarray:
        """The 8 corners (8, 3) of box ``g`` in odom."""
        sx, sy, sz = np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], indexing="ij")
        local = np.stack([sx.ravel(), sy.ravel(), sz.ravel()], axis=1) * self.half[g]
        c, s = self.cos[g], self.sin[g]
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return local @ R.T + self.centre[g]

    def bounding_radius(self) -> np.ndarray:
        """Radius (G,) of each box's bounding sphere around its centre."""
        return np.linalg.norm(self.half, axis=1)

    def candidates(self, origin: np.ndarray, dirs: np.ndarray) -> list[np.ndarray]:
        """For rays from one ``origin`` (3,), the indices of the rays whose line passes within each box's
        bounding sphere (a cone test in direction space, one pass over the rays per box)."""
        radius = self.bounding_radius()
        out = []
        for g in range(self.count):
            rel = self.centre[g] - origin
            dist = float(np.linalg.norm(rel))
            if dist <= radius[g]:
                out.append(np.arange(len(dirs)))
                continue
            u = (rel / dist).astype(np.float32)
            cos_max = np.float32(np.sqrt(1.0 - (radius[g] / dist) ** 2))
            dot = dirs[:, 0] * u[0]
            dot += dirs[:, 1] * u[1]
            dot += dirs[:, 2] * u[2]
            out.append(np.flatnonzero(dot >= cos_max))
        return out


def grass_returns(
    volumes: GrassVolumes,
    origins: np.ndarray,
    dirs: np.ndarray,
    limit: np.ndarray,
    *,
    rate: float,
    rng: np.random.Generator,
    candidates: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Where rays terminate inside grass before ``limit`` (their solid hit or max range).

    ``origins``: (3,) shared or (N, 3); ``dirs``: (N, 3) unit; ``limit``: (N,). Returns ``(distance (N,),
    grass_index (N,) int32)`` with inf / -1 where a ray crosses no grass or passes through it.
    ``candidates[g]``: indices of the rays that may meet box ``g`` (a superset; sensors derive it from their
    ray pattern); by default a cone test for a shared origin, every ray otherwise.
    """
    n = len(dirs)
    dist = np.full(n, np.inf)
    index = np.full(n, -1, dtype=np.int32)
    if volumes.count == 0 or rate <= 0.0 or n == 0:
        return dist, index
    shared = np.ndim(origins) == 1
    origin = np.asarray(origins, dtype=float) if shared else None
    if candidates is not None:
        cand = candidates
    elif shared:
        cand = volumes.candidates(origin, dirs)
    else:
        cand = [np.arange(n)] * volumes.count
    for g in range(volumes.count):
        rays = cand[g]
        if len(rays) == 0:
            continue
        if shared:
            rays, t_in, t_out = _crossings_shared(volumes, g, origin, dirs=dirs, limit=limit, rays=rays)
        else:
            o = origin if shared else origins[rays]
            t_in, t_out = volumes.slab(g, o, dirs[rays].astype(float))
            t_in = np.maximum(t_in, 0.0)
            t_out = np.minimum(t_out, limit[rays])
            crossing = t_in < t_out
            rays, t_in, t_out = rays[crossing], t_in[crossing], t_out[crossing]
        t = t_in + rng.exponential(1.0 / rate, len(rays))
        hit = (t < t_out) & (t < dist[rays])
        dist[rays[hit]] = t[hit]
        index[rays[hit]] = g
    return dist, index


def _crossings_shared(
    volumes: GrassVolumes,
    g: int,
    origin: np.ndarray,
    *,
    dirs: np.ndarray,
    limit: np.ndarray,
    rays: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of the ``rays`` (M,) (indices into ``dirs`` (N, 3) and ``limit`` (N,), all from one ``origin``), those
    that cross box ``g`` before their ``limit``, with their entry (clamped at 0) and exit parameters:
    :meth:`GrassVolumes.slab` and the crossing test in one compiled pass, the same float64 operations in the
    same order (identical results)."""
    c, s = volumes.cos[g], volumes.sin[g]
    o = volumes.to_box(g, origin)
    out_rays = np.empty(len(rays), dtype=np.int64)
    t_in = np.empty(len(rays))
    t_out = np.empty(len(rays))
    k = _crossing_loop(o, float(c), float(s), volumes.half[g], dirs, limit, rays, out_rays, t_in, t_out)
    return out_rays[:k], t_in[:k], t_out[:k]


def _crossing_loop(o, c, s, half, dirs, limit, rays, out_rays, t_in, t_out):  # noqa: PLR0917  # pragma: no cover
    """Compiled body of :func:`_crossings_shared`; returns how many rays cross. NaN handling as numpy's
    fmin / fmax / nanmax / nanmin / maximum / minimum; division by zero gives inf (error_model numpy)."""
    k = 0
    ms = -s
    for m in range(rays.shape[0]):
        r = rays[m]
        d0 = np.float64(dirs[r, 0])
        d1 = np.float64(dirs[r, 1])
        d2 = np.float64(dirs[r, 2])
        e = (c * d0 + s * d1, ms * d0 + c * d1, d2)
        lo = np.nan
        hi = np.nan
        for a in range(3):
            inv = 1.0 / e[a]
            t1 = (-half[a] - o[a]) * inv
            t2 = (half[a] - o[a]) * inv
            if math.isnan(t1):
                mn = t2
                mx = t2
            elif math.isnan(t2):
                mn = t1
                mx = t1
            else:
                mn = min(t1, t2)
                mx = max(t1, t2)
            if not math.isnan(mn) and not (lo >= mn):
                lo = mn
            if not math.isnan(mx) and not (hi <= mx):
                hi = mx
        if math.isnan(lo) or math.isnan(hi):  # every axis NaN: numpy's comparison below is False too
            continue
        lo = lo if lo > 0.0 else 0.0  # as np.maximum(lo, 0.0), signed zero included
        lim = limit[r]
        hi = hi if hi < lim else lim  # as np.minimum (NaN limit -> NaN -> no crossing)
        if lo < hi:
            out_rays[k] = r
            t_in[k] = lo
            t_out[k] = hi
            k += 1
    return k


_crossing_loop = numba.njit(cache=True, nogil=True, error_model="numpy")(_crossing_loop)
