"""Free-space evidence from a depth image: stored obstacles that the current view looks through are cleared.

The elevation map overwrites a cell only when a scan puts points in it. For a camera that is not enough:
a cell the camera sees *past* gets no point, so a wrong obstacle stored there (a monocular depth error
that once put points in the air) would stay forever. This is fatal right in front of the robot, where the
camera cannot see the ground (with the default mount, closer than about 1.9 m from base_link): a phantom
there is never overwritten by ground points, and the robot, stopped in front of it, keeps seeing the same
view. Here every stored obstacle cell inside the view that the scan did not update is tested: the top of
its column (stored ground + obstacle height, at the cell centre and its four corners) is projected into the
depth image; when every sample that lands on a valid pixel has its pixel's depth clearly beyond the sample
(the ray passed through where the obstacle would be and hit something farther), its obstacle
height is reset to zero (the global map then forgets it too). Occluded cells (a nearer surface in front)
and cells the view does not cover keep their memory.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.special import ndtr

from stack.core.messages import DepthView
from stack.mapping.elevation import ElevationMap

#: Cell-top samples: centre and four corners, as fractions of a cell from its lower-left corner.
_SAMPLES = np.array([[0.5, 0.5], [0.02, 0.02], [0.98, 0.02], [0.02, 0.98], [0.98, 0.98]])


def contradicted(
    view: DepthView,
    points: np.ndarray,
    *,
    rel_margin: float = 0.2,
    abs_margin: float = 0.2,
    min_depth: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """For (N, 3) odom ``points``: (visible (N,), seen_through (N,)). ``visible``: the point projects onto a
    pixel with a finite depth; ``seen_through``: that depth exceeds the point's by ``rel_margin`` (relative)
    plus ``abs_margin`` (m), i.e. the view contradicts something being there."""
    z, d, visible = sample_depth(view, points, min_depth=min_depth)
    through = visible & (d > z * (1.0 + rel_margin) + abs_margin)
    return visible, through


def sample_depth(
    view: DepthView, points: np.ndarray, *, min_depth: float = 0.1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For (N, 3) odom ``points``: (z (N,), depth (N,), visible (N,)): each point's z-depth in the camera,
    the depth of the pixel it projects onto (inf where off the image or closer than ``min_depth``) and
    whether that depth is finite."""
    T = np.asarray(view.T_odom_cam, dtype=np.float64)
    p = (np.asarray(points, dtype=np.float64) - T[:3, 3]) @ T[:3, :3]  # odom -> optical
    k = view.intrinsics
    h, w = view.depth.shape
    z = p[:, 2]
    front = z > min_depth
    zs = np.where(front, z, 1.0)
    u = np.floor(k.fx * p[:, 0] / zs + k.cx)
    v = np.floor(k.fy * p[:, 1] / zs + k.cy)
    inside = front & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    d = np.full(len(p), np.inf)
    d[inside] = view.depth[v[inside].astype(np.intp), u[inside].astype(np.intp)]
    visible = inside & np.isfinite(d)
    return z, d, visible


def _hidden(pts, ground_z, T, fy, below, eps, out):  # noqa: PLR0917  # pragma: no cover - compiled
    """out[i]: the ground spot under point i is behind the camera (optical z <= eps) or below the image's
    bottom edge (fy * y >= below * z); float32 throughout, the optical z and y column by column."""
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - T[0, 3]
        dy = pts[i, 1] - T[1, 3]
        dz = ground_z[i] - T[2, 3]
        z = dx * T[0, 2] + dy * T[1, 2] + dz * T[2, 2]
        y = dx * T[0, 1] + dy * T[1, 1] + dz * T[2, 1]
        out[i] = z <= eps or fy * y >= below * z


_hidden = numba.njit(cache=True, nogil=True)(_hidden)


