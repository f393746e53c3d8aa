"""Heightfields of the procedural worlds: rolling hills and ramps to a plateau.

Every heightfield is sampled on the arena at ``TERRAIN_RESOLUTION`` and shifted so that the ground under
the start (odom origin) is at z = 0, as the world format requires.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Sample spacing of generated heightfields (m); the paper's hard world uses the same.
TERRAIN_RESOLUTION = 0.25


@dataclass(frozen=True)
class Arena:
    """The rectangle the robot drives in (m, odom): x in [xmin, xmax], y in [-half_width, half_width]."""

    xmin: float = -6.0
    xmax: float = 52.0
    half_width: float = 15.0

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.xmax, -self.half_width, self.half_width)

    def sample_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Sample coordinates (ny, nx) of the heightfield, sample [0][0] at (xmin, -half_width)."""
        nx = round((self.xmax - self.xmin) / TERRAIN_RESOLUTION) + 1
        ny = round(2 * self.half_width / TERRAIN_RESOLUTION) + 1
        xs = self.xmin + np.arange(nx) * TERRAIN_RESOLUTION
        ys = -self.half_width + np.arange(ny) * TERRAIN_RESOLUTION
        return np.meshgrid(xs, ys)


def _zero_at_origin(h: np.ndarray, arena: Arena) -> np.ndarray:
    j = round(-arena.xmin / TERRAIN_RESOLUTION)
    i = round(arena.half_width / TERRAIN_RESOLUTION)
    return (h - h[i, j]).astype(np.float32)


def rolling(arena: Arena, rng: np.random.Generator, *, amplitude: float, wavelength: float) -> np.ndarray:
    """Hills (ny, nx) float32: six plane waves of wavelengths 0.7-1.3 x ``wavelength`` in random
    directions and phases, scaled so that the highest |height - mean| is ``amplitude``."""
    x, y = arena.sample_grid()
    h = np.zeros_like(x)
    for _ in range(6):
        lam = wavelength * rng.uniform(0.7, 1.3)
        ang = rng.uniform(0.0, math.pi)
        phase = rng.uniform(0.0, 2 * math.pi)
        weight = rng.uniform(0.5, 1.0)
        h += weight * np.sin(2 * math.pi * (x * math.cos(ang) + y * math.sin(ang)) / lam + phase)
    h -= h.mean()
    h *= amplitude / max(float(np.abs(h).max()), 1e-9)
    return _zero_at_origin(h, arena)


def ramp(
    arena: Arena, rng: np.random.Generator, *, slope_deg: float, height: float, heading_deg: float
) -> np.ndarray:
    """A plateau of ``height`` reached by a ramp of ``slope_deg`` up and left by one of the same slope
    down, both along the fall line at ``heading_deg`` from +x; the ramp starts 6-10 m from the start and
    the plateau is 5-10 m long. Planar pieces, so the robot's tilt on a ramp is exactly ``slope_deg``."""
    x, y = arena.sample_grid()
    s = x * math.cos(math.radians(heading_deg)) + y * math.sin(math.radians(heading_deg))
    run = height / math.tan(math.radians(slope_deg))
    s0 = rng.uniform(6.0, 10.0)
    s1 = s0 + run
    s2 = s1 + rng.uniform(5.0, 10.0)
    up = np.clip((s - s0) / run, 0.0, 1.0)
    down = np.clip((s - s2) / run, 0.0, 1.0)
    return _zero_at_origin(height * (up - down), arena)
