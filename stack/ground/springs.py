"""The cloth's springs, as disjoint colour groups so one group is a single vectorised update.

The reference links every particle to its 8 neighbours at grid distance 1 and its 8 at distance 2
(``Cloth.cpp``) and relaxes them in place, particle by particle (an OpenMP loop that races). Here the
constraints of one direction are split into two colours whose pairs share no particle, so each colour is
applied exactly (Gauss-Seidel order between groups, deterministic) with two views of the height array.
The grid is padded to multiples of 4 so every group is a plain reshape view; padded cells take no part.
"""

from __future__ import annotations

import numpy as np

from stack.ground.config import DOUBLE_MOVE, SINGLE_MOVE

Views = list[tuple[np.ndarray, np.ndarray]]


def pair_views(a: np.ndarray) -> Views:
    """The 16 (A, B) view pairs of a padded (NY, NX) array: 8 directions x 2 colours, A[k] <-> B[k]."""
    ny, nx = a.shape
    h2 = a.reshape(ny, nx // 2, 2)
    v2 = a.reshape(ny // 2, 2, nx)
    h4 = a.reshape(ny, nx // 4, 4)
    v4 = a.reshape(ny // 4, 4, nx)
    return [
        # distance 1: +x, +y, diagonal (+x, +y), anti-diagonal (-x, +y)
        (h2[:, :, 0], h2[:, :, 1]),
        (h2[:, :-1, 1], h2[:, 1:, 0]),
        (v2[:, 0], v2[:, 1]),
        (v2[:-1, 1], v2[1:, 0]),
        (v2[:, 0, :-1], v2[:, 1, 1:]),
        (v2[:-1, 1, :-1], v2[1:, 0, 1:]),
        (v2[:, 0, 1:], v2[:, 1, :-1]),
        (v2[:-1, 1, 1:], v2[1:, 0, :-1]),
        # distance 2, same four directions
        (h4[:, :, 0:2], h4[:, :, 2:4]),
        (h4[:, :-1, 2:4], h4[:, 1:, 0:2]),
        (v4[:, 0:2], v4[:, 2:4]),
        (v4[:-1, 2:4], v4[1:, 0:2]),
        (v4[:, 0:2, :-2], v4[:, 2:4, 2:]),
        (v4[:-1, 2:4, :-2], v4[1:, 0:2, 2:]),
        (v4[:, 0:2, 2:], v4[:, 2:4, :-2]),
        (v4[:-1, 2:4, 2:], v4[1:, 0:2, :-2]),
    ]


def move_factors(rigidness: int) -> tuple[float, float]:
    """(both movable, one pinned) fractions of the gap moved per sweep.

    The reference meets every constraint twice per iteration (once from each end's neighbour list); one
    colour-group pass here applies both at once: gap * (1 - 2d)**2 and gap * (1 - s)**2 remain.
    """
    d = DOUBLE_MOVE[rigidness]
    s = SINGLE_MOVE[rigidness]
    return (1.0 - (1.0 - 2.0 * d) ** 2) / 2.0, 1.0 - (1.0 - s) ** 2


class Springs:
    """Spring relaxation on a padded height array; coefficients follow the movable mask."""

    def __init__(self, heights: np.ndarray, movable: np.ndarray, real: np.ndarray, rigidness: int) -> None:
        self._h_views = pair_views(heights)
        self._m_views = pair_views(movable)
        self._r_views = pair_views(real)
        self._double, self._single = move_factors(rigidness)
        self._coef: list[tuple[np.ndarray, np.ndarray] | None] = []
        self.update()

    def update(self) -> None:
        """Recompute the per-constraint factors after the movable mask changed."""
        d, s = self._double, self._single
        self._coef = []
        for (ma, mb), (ra, rb) in zip(self._m_views, self._r_views, strict=True):
            fa = ma * (rb * s + mb * (d - s))
            fb = mb * (ra * s + ma * (d - s))
            self._coef.append((fa, fb) if (fa.any() or fb.any()) else None)

    def relax(self) -> None:
        """One sweep over the 16 groups, in place."""
        for (a, b), coef in zip(self._h_views, self._coef, strict=True):
            if coef is None:
                continue
            fa, fb = coef
            gap = b - a
            np.add(a, fa * gap, out=a)
            np.subtract(b, fb * gap, out=b)
