"""A smooth local correction of the rescaled depth from the sparse points' residuals (beyond the paper).

One (scale, shift) per frame leaves the network's low-frequency error: whole regions (a tree line, a
slope) sit a few to 30 % too near or too far, and the back-projected points of an obstacle land in free
space in front of it or behind it. The sparse metric points measure that error where they are: after the
affine fit, each point's residual ``r_i = log(inv_ref_i / (scale * disparity_i + shift))``. The gain field
is their Gaussian-kernel (Nadaraya-Watson) regression with a prior of ``prior_weight`` points at zero,

    g(p) = sum_i w_i(p) r_i / (prior_weight + sum_i w_i(p)),    w_i(p) = exp(-|p - p_i|^2 / (2 sigma^2)),

so the correction fades to none where no point is near, and the rescaled inverse depth becomes
``(scale * disparity + shift) * exp(g)``. Residuals beyond ``max_abs_log`` are not used, and one pass
drops the points whose residual departs from the field of the others (leave-one-out) by more than
``outlier_log`` (a point on a blurred border, a SLAM point on a moving object). The field is evaluated on
a coarse node grid (separable kernel) and upsampled bilinearly.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class GainField:
    """Log-gain on a coarse node grid (gh, gw) spanning an (h, w) image; ``n_points`` residuals used."""

    log_gain: np.ndarray
    shape: tuple[int, int]
    n_points: int

    def full(self) -> np.ndarray:
        """Multiplicative gain (h, w) float32 on the inverse depth, bilinear between the nodes."""
        h, w = self.shape
        return cv2.resize(np.exp(self.log_gain).astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)


def _node_coords(n_nodes: int, size: int) -> np.ndarray:
    """Pixel coordinates of ``n_nodes`` nodes across ``size`` pixels, as cv2.resize maps them."""
    return (np.arange(n_nodes) + 0.5) * size / n_nodes - 0.5


def _gauss(d2: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian kernel weights of squared pixel distances ``d2``."""
    return np.exp(-d2 / (2.0 * sigma * sigma))


def fit_gain_field(
    uv: np.ndarray,
    residual: np.ndarray,
    shape: tuple[int, int],
    *,
    sigma_px: float,
    prior_weight: float,
    max_abs_log: float = 0.5,
    outlier_log: float = 0.15,
    node_px: float = 16.0,
) -> GainField | None:
    """The gain field of log residuals ``residual`` (N,) at pixels ``uv`` (N, 2) for an image ``shape``
    (h, w); None when no finite residual within ``max_abs_log`` remains."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(residual, dtype=np.float64).reshape(-1)
    ok = np.isfinite(r) & np.all(np.isfinite(uv), axis=1) & (np.abs(r) < max_abs_log)
    uv, r = uv[ok], r[ok]
    if len(r) == 0:
        return None
    if len(r) > 1:
        w = _gauss(((uv[:, None, :] - uv[None, :, :]) ** 2).sum(axis=2), sigma_px)
        np.fill_diagonal(w, 0.0)
        loo = (w @ r) / (prior_weight + w.sum(axis=1))
        keep = np.abs(r - loo) < outlier_log
        uv, r = uv[keep], r[keep]
        if len(r) == 0:
            return None
    h, w_img = shape
    gh = max(2, round(h / node_px))
    gw = max(2, round(w_img / node_px))
    # the kernel is separable: weights (gh, N) along v times (gw, N) along u
    wy = _gauss((_node_coords(gh, h)[:, None] - uv[None, :, 1]) ** 2, sigma_px)
    wx = _gauss((_node_coords(gw, w_img)[:, None] - uv[None, :, 0]) ** 2, sigma_px)
    g = ((wy * r) @ wx.T) / (prior_weight + wy @ wx.T)
    return GainField(log_gain=g.astype(np.float32), shape=(h, w_img), n_points=len(r))
