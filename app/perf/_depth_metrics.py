"""Depth-quality metrics of ``offroad-nav perf perception`` (the usual zero-shot protocol): oracle affine
alignment, AbsRel, delta1, the 10-90 % border width of a prediction across true depth steps, and each
pixel's distance from the nearest true depth discontinuity."""

from __future__ import annotations

import numpy as np

from stack.core.distance import exact_distance_cells

#: Depth range of the evaluation (KITTI's usual cap); predictions are clipped to it as in that protocol.
EVAL_MIN_DEPTH = 1e-3
EVAL_MAX_DEPTH = 80.0
#: A true depth discontinuity: neighbouring pixels whose depths differ by more than this ratio.
DISCONTINUITY_RATIO = 1.1


def valid_depth_mask(depth: np.ndarray, *, max_depth: float = EVAL_MAX_DEPTH) -> np.ndarray:
    """Pixels with a finite ground-truth depth in (EVAL_MIN_DEPTH, max_depth]."""
    return np.isfinite(depth) & (depth > EVAL_MIN_DEPTH) & (depth <= max_depth)


def oracle_affine(disparity: np.ndarray, gt_depth: np.ndarray, valid: np.ndarray) -> tuple[float, float]:
    """Least-squares (scale, shift) of ``disparity`` against the true inverse depth over ``valid`` pixels."""
    x = disparity[valid].astype(np.float64)
    y = 1.0 / gt_depth[valid].astype(np.float64)
    A = np.stack([x, np.ones_like(x)], axis=1)
    (s, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(s), float(b)


def aligned_depth(disparity: np.ndarray, scale: float, shift: float) -> np.ndarray:
    """Depth of an aligned disparity, clipped to [EVAL_MIN_DEPTH, EVAL_MAX_DEPTH]."""
    inv = scale * disparity.astype(np.float64) + shift
    inv = np.maximum(inv, 1.0 / EVAL_MAX_DEPTH)
    return np.clip(1.0 / inv, EVAL_MIN_DEPTH, EVAL_MAX_DEPTH)


def absrel_delta1(pred: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    """AbsRel = mean |d - d*| / d* and delta1 = fraction with max(d / d*, d* / d) < 1.25, over (N,) arrays."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if len(gt) == 0:
        return float("nan"), float("nan")
    absrel = float(np.mean(np.abs(pred - gt) / gt))
    delta1 = float(np.mean(np.maximum(pred / gt, gt / pred) < 1.25))
    return absrel, delta1


def oracle_metrics(disparity: np.ndarray, gt_depth: np.ndarray) -> tuple[float, float]:
    """(AbsRel, delta1) of ``disparity`` after the oracle affine alignment over all valid pixels."""
    valid = valid_depth_mask(gt_depth) & np.isfinite(disparity)
    if valid.sum() < 2:
        return float("nan"), float("nan")
    s, b = oracle_affine(disparity, gt_depth, valid)
    return absrel_delta1(aligned_depth(disparity[valid], s, b), gt_depth[valid])


def border_width_px(
    disparity: np.ndarray, gt_depth: np.ndarray, *, half: int = 10, min_ratio: float = 1.5
) -> tuple[float, int]:
    """Median 10-90 % rise width (px) of ``disparity`` across the horizontal depth steps of ``gt_depth``.

    A step is a pixel pair (v, u | u + 1) whose true depths differ by more than ``min_ratio`` with the true
    depth flat (within 5 %) over ``half`` pixels on each side, so the row profile's rise comes from the
    prediction's blur alone; the border's slant (from the same step in the 3 rows above and below)
    converts the row's rise into the width across the border. Widths interpolate linearly between
    pixels. Returns (median width, number of steps).
    """
    d = np.asarray(gt_depth, dtype=np.float64)
    ld = np.log(np.where(np.isfinite(d) & (d > 0), d, np.nan))
    jump = np.abs(ld[:, 1:] - ld[:, :-1]) > np.log(min_ratio)
    vs, us = np.nonzero(jump)
    nrow = jump.shape[0]

    w = d.shape[1]
    widths = []
    for v, u in zip(vs, us, strict=True):
        if u - half + 1 < 0 or u + 1 + half > w:
            continue
        left, right = ld[v, u - half + 1 : u + 1], ld[v, u + 1 : u + 1 + half]
        if not (np.all(np.isfinite(left)) and np.all(np.isfinite(right))):
            continue
        if np.ptp(left) > 0.05 or np.ptp(right) > 0.05 or v < 3 or v + 3 >= nrow:
            continue
        # the border's slant from the same step in the 3 rows above and below (within 4 columns)
        cols = []
        for dv in range(-3, 4):
            near = np.flatnonzero(jump[v + dv, max(u - 4, 0) : u + 5])
            if len(near) == 0:
                break
            cols.append(max(u - 4, 0) + near[np.argmin(np.abs(max(u - 4, 0) + near - u))])
        if len(cols) < 7:
            continue
        slant = np.polyfit(np.arange(-3, 4), np.asarray(cols, float), 1)[0]  # columns per row
        prof = np.asarray(disparity[v, u - half + 1 : u + 1 + half], dtype=np.float64)
        lo, hi = prof[:3].mean(), prof[-3:].mean()
        if not np.isfinite(lo + hi) or abs(hi - lo) < 1e-9:
            continue
        x = (prof - lo) / (hi - lo)
        if not np.all(np.diff(x) > -0.02):  # not monotone: another structure nearby
            continue
        mono = np.maximum.accumulate(x)
        rise = np.interp(0.9, mono, np.arange(len(x))) - np.interp(0.1, mono, np.arange(len(x)))
        widths.append(rise / np.sqrt(1.0 + slant * slant))  # across the border, not along the row
    if not widths:
        return float("nan"), 0
    return float(np.median(widths)), len(widths)


def discontinuity_distance_px(gt_depth: np.ndarray, *, min_ratio: float = 1.1) -> np.ndarray:
    """Euclidean distance (H, W) float32 in pixels from each pixel to the nearest true depth discontinuity.

    A discontinuity pixel has a 4-neighbour whose true depth differs by more than ``min_ratio``, or one
    side with depth and the other without (sky, no return). A smooth surface seen at a grazing angle
    (terrain at 20 m changes by a few % a row) is no discontinuity. No discontinuity at all: every
    distance is inf.
    """
    d = np.asarray(gt_depth, dtype=np.float64)
    has = np.isfinite(d) & (d > 0)
    ld = np.log(np.where(has, d, 1.0))
    edge = np.zeros(d.shape, bool)
    thr = np.log(min_ratio)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        jump = (has[tuple(a)] != has[tuple(b)]) | (
            has[tuple(a)] & has[tuple(b)] & (np.abs(ld[tuple(a)] - ld[tuple(b)]) > thr)
        )
        edge[tuple(a)] |= jump
        edge[tuple(b)] |= jump
    if not edge.any():
        return np.full(d.shape, np.inf, np.float32)
    return exact_distance_cells(~edge).astype(np.float32)
