"""Levenberg–Marquardt over a batch of bands: outer iterations (resize, reassociate via-points, obstacle
weight x ``weight_adapt_factor``) x inner iterations. The normal equations are banded (bandwidth 10 in the
``[x, y, theta, dt]``-per-pose ordering) and solved with LAPACK's banded Cholesky (``pbsv``); bands stay
independent, each with its own damping and its own accept / reject decision.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.linalg import LinAlgError, get_lapack_funcs

from stack.core.robot import RobotModel
from stack.planning.teb import kernels
from stack.planning.teb.band import Band, resize_band
from stack.planning.teb.config import TEBConfig
from stack.planning.teb.costs import Batch, Block, Weights, evaluate
from stack.planning.teb.obstacles import ObstacleField

_U = kernels.U  # upper bandwidth of the Hessian
(_PBSV,) = get_lapack_funcs(("pbsv",), (np.zeros((1, 1)), np.zeros(1)))


def footprint_circles(cfg: TEBConfig, robot: RobotModel) -> tuple[np.ndarray, float]:
    """Centres (C,) along x and common radius (m) of circles covering the robot's footprint rectangle
    (+-half_length x +-half_width)."""
    n = cfg.footprint_circles
    L, H = robot.half_length, robot.half_width
    half_seg = L / n
    xs = -L + half_seg * (2 * np.arange(n) + 1)
    return xs, math.hypot(half_seg, H)


def make_weights(cfg: TEBConfig, obstacle_scale: float, robot: RobotModel) -> Weights:
    """Square-rooted weights (residuals are squared) and the limits, with margins ``penalty_epsilon``."""
    eps = cfg.penalty_epsilon
    xs, r = footprint_circles(cfg, robot)
    sq = math.sqrt
    return Weights(
        vel=sq(cfg.weight_max_vel_x),
        omega=sq(cfg.weight_max_vel_theta),
        acc=sq(cfg.weight_acc_lim_x),
        acc_theta=sq(cfg.weight_acc_lim_theta),
        nh=sq(cfg.weight_kinematics_nh),
        fwd=sq(cfg.weight_kinematics_forward_drive),
        time=sq(cfg.weight_optimaltime),
        short=sq(cfg.weight_shortest_path),
        obst=sq(cfg.weight_obstacle * obstacle_scale),
        infl=sq(cfg.weight_inflation),
        via=sq(cfg.weight_viapoint),
        v_lo=min(-cfg.max_vel_x_backwards + eps, 0.0),
        v_hi=max(cfg.max_vel_x - eps, 0.5 * cfg.max_vel_x),
        w_hi=max(cfg.max_vel_theta - eps, 0.5 * cfg.max_vel_theta),
        a_hi=max(cfg.acc_lim_x - eps, 0.5 * cfg.acc_lim_x),
        aw_hi=max(cfg.acc_lim_theta - eps, 0.5 * cfg.acc_lim_theta),
        min_dist=cfg.min_obstacle_dist,
        infl_dist=cfg.inflation_dist,
        obst_exponent=cfg.obstacle_cost_exponent,
        goal_acc=not cfg.free_goal_vel,
        circle_x=xs,
        circle_r=r,
    )


def pack(bands: list[Band], v0: float, w0: float, via: np.ndarray, dt_ref: float) -> tuple[np.ndarray, Batch]:
    """Concatenate bands into a state (P, 4) and their structure; via-points go to each band's closest
    interior pose."""
    X = np.concatenate([np.column_stack([b.poses, np.append(b.dts, dt_ref)]) for b in bands])
    sizes = np.array([b.n for b in bands])
    band = np.repeat(np.arange(len(bands)), sizes)
    P = len(X)
    ends = np.cumsum(sizes) - 1
    starts = ends - sizes + 1
    free = np.ones((P, 4))
    free[starts, :3] = 0.0
    free[ends, :] = 0.0
    edge_valid = (band[1:] == band[:-1]).astype(float)
    triple_valid = (band[2:] == band[:-2]).astype(float)
    first_edge = np.zeros(P - 1)
    first_edge[starts] = 1.0
    last_edge = np.zeros(P - 1)
    last_edge[ends[ends > 0] - 1] = 1.0
    last_edge *= edge_valid
    via_idx, via_xy = [], []
    if len(via):
        for s, e in zip(starts, ends, strict=True):
            if e - s < 2:
                continue
            inner = X[s + 1 : e, :2]
            d2 = ((via[:, None, :] - inner[None, :, :]) ** 2).sum(axis=2)
            via_idx.append(s + 1 + np.argmin(d2, axis=1))
            via_xy.append(via)
    batch = Batch(
        band=band,
        n_bands=len(bands),
        free=free.ravel(),
        edge_valid=edge_valid,
        triple_valid=triple_valid,
        first_edge=first_edge,
        last_edge=last_edge,
        v0=np.full(P - 1, v0),
        w0=np.full(P - 1, w0),
        via_xy=np.concatenate(via_xy) if via_xy else np.zeros((0, 2)),
        via_idx=np.concatenate(via_idx).astype(np.intp) if via_idx else np.zeros(0, dtype=np.intp),
    )
    return X, batch


def unpack(X: np.ndarray, batch: Batch, bands: list[Band]) -> None:
    """Write the state back into the bands (in place)."""
    k = 0
    for b in bands:
        n = b.n
        b.poses = X[k : k + n, :3].copy()
        b.dts = X[k : k + n - 1, 3].copy()
        k += n


def _assemble(blocks: list[Block], free: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """Upper banded J^T J (U+1, N) and J^T r (N,) with the fixed variables' columns removed."""
    ab = np.zeros((_U + 1) * N)
    g = np.zeros(N)
    for bl in blocks:
        kernels.accumulate(bl.J, bl.r, bl.start, free, N, ab, g)
    return ab.reshape(_U + 1, N), g


