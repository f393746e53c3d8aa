"""The oracle reference path on small worlds built in code."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.bench import OracleConfig, OracleError, compute_oracle_path, oracle_path
from stack.worlds import parse_world, rectangle_corners


def _world(obstacles: list[dict], goal=(10.0, 0.0)) -> object:
    return parse_world(
        {
            "name": "tiny",
            "terrain": {"kind": "flat", "extent": [-3.0, 13.0, -6.0, 6.0]},
            "obstacles": obstacles,
            "goals": {"g": {"x": goal[0], "y": goal[1]}},
        }
    )


WALL = {"kind": "box", "id": "wall", "x": 5.0, "y": 0.0, "z": 0.5, "size": [1.0, 4.0, 1.0]}


def _clearance(points: np.ndarray, poly: np.ndarray) -> float:
    """Smallest distance from the densely sampled path to a convex polygon's boundary."""
    samples = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = int(np.ceil(np.linalg.norm(b - a) / 0.01)) + 1
        samples.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
    p = np.vstack(samples)
    d = np.full(len(p), np.inf)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        e = b - a
        t = np.clip(((p - a) @ e) / (e @ e), 0, 1)
        d = np.minimum(d, np.linalg.norm(p - (a + t[:, None] * e), axis=1))
    return float(d.min())


def test_free_world_gives_the_straight_line():
    w = _world([])
    p = compute_oracle_path(w, (10.0, 0.0))
    assert p.length == pytest.approx(10.0, abs=1e-9)
    assert len(p.points) == 2
    np.testing.assert_allclose(p.points[0], [0.0, 0.0])
    np.testing.assert_allclose(p.points[-1], [10.0, 0.0])


def test_path_goes_around_a_wall_with_the_robot_clearance():
    w = _world([WALL])
    p = compute_oracle_path(w, (10.0, 0.0))
    # analytic shortest path around the wall grown by 0.6 m (rounded corners):
    # tangent, arc, edge, arc, tangent
    r, c = 0.6, np.array([4.5, 2.0])
    d = float(np.linalg.norm(c))
    tangent = math.sqrt(d * d - r * r)
    theta = math.atan2(c[1], c[0]) + math.asin(r / d)  # heading of the tangent = angle of the arc to the top
    analytic = 2 * tangent + 2 * r * theta + 1.0  # = 11.424 m
    assert analytic < p.length < analytic + 0.15
    poly = rectangle_corners(5.0, 0.0, 0.0, 1.0, 4.0)
    assert _clearance(p.points, poly) >= 0.6 - 0.1 * math.sqrt(2) / 2  # cell-centre discretisation
    assert p.grid_length >= p.length - 1e-9
    np.testing.assert_allclose(p.points[[0, -1]], [[0.0, 0.0], [10.0, 0.0]])


def test_gap_narrower_than_the_robot_is_not_taken():
    # two boxes leave a 1.0 m gap on the straight line (the robot is 1.2 m wide): the path goes around
    top = {"kind": "box", "id": "top", "x": 5.0, "y": 2.75, "z": 0.5, "size": [1.0, 4.5, 1.0]}
    bottom = {"kind": "box", "id": "bottom", "x": 5.0, "y": -2.5, "z": 0.5, "size": [1.0, 4.0, 1.0]}
    p = compute_oracle_path(_world([top, bottom]), (10.0, 0.0))
    assert np.abs(p.points[:, 1]).max() > 4.0
    # with no clearance the 1.0 m gap is open: straight line
    q = compute_oracle_path(_world([top, bottom]), (10.0, 0.0), config=OracleConfig(clearance=0.0))
    assert q.length == pytest.approx(10.0, abs=1e-6)


def test_enclosed_goal_raises():
    box = [
        {"kind": "wall", "id": f"w{k}", "x": x, "y": y, "z": 0.5, "size": list(s)}
        for k, (x, y, s) in enumerate(
            [(10, 2, (4.2, 0.2, 1)), (10, -2, (4.2, 0.2, 1)), (8, 0, (0.2, 4.2, 1)), (12, 0, (0.2, 4.2, 1))]
        )
    ]
    with pytest.raises(OracleError):
        compute_oracle_path(_world(box), (10.0, 0.0))


def test_cached_on_disk_and_keyed_by_content(tmp_path):
    w = _world([WALL])
    a = oracle_path(w, (10.0, 0.0), cache=tmp_path)
    files = list((tmp_path / "oracle").glob("*.json"))
    assert len(files) == 1 and files[0].stem == a.key
    b = oracle_path(w, (10.0, 0.0), cache=tmp_path)
    np.testing.assert_allclose(a.points, b.points, atol=1e-4)
    assert b.length == a.length
    # another world content or another parameter: another key, another file
    w2 = _world([{**WALL, "y": 0.5}])
    c = oracle_path(w2, (10.0, 0.0), cache=tmp_path)
    d = oracle_path(w, (10.0, 0.0), cache=tmp_path, config=OracleConfig(clearance=0.8))
    assert len({a.key, c.key, d.key}) == 3
    assert d.length > a.length
    assert len(list((tmp_path / "oracle").glob("*.json"))) == 3
