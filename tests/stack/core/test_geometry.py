"""polyline_length: the one length of a path, a band or a driven trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core import polyline_length


def test_polyline_length_of_an_l_shape():
    ref = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 4.0]])
    assert polyline_length(ref) == pytest.approx(10.0)
    assert polyline_length(ref[:1]) == 0.0
    assert polyline_length(np.zeros((0, 2))) == 0.0


def test_polyline_length_reads_only_x_y_of_poses():
    poses = np.array([[0.0, 0.0, 0.3], [3.0, 4.0, -2.0], [3.0, 4.0, 1.0]])  # (x, y, yaw): yaw ignored
    assert polyline_length(poses) == pytest.approx(5.0)


def test_polyline_length_matches_the_segment_sum_bitwise():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(50, 2)) * 10.0
    expected = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    assert polyline_length(pts) == expected
