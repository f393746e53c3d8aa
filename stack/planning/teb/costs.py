"""TEB soft constraints as weighted hinge residuals with analytic Jacobians, vectorised over a batch of bands.

All candidate bands are concatenated into one pose sequence; each pose owns four variables
``[x, y, theta, dt]`` (``dt`` = time gap to the next pose; the last pose's is a fixed dummy), so every
residual touches a contiguous window of variables starting at ``4 k``:

- edge k -> k+1 (window 7): velocity and yaw-rate limits, non-holonomic kinematics
  ``(cos th_k + cos th_k+1) dy - (sin th_k + sin th_k+1) dx = 0``, forward drive, time optimality, shortest
  path, start / goal acceleration (with the measured start velocity);
- triple k, k+1, k+2 (window 11): linear and angular acceleration limits;
- pose k (window 3): obstacle distance of each footprint circle from the signed distance field
  (``min_obstacle_dist`` and ``inflation_dist`` hinges);
- via-point (window 2): distance of its associated pose to a point of the global plan.

Residuals that would join two different bands are masked to zero. Squared residuals sum to the TEB cost.
The edge, triple and obstacle blocks are computed in compiled loops (:mod:`stack.planning.teb.kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stack.planning.teb import kernels
from stack.planning.teb.obstacles import ObstacleField

_NONE = np.zeros((0, 0))  # no precomputed obstacle errors (plain hinge)


@dataclass
class Block:
    """Residuals sharing a window: ``r`` (R, m), ``J`` (R, m, W), window ``start`` (R,), ``band`` (R,)."""

    r: np.ndarray
    J: np.ndarray
    start: np.ndarray
    band: np.ndarray


@dataclass
class Batch:
    """The concatenated bands' structure (fixed during one outer iteration)."""

    band: np.ndarray  # (P,) band id of each pose
    n_bands: int
    free: np.ndarray  # (4P,) 1.0 for optimised variables, 0.0 for fixed
    edge_valid: np.ndarray  # (P-1,)
    triple_valid: np.ndarray  # (P-2,)
    first_edge: np.ndarray  # (P-1,)
    last_edge: np.ndarray  # (P-1,)
    v0: np.ndarray  # (P-1,) measured start speed per edge's band
    w0: np.ndarray  # (P-1,) measured start yaw rate
    via_xy: np.ndarray  # (V, 2)
    via_idx: np.ndarray  # (V,) associated pose index
    starts: np.ndarray = field(init=False)  # (P,) first variable of each pose (4 k)

    def __post_init__(self) -> None:
        self.starts = 4 * np.arange(len(self.band))


@dataclass
class Weights:
    """Square roots of the TEB weights and the limits used by the residuals."""

    vel: float
    omega: float
    acc: float
    acc_theta: float
    nh: float
    fwd: float
    time: float
    short: float
    obst: float
    infl: float
    via: float
    v_lo: float
    v_hi: float
    w_hi: float
    a_hi: float
    aw_hi: float
    min_dist: float
    infl_dist: float
    obst_exponent: float  # teb_local_planner's obstacle_cost_exponent (1: plain hinge)
    goal_acc: bool
    circle_x: np.ndarray  # (C,) footprint circle centres along x (m)
    circle_r: float
    vector: np.ndarray = field(init=False)  # the compiled kernels' weight vector

    def __post_init__(self) -> None:
        self.circle_x = np.ascontiguousarray(self.circle_x, dtype=np.float64)
        v = np.zeros(kernels.N_WEIGHTS)
        v[kernels.W_VEL], v[kernels.W_OMEGA], v[kernels.W_ACC] = self.vel, self.omega, self.acc
        v[kernels.W_ACC_THETA], v[kernels.W_NH], v[kernels.W_FWD] = self.acc_theta, self.nh, self.fwd
        v[kernels.W_TIME], v[kernels.W_SHORT], v[kernels.W_OBST] = self.time, self.short, self.obst
        v[kernels.W_INFL], v[kernels.W_V_LO], v[kernels.W_V_HI] = self.infl, self.v_lo, self.v_hi
        v[kernels.W_W_HI], v[kernels.W_A_HI], v[kernels.W_AW_HI] = self.w_hi, self.a_hi, self.aw_hi
        v[kernels.W_MIN_DIST], v[kernels.W_INFL_DIST] = self.min_dist, self.infl_dist
        v[kernels.W_GOAL_ACC] = 1.0 if self.goal_acc else 0.0
        v[kernels.W_CIRCLE_R] = self.circle_r
        self.vector = v


def _via_block(X: np.ndarray, b: Batch, w: Weights) -> Block:
    """Distance of each via-point's associated pose to the via-point (window 2)."""
    vi = b.via_idx
    r_v = w.via * (X[vi, :2] - b.via_xy)
    J_v = np.zeros((len(vi), 2, 2))
    J_v[:, 0, 0] = w.via
    J_v[:, 1, 1] = w.via
    return Block(r_v, J_v, 4 * vi, b.band[vi])


def evaluate(X: np.ndarray, b: Batch, w: Weights, field: ObstacleField) -> tuple[list[Block], np.ndarray]:
    """Residual blocks at state ``X`` (P, 4) and the cost of each band (n_bands,)."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    th = X[:, 2]
    c, s = np.cos(th), np.sin(th)
    dist = kernels.circle_distances(
        X, c, s, field.sdf, field.origin[0], field.origin[1], field.resolution, w.circle_x, w.circle_r
    )
    e_pow = slope_pow = _NONE
    if w.obst_exponent != 1.0 and w.min_dist > 0.0:
        # teb_local_planner: error = min_dist * (e / min_dist) ** exponent; shallow intrusions cost little,
        # deep ones much more.
        d = dist[0]
        q = np.where(d < w.min_dist, w.min_dist - d, 0.0) / w.min_dist
        slope_pow = w.obst_exponent * q ** (w.obst_exponent - 1.0)
        e_pow = w.min_dist * q**w.obst_exponent
    infl_on = w.infl_dist > w.min_dist and w.infl > 0.0
    r_e, J_e, r_t, J_t, r_o, J_o = kernels.residuals(
        X,
        c,
        s,
        dist,
        e_pow,
        slope_pow,
        b.first_edge,
        b.last_edge,
        b.edge_valid,
        b.triple_valid,
        b.v0,
        b.w0,
        w.vector,
        infl_on,
    )
    P = len(X)
    blocks = [Block(r_e, J_e, b.starts[: P - 1], b.band[:-1])]
    if P >= 3:
        blocks.append(Block(r_t, J_t, b.starts[: P - 2], b.band[:-2]))
    blocks.append(Block(r_o, J_o, b.starts, b.band))
    if len(b.via_idx):
        blocks.append(_via_block(X, b, w))
    return blocks, band_costs(blocks, b.n_bands)


def band_costs(blocks: list[Block], n_bands: int) -> np.ndarray:
    """Sum of squared residuals per band."""
    out = np.zeros(n_bands)
    for bl in blocks:
        kernels.add_band_costs(bl.r, bl.band, out)
    return out
