"""Metric rescaling of an affine-invariant disparity map from sparse metric points.

Model (Depth Anything's output is affine-invariant inverse depth): ``1 / depth = scale * disparity + shift``.
The fit is a RANSAC over minimal two-point samples followed by a least-squares refit on the inliers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AffineFit:
    """A (scale, shift) fit of inverse depth against disparity; ``n_points`` used, ``n_inliers`` kept."""

    scale: float
    shift: float
    n_points: int
    n_inliers: int


def sample_bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` (H, W) at ``uv`` (N, 2) pixel coordinates (u = column, v = row; pixel
    centres at integers). Points outside [0, W-1] x [0, H-1] give NaN."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    h, w = image.shape
    u, v = uv[:, 0], uv[:, 1]
    inside = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    out = np.full(len(uv), np.nan)
    if not inside.any():
        return out
    u, v = u[inside], v[inside]
    j = np.minimum(np.floor(u).astype(np.int64), w - 2) if w > 1 else np.zeros(len(u), np.int64)
    i = np.minimum(np.floor(v).astype(np.int64), h - 2) if h > 1 else np.zeros(len(v), np.int64)
    a = u - j
    b = v - i
    j1 = np.minimum(j + 1, w - 1)
    i1 = np.minimum(i + 1, h - 1)
    img = image.astype(np.float64, copy=False)
    top = img[i, j] * (1 - a) + img[i, j1] * a
    bot = img[i1, j] * (1 - a) + img[i1, j1] * a
    out[inside] = top * (1 - b) + bot * b
    return out


def _lstsq(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    A = np.stack([x, np.ones_like(x)], axis=1)
    (s, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(s), float(b)


def fit_scale_shift(
    disparity: np.ndarray,
    inv_depth: np.ndarray,
    *,
    iterations: int = 200,
    rel_threshold: float = 0.1,
    rng: np.random.Generator | None = None,
) -> AffineFit | None:
    """Robust fit of ``inv_depth ~ scale * disparity + shift`` over (N,) samples.

    A sample is an inlier when its predicted inverse depth is within ``rel_threshold`` (relative) of the
    reference, i.e. about that relative depth error. Models with scale <= 0 are rejected (disparity grows
    with inverse depth). Returns None when fewer than 2 finite samples or no positive-scale model exists.
    """
    x = np.asarray(disparity, dtype=np.float64).ravel()
    y = np.asarray(inv_depth, dtype=np.float64).ravel()
    ok = np.isfinite(x) & np.isfinite(y) & (y > 0)
    x, y = x[ok], y[ok]
    n = len(x)
    if n < 2:
        return None
    rng = rng or np.random.default_rng(0)
    i = rng.integers(0, n, size=iterations)
    j = rng.integers(0, n, size=iterations)
    dx = x[j] - x[i]
    good = np.abs(dx) > 1e-12
    i, j, dx = i[good], j[good], dx[good]
    if len(i) == 0:
        return None
    s = (y[j] - y[i]) / dx
    b = y[i] - s * x[i]
    pos = s > 0
    s, b = s[pos], b[pos]
    if len(s) == 0:
        return None
    resid = np.abs(s[:, None] * x[None, :] + b[:, None] - y[None, :]) / y[None, :]  # (K, N)
    inl = resid < rel_threshold
    counts = inl.sum(axis=1)
    # most inliers first, then the smallest truncated residual among equals
    score = counts - np.minimum(resid, rel_threshold).sum(axis=1) / (n * rel_threshold + 1e-9)
    best = int(np.argmax(score))
    mask = inl[best]
    if mask.sum() < 2:
        return None
    scale, shift = _lstsq(x[mask], y[mask])
    for _ in range(2):  # refit on the inliers of the refined model
        new = np.abs(scale * x + shift - y) / y < rel_threshold
        if new.sum() < 2 or np.array_equal(new, mask):
            break
        mask = new
        scale, shift = _lstsq(x[mask], y[mask])
    if not (np.isfinite(scale) and np.isfinite(shift)) or scale <= 0:
        return None
    return AffineFit(scale=scale, shift=shift, n_points=n, n_inliers=int(mask.sum()))


def disparity_to_depth(
    disparity: np.ndarray, scale: float, shift: float, *, max_depth: float, gain: np.ndarray | None = None
) -> np.ndarray:
    """Metric z-depth (H, W) float32 from ``1 / (gain * (scale * disparity + shift))`` (``gain``: an
    optional (H, W) local correction of the inverse depth, :mod:`stack.perception.mono.local_gain`); inf where
    beyond ``max_depth`` or where the rescaled inverse depth is not positive (sky, invalid)."""
    inv = scale * disparity.astype(np.float32) + np.float32(shift)
    if gain is not None:
        inv = inv * gain
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = np.where(inv > 1.0 / max_depth, 1.0 / inv, np.inf)
    return depth.astype(np.float32, copy=False)


def inverse_depth_sigma(ref_depth: np.ndarray, predicted_inv_depth: np.ndarray) -> float | None:
    """The frame's own evidence of its depth error: a robust sigma (1.4826 x the median absolute deviation)
    of the inverse-depth residuals ``1 / ref_depth - predicted_inv_depth`` (1/m) over the metric points
    (``ref_depth`` (N,) m, the rescaled model's ``predicted_inv_depth`` (N,) 1/m at them). None with fewer
    than 2 finite residuals."""
    d = np.asarray(ref_depth, dtype=np.float64).ravel()
    p = np.asarray(predicted_inv_depth, dtype=np.float64).ravel()
    with np.errstate(divide="ignore", invalid="ignore"):
        r = 1.0 / d - p
    r = r[np.isfinite(r) & (d > 0)]
    if len(r) < 2:
        return None
    return float(1.4826 * np.median(np.abs(r - np.median(r))))
