"""The camera's per-pixel shading pass (texture, albedo x Lambert colour, z-depth) in one loop.

Compiled with numba (one pass over the image instead of a dozen numpy temporaries of
H*W floats); the numpy version computes the same float32 operations in the same order, so both give
bit-identical images (tests/stack/sim/test_shading.py).
"""

from __future__ import annotations

import numba
import numpy as np


def _shade_loop(  # noqa: PLR0917 - a compiled kernel takes arrays positionally
    dist: np.ndarray,
    rows: np.ndarray,
    origin: np.ndarray,
    ws: np.ndarray,
    dz: np.ndarray,
    textured: np.ndarray,
    colour: np.ndarray,
    noise: np.ndarray,
    k: np.float32,
    contrast: np.float32,
    rgb: np.ndarray,
    depth: np.ndarray,
) -> None:
    one = np.float32(1.0)
    zero = np.float32(0.0)
    ox, oy, oz = origin[0], origin[1], origin[2]
    for j in range(dist.shape[0]):
        d = dist[j]
        row = rows[j]
        depth[j] = d * dz[j]
        shade = one
        if textured[row]:
            r = d if np.isfinite(d) else zero
            x = ox + ws[0, j] * r
            y = oy + ws[1, j] * r
            z = oz + ws[2, j] * r
            a = np.int32(np.floor((x + z) * k)) & 255
            b = np.int32(np.floor((y - z) * k)) & 255
            shade = noise[a | (b << 8)] * contrast + one
        for c in range(3):
            rgb[j, c] = np.uint8(colour[row, c] * shade)


_shade_loop = numba.njit(cache=True, nogil=True)(_shade_loop)


def _shade_numpy(  # noqa: PLR0917 - the kernel's signature
    dist: np.ndarray,
    rows: np.ndarray,
    origin: np.ndarray,
    ws: np.ndarray,
    dz: np.ndarray,
    textured: np.ndarray,
    colour: np.ndarray,
    noise: np.ndarray,
    k: np.float32,
    contrast: np.float32,
) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(invalid="ignore", over="ignore"):
        r = np.where(np.isfinite(dist), dist, np.float32(0.0))
        x, y, z = (origin[i] + ws[i] * r for i in range(3))
        a = np.floor((x + z) * k).astype(np.int32) & 255
        b = np.floor((y - z) * k).astype(np.int32) & 255
        tex = np.take(noise, a | (b << 8)) * contrast + np.float32(1.0)
        shade = np.where(np.take(textured, rows), tex, np.float32(1.0))
    rgb = np.take(colour, rows, axis=0)
    rgb *= shade[:, None]
    return rgb.astype(np.uint8), dist * dz


def shade(
    dist: np.ndarray,
    rows: np.ndarray,
    origin: np.ndarray,
    ws: np.ndarray,
    *,
    dz: np.ndarray,
    textured: np.ndarray,
    colour: np.ndarray,
    noise: np.ndarray,
    cell: float,
    contrast: float,
    compiled: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """RGB (N, 3) uint8 and z-depth (N,) float32 of N pixels.

    ``dist`` (N,) float32 ray distances (inf = sky), ``rows`` (N,) int colour rows, ``origin`` (3,) float32,
    ``ws`` (3, N) float32 unit directions in odom, ``dz`` (N,) float32 optical z of the directions,
    ``textured`` (rows,) bool, ``colour`` (rows, 3) float32 0-255, ``noise`` (65536,) float32 texture table
    indexed by cells of ``cell`` metres, ``contrast`` its amplitude. ``compiled=False`` runs the numpy version
    (the tests' reference).
    """
    k, c = np.float32(1.0 / cell), np.float32(contrast)
    if not compiled:
        return _shade_numpy(dist, rows, origin, ws, dz, textured, colour, noise, k, c)
    n = len(dist)
    rgb = np.empty((n, 3), dtype=np.uint8)
    depth = np.empty(n, dtype=np.float32)
    _shade_loop(
        np.ascontiguousarray(dist, dtype=np.float32),
        np.ascontiguousarray(rows, dtype=np.int32),
        np.ascontiguousarray(origin, dtype=np.float32),
        np.ascontiguousarray(ws, dtype=np.float32),
        np.ascontiguousarray(dz, dtype=np.float32),
        np.ascontiguousarray(textured, dtype=np.bool_),
        np.ascontiguousarray(colour, dtype=np.float32),
        np.ascontiguousarray(noise, dtype=np.float32),
        k,
        c,
        rgb,
        depth,
    )
    return rgb, depth
