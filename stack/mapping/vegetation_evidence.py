"""Per-scan evidence that an obstacle cell is vegetation, from what a real robot's sensors give.

LiDAR (penetrability): the returns in a cell's obstacle volume against the rays that cross that volume and
end behind it. A solid surface (a rock, a cube, a trunk, a wall, a dense crown) stops every ray that meets
it, so its cells collect hits and almost no crossings; grass lets a share of the rays through to the ground
or to obstacles behind it.

Camera: the excess-green index ``2g - r - b`` of the chromaticity of each point's pixel (a classic of
agricultural vision, Woebbecke et al. 1995) and the depth scatter of the cell's points: a solid surface
seen by a camera gives points on a surface, high grass gives points scattered through its volume (and a
depth image that is rough at the pixel scale). Colour alone cannot decide: a conifer's crown is greener
than grass.

All arrays are unrolled local-window layers (ny, nx) of the elevation map (row = y, column = x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from stack.core.messages import DepthView


@dataclass(frozen=True)
class WindowGeometry:
    """The local window's lattice: absolute index (kx0, ky0) of unrolled cell (0, 0), side ``n`` cells of
    ``resolution`` metres."""

    k0: tuple[int, int]
    n: int
    resolution: float

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row (N,), col (N,), inside (N,) bool) of odom points ``xy`` (N, 2); NaN points are outside."""
        res = self.resolution
        with np.errstate(invalid="ignore"):
            j = np.floor(np.asarray(xy[:, 0], dtype=np.float64) / res) - self.k0[0]
            i = np.floor(np.asarray(xy[:, 1], dtype=np.float64) / res) - self.k0[1]
        inside = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
        return np.where(inside, i, 0).astype(np.intp), np.where(inside, j, 0).astype(np.intp), inside


def _cell_counts(geom: WindowGeometry, rows: np.ndarray, cols: np.ndarray, weights=None) -> np.ndarray:
    n = geom.n
    out = np.bincount(rows * n + cols, weights=weights, minlength=n * n)
    return out.reshape(n, n).astype(np.float32)


#: Height of the voxels a cell's column is split into for LiDAR crossings (m) and their number.
VOXEL_M = 0.25
VOXELS = 16