def _solve(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``scipy.linalg.solveh_banded(ab, rhs)`` (upper form) through its LAPACK routine directly: the same
    factorisation without the wrapper's per-call validation."""
    _, x, info = _PBSV(ab, rhs, lower=0, overwrite_ab=1, overwrite_b=1)
    if info > 0:
        raise LinAlgError(f"{info}th leading minor not positive definite")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal pbsv")
    return x


def _mix(new: list[Block], old: list[Block], accept: np.ndarray) -> list[Block]:
    out = []
    for bn, bo in zip(new, old, strict=True):
        m = accept[bn.band]
        out.append(
            Block(np.where(m[:, None], bn.r, bo.r), np.where(m[:, None, None], bn.J, bo.J), bn.start, bn.band)
        )
    return out


def optimize(
    bands: list[Band],
    cfg: TEBConfig,
    field: ObstacleField,
    *,
    v0: float,
    w0: float,
    via: np.ndarray,
    robot: RobotModel,
    deadline: float | None = None,
) -> tuple[np.ndarray, int]:
    """Optimise ``bands`` in place for ``robot``'s footprint. Returns (cost per band at the final weights,
    outer loops completed)."""
    costs = np.full(len(bands), math.inf)
    done = 0
    for outer in range(cfg.no_outer_iterations):
        if deadline is not None and time.perf_counter() > deadline and done > 0:
            break
        for b in bands:
            resize_band(b, cfg.dt_ref, cfg.dt_hysteresis, cfg.min_samples, cfg.max_samples)
        X, batch = pack(bands, v0, w0, via, cfg.dt_ref)
        w = make_weights(cfg, cfg.weight_adapt_factor**outer, robot)
        N = X.size
        band_var = np.repeat(batch.band, 4)
        free = batch.free
        fixed = 1.0 - free
        lam = np.full(len(bands), 1e-2)
        blocks, costs = evaluate(X, batch, w, field)
        for _ in range(cfg.no_inner_iterations):
            ab, g = _assemble(blocks, free, N)
            diag = ab[_U].copy()
            ab[_U] = diag + lam[band_var] * (diag + 1e-6) + fixed
            try:
                step = _solve(ab, -g)
            except (LinAlgError, ValueError):
                lam *= 10.0
                continue
            Xt = X + step.reshape(X.shape)
            Xt[:, 2] = (Xt[:, 2] + np.pi) % (2.0 * np.pi) - np.pi
            Xt[:, 3] = np.minimum(np.maximum(Xt[:, 3], 0.01), 10.0)  # np.clip's values, without its wrapper
            blocks_t, costs_t = evaluate(Xt, batch, w, field)
            accept = costs_t < costs
            lam = np.minimum(np.maximum(np.where(accept, lam / 3.0, lam * 4.0), 1e-7), 1e7)
            if accept.all():
                X, blocks, costs = Xt, blocks_t, costs_t
            elif accept.any():
                X = np.where(accept[batch.band][:, None], Xt, X)
                blocks = _mix(blocks_t, blocks, accept)
                costs = np.where(accept, costs_t, costs)
            if deadline is not None and time.perf_counter() > deadline:
                break
        unpack(X, batch, bands)
        done += 1
    return costs, done
