"""The paper's navigation metrics: success rate, SPL (as the paper writes it, and the standard one) and DR.

Definitions (the paper's Table I):

- success S_i: the final position lies within ``success_radius`` (2 m) of the goal;
- SPL (paper) = (1/N) sum_i S_i * l*_i / l^_i, with l* the reference length and l^ the driven length. There
  is no ``max``: a run shorter than the reference scores above 1 for that run;
- SPL (standard, Anderson et al. 2018) = (1/N) sum_i S_i * l*_i / max(l^_i, l*_i), always in [0, 1];
- DR (distance ratio) = 1 for a success, else the largest reference progress l*_j / l* over the robot's
  positions within ``delta`` (2 m) of the reference, j being the reference point nearest the position.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from stack.core import polyline_length


def is_success(final_xy: Sequence[float], goal_xy: Sequence[float], radius: float = 2.0) -> bool:
    """Whether the final position lies within ``radius`` metres of the goal (the paper's criterion)."""
    return bool(np.hypot(final_xy[0] - goal_xy[0], final_xy[1] - goal_xy[1]) <= radius)


def spl_term(success: bool, reference_length: float, path_length: float, *, clip: bool = False) -> float:
    """One run's SPL term: S * l* / l^ (paper) or S * l* / max(l^, l*) (``clip``, the standard SPL).

    A success with a zero driven length (start inside the goal radius) counts 1.
    """
    if not success:
        return 0.0
    denom = max(path_length, reference_length) if clip else path_length
    return 1.0 if denom <= 0.0 else float(reference_length / denom)


def project_onto(reference: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``positions`` (N, 2): the distance to the nearest point of the ``reference`` polyline
    (M, 2) and the arc length (m) of that point along the reference. Returns ((N,), (N,))."""
    ref = np.asarray(reference, dtype=float).reshape(-1, 2)
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    if len(ref) == 1:
        return np.linalg.norm(pos - ref[0], axis=1), np.zeros(len(pos))
    a, seg = ref[:-1], np.diff(ref, axis=0)  # (S, 2)
    seg_len2 = (seg**2).sum(axis=1)
    cum = np.concatenate([[0.0], np.cumsum(np.sqrt(seg_len2))])[:-1]
    rel = pos[:, None, :] - a[None]  # (N, S, 2)
    s = np.clip((rel * seg[None]).sum(axis=2) / np.maximum(seg_len2, 1e-18)[None], 0.0, 1.0)
    d = np.linalg.norm(rel - s[..., None] * seg[None], axis=2)  # (N, S)
    k = np.argmin(d, axis=1)
    rows = np.arange(len(pos))
    return d[rows, k], cum[k] + s[rows, k] * np.sqrt(seg_len2[k])


def reference_progress(reference: np.ndarray, positions: np.ndarray, *, delta: float = 2.0) -> float:
    """Largest reference progress l*_j / l* over the robot ``positions`` (N, 2) that lie within ``delta``
    of the ``reference`` (M, 2), j being the reference point nearest the position; 0 when the robot never
    came that close. The reference is taken continuously (its segments, not only its vertices)."""
    ref = np.asarray(reference, dtype=float).reshape(-1, 2)
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    total = polyline_length(ref)
    if total <= 0.0 or len(pos) == 0:
        return 0.0
    dist, along = project_onto(ref, pos)
    near = dist <= delta
    return float(min(along[near].max() / total, 1.0)) if near.any() else 0.0


def distance_ratio(
    success: bool, reference: np.ndarray, positions: np.ndarray, *, delta: float = 2.0
) -> float:
    """One run's DR: 1 for a success, else :func:`reference_progress`."""
    return 1.0 if success else reference_progress(reference, positions, delta=delta)


@dataclass(frozen=True)
class CellMetrics:
    """SR, SPL (paper and standard) and DR over ``n`` runs of one (configuration, world, goal) cell."""

    n: int
    sr: float
    spl: float
    spl_standard: float
    dr: float

    def as_dict(self) -> dict[str, float | int]:
        return {"n": self.n, "sr": self.sr, "spl": self.spl, "spl_standard": self.spl_standard, "dr": self.dr}


@dataclass(frozen=True)
class RunScore:
    """What one run contributes: success, driven length, reference length and its DR."""

    success: bool
    path_length: float
    reference_length: float
    dr: float


def aggregate(runs: Iterable[RunScore]) -> CellMetrics:
    """Average the runs of one cell (all metrics NaN for no runs)."""
    runs = list(runs)
    if not runs:
        nan = float("nan")
        return CellMetrics(0, nan, nan, nan, nan)
    n = len(runs)
    return CellMetrics(
        n=n,
        sr=sum(r.success for r in runs) / n,
        spl=sum(spl_term(r.success, r.reference_length, r.path_length) for r in runs) / n,
        spl_standard=sum(spl_term(r.success, r.reference_length, r.path_length, clip=True) for r in runs) / n,
        dr=sum(r.dr for r in runs) / n,
    )


def mean_metrics(cells: Iterable[CellMetrics]) -> CellMetrics:
    """Unweighted mean over cells (the paper's "average over worlds"); NaN cells are skipped."""
    cells = [c for c in cells if c.n > 0]
    if not cells:
        nan = float("nan")
        return CellMetrics(0, nan, nan, nan, nan)
    k = len(cells)
    return CellMetrics(
        n=sum(c.n for c in cells),
        sr=sum(c.sr for c in cells) / k,
        spl=sum(c.spl for c in cells) / k,
        spl_standard=sum(c.spl_standard for c in cells) / k,
        dr=sum(c.dr for c in cells) / k,
    )