def ground_hidden(view: DepthView, points: np.ndarray, ground_z: np.ndarray) -> np.ndarray:
    """(N,) bool: for (N, 3) odom ``points`` with the ground height ``ground_z`` (N,) under each, whether
    the camera cannot see that ground spot (it projects below the image's bottom edge or behind the lens):
    the ground blind zone in front of the robot (default mount: closer than ~1.9 m from base_link).

    A camera point there is not a measurement of the cell: the rays that reach it are the bottom rows, whose
    true hit lies farther on the ground; a depth under-estimate drops such a ray's point into the blind zone
    above the ground (at up to the camera height times the relative error). Below the camera's height, such
    points are mostly errors; a real obstacle there was normally mapped earlier, from farther away."""
    T = np.asarray(view.T_odom_cam, dtype=np.float32)
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    gz = np.asarray(ground_z, dtype=np.float32).reshape(-1)
    k = view.intrinsics
    out = np.empty(len(pts), np.bool_)
    # below the bottom edge: fy * y / z + cy >= H, written without the division
    f32 = np.float32
    _hidden(pts, gz, T, f32(k.fy), f32(view.depth.shape[0] - k.cy), f32(1e-6), out)
    return out


def clear_seen_through(
    emap: ElevationMap, view: DepthView, t: float, *, min_height: float, **margins: float
) -> int:
    """Set the obstacle height to zero in every cell of ``emap`` holding an obstacle of at least
    ``min_height`` that was not updated at ``t`` and whose column top the view sees through at every
    visible sample (module docstring).
    Returns the number of cells cleared."""
    columns = _column_tops(emap, t, min_height)
    if columns is None:
        return 0
    cand, pts = columns
    m = len(_SAMPLES)
    visible, through = contradicted(view, pts, **margins)
    visible, through = visible.reshape(-1, m), through.reshape(-1, m)
    clear = visible.any(axis=1) & (through == visible).all(axis=1)
    if not clear.any():
        return 0
    # the view shows the column free down to the ray: no obstacle there (the stored ground stays)
    emap.clear_obstacles(cand[clear])
    return int(clear.sum())


def free_space_evidence(
    emap: ElevationMap, view: DepthView, t: float, *, min_height: float, inverse_depth_sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """Graded free-space evidence of a depth image for ``fusion: gaussian``: the candidate cells of
    :func:`clear_seen_through` and, for each whose column top some sample sees, a weight in [0, 1]: the
    smallest over its visible samples of ``2 P(ray passed the sample) - 1``, with the pixel's depth ``d``
    Gaussian about the image's value at sigma ``d^2 * inverse_depth_sigma`` (1/m). A near ray well past the
    column gives ~1, a far ray (large sigma) or one that ends at the column gives ~0, a nearer surface 0.
    Returns (flat storage index (M,), weight (M,) float64) of the cells with a weight > 0."""
    empty = np.zeros(0, dtype=np.int64), np.zeros(0)
    columns = _column_tops(emap, t, min_height)
    if columns is None:
        return empty
    cand, pts = columns
    m = len(_SAMPLES)
    z, d, visible = sample_depth(view, pts)
    sigma = np.maximum(np.where(visible, d, 1.0) ** 2 * inverse_depth_sigma, 1e-6)
    p = ndtr(np.where(visible, (np.where(visible, d, 0.0) - z) / sigma, 0.0))
    w = np.where(visible, np.clip(2.0 * p - 1.0, 0.0, 1.0), 1.0).reshape(-1, m)
    w = np.where(visible.reshape(-1, m).any(axis=1), w.min(axis=1), 0.0)
    keep = w > 0.0
    return cand[keep], w[keep]


def _column_tops(emap: ElevationMap, t: float, min_height: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(flat storage index (M,), column-top samples (M * 5, 3) odom) of the cells holding an obstacle of at
    least ``min_height`` not updated at ``t``, or None when there is none."""
    oh = emap.storage("obstacle_height")
    seen = emap.storage("last_observed")
    with np.errstate(invalid="ignore"):
        cand = np.flatnonzero((oh.reshape(-1) >= min_height) & (seen.reshape(-1) != t))
    if len(cand) == 0:
        return None
    n, res = emap.n, emap.resolution
    r0, c0 = emap.start_index
    rows, cols = np.divmod(cand, n)
    i = (rows - r0) % n  # unrolled row (y) and column (x) indices
    j = (cols - c0) % n
    ox, oy = emap.origin
    top = emap.storage("ground_height").reshape(-1)[cand] + oh.reshape(-1)[cand]
    top = np.where(np.isfinite(top), top, oh.reshape(-1)[cand])
    m = len(_SAMPLES)
    x = ox + (j[:, None] + _SAMPLES[None, :, 0]) * res
    y = oy + (i[:, None] + _SAMPLES[None, :, 1]) * res
    return cand, np.stack([x.ravel(), y.ravel(), np.repeat(top, m)], axis=1)
