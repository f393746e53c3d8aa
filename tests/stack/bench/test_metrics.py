"""SR / SPL / DR against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from stack.bench import (
    RunScore,
    aggregate,
    distance_ratio,
    is_success,
    mean_metrics,
    reference_progress,
    spl_term,
)

# An L-shaped reference: (0, 0) -> (6, 0) -> (6, 4); length 10.
REF = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 4.0]])


def test_success_radius_is_inclusive():
    assert is_success((10.0, 1.9), (10.0, 0.0))
    assert is_success((12.0, 0.0), (10.0, 0.0))  # exactly 2 m
    assert not is_success((10.0, 2.01), (10.0, 0.0))


def test_spl_without_max_can_exceed_one():
    # the paper's SPL: l* / l^ with no max; a run that stops 1 m short of the goal scores > 1
    assert spl_term(True, 10.0, 8.0) == pytest.approx(1.25)
    assert spl_term(True, 10.0, 8.0, clip=True) == pytest.approx(1.0)
    assert spl_term(True, 10.0, 12.5) == pytest.approx(0.8)
    assert spl_term(True, 10.0, 12.5, clip=True) == pytest.approx(0.8)
    assert spl_term(False, 10.0, 5.0) == 0.0


def test_aggregate_hand_computed():
    runs = [
        RunScore(True, 8.0, 10.0, 1.0),  # spl 1.25 (paper) / 1.0 (standard)
        RunScore(True, 12.5, 10.0, 1.0),  # 0.8 / 0.8
        RunScore(False, 4.0, 10.0, 0.3),  # 0 / 0
        RunScore(True, 20.0, 10.0, 1.0),  # 0.5 / 0.5
    ]
    m = aggregate(runs)
    assert m.n == 4
    assert m.sr == pytest.approx(0.75)
    assert m.spl == pytest.approx((1.25 + 0.8 + 0.0 + 0.5) / 4)
    assert m.spl_standard == pytest.approx((1.0 + 0.8 + 0.0 + 0.5) / 4)
    assert m.dr == pytest.approx((1.0 + 1.0 + 0.3 + 1.0) / 4)
    assert np.isnan(aggregate([]).sr)


def test_mean_over_worlds_is_unweighted_and_skips_empty_cells():
    a = aggregate([RunScore(True, 10.0, 10.0, 1.0)])
    b = aggregate([RunScore(False, 1.0, 10.0, 0.5)] * 3)
    m = mean_metrics([a, b, aggregate([])])
    assert m.sr == pytest.approx(0.5)
    assert m.dr == pytest.approx(0.75)
    assert m.n == 4


def test_progress_is_the_projection_of_the_farthest_close_position():
    # robot drove along the first leg to x = 4, 0.5 m to the side: progress 4 / 10
    pos = np.array([[0.0, 0.5], [2.0, 0.5], [4.0, 0.5]])
    assert reference_progress(REF, pos) == pytest.approx(0.4)
    # up the second leg to y = 3, 1.5 m off: progress (6 + 3) / 10
    pos2 = np.vstack([pos, [[7.5, 3.0]]])
    assert reference_progress(REF, pos2) == pytest.approx(0.9)


def test_progress_ignores_positions_farther_than_delta():
    # 2.5 m beside the end of the second leg: too far with delta 2, counted with delta 3
    pos = np.array([[0.0, 0.0], [8.5, 4.0]])
    assert reference_progress(REF, pos, delta=2.0) == pytest.approx(0.0)
    assert reference_progress(REF, pos, delta=3.0) == pytest.approx(1.0)
    assert reference_progress(REF, np.array([[3.0, 5.0]]), delta=2.0) == 0.0


def test_progress_uses_the_nearest_reference_point():
    # (5, 1): nearest reference point is (5, 0) on the first leg (distance 1), not (6, 1) (distance 1 too:
    # ties go to the first segment); at (5.5, 1.2) it is (6, 1.2) on the second leg (0.5 m)
    assert reference_progress(REF, np.array([[5.5, 1.2]])) == pytest.approx(0.72)
    assert reference_progress(REF, np.array([[2.0, -1.0]])) == pytest.approx(0.2)


def test_distance_ratio():
    pos = np.array([[0.0, 0.5], [3.0, 0.5]])
    assert distance_ratio(True, REF, pos) == 1.0
    assert distance_ratio(False, REF, pos) == pytest.approx(0.3)