def lidar_evidence(
    points: np.ndarray,
    above: np.ndarray,
    origin: np.ndarray,
    geom: WindowGeometry,
    ground: np.ndarray,
    *,
    band_bottom: float,
    stride: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """(hits (ny, nx), crossings (ny, nx)) float32 of one LiDAR scan.

    ``points`` (N, 3) odom returns, ``above`` (N,) their height above the cloth, ``origin`` (3,) the sensor
    in odom; ``ground`` (ny, nx): each cell's ground height (odom z, NaN unknown). A cell's column above
    ``band_bottom`` is split into :data:`VOXELS` voxels of :data:`VOXEL_M`; the voxels holding a return of
    this scan are occupied. ``hits``: the returns in the column; ``crossings``: for every ``stride``-th ray,
    the occupied voxels it passes through before ending in another cell (behind it, seen from the sensor).
    A solid surface stops the rays that reach its voxels; a ray can pass an occupied voxel of a surface only
    beside the part that returned, which a volume of grass allows everywhere.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    h = np.asarray(above, dtype=np.float64).reshape(-1)
    g = np.asarray(ground, dtype=np.float64)
    rows, cols, inside = geom.cells(pts[:, :2])
    with np.errstate(invalid="ignore"):
        in_band = inside & np.isfinite(h) & (h >= band_bottom) & np.isfinite(pts[:, 2])
    in_band &= np.isfinite(g)[rows, cols]
    n = geom.n
    hits = _cell_counts(geom, rows[in_band], cols[in_band])
    crossings = np.zeros((n, n), dtype=np.float32)
    if not in_band.any():
        return hits, crossings
    k = np.minimum(((h[in_band] - band_bottom) / VOXEL_M).astype(np.int64), VOXELS - 1)
    occupied = np.zeros((n, n, VOXELS), dtype=bool)
    occupied[rows[in_band], cols[in_band], k] = True
    kx0, ky0 = geom.k0
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    rel0 = np.array([o[0] / geom.resolution - kx0, o[1] / geom.resolution - ky0, o[2]])
    ends = np.ascontiguousarray(pts[:: max(1, int(stride))])
    ends[:, 0] = ends[:, 0] / geom.resolution - kx0
    ends[:, 1] = ends[:, 1] / geom.resolution - ky0
    base = np.where(np.isfinite(g), g + band_bottom, np.nan)
    _crossing_counts(rel0, ends, occupied, base, VOXEL_M, crossings)
    return hits, crossings


@numba.njit(cache=True, nogil=True)
def _crossing_counts(origin, ends, occupied, base, dz, out):  # noqa: PLR0917  # pragma: no cover
    """Amanatides-Woo traversal of each ray from ``origin`` (x, y in cell units, z in m) to ``ends`` (M, 3)
    over the grid; in every cell the ray crosses (its end cell excluded), each occupied voxel (the column
    from ``base`` in steps of ``dz``) that the ray's height span in the cell overlaps counts one crossing."""
    n = occupied.shape[0]
    nk = occupied.shape[2]
    ox, oy, oz = origin[0], origin[1], origin[2]
    for r in range(ends.shape[0]):
        ex, ey, ez = ends[r, 0], ends[r, 1], ends[r, 2]
        if not (np.isfinite(ex) and np.isfinite(ey) and np.isfinite(ez)):
            continue
        dx, dy, dzr = ex - ox, ey - oy, ez - oz
        j, i = int(np.floor(ox)), int(np.floor(oy))
        je, ie = int(np.floor(ex)), int(np.floor(ey))
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        tdx = abs(1.0 / dx) if dx != 0 else np.inf
        tdy = abs(1.0 / dy) if dy != 0 else np.inf
        tmx = ((j + 1 - ox) if dx > 0 else (ox - j)) * tdx if dx != 0 else np.inf
        tmy = ((i + 1 - oy) if dy > 0 else (oy - i)) * tdy if dy != 0 else np.inf
        t0 = 0.0
        steps = abs(je - j) + abs(ie - i)
        for _ in range(steps):
            t1 = min(tmx, tmy, 1.0)
            if 0 <= i < n and 0 <= j < n and np.isfinite(base[i, j]):
                za, zb = oz + dzr * t0, oz + dzr * t1
                klo = int(np.floor((min(za, zb) - base[i, j]) / dz))
                khi = int(np.floor((max(za, zb) - base[i, j]) / dz))
                klo = max(klo, 0)
                khi = min(khi, nk - 1)
                for k in range(klo, khi + 1):
                    if occupied[i, j, k]:
                        out[i, j] += 1.0
            if tmx < tmy:
                t0 = tmx
                tmx += tdx
                j += sx
            else:
                t0 = tmy
                tmy += tdy
                i += sy


def excess_green(rgb: np.ndarray) -> np.ndarray:
    """Excess-green index ``2g - r - b`` (..., ) float32 of ``rgb`` (..., 3) on its chromaticity
    (each channel over their sum; 0 for black)."""
    c = np.asarray(rgb, dtype=np.float32)
    s = c.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (2.0 * c[..., 1] - c[..., 0] - c[..., 2]) / s
    return np.where(s > 0, out, 0.0).astype(np.float32)


#: Names of the per-cell point moments (:func:`point_moments`): count, first and second moments of the
#: points' offsets from the cell's centre (x, y) and ground (z).
MOMENTS = ("n", "sx", "sy", "sz", "sxx", "syy", "szz", "sxy", "sxz", "syz")


def point_moments(
    points: np.ndarray, above: np.ndarray, geom: WindowGeometry, *, band_bottom: float
) -> dict[str, np.ndarray]:
    """Per-cell moments (ny, nx) float32 (names :data:`MOMENTS`) of the points at least ``band_bottom`` above
    the cloth: offsets from the cell centre in x, y and the height above the cloth in z."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    h = np.asarray(above, dtype=np.float64).reshape(-1)
    rows, cols, inside = geom.cells(pts[:, :2])
    with np.errstate(invalid="ignore"):
        keep = inside & np.isfinite(h) & (h >= band_bottom)
    rows, cols, h, pts = rows[keep], cols[keep], h[keep], pts[keep]
    res = geom.resolution
    x = pts[:, 0] - (cols + geom.k0[0] + 0.5) * res
    y = pts[:, 1] - (rows + geom.k0[1] + 0.5) * res
    comps = {"sx": x, "sy": y, "sz": h, "sxx": x * x, "syy": y * y, "szz": h * h}
    comps.update(sxy=x * y, sxz=x * h, syz=y * h)
    out = {"n": _cell_counts(geom, rows, cols)}
    out.update({k: _cell_counts(geom, rows, cols, v) for k, v in comps.items()})
    return out


def scatter_saliency(moments: dict[str, np.ndarray], min_points: float) -> np.ndarray:
    """(ny, nx) float64: the smallest over the largest eigenvalue of each cell's point covariance (from
    :func:`point_moments`' sums, possibly accumulated): near 0 for points on a surface or a line, up to 1
    for points filling a volume (Lalonde et al. 2006's scatter feature); NaN with fewer than
    ``min_points`` points."""
    n = np.asarray(moments["n"], dtype=np.float64)
    ok = n >= max(min_points, 2.0)
    out = np.full(n.shape, np.nan)
    if not ok.any():
        return out
    m = {k: np.asarray(v, dtype=np.float64)[ok] / n[ok] for k, v in moments.items() if k != "n"}
    mean = np.stack([m["sx"], m["sy"], m["sz"]], axis=1)
    second = np.stack(
        [
            np.stack([m["sxx"], m["sxy"], m["sxz"]], 1),
            np.stack([m["sxy"], m["syy"], m["syz"]], 1),
            np.stack([m["sxz"], m["syz"], m["szz"]], 1),
        ],
        axis=1,
    )
    cov = second - mean[:, :, None] * mean[:, None, :]
    ev = np.linalg.eigvalsh(cov)  # ascending
    out[ok] = np.clip(ev[:, 0], 0.0, None) / np.maximum(ev[:, 2], 1e-12)
    return out


def pixel_colours(view: DepthView, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rgb (N, 3) uint8, visible (N,) bool): the image colour at each odom point's projection into the
    view's image (``view.rgb``); invisible points get black."""
    T = np.asarray(view.T_odom_cam, dtype=np.float64)
    p = (np.asarray(points, dtype=np.float64) - T[:3, 3]) @ T[:3, :3]  # odom -> optical
    k = view.intrinsics
    h, w = view.depth.shape
    z = p[:, 2]
    front = z > 1e-3
    zs = np.where(front, z, 1.0)
    u = np.floor(k.fx * p[:, 0] / zs + k.cx)
    v = np.floor(k.fy * p[:, 1] / zs + k.cy)
    ok = front & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    rgb = np.zeros((len(p), 3), dtype=np.uint8)
    if view.rgb is not None and ok.any():
        rgb[ok] = np.asarray(view.rgb)[v[ok].astype(np.intp), u[ok].astype(np.intp)]
    else:
        ok[:] = False
    return rgb, ok


def green_counts(
    points: np.ndarray,
    above: np.ndarray,
    view: DepthView,
    geom: WindowGeometry,
    *,
    band_bottom: float,
    min_excess_green: float,
    max_height: float,
    tall_radius: float,
) -> dict[str, np.ndarray]:
    """Per-cell colour evidence (ny, nx) float32 of one camera cloud, from its points at least
    ``band_bottom`` above the cloth that project into the view's image: ``coloured`` (those points),
    ``green`` (of them, those whose pixel's excess-green index reaches ``min_excess_green``), and
    ``verified`` / ``verified_green``: the same counts over the points from which the camera also saw the
    space where a crown's tall part would stand (``max_height`` above the ground, ``tall_radius`` nearer to
    the camera, inside the image): near the camera the lower branches of a crown fill the view while its
    top is above the image, and it looks like grass. ``points`` (N, 3) odom, ``above`` (N,) m, ``view`` the
    depth view the cloud came from (with its image ``rgb``)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    h = np.asarray(above, dtype=np.float64).reshape(-1)
    rows, cols, inside = geom.cells(pts[:, :2])
    with np.errstate(invalid="ignore"):
        keep = inside & np.isfinite(h) & (h >= band_bottom)
    pts, h = pts[keep], h[keep]
    rgb, visible = pixel_colours(view, pts)
    cam = np.asarray(view.T_odom_cam, dtype=np.float64)[:3, 3]
    toward = cam[:2] - pts[:, :2]
    dist = np.maximum(np.hypot(toward[:, 0], toward[:, 1]), 1e-9)
    probe = np.column_stack(
        [
            pts[:, :2] + toward * (np.minimum(tall_radius, dist) / dist)[:, None],
            pts[:, 2] - h + max_height,
        ]
    )
    _, top_seen = pixel_colours(view, probe)
    rows, cols = rows[keep][visible], cols[keep][visible]
    green = excess_green(rgb[visible]) >= min_excess_green
    seen = top_seen[visible].astype(np.float64)
    return {
        "coloured": _cell_counts(geom, rows, cols),
        "green": _cell_counts(geom, rows, cols, green.astype(np.float64)),
        "verified": _cell_counts(geom, rows, cols, seen),
        "verified_green": _cell_counts(geom, rows, cols, seen * green),
    }
