"""Per-cell Gaussian fusion of obstacle heights (``mapping.elevation.fusion: gaussian``).

In the spirit of probabilistic robot-centric elevation mapping (Fankhauser et al. 2014, 2018): each cell
holds a height estimate ``mu`` with a variance ``var``. One scan is first reduced per cell to its highest
point (never an average of ground and rock points in one cell), then fused with the stored estimate by a
one-dimensional Kalman update, which is the product of the two Gaussians:

    mu' = (r mu + var z) / (var + r),    var' = var r / (var + r).

An observation ``z`` farther than ``bound`` from the estimate in Mahalanobis distance,
``|z - mu| / sqrt(var + r) > bound``, replaces it instead (``mu' = z``, ``var' = r``): the cell's content
changed (a moved or removed obstacle), it is not noise about the same surface.

A point whose horizontal position is uncertain along its ray (a far camera point) spreads its evidence over
the cells its range interval crosses, each weighted by the Gaussian mass ``m`` of the point's position that
falls in the cell (:func:`spread_along_rays`). Such a share is an observation of height ``h`` that holds with
probability ``m``; otherwise the cell shows what lies there instead, typically ground, an error of ``h``.
Its variance is that mixture's, ``var + (1 - m) h^2``, divided by the share ``m`` (evidence weight)
(:func:`share_variance`): a point fully in one cell keeps its own variance, a thin share hardly counts.
A point surer than half a cell is not spread (the cell's extent is the larger error, and a share of a
solid obstacle that crosses to the next cell finds the same obstacle there, not ground). Of the shares
that reach a cell in one scan, the one whose height is surely highest (height minus
``confidence_k`` sigmas) is its observation: the highest-point rule, for uncertain points.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr


def kalman_fuse(
    mu: np.ndarray, var: np.ndarray, z: np.ndarray, r: np.ndarray, *, bound: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fuse observations ``z`` (N,) with variances ``r`` (N,) into estimates ``mu`` / ``var`` (N,) (NaN
    ``mu``: unknown, the observation initialises it). Returns (mu', var', replaced (N,) bool): replaced =
    the observation lay beyond ``bound`` Mahalanobis distance and replaced the estimate (module docstring);
    unknown cells are initialised, not counted as replaced."""
    mu = np.asarray(mu, dtype=np.float64)
    var = np.asarray(var, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    known = np.isfinite(mu) & np.isfinite(var)
    mu_k = np.where(known, mu, 0.0)
    var_k = np.where(known, var, 1.0)
    total = var_k + r
    replaced = known & (np.abs(z - mu_k) > bound * np.sqrt(total))
    fused_mu = (r * mu_k + var_k * z) / total
    fused_var = var_k * r / total
    take = ~known | replaced
    return np.where(take, z, fused_mu), np.where(take, r, fused_var), replaced


def highest_per_cell(cell: np.ndarray, height: np.ndarray, n_cells: int) -> tuple[np.ndarray, np.ndarray]:
    """For samples in flat cells ``cell`` (N,) int with heights ``height`` (N,): (cells (M,), index (M,)),
    the occupied cells in increasing order and the index of each one's highest sample (ties: the last)."""
    hmax = np.full(n_cells, -np.inf, dtype=np.float64)
    h = np.asarray(height, dtype=np.float64)
    np.maximum.at(hmax, cell, h)
    top = np.flatnonzero(h == hmax[cell])
    best = np.full(n_cells, -1, dtype=np.int64)
    best[cell[top]] = top
    cells = np.flatnonzero(best >= 0)
    return cells, best[cells]


def spread_along_rays(
    xy: np.ndarray,
    sigma: np.ndarray,
    ray_xy: np.ndarray,
    *,
    n_sigmas: float,
    step: float,
    min_sigma: float = 0.0,
    max_samples: int = 64,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample each point's horizontal position along its ray: point ``xy`` (N, 2) with sigma ``sigma`` (N,)
    along the unit direction ``ray_xy`` (N, 2) covers ``[-n_sigmas, n_sigmas]`` sigmas in samples at most
    ``step`` apart (at most ``max_samples`` per point); each sample carries the Gaussian mass of its
    interval. A point whose interval is shorter than ``step``, or whose sigma is below ``min_sigma``, is one
    sample of mass 1 at the point.

    Returns (sample_xy (S, 2) float64, source (S,) int64 point index, mass (S,) float64), samples of a
    point consecutive and ordered along the ray."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(sigma, dtype=np.float64).reshape(-1)
    ray = np.asarray(ray_xy, dtype=np.float64).reshape(-1, 2)
    width = 2.0 * n_sigmas * s
    spread = (width >= step) & (s >= min_sigma)
    k = np.ones(len(xy), dtype=np.int64)
    k[spread] = np.minimum(np.ceil(width[spread] / step).astype(np.int64) + 1, max_samples)
    src = np.repeat(np.arange(len(xy)), k)
    out = xy[src]
    mass = np.ones(len(src))
    many = np.flatnonzero(k[src] > 1)  # samples of spread points
    if len(many):
        sp = src[many]
        start = np.cumsum(k) - k
        pos = many - start[sp]  # index of the sample within its point
        spacing = width[sp] / (k[sp] - 1)
        z = (pos * spacing) / s[sp] - n_sigmas  # sample centre in sigmas from the point
        half = 0.5 * spacing / s[sp]
        mass[many] = ndtr(z + half) - ndtr(z - half)
        out[many] += (z * s[sp])[:, None] * ray[sp]
    return out, src, mass


def merge_runs(source: np.ndarray, cell: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sum the masses of consecutive samples of one point in one cell (a ray crosses a cell in one run).
    Returns (source (R,), cell (R,), mass (R,)), one row per (point, cell) run."""
    if len(source) == 0:
        return source, cell, mass
    new = np.ones(len(source), dtype=bool)
    new[1:] = (source[1:] != source[:-1]) | (cell[1:] != cell[:-1])
    starts = np.flatnonzero(new)
    return source[starts], cell[starts], np.add.reduceat(mass, starts)


def share_variance(height_var: np.ndarray, height: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Variance of a point's share ``mass`` (0, 1] of its evidence in a cell: ``(var + (1 - m) h^2) / m``
    with the height above the cloth ``h`` clipped at 0 (module docstring)."""
    h = np.maximum(np.asarray(height, dtype=np.float64), 0.0)
    m = np.clip(np.asarray(mass, dtype=np.float64), 1e-6, 1.0)
    return (np.asarray(height_var, dtype=np.float64) + (1.0 - m) * h * h) / m


def confident_heights(
    mu: np.ndarray, var: np.ndarray, *, k: float, max_sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """What the costmaps see of a fused layer: (heights, uncertain). ``heights`` = ``mu - k sigma`` (a cell
    reaches a threshold only when it is that sure to), NaN (unknown) where never observed or where
    ``sigma > max_sigma``; ``uncertain``: the observed cells made unknown by that test. Same shape and
    float dtype as ``mu``."""
    mu = np.asarray(mu)
    with np.errstate(invalid="ignore"):
        sigma = np.sqrt(np.asarray(var, dtype=mu.dtype))
        uncertain = np.isfinite(mu) & ~(sigma <= max_sigma)
        heights = mu - mu.dtype.type(k) * sigma
    heights[uncertain] = np.nan
    return heights, uncertain
