"""The scalar roll-pitch-yaw matrix against scipy, bit for bit."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stack.core import rpy_to_matrix


def _scipy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return Rotation.from_euler("xyz", (roll, pitch, yaw)).as_matrix()


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype == np.float64 and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_rpy_matrix_is_scipys_to_the_bit_on_random_angles() -> None:
    rng = np.random.default_rng(3)
    angles = np.concatenate([rng.uniform(-7.0, 7.0, (3000, 3)), rng.normal(0.0, 0.05, (3000, 3))])
    for roll, pitch, yaw in angles:
        assert _same_bits(rpy_to_matrix(roll, pitch, yaw), _scipy(roll, pitch, yaw))


def test_rpy_matrix_keeps_scipys_signed_zeros_and_special_angles() -> None:
    special = [0.0, -0.0, math.pi, -math.pi, 0.5 * math.pi, -0.5 * math.pi, 2.0 * math.pi, 1e-300, -1e-9]
    for roll, pitch, yaw in itertools.product(special, repeat=3):
        assert _same_bits(rpy_to_matrix(roll, pitch, yaw), _scipy(roll, pitch, yaw)), (roll, pitch, yaw)


@pytest.mark.parametrize("value", [np.float32(0.3), np.float64(-1.2), 2])
def test_rpy_matrix_takes_numpy_scalars_and_ints_as_scipy_does(value: float) -> None:
    assert _same_bits(rpy_to_matrix(value, 0.1, value), _scipy(value, 0.1, value))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_rpy_matrix_of_non_finite_angles_matches_scipy(bad: float) -> None:
    np.testing.assert_array_equal(rpy_to_matrix(0.1, bad, 0.2), _scipy(0.1, bad, 0.2))
