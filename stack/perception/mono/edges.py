"""Edge mask of a disparity map: pixels near depth discontinuities, where a depth network blurs the
border between an object and its background and back-projection puts phantom points in free space."""

from __future__ import annotations

from typing import Literal

import cv2
import numba
import numpy as np


def _scale(d, lo, k, out):  # pragma: no cover - compiled
    """out = uint8(clip((d - lo) * k, 0, 255)) in double, non-finite pixels taken as ``lo`` (0)."""
    for i in range(d.shape[0]):
        for j in range(d.shape[1]):
            v = np.float64(d[i, j])
            x = (v - lo) * k if np.isfinite(v) else 0.0
            out[i, j] = np.uint8(min(max(x, 0.0), 255.0))


_scale = numba.njit(cache=True, nogil=True)(_scale)


def _to_u8(disparity: np.ndarray) -> np.ndarray:
    """Disparity -> uint8 over its robust range (1st-99.9th percentile of the finite values)."""
    d = np.asarray(disparity, dtype=np.float32)
    finite = np.isfinite(d)
    if not finite.any():
        return np.zeros(d.shape, np.uint8)
    sub = d[::2, ::2][finite[::2, ::2]]
    lo, hi = np.percentile(sub if len(sub) else d[finite], [1.0, 99.9])
    if hi <= lo:
        return np.zeros(d.shape, np.uint8)
    out = np.empty(d.shape, np.uint8)
    _scale(d, float(lo), 255.0 / (hi - lo), out)
    return out


def _log(disparity: np.ndarray) -> np.ndarray:
    """log of the disparity, floored at a small positive value (sky / non-positive disparities); NaN where
    the disparity is not finite."""
    d = np.asarray(disparity, dtype=np.float32)
    finite = np.isfinite(d)
    sub = d[::4, ::4]
    pos = sub[np.isfinite(sub) & (sub > 0)]
    if len(pos) == 0:
        pos = d[finite & (d > 0)]
    if len(pos) == 0:
        return np.where(finite, 0.0, np.nan).astype(np.float32)
    floor = max(float(np.percentile(pos, 1.0)), 1e-6)
    out = np.maximum(d, floor)
    np.log(out, out=out)
    if not finite.all():
        out[~finite] = np.nan
    return out


def edge_mask(
    disparity: np.ndarray,
    *,
    detector: Literal["sobel", "canny"] = "sobel",
    dilation_px: int = 5,
    log_disparity: bool = True,
    threshold_scale: float = 1.0,
    far_side_px: int = 0,
) -> np.ndarray:
    """Boolean (H, W) mask of depth-discontinuity pixels of ``disparity`` (H, W).

    ``sobel`` (the paper's choice): Sobel gradient magnitude of the 5x5-Gaussian-smoothed disparity (scaled
    to 8 bits by its 99.5th percentile), binarised by Otsu's threshold. ``canny``: Canny with thresholds
    0.66 / 1.33 x the median of the 8-bit disparity (the released code's setting). The edges are
    then dilated by a disc of radius ``dilation_px`` pixels. ``threshold_scale`` multiplies Otsu's
    threshold (Sobel only).

    ``far_side_px`` > 0 dilates by that much more, but only on the far (lower-disparity) side of an edge
    (pixels below the local mid-level of the image): there the blur pulls background pixels towards the
    object, into the free space in front of the background, whereas the near side holds the object's own
    points (obstacle points worth keeping).

    ``log_disparity`` (default) runs the detector on log(disparity), a relative gradient: the disparity of a
    flat ground plane rises linearly towards the bottom of the image, so near the robot its smooth ramp is
    as steep as a far object's border and plain disparity gradients mark the whole foreground as edges.
    """
    img = _to_u8(_log(disparity) if log_disparity else disparity)
    if detector == "sobel":
        blurred = cv2.GaussianBlur(img.astype(np.float32), (5, 5), 0)
        gx = cv2.Sobel(blurred, cv2.CV_32F, 1, 0, ksize=3)
        gy = cv2.Sobel(blurred, cv2.CV_32F, 0, 1, ksize=3)
        mag = cv2.magnitude(gx, gy)
        # scale by a high percentile, not the max: one very strong edge (an object against the sky) would
        # otherwise squash every other gradient into the lowest bins and drag Otsu's threshold to ~0
        top = float(np.percentile(mag[::4, ::4], 99.5))
        if top <= 0.0:
            return np.zeros(img.shape, bool)
        mag *= 255.0 / top
        mag8 = np.clip(mag, 0, 255, out=mag).astype(np.uint8)
        otsu, _ = cv2.threshold(mag8[::2, ::2], 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        edges = np.where(mag8 > otsu * threshold_scale, np.uint8(255), np.uint8(0))
    elif detector == "canny":
        med = float(np.median(img))
        lo = max(int(img.min()), int(0.66 * med))
        hi = min(int(img.max()), int(1.33 * med))
        edges = cv2.Canny(img, lo, max(hi, lo + 1))
    else:
        raise ValueError(f"unknown edge detector {detector!r}: use 'sobel' or 'canny'")
    band = edges
    if dilation_px > 0:
        k = 2 * int(dilation_px) + 1
        edges = cv2.dilate(edges, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    if far_side_px > 0:
        # widen the mask only on the far (lower-disparity) side: there the blur pulls background pixels
        # towards the object, into the free space in front of the background
        r = int(dilation_px) + int(far_side_px)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        # local mid-level over twice the radius, so every pixel the wide band reaches sees across the step
        # (a square window: separable, so cheap on the 8-bit image)
        big = cv2.getStructuringElement(cv2.MORPH_RECT, (4 * r + 1, 4 * r + 1))
        twice_mid = cv2.dilate(img, big).astype(np.int16) + cv2.erode(img, big)
        far = 2 * img.astype(np.int16) < twice_mid
        return (edges > 0) | ((cv2.dilate(band, kernel) > 0) & far)
    return edges > 0
