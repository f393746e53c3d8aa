"""Synthetic terrains with obstacles for the ground filter's tests: points and their true labels."""

from __future__ import annotations

import numpy as np

SIZE = 18.0  # metres, the square the points cover


def surface(xy: np.ndarray, amplitude: float) -> np.ndarray:
    """Rolling hills: +-``amplitude`` metres over 14 m x 18 m wavelengths (the generator's rolling family)."""
    return amplitude * np.sin(2 * np.pi * xy[:, 0] / 14.0) * np.cos(2 * np.pi * xy[:, 1] / 18.0)


def terrain_with_obstacles(
    amplitude: float, *, seed: int = 0, density: float = 16.0
) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3), obstacle (N,) bool): ground at ``density`` points / m2 and ten boxes and five trunks
    standing on it, their points from 0.1 m above the local ground to their tops (0.5-1.5 m boxes, 2 m
    trunks). The robot's 1.9 x 1.2 m footprint plus 1 m around the centre is kept free of obstacles."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, SIZE, (int(density * SIZE * SIZE), 2))
    ground = np.column_stack([xy, surface(xy, amplitude) + rng.normal(0.0, 0.01, len(xy))])
    parts = [ground]
    centre = np.array([SIZE / 2, SIZE / 2])
    placed = 0
    while placed < 15:
        c = rng.uniform(2.0, SIZE - 2.0, 2)
        if np.all(np.abs(c - centre) < 3.5):
            continue
        base = float(surface(c[None], amplitude)[0])
        if placed < 10:  # a box: sides and top
            half, top = rng.uniform(0.25, 0.5), rng.uniform(0.5, 1.5)
            u = rng.uniform(-half, half, (600, 2))
            side = rng.integers(0, 4, 600)
            u[side == 0, 0], u[side == 1, 0] = -half, half
            u[side == 2, 1], u[side == 3, 1] = -half, half
            z = rng.uniform(0.1, top, 600)
            lid = rng.uniform(-half, half, (150, 2))
            pts = np.vstack(
                [np.column_stack([c + u, base + z]), np.column_stack([c + lid, np.full(150, base + top)])]
            )
        else:  # a trunk
            a = rng.uniform(0.0, 2 * np.pi, 500)
            pts = np.column_stack(
                [c + 0.2 * np.column_stack([np.cos(a), np.sin(a)]), base + rng.uniform(0.1, 2.0, 500)]
            )
        parts.append(pts)
        placed += 1
    points = np.vstack(parts)
    obstacle = np.zeros(len(points), dtype=bool)
    obstacle[len(ground) :] = True
    return points, obstacle
