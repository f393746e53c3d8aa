"""The TEB residuals, their Jacobians and the normal equations in compiled loops (numba).

One pass per pose sequence replaces some forty small numpy calls per cost evaluation. Every residual and
Jacobian entry is the same float64 expression, evaluated in the same order, as in the vectorised numpy
formulation (no fast-math, no fused multiply-add), and the normal equations add the products per residual row
in window order as ``einsum`` + ``bincount`` do, so the optimiser's results are identical to the bit. The
functions whose numpy implementation is vectorised by the CPU's own routines (``cos``, ``sin``, ``power``)
are evaluated by numpy and passed in: their results may differ in the last bit from the C library's.

``weights`` is the float64 vector made by :func:`weight_vector` (the ``W_*`` indices below).
"""

from __future__ import annotations

import math

import numba
import numpy as np

U = 10  # upper bandwidth of the Hessian in the [x, y, theta, dt]-per-pose ordering

# Indices into the weight vector.
W_VEL, W_OMEGA, W_ACC, W_ACC_THETA, W_NH, W_FWD, W_TIME, W_SHORT, W_OBST, W_INFL = range(10)
W_V_LO, W_V_HI, W_W_HI, W_A_HI, W_AW_HI, W_MIN_DIST, W_INFL_DIST, W_GOAL_ACC, W_CIRCLE_R = range(10, 19)
N_WEIGHTS = 19

EDGE_ROWS = 10  # residuals per edge
TRIPLE_ROWS = 2  # residuals per triple


def _hinge(x, lo, hi):  # pragma: no cover - compiled
    """Penalty outside [lo, hi] and its slope (-1, 0 or +1)."""
    if x > hi:
        return x - hi, 1.0
    if x < lo:
        return lo - x, -1.0
    return 0.0, 0.0


def _sdf_at(sdf, ox, oy, res, px, py):  # noqa: PLR0917  # pragma: no cover - compiled
    """Bilinear signed distance at (px, py) and its gradient (0 outside the cell centres' hull), as
    :meth:`stack.planning.teb.obstacles.ObstacleField.query`."""
    ny, nx = sdf.shape
    u = (px - ox) / res - 0.5
    v = (py - oy) / res - 0.5
    j0 = min(max(int(math.floor(u)), 0), max(nx - 2, 0))
    i0 = min(max(int(math.floor(v)), 0), max(ny - 2, 0))
    fx = u - j0
    if fx < 0.0:
        fx = 0.0
    elif fx > 1.0:
        fx = 1.0
    fy = v - i0
    if fy < 0.0:
        fy = 0.0
    elif fy > 1.0:
        fy = 1.0
    j1 = min(j0 + 1, nx - 1)
    i1 = min(i0 + 1, ny - 1)
    v00, v01, v10, v11 = sdf[i0, j0], sdf[i0, j1], sdf[i1, j0], sdf[i1, j1]
    a = v00 + fx * (v01 - v00)
    b = v10 + fx * (v11 - v10)
    d = a + fy * (b - a)
    if u >= 0 and u <= nx - 1 and v >= 0 and v <= ny - 1:
        gx = ((1 - fy) * (v01 - v00) + fy * (v11 - v10)) / res
        gy = (b - a) / res
    else:
        gx = 0.0
        gy = 0.0
    return d, gx, gy


def _circle_distances(X, c, s, sdf, ox, oy, res, circle_x, circle_r):  # noqa: PLR0917  # pragma: no cover
    """(4, P, C): distance of each footprint circle of each pose to the obstacles (circle radius taken off)
    and its gradient over (x, y, theta)."""
    P, C = X.shape[0], circle_x.shape[0]
    out = np.empty((4, P, C))
    for p in range(P):
        for j in range(C):
            o = circle_x[j]
            d, gx, gy = _sdf_at(sdf, ox, oy, res, X[p, 0] + o * c[p], X[p, 1] + o * s[p])
            out[0, p, j] = d - circle_r
            out[1, p, j] = gx
            out[2, p, j] = gy
            out[3, p, j] = gx * (-o * s[p]) + gy * (o * c[p])
    return out


