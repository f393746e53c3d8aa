"""The cloth's free fall: gravity with damping while no particle can touch the terrain yet."""

from __future__ import annotations

from stack.ground.config import CSFConfig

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
