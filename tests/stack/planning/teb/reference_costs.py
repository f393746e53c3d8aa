"""The TEB costs' vectorised numpy formulation, for the tests: the compiled kernels of
:mod:`stack.planning.teb.kernels` must reproduce its residuals, Jacobians, band costs and normal equations to
the bit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.planning.teb.costs import Batch, Block, Weights
from stack.planning.teb.obstacles import ObstacleField

_U = 10
_PAIRS = {W: np.triu_indices(W) for W in (2, 3, 7, 11)}


def _hinge(x: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Penalty outside [lo, hi] and its slope (-1, 0 or +1)."""
    over = x > hi
    under = x < lo
    e = np.where(over, x - hi, np.where(under, lo - x, 0.0))
    return e, over.astype(float) - under.astype(float)


@dataclass
class _Edges:
    """Per-edge quantities of the concatenated bands (E = P - 1 edges): displacement, length, heading
    cosines / sines at both ends, time gap, signed speed, yaw rate and the Jacobians of speed and yaw rate
    over the edge's 7-variable window."""

    dx: np.ndarray
    dy: np.ndarray
    dist: np.ndarray
    c0: np.ndarray
    s0: np.ndarray
    c1: np.ndarray
    s1: np.ndarray
    dt: np.ndarray
    proj: np.ndarray
    inv_dt: np.ndarray
    v: np.ndarray
    om: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    zero: np.ndarray
    Jv: np.ndarray  # (E, 7)
    Jw: np.ndarray  # (E, 7)


def _edges(X: np.ndarray) -> _Edges:
    """The edge quantities of state ``X`` (P, 4)."""
    x, y, th, dt_all = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    E = len(X) - 1
    dx, dy = x[1:] - x[:-1], y[1:] - y[:-1]
    dist = np.sqrt(dx * dx + dy * dy + 1e-12)
    c, s = np.cos(th), np.sin(th)
    c0, s0, c1, s1 = c[:-1], s[:-1], c[1:], s[1:]
    dth = (th[1:] - th[:-1] + np.pi) % (2.0 * np.pi) - np.pi
    dt = dt_all[:-1]
    proj = dx * c0 + dy * s0
    sgn = np.where(proj >= 0.0, 1.0, -1.0)
    inv_dt = 1.0 / dt
    v = sgn * dist * inv_dt
    om = dth * inv_dt
    ux, uy = dx / dist, dy / dist
    zero = np.zeros(E)
    k = sgn * inv_dt
    Jv = np.stack([-ux * k, -uy * k, zero, -v * inv_dt, ux * k, uy * k, zero], axis=1)
    Jw = np.stack([zero, zero, -inv_dt, -om * inv_dt, zero, zero, inv_dt], axis=1)
    return _Edges(dx, dy, dist, c0, s0, c1, s1, dt, proj, inv_dt, v, om, ux, uy, zero, Jv, Jw)


def _boundary_accelerations(e: _Edges, b: Batch, w: Weights) -> tuple[list, list, list]:
    """Start accelerations (from the measured velocity) and goal accelerations (to rest) of each edge:
    (errors, slopes, Jacobians) in the order start linear, start angular, goal linear, goal angular."""
    a_s = (e.v - b.v0) * e.inv_dt
    J_as = e.Jv * e.inv_dt[:, None]
    J_as[:, 3] -= a_s * e.inv_dt
    aw_s = (e.om - b.w0) * e.inv_dt
    J_aws = e.Jw * e.inv_dt[:, None]
    J_aws[:, 3] -= aw_s * e.inv_dt
    e_as, s_as = _hinge(a_s, -w.a_hi, w.a_hi)
    e_aws, s_aws = _hinge(aw_s, -w.aw_hi, w.aw_hi)
    a_g = -e.v * e.inv_dt
    J_ag = -e.Jv * e.inv_dt[:, None]
    J_ag[:, 3] -= a_g * e.inv_dt
    aw_g = -e.om * e.inv_dt
    J_awg = -e.Jw * e.inv_dt[:, None]
    J_awg[:, 3] -= aw_g * e.inv_dt
    e_ag, s_ag = _hinge(a_g, -w.a_hi, w.a_hi)
    e_awg, s_awg = _hinge(aw_g, -w.aw_hi, w.aw_hi)
    return [e_as, e_aws, e_ag, e_awg], [s_as, s_aws, s_ag, s_awg], [J_as, J_aws, J_ag, J_awg]


