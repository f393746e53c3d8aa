"""Scalar rotation conversions (rpy -> matrix, matrix -> quaternion, SO(3) log) against scipy, to the bit."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stack.core import matrix_to_quat, rpy_to_matrix
from stack.core.transforms import rotation_vector


def _scipy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return Rotation.from_euler("xyz", (roll, pitch, yaw)).as_matrix()


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype == np.float64 and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_rpy_matrix_is_scipys_to_the_bit_on_random_angles() -> None:
    rng = np.random.default_rng(3)
    angles = np.concatenate([rng.uniform(-7.0, 7.0, (1500, 3)), rng.normal(0.0, 0.05, (1500, 3))])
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


def _rotations(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Rotation matrices as the stack makes them: from rpy (wide and near zero) and products of two."""
    angles = np.concatenate([rng.uniform(-4.0, 4.0, (n, 3)), rng.normal(0.0, 1e-3, (n, 3))])
    mats = [rpy_to_matrix(*a) for a in angles]
    mats += [a.T @ b for a, b in zip(mats[: n // 2], mats[n // 2 : n], strict=True)]
    special = [0.0, math.pi, -0.5 * math.pi, 0.5 * math.pi]
    mats += [rpy_to_matrix(*a) for a in itertools.product(special, repeat=3)]
    return mats


def test_matrix_to_quat_is_scipys_to_the_bit() -> None:
    for R in _rotations(np.random.default_rng(4), 600):
        ref = Rotation.from_matrix(R, assume_valid=True).as_quat()
        assert _same_bits(matrix_to_quat(R), ref)
        # these matrices are orthogonal within scipy's 1e-12, so its checked path gives the same quaternion
        assert _same_bits(ref, Rotation.from_matrix(R).as_quat())


def test_rotation_vector_is_scipys_to_the_bit() -> None:
    mats = _rotations(np.random.default_rng(6), 600)
    mats.append(np.eye(3))
    for R in mats:
        assert _same_bits(rotation_vector(R), Rotation.from_matrix(R, assume_valid=True).as_rotvec())


def test_quat_and_rotation_vector_of_a_non_finite_matrix_match_scipy() -> None:
    R = np.eye(3)
    R[0, 1] = math.nan
    np.testing.assert_array_equal(matrix_to_quat(R), Rotation.from_matrix(R, assume_valid=True).as_quat())
    np.testing.assert_array_equal(rotation_vector(R), Rotation.from_matrix(R, assume_valid=True).as_rotvec())
