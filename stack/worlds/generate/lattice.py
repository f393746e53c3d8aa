"""The SE(2) state lattice of the feasibility search: 16 headings and the motion primitives between them.

Headings are the directions of the integer vectors (1, 0), (2, 1), (1, 1), (1, 2), ... so that a straight
move ends exactly on a cell centre. Every primitive starts at a cell centre with a lattice heading and ends
at another with a lattice heading; its intermediate poses (x, y, yaw) are sampled at most half a cell apart
for the collision check. Kinds:

- ``forward``: a straight move along the heading, or a line-arc-line turn to the heading 1 or 2 steps
  away whose arc radius is at least ``min_turn_radius`` (the shortest such turn ending on a cell centre);
- ``rotate``: rotation in place to the neighbouring heading (valid only where the circumscribed disc is
  free; it has no swept samples);
- ``reverse``: a forward primitive driven backwards (start and end swapped).

Pure numpy; units are cells unless stated.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from stack.core.transforms import wrap_angle

#: Integer direction vectors (dx, dy) of the 16 lattice headings, counter-clockwise from +x.
HEADING_VECTORS: tuple[tuple[int, int], ...] = (
    (1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1),
    (-1, 0), (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1),
)  # fmt: skip
N_HEADINGS = len(HEADING_VECTORS)
HEADING_ANGLES = np.array([math.atan2(dy, dx) for dx, dy in HEADING_VECTORS])

PrimitiveKind = Literal["forward", "rotate", "reverse"]


@dataclass(frozen=True)
class Primitive:
    """A move from heading ``start`` at cell (0, 0) to heading ``end`` at cell offset ``delta`` (di, dj).

    ``samples``: (M, 3) float poses (x, y, yaw) along the move in cells / radians relative to the start cell
    centre, both ends included (empty for ``rotate``).
    """

    kind: PrimitiveKind
    start: int
    end: int
    delta: tuple[int, int]
    samples: np.ndarray


def _sample_line_arc_line(
    u0: np.ndarray, t0: float, *, radius: float, dtheta: float, t1: float, yaw0: float
) -> np.ndarray:
    """Poses (M, 3) along: a line of length ``t0`` along ``u0``, an arc of ``radius`` turning ``dtheta``,
    a line of length ``t1``, spaced at most half a cell."""
    length = t0 + radius * abs(dtheta) + t1
    n = max(2, math.ceil(length / 0.5) + 1)
    s = np.linspace(0.0, length, n)
    out = np.empty((n, 3))
    sign = 1.0 if dtheta >= 0 else -1.0
    normal = sign * np.array([-u0[1], u0[0]])
    centre = t0 * u0 + radius * normal
    arc_len = radius * abs(dtheta)
    end_arc_yaw = yaw0 + dtheta
    u1 = np.array([math.cos(end_arc_yaw), math.sin(end_arc_yaw)])
    arc_end = centre - radius * sign * np.array([-u1[1], u1[0]])
    for k, sk in enumerate(s):
        if sk <= t0:
            p, yaw = sk * u0, yaw0
        elif sk <= t0 + arc_len:
            phi = (sk - t0) / max(radius, 1e-12) * sign
            yaw = yaw0 + phi
            p = centre - radius * sign * np.array([-math.sin(yaw), math.cos(yaw)])
        else:
            p, yaw = arc_end + (sk - t0 - arc_len) * u1, end_arc_yaw
        out[k] = (p[0], p[1], yaw)
    return out


def _turn(start: int, end: int, min_radius_cells: float, reach: int) -> Primitive | None:
    """The shortest line-arc-line move from ``start`` to ``end`` heading ending on a cell centre."""
    a0, a1 = HEADING_ANGLES[start], HEADING_ANGLES[end]
    dtheta = wrap_angle(a1 - a0)
    u0 = np.array([math.cos(a0), math.sin(a0)])
    u1 = np.array([math.cos(a1), math.sin(a1)])
    inverse = np.linalg.inv(np.stack([u0, u1], axis=1))
    grid = np.arange(-reach, reach + 1)
    dx, dy = (a.ravel() for a in np.meshgrid(grid, grid))
    t, s = inverse @ np.stack([dx, dy]).astype(float)  # end = t u0 + s u1 (tangent-line intersection)
    tangent = np.minimum(t, s)
    radius = tangent / math.tan(abs(dtheta) / 2.0)
    ok = (t >= 0) & (s >= 0) & (radius >= min_radius_cells - 1e-9)
    if not ok.any():
        return None
    length = t + s - 2.0 * tangent + radius * abs(dtheta)
    # shortest, then most symmetric, then the first in a fixed order (deterministic)
    k = int(np.flatnonzero(ok)[np.lexsort((np.abs(t - s)[ok], np.round(length[ok], 9)))[0]])
    best = (dy[k], dx[k]), t[k] - tangent[k], radius[k], s[k] - tangent[k]
    (di, dj), lead, radius, tail = best
    di, dj = int(di), int(dj)
    samples = _sample_line_arc_line(u0, lead, radius=radius, dtheta=dtheta, t1=tail, yaw0=a0)
    samples[-1, :2] = (dj, di)  # exact lattice end (the sampled one is within rounding)
    return Primitive("forward", start, end, (di, dj), samples)


@functools.lru_cache(maxsize=16)
def build_primitives(
    resolution: float, *, min_turn_radius: float, allow_reverse: bool, max_heading_step: int = 2
) -> tuple[tuple[Primitive, ...], ...]:
    """Primitives by start heading (``N_HEADINGS`` tuples) for cells of ``resolution`` m (cached: treat
    the result as read-only).

    ``min_turn_radius`` (m): smallest arc radius of a forward turn; ``max_heading_step``: turns change the
    heading by 1 .. this many lattice steps; ``allow_reverse``: add every forward move driven backwards.
    """
    min_r = min_turn_radius / resolution
    reach = max(4, math.ceil(3.0 * min_r) + 2)
    by_start: list[list[Primitive]] = [[] for _ in range(N_HEADINGS)]
    forward: list[Primitive] = []
    for h, (dx, dy) in enumerate(HEADING_VECTORS):
        n = max(2, math.ceil(math.hypot(dx, dy) / 0.5) + 1)
        line = np.stack([np.linspace(0, dx, n), np.linspace(0, dy, n), np.full(n, HEADING_ANGLES[h])], axis=1)
        forward.append(Primitive("forward", h, h, (dy, dx), line))
        for step in range(1, max_heading_step + 1):
            for sign in (1, -1):
                p = _turn(h, (h + sign * step) % N_HEADINGS, min_r, reach)
                if p is not None:
                    forward.append(p)
        for sign in (1, -1):
            by_start[h].append(Primitive("rotate", h, (h + sign) % N_HEADINGS, (0, 0), np.zeros((0, 3))))
    for p in forward:
        by_start[p.start].append(p)
        if allow_reverse:
            back = p.samples[::-1].copy()
            back[:, :2] -= (p.delta[1], p.delta[0])
            by_start[p.end].append(Primitive("reverse", p.end, p.start, (-p.delta[0], -p.delta[1]), back))
    return tuple(tuple(ps) for ps in by_start)