def _edge_block(e: _Edges, b: Batch, w: Weights) -> Block:
    """Edge residuals (window 7): velocity and yaw-rate limits, non-holonomic kinematics, forward drive,
    time optimality, shortest path, start / goal accelerations."""
    E, zero = len(e.dt), e.zero
    ev, sv = _hinge(e.v, w.v_lo, w.v_hi)
    ew, sw = _hinge(e.om, -w.w_hi, w.w_hi)
    cs, ss = e.c0 + e.c1, e.s0 + e.s1
    e_nh = cs * e.dy - ss * e.dx
    J_nh = np.stack([ss, -cs, -e.s0 * e.dy - e.c0 * e.dx, zero, -ss, cs, -e.s1 * e.dy - e.c1 * e.dx], axis=1)
    fwd_on = e.proj < 0.0
    e_fw = np.where(fwd_on, -e.proj, 0.0)
    J_fw = -fwd_on[:, None].astype(float) * np.stack(
        [-e.c0, -e.s0, -e.dx * e.s0 + e.dy * e.c0, zero, e.c0, e.s0, zero], axis=1
    )
    J_t = np.zeros((E, 7))
    J_t[:, 3] = 1.0
    J_sp = np.stack([-e.ux, -e.uy, zero, zero, e.ux, e.uy, zero], axis=1)
    (e_as, e_aws, e_ag, e_awg), (s_as, s_aws, s_ag, s_awg), (J_as, J_aws, J_ag, J_awg) = (
        _boundary_accelerations(e, b, w)
    )
    fe = b.first_edge
    le = b.last_edge if w.goal_acc else np.zeros(E)
    r_e = np.stack(
        [
            w.vel * ev,
            w.omega * ew,
            w.nh * e_nh,
            w.fwd * e_fw,
            w.time * e.dt,
            w.short * e.dist,
            w.acc * e_as * fe,
            w.acc_theta * e_aws * fe,
            w.acc * e_ag * le,
            w.acc_theta * e_awg * le,
        ],
        axis=1,
    )
    J_e = np.stack(
        [
            (w.vel * sv)[:, None] * e.Jv,
            (w.omega * sw)[:, None] * e.Jw,
            w.nh * J_nh,
            w.fwd * J_fw,
            w.time * J_t,
            w.short * J_sp,
            (w.acc * s_as * fe)[:, None] * J_as,
            (w.acc_theta * s_aws * fe)[:, None] * J_aws,
            (w.acc * s_ag * le)[:, None] * J_ag,
            (w.acc_theta * s_awg * le)[:, None] * J_awg,
        ],
        axis=1,
    )
    ev_mask = b.edge_valid
    r_e *= ev_mask[:, None]
    J_e *= ev_mask[:, None, None]
    return Block(r_e, J_e, 4 * np.arange(E), b.band[:-1])


def _triple_block(e: _Edges, b: Batch, w: Weights) -> Block:
    """Linear and angular acceleration limits over each triple of consecutive poses (window 11)."""
    dt, v, om, Jv, Jw = e.dt, e.v, e.om, e.Jv, e.Jw
    dsum = dt[:-1] + dt[1:]
    inv_s = 1.0 / dsum
    T = len(dt) - 1
    acc = 2.0 * (v[1:] - v[:-1]) * inv_s
    Ja = np.zeros((T, 11))
    Ja[:, 0:7] -= Jv[:-1]
    Ja[:, 4:11] += Jv[1:]
    Ja *= (2.0 * inv_s)[:, None]
    Ja[:, 3] -= acc * inv_s
    Ja[:, 7] -= acc * inv_s
    aw = 2.0 * (om[1:] - om[:-1]) * inv_s
    Jaw = np.zeros((T, 11))
    Jaw[:, 0:7] -= Jw[:-1]
    Jaw[:, 4:11] += Jw[1:]
    Jaw *= (2.0 * inv_s)[:, None]
    Jaw[:, 3] -= aw * inv_s
    Jaw[:, 7] -= aw * inv_s
    ea, sa = _hinge(acc, -w.a_hi, w.a_hi)
    eaw, saw = _hinge(aw, -w.aw_hi, w.aw_hi)
    tv = b.triple_valid
    r_t = np.stack([w.acc * ea * tv, w.acc_theta * eaw * tv], axis=1)
    J_t3 = np.stack([(w.acc * sa * tv)[:, None] * Ja, (w.acc_theta * saw * tv)[:, None] * Jaw], axis=1)
    return Block(r_t, J_t3, 4 * np.arange(T), b.band[:-2])