def _edge_kinematics(X, c, s, vw, Jv, Jw):  # noqa: PLR0917  # pragma: no cover - compiled
    """Per edge: signed speed and yaw rate (vw (E, 2)) and their Jacobians over the 7-variable window."""
    for k in range(X.shape[0] - 1):
        dx = X[k + 1, 0] - X[k, 0]
        dy = X[k + 1, 1] - X[k, 1]
        dist = math.sqrt(dx * dx + dy * dy + 1e-12)
        dth = (X[k + 1, 2] - X[k, 2] + np.pi) % (2.0 * np.pi) - np.pi
        proj = dx * c[k] + dy * s[k]
        sgn = 1.0 if proj >= 0.0 else -1.0
        inv_dt = 1.0 / X[k, 3]
        v = sgn * dist * inv_dt
        om = dth * inv_dt
        ux, uy = dx / dist, dy / dist
        kk = sgn * inv_dt
        vw[k, 0] = v
        vw[k, 1] = om
        Jv[k, 0] = -ux * kk
        Jv[k, 1] = -uy * kk
        Jv[k, 2] = 0.0
        Jv[k, 3] = -v * inv_dt
        Jv[k, 4] = ux * kk
        Jv[k, 5] = uy * kk
        Jv[k, 6] = 0.0
        Jw[k, 0] = 0.0
        Jw[k, 1] = 0.0
        Jw[k, 2] = -inv_dt
        Jw[k, 3] = -om * inv_dt
        Jw[k, 4] = 0.0
        Jw[k, 5] = 0.0
        Jw[k, 6] = inv_dt


def _boundary(r, J, row, value, ref, inv_dt, Jq, k, lim, weight, on, negate):  # noqa: PLR0917  # pragma: no cover
    """One start / goal acceleration residual (row ``row`` of edge ``k``): a = (+-q - ref) / dt."""
    if negate:
        a = -value * inv_dt
    else:
        a = (value - ref) * inv_dt
    e, sl = _hinge(a, -lim, lim)
    r[k, row] = weight * e * on
    coef = weight * sl * on
    for i in range(7):
        q = -Jq[k, i] * inv_dt if negate else Jq[k, i] * inv_dt
        if i == 3:
            q = q - a * inv_dt
        J[k, row, i] = coef * q


def _edge_rows(X, c, s, vw, Jv, Jw, first_edge, last_edge, edge_valid, v0, w0, wt, r, J):  # noqa: PLR0917, PLR0915  # pragma: no cover
    """Edge residuals (E, 10) and Jacobians (E, 10, 7): velocity and yaw-rate limits, non-holonomic
    kinematics, forward drive, time optimality, shortest path, start / goal accelerations."""
    goal_acc = wt[W_GOAL_ACC] != 0.0
    a_hi, aw_hi = wt[W_A_HI], wt[W_AW_HI]
    for k in range(X.shape[0] - 1):
        dx = X[k + 1, 0] - X[k, 0]
        dy = X[k + 1, 1] - X[k, 1]
        dist = math.sqrt(dx * dx + dy * dy + 1e-12)
        c0, s0, c1, s1 = c[k], s[k], c[k + 1], s[k + 1]
        dt = X[k, 3]
        proj = dx * c0 + dy * s0
        ux, uy = dx / dist, dy / dist
        v, om = vw[k, 0], vw[k, 1]
        inv_dt = 1.0 / dt
        ev, sv = _hinge(v, wt[W_V_LO], wt[W_V_HI])
        ew, sw = _hinge(om, -wt[W_W_HI], wt[W_W_HI])
        cs, ss = c0 + c1, s0 + s1
        fwd_on = proj < 0.0
        fwd = 1.0 if fwd_on else 0.0
        r[k, 0] = wt[W_VEL] * ev
        r[k, 1] = wt[W_OMEGA] * ew
        r[k, 2] = wt[W_NH] * (cs * dy - ss * dx)
        r[k, 3] = wt[W_FWD] * (-proj if fwd_on else 0.0)
        r[k, 4] = wt[W_TIME] * dt
        r[k, 5] = wt[W_SHORT] * dist
        cv, cw = wt[W_VEL] * sv, wt[W_OMEGA] * sw
        for i in range(7):
            J[k, 0, i] = cv * Jv[k, i]
            J[k, 1, i] = cw * Jw[k, i]
        nh = wt[W_NH]
        J[k, 2, 0] = nh * ss
        J[k, 2, 1] = nh * -cs
        J[k, 2, 2] = nh * (-s0 * dy - c0 * dx)
        J[k, 2, 3] = nh * 0.0
        J[k, 2, 4] = nh * -ss
        J[k, 2, 5] = nh * cs
        J[k, 2, 6] = nh * (-s1 * dy - c1 * dx)
        fw, nf = wt[W_FWD], -fwd
        J[k, 3, 0] = fw * (nf * -c0)
        J[k, 3, 1] = fw * (nf * -s0)
        J[k, 3, 2] = fw * (nf * (-dx * s0 + dy * c0))
        J[k, 3, 3] = fw * (nf * 0.0)
        J[k, 3, 4] = fw * (nf * c0)
        J[k, 3, 5] = fw * (nf * s0)
        J[k, 3, 6] = fw * (nf * 0.0)
        tw = wt[W_TIME]
        for i in range(7):
            J[k, 4, i] = tw * (1.0 if i == 3 else 0.0)
        sp = wt[W_SHORT]
        J[k, 5, 0] = sp * -ux
        J[k, 5, 1] = sp * -uy
        J[k, 5, 2] = sp * 0.0
        J[k, 5, 3] = sp * 0.0
        J[k, 5, 4] = sp * ux
        J[k, 5, 5] = sp * uy
        J[k, 5, 6] = sp * 0.0
        fe = first_edge[k]
        le = last_edge[k] if goal_acc else 0.0
        _boundary(r, J, 6, v, v0[k], inv_dt, Jv, k, a_hi, wt[W_ACC], fe, False)
        _boundary(r, J, 7, om, w0[k], inv_dt, Jw, k, aw_hi, wt[W_ACC_THETA], fe, False)
        _boundary(r, J, 8, v, 0.0, inv_dt, Jv, k, a_hi, wt[W_ACC], le, True)
        _boundary(r, J, 9, om, 0.0, inv_dt, Jw, k, aw_hi, wt[W_ACC_THETA], le, True)
        m = edge_valid[k]
        for row in range(EDGE_ROWS):
            r[k, row] *= m
            for i in range(7):
                J[k, row, i] *= m


