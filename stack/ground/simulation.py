"""Time stepping of the cloth: gravity with damping, springs, collision pinning, early stop."""

from __future__ import annotations

import numpy as np

from stack.ground.config import CSFConfig
from stack.ground.springs import Springs

DAMPING = 0.01  # the authors' velocity damping per iteration


def free_fall(start: float, ceiling: float, config: CSFConfig) -> tuple[float, float, int, bool]:
    """Advance a uniform cloth while no particle can touch the terrain (the springs do nothing then).

    Heights are in original z: the cloth rises from ``start`` and first touches at ``ceiling`` (the lowest
    particle height). Returns (height, previous height, iterations done, stopped early).
    """
    disp = config.gravity_displacement
    h = old = start
    for it in range(config.iterations):
        new = h + (h - old) * (1.0 - DAMPING) + disp
        if new > ceiling:
            return h, old, it, False
        old, h = h, new
        diff = abs(h - old)
        if diff != 0.0 and diff < config.stop_threshold:
            return h, old, it + 1, True
    return h, old, config.iterations, True


def simulate(
    terrain: np.ndarray,
    start: np.ndarray,
    previous: np.ndarray,
    config: CSFConfig,
    max_iterations: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Run the cloth on ``terrain`` ((ny, nx) particle heights, original z) from ``start``.

    ``previous`` holds the heights one iteration earlier (Verlet velocity). The cloth rises (it falls in
    the reference's inverted frame); a particle that passes its terrain height is set to it and pinned.
    Returns (heights (ny, nx) float32, movable (ny, nx) bool, iterations run).
    """
    ny, nx = terrain.shape
    py, px = -(-ny // 4) * 4, -(-nx // 4) * 4
    hv = np.full((py, px), np.inf, dtype=np.float32)
    hv[:ny, :nx] = terrain
    h = np.zeros((py, px), dtype=np.float32)
    h[:ny, :nx] = start
    old = np.zeros((py, px), dtype=np.float32)
    old[:ny, :nx] = previous
    real = np.zeros((py, px), dtype=np.float32)
    real[:ny, :nx] = 1.0
    hit = h > hv
    h[hit] = hv[hit]
    movable = real.copy()
    movable[hit] = 0.0
    springs = Springs(h, movable, real, config.rigidness)
    disp = np.float32(config.gravity_displacement)
    keep = np.float32(1.0 - DAMPING)
    vel = np.empty_like(h)
    it = 0
    while it < max_iterations:
        it += 1
        np.subtract(h, old, out=vel)
        vel *= keep
        vel += disp
        vel *= movable
        old[...] = h
        h += vel
        springs.relax()
        np.subtract(h, old, out=vel)
        max_diff = float(np.abs(vel, out=vel).max())
        np.greater(h, hv, out=hit)
        if hit.any():
            h[hit] = hv[hit]
            movable[hit] = 0.0
            springs.update()
        if max_diff < config.stop_threshold and max_diff != 0.0:
            break
        if max_diff == 0.0 and not movable.any():
            break
    return h[:ny, :nx].copy(), movable[:ny, :nx] > 0, it