def _obstacle_block(X: np.ndarray, b: Batch, w: Weights, field: ObstacleField) -> Block:
    """Obstacle distance of each footprint circle (at x offsets along the heading) per pose (window 3)."""
    x, y, th = X[:, 0], X[:, 1], X[:, 2]
    c, s = np.cos(th), np.sin(th)
    ox = w.circle_x[None, :]
    px = x[:, None] + ox * c[:, None]
    py = y[:, None] + ox * s[:, None]
    d, gx, gy = field.query(np.stack([px, py], axis=-1))
    d = d - w.circle_r
    gth = gx * (-ox * s[:, None]) + gy * (ox * c[:, None])
    grad = np.stack([gx, gy, gth], axis=-1)  # (P, C, 3)
    on1 = d < w.min_dist
    e1 = np.where(on1, w.min_dist - d, 0.0)
    if w.obst_exponent != 1.0 and w.min_dist > 0.0:
        # teb_local_planner: error = min_dist * (e / min_dist) ** exponent; shallow intrusions cost little,
        # deep ones much more.
        q = e1 / w.min_dist
        slope = w.obst_exponent * q ** (w.obst_exponent - 1.0)
        e1 = w.min_dist * q**w.obst_exponent
    else:
        slope = on1.astype(float)
    r_o = [w.obst * e1]
    J_o = [-(w.obst * slope * on1)[..., None] * grad]
    if w.infl_dist > w.min_dist and w.infl > 0.0:
        on2 = d < w.infl_dist
        r_o.append(w.infl * np.where(on2, w.infl_dist - d, 0.0))
        J_o.append(-(w.infl * on2.astype(float))[..., None] * grad)
    return Block(np.concatenate(r_o, axis=1), np.concatenate(J_o, axis=1), 4 * np.arange(len(X)), b.band)


def _via_block(X: np.ndarray, b: Batch, w: Weights) -> Block:
    """Distance of each via-point's associated pose to the via-point (window 2)."""
    vi = b.via_idx
    r_v = w.via * (X[vi, :2] - b.via_xy)
    J_v = np.zeros((len(vi), 2, 2))
    J_v[:, 0, 0] = w.via
    J_v[:, 1, 1] = w.via
    return Block(r_v, J_v, 4 * vi, b.band[vi])


def evaluate_reference(
    X: np.ndarray, b: Batch, w: Weights, field: ObstacleField
) -> tuple[list[Block], np.ndarray]:
    """Residual blocks at state ``X`` (P, 4) and the cost of each band (n_bands,)."""
    e = _edges(X)
    blocks = [_edge_block(e, b, w)]
    if len(X) >= 3:
        blocks.append(_triple_block(e, b, w))
    blocks.append(_obstacle_block(X, b, w, field))
    if len(b.via_idx):
        blocks.append(_via_block(X, b, w))
    return blocks, band_costs(blocks, b.n_bands)


def band_costs(blocks: list[Block], n_bands: int) -> np.ndarray:
    """Sum of squared residuals per band."""
    out = np.zeros(n_bands)
    for bl in blocks:
        out += np.bincount(bl.band, weights=np.einsum("rm,rm->r", bl.r, bl.r), minlength=n_bands)
    return out


class AssemblerReference:
    """Upper banded J^T J (U+1, N) and J^T r (N,) with the fixed variables' columns removed.

    The blocks' structure (windows, widths, free mask) is fixed within an outer iteration, so the scatter
    indices and column masks are computed once from the first blocks and reused every inner iteration.
    """

    def __init__(self, blocks: list[Block], free: np.ndarray, N: int) -> None:
        self.N = N
        self.masks, self.pairs = [], []
        flat_idx, g_idx = [], []
        for bl in blocks:
            W = bl.J.shape[2]
            cols = bl.start[:, None] + np.arange(W)[None, :]
            self.masks.append(free[cols][:, None, :])
            iu, ju = _PAIRS[W]
            self.pairs.append((iu, ju))
            flat_idx.append(((_U - (ju - iu))[None, :] * N + bl.start[:, None] + ju[None, :]).ravel())
            g_idx.append(cols.ravel())
        self.flat_idx = np.concatenate(flat_idx)
        self.g_idx = np.concatenate(g_idx)

    def __call__(self, blocks: list[Block]) -> tuple[np.ndarray, np.ndarray]:
        N = self.N
        flat_val, g_val = [], []
        for bl, mask, (iu, ju) in zip(blocks, self.masks, self.pairs, strict=True):
            J = bl.J * mask
            flat_val.append(np.einsum("rmi,rmj->rij", J, J)[:, iu, ju].ravel())
            g_val.append(np.einsum("rmi,rm->ri", J, bl.r).ravel())
        ab = np.bincount(self.flat_idx, np.concatenate(flat_val), minlength=(_U + 1) * N)
        g = np.bincount(self.g_idx, np.concatenate(g_val), minlength=N)
        return ab[: (_U + 1) * N].reshape(_U + 1, N), g[:N]