def _triple_rows(X, vw, Jv, Jw, triple_valid, wt, r, J):  # noqa: PLR0917  # pragma: no cover - compiled
    """Linear and angular acceleration limits over each triple of consecutive poses: (T, 2), (T, 2, 11)."""
    a_hi, aw_hi = wt[W_A_HI], wt[W_AW_HI]
    Ja = np.empty(11)
    for t in range(X.shape[0] - 2):
        inv_s = 1.0 / (X[t, 3] + X[t + 1, 3])
        f = 2.0 * inv_s
        tv = triple_valid[t]
        for q in range(2):
            Jq = Jv if q == 0 else Jw
            a = 2.0 * (vw[t + 1, q] - vw[t, q]) * inv_s
            for i in range(11):
                Ja[i] = 0.0
            for i in range(7):
                Ja[i] = Ja[i] - Jq[t, i]
            for i in range(7):
                Ja[4 + i] = Ja[4 + i] + Jq[t + 1, i]
            for i in range(11):
                Ja[i] = Ja[i] * f
            Ja[3] = Ja[3] - a * inv_s
            Ja[7] = Ja[7] - a * inv_s
            lim, weight = (a_hi, wt[W_ACC]) if q == 0 else (aw_hi, wt[W_ACC_THETA])
            e, sl = _hinge(a, -lim, lim)
            r[t, q] = weight * e * tv
            coef = weight * sl * tv
            for i in range(11):
                J[t, q, i] = coef * Ja[i]


def _obstacle_rows(dist, e_pow, slope_pow, wt, infl_on, r, J):  # noqa: PLR0917  # pragma: no cover - compiled
    """Obstacle residuals per pose (P, C or 2 C) and Jacobians (P, ., 3) from the circles' distances
    ``dist`` (4, P, C); ``e_pow`` / ``slope_pow`` (P, C): the min_obstacle_dist error and slope with the cost
    exponent applied (empty: plain hinge)."""
    P, C = dist.shape[1], dist.shape[2]
    md, idist = wt[W_MIN_DIST], wt[W_INFL_DIST]
    powered = e_pow.shape[0] > 0
    for p in range(P):
        for j in range(C):
            d = dist[0, p, j]
            on1 = d < md
            if powered:
                e1, slope = e_pow[p, j], slope_pow[p, j]
            else:
                e1 = md - d if on1 else 0.0
                slope = 1.0 if on1 else 0.0
            r[p, j] = wt[W_OBST] * e1
            coef = -(wt[W_OBST] * slope * (1.0 if on1 else 0.0))
            for i in range(3):
                J[p, j, i] = coef * dist[1 + i, p, j]
            if infl_on:
                on2 = d < idist
                r[p, C + j] = wt[W_INFL] * (idist - d if on2 else 0.0)
                coef2 = -(wt[W_INFL] * (1.0 if on2 else 0.0))
                for i in range(3):
                    J[p, C + j, i] = coef2 * dist[1 + i, p, j]


