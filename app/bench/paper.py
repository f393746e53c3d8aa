"""The paper's published numbers (its Tables I and IV) for side-by-side tables."""

from __future__ import annotations

from pathlib import Path

from stack.worlds import World
from stack.worlds.loader import WORLDS_DIR

#: The paper's three worlds (the built-in world files of these names).
PAPER_WORLDS = ("easy", "medium", "hard")


def is_paper_world(world: World) -> bool:
    """Whether ``world`` is one of the paper's built-in worlds (a user's file named ``easy`` is not)."""
    if world.name not in PAPER_WORLDS or world.path is None:
        return False
    return Path(world.path).resolve() == (WORLDS_DIR / f"{world.name}.yaml").resolve()


#: Table I, averages over the three worlds: (configuration, goal) -> (SR, SPL, DR).
TABLE_I_AVERAGE: dict[tuple[str, str], tuple[float, float, float]] = {
    ("lidar-sim-tuned", "10m"): (0.80, 0.58, 0.92),
    ("lidar-real-params", "10m"): (0.70, 0.47, 0.87),
    ("mono-stcd", "10m"): (0.77, 0.57, 0.89),
    ("lidar-sim-tuned", "20m"): (0.63, 0.53, 0.76),
    ("lidar-real-params", "20m"): (0.57, 0.44, 0.74),
    ("mono-stcd", "20m"): (0.97, 0.75, 0.98),
    ("lidar-sim-tuned", "30m"): (0.73, 0.57, 0.84),
    ("lidar-real-params", "30m"): (0.67, 0.51, 0.80),
    ("mono-stcd", "30m"): (0.43, 0.35, 0.73),
}

#: Table IV, average SPL of the monocular configuration: (edge mask, smoothing) -> SPL.
TABLE_IV_SPL: dict[tuple[bool, bool], float] = {
    (False, False): 0.39,
    (False, True): 0.48,
    (True, False): 0.52,
    (True, True): 0.58,
}

#: The hand-drawn reference lengths (m) the paper's SPL used, where they are reliable (easy world only).
REFERENCE_LENGTHS: dict[tuple[str, str], float] = {
    ("easy", "10m"): 13.94,
    ("easy", "20m"): 31.63,
    ("easy", "30m"): 39.82,
}
