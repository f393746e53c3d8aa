"""Triangle meshes of world elements: terrain, boxes, cylinders (trunks), cones (crowns) and rocks.

Every builder returns ``(vertices (V, 3) float64, faces (F, 3) int64)``. Winding is not relied upon: the
scene orients each triangle's normal outward from the solid's centre (or up, for terrain).
"""

from __future__ import annotations

import zlib

import numpy as np

Mesh = tuple[np.ndarray, np.ndarray]

#: Rocks are closed solids that reach this far below their ``ground_z`` so uneven ground leaves no gap (m).
ROCK_SKIRT = 0.3


def _grid_faces(rows: int, cols: int) -> np.ndarray:
    """Two triangles per cell of a (rows, cols) vertex grid stored row-major."""
    i = (np.arange(rows - 1)[:, None] * cols + np.arange(cols - 1)[None, :]).ravel()
    return np.concatenate(
        [np.stack([i, i + 1, i + cols + 1], axis=1), np.stack([i, i + cols + 1, i + cols], axis=1)]
    )


def flat_terrain_mesh(extent: tuple[float, float, float, float], height: float) -> Mesh:
    """A horizontal rectangle (two triangles)."""
    x0, x1, y0, y1 = extent
    v = np.array([[x0, y0, height], [x1, y0, height], [x0, y1, height], [x1, y1, height]], dtype=float)
    return v, _grid_faces(2, 2)


def heightfield_mesh(heights: np.ndarray, origin: tuple[float, float], resolution: float) -> Mesh:
    """Triangles of a regular heightfield: sample (i, j) at (origin + (j, i) * resolution, heights[i, j])."""
    ny, nx = heights.shape
    xs = origin[0] + np.arange(nx) * resolution
    ys = origin[1] + np.arange(ny) * resolution
    X, Y = np.meshgrid(xs, ys)
    v = np.stack([X, Y, heights.astype(float)], axis=-1).reshape(-1, 3)
    return v, _grid_faces(ny, nx)


def box_mesh(center: tuple[float, float, float], size: tuple[float, float, float], yaw: float) -> Mesh:
    """A box rotated by ``yaw`` about z (12 triangles)."""
    sx, sy, sz = (0.5 * s for s in size)
    corners = np.array(
        [[x, y, z] for z in (-sz, sz) for y in (-sy, sy) for x in (-sx, sx)], dtype=float
    )  # index = 4*iz + 2*iy + ix
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    v = corners @ R.T + np.asarray(center, dtype=float)
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    f = [(a, b, cc) for a, b, cc, d in quads] + [(a, cc, d) for a, b, cc, d in quads]
    return v, np.array(f, dtype=np.int64)


def _ring_band_faces(n: int, lower: int, upper: int) -> np.ndarray:
    """Triangles joining two rings of ``n`` vertices starting at indices ``lower`` and ``upper``."""
    k = np.arange(n)
    k1 = (k + 1) % n
    return np.concatenate(
        [np.stack([lower + k, lower + k1, upper + k1], 1), np.stack([lower + k, upper + k1, upper + k], 1)]
    )


def _fan_faces(n: int, ring: int, apex: int) -> np.ndarray:
    k = np.arange(n)
    return np.stack([ring + k, ring + (k + 1) % n, np.full(n, apex)], axis=1)


def cylinder_mesh(x: float, y: float, radius: float, z0: float, z1: float, *, segments: int = 12) -> Mesh:
    """A closed vertical cylinder (trunk)."""
    a = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.stack([x + radius * np.cos(a), y + radius * np.sin(a)], axis=1)
    v = np.concatenate(
        [np.c_[ring, np.full(segments, z0)], np.c_[ring, np.full(segments, z1)], [[x, y, z0], [x, y, z1]]]
    )
    f = np.concatenate(
        [
            _ring_band_faces(segments, 0, segments),
            _fan_faces(segments, 0, 2 * segments),
            _fan_faces(segments, segments, 2 * segments + 1),
        ]
    )
    return v, f


def cone_mesh(x: float, y: float, radius: float, z0: float, z1: float, *, segments: int = 12) -> Mesh:
    """A closed vertical cone with its base (radius ``radius``) at ``z0`` and apex at ``z1`` (crown)."""
    a = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.c_[x + radius * np.cos(a), y + radius * np.sin(a), np.full(segments, z0)]
    v = np.concatenate([ring, [[x, y, z1], [x, y, z0]]])
    f = np.concatenate([_fan_faces(segments, 0, segments), _fan_faces(segments, 0, segments + 1)])
    return v, f


def rock_mesh(rock_id: str, footprint: np.ndarray, ground_z: float, height: float) -> Mesh:
    """A closed, rock-like solid on a convex ``footprint`` (K, 2).

    The ring at ``ground_z`` is exactly the footprint (so the collider polygon is the rock's outline on the
    ground); a vertical skirt reaches ``ROCK_SKIRT`` below it; above, rings shrink towards the centroid in a
    dome profile with a per-vertex jitter seeded from the id (deterministic), closed by a top vertex at
    ``ground_z + height``. Every vertex above ground lies inside the footprint.
    """
    fp = np.asarray(footprint, dtype=float)
    n = len(fp)
    centre = fp.mean(axis=0)
    rng = np.random.default_rng(zlib.crc32(rock_id.encode()))
    fractions = (0.35, 0.65, 0.88)
    scales = (0.93, 0.75, 0.45)
    rings = [np.c_[fp, np.full(n, ground_z - ROCK_SKIRT)], np.c_[fp, np.full(n, ground_z)]]
    for f, s in zip(fractions, scales, strict=True):
        jitter = s * rng.uniform(0.85, 1.0, n)
        xy = centre + (fp - centre) * jitter[:, None]
        z = ground_z + height * (f + rng.uniform(-0.04, 0.04, n))
        rings.append(np.c_[xy, z])
    top = np.r_[centre + rng.uniform(-0.05, 0.05, 2) * np.ptp(fp, axis=0), ground_z + height]
    bottom = np.r_[centre, ground_z - ROCK_SKIRT]
    v = np.concatenate([*rings, [top, bottom]])
    nr = len(rings)
    faces = [_ring_band_faces(n, r * n, (r + 1) * n) for r in range(nr - 1)]
    faces.append(_fan_faces(n, (nr - 1) * n, nr * n))
    faces.append(_fan_faces(n, 0, nr * n + 1))
    return v, np.concatenate(faces)