def _residuals(  # noqa: PLR0913, PLR0917  # pragma: no cover - compiled
    X, c, s, dist, e_pow, slope_pow, first_edge, last_edge, edge_valid, triple_valid, v0, w0, wt, infl_on
):
    """Edge, triple and obstacle blocks at state ``X`` (P, 4) with cos / sin of its headings and its circles'
    distances: (r_e (E, 10), J_e (E, 10, 7), r_t (T, 2), J_t (T, 2, 11), r_o (P, C or 2 C), J_o (P, ., 3))."""
    P, C = X.shape[0], dist.shape[2]
    E, T = max(P - 1, 0), max(P - 2, 0)
    vw = np.empty((E, 2))
    Jv = np.empty((E, 7))
    Jw = np.empty((E, 7))
    _edge_kinematics(X, c, s, vw, Jv, Jw)
    r_e = np.empty((E, EDGE_ROWS))
    J_e = np.empty((E, EDGE_ROWS, 7))
    _edge_rows(X, c, s, vw, Jv, Jw, first_edge, last_edge, edge_valid, v0, w0, wt, r_e, J_e)
    r_t = np.empty((T, TRIPLE_ROWS))
    J_t = np.empty((T, TRIPLE_ROWS, 11))
    _triple_rows(X, vw, Jv, Jw, triple_valid, wt, r_t, J_t)
    n = 2 * C if infl_on else C
    r_o = np.empty((P, n))
    J_o = np.empty((P, n, 3))
    _obstacle_rows(dist, e_pow, slope_pow, wt, infl_on, r_o, J_o)
    return r_e, J_e, r_t, J_t, r_o, J_o


def _accumulate(J, r, start, free, N, ab, g):  # noqa: PLR0917  # pragma: no cover - compiled
    """Add one block's J^T J (upper band, flat (U + 1) * N) and J^T r (N,) with fixed variables' columns
    zeroed, row by row in window order (the order of ``bincount`` over the rows' upper-triangle pairs)."""
    R, m, W = J.shape
    Jm = np.empty((m, W))
    for row in range(R):
        s0 = start[row]
        for k in range(m):
            for i in range(W):
                Jm[k, i] = J[row, k, i] * free[s0 + i]
        for i in range(W):
            for j in range(i, W):
                acc = 0.0
                for k in range(m):
                    acc += Jm[k, i] * Jm[k, j]
                ab[(U - (j - i)) * N + s0 + j] += acc
        for i in range(W):
            acc = 0.0
            for k in range(m):
                acc += Jm[k, i] * r[row, k]
            g[s0 + i] += acc


def _row_square(r, i):  # pragma: no cover - compiled
    """Sum of squares of row ``i`` of ``r`` (R, m) as numpy's ``einsum("rm,rm->r")`` adds it: two lanes
    (even and odd columns), eight columns per step taken from the highest pair down, then the lanes
    added."""
    m = r.shape[1]
    l0 = 0.0
    l1 = 0.0
    k = 0
    while m - k >= 8:
        for q in (6, 4, 2, 0):
            l0 = r[i, k + q] * r[i, k + q] + l0
            l1 = r[i, k + q + 1] * r[i, k + q + 1] + l1
        k += 8
    while k < m:
        l0 = r[i, k] * r[i, k] + l0
        if k + 1 < m:
            l1 = r[i, k + 1] * r[i, k + 1] + l1
        k += 2
    return l0 + l1


def _add_band_costs(r, band, out):  # pragma: no cover - compiled
    """out (n_bands,) += each band's sum of squared residuals of one block, as ``bincount`` adds them."""
    acc = np.zeros(out.shape[0])
    for i in range(r.shape[0]):
        acc[band[i]] += _row_square(r, i)
    for b in range(out.shape[0]):
        out[b] += acc[b]


_hinge = numba.njit(cache=True, nogil=True, inline="always")(_hinge)
_sdf_at = numba.njit(cache=True, nogil=True, inline="always")(_sdf_at)
_boundary = numba.njit(cache=True, nogil=True, inline="always")(_boundary)
_edge_kinematics = numba.njit(cache=True, nogil=True)(_edge_kinematics)
_edge_rows = numba.njit(cache=True, nogil=True)(_edge_rows)
_triple_rows = numba.njit(cache=True, nogil=True)(_triple_rows)
_obstacle_rows = numba.njit(cache=True, nogil=True)(_obstacle_rows)
circle_distances = numba.njit(cache=True, nogil=True)(_circle_distances)
residuals = numba.njit(cache=True, nogil=True)(_residuals)
accumulate = numba.njit(cache=True, nogil=True)(_accumulate)
_row_square = numba.njit(cache=True, nogil=True, inline="always")(_row_square)
add_band_costs = numba.njit(cache=True, nogil=True)(_add_band_costs)
