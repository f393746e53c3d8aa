"""Edge mask of a disparity map: pixels near depth discontinuities, where a depth network blurs the
border between an object and its background and back-projection puts phantom points in free space."""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np


def _to_u8(disparity: np.ndarray) -> np.ndarray:
    """Disparity -> uint8 over its robust range (1st-99.9th percentile of the finite values)."""
    d = np.asarray(disparity, dtype=np.float32)
    finite = np.isfinite(d)
    if not finite.any():
        return np.zeros(d.shape, np.uint8)
    lo, hi = np.percentile(d[finite], [1.0, 99.9])
    if hi <= lo:
        return np.zeros(d.shape, np.uint8)
    d = np.where(finite, d, lo)
    return np.clip((d - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)


def edge_mask(
    disparity: np.ndarray,
    *,
    detector: Literal["sobel", "canny"] = "sobel",
    dilation_px: int = 5,
) -> np.ndarray:
    """Boolean (H, W) mask of depth-discontinuity pixels of ``disparity`` (H, W).

    ``sobel`` (the paper's choice): Sobel gradient magnitude of the 5x5-Gaussian-smoothed disparity, binarised
    by Otsu's threshold. ``canny``: Canny with thresholds 0.66 / 1.33 x the median of the 8-bit disparity (the
    released code's setting). The edges are then dilated by a disc of radius ``dilation_px`` pixels.
    """
    img = _to_u8(disparity)
    if detector == "sobel":
        blurred = cv2.GaussianBlur(img.astype(np.float32), (5, 5), 0)
        gx = cv2.Sobel(blurred, cv2.CV_32F, 1, 0, ksize=3)
        gy = cv2.Sobel(blurred, cv2.CV_32F, 0, 1, ksize=3)
        mag = cv2.magnitude(gx, gy)
        top = float(mag.max())
        if top <= 0.0:
            return np.zeros(img.shape, bool)
        mag8 = np.clip(mag * (255.0 / top), 0, 255).astype(np.uint8)
        _, edges = cv2.threshold(mag8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    elif detector == "canny":
        med = float(np.median(img))
        lo = max(int(img.min()), int(0.66 * med))
        hi = min(int(img.max()), int(1.33 * med))
        edges = cv2.Canny(img, lo, max(hi, lo + 1))
    else:
        raise ValueError(f"unknown edge detector {detector!r}: use 'sobel' or 'canny'")
    if dilation_px > 0:
        k = 2 * int(dilation_px) + 1
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        edges = cv2.dilate(edges, kernel)
    return edges > 0
