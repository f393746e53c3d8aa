"""Depth-quality metrics (the usual zero-shot protocol): oracle affine alignment, AbsRel, delta1."""

from __future__ import annotations

import numpy as np

#: Depth range of the evaluation (KITTI's usual cap); predictions are clipped to it as in that protocol.
EVAL_MIN_DEPTH = 1e-3
EVAL_MAX_DEPTH = 80.0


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
