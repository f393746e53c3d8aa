"""tools.attribution: the true depth discontinuities, the pixel places and the per-pipeline counts."""

from __future__ import annotations

import numpy as np

from tools.attribution import discontinuity_distance_px


def test_discontinuity_distance_of_a_step_a_ramp_and_the_sky():
    depth = np.full((40, 60), 10.0)
    depth[:, 30:] = 5.0  # a step: columns 29 | 30
    d = discontinuity_distance_px(depth)
    assert d[5, 29] == 0.0 and d[5, 30] == 0.0
    assert d[5, 20] == 9.0 and d[5, 45] == 15.0
    # a smooth ramp (2 % a column) has no discontinuity
    ramp = 10.0 * 1.02 ** np.arange(60)[None, :].repeat(40, axis=0)
    assert np.all(np.isinf(discontinuity_distance_px(ramp)))
    # sky above row 10: the horizon is a discontinuity, along rows
    sky = np.full((40, 60), 8.0)
    sky[:10] = np.inf
    d = discontinuity_distance_px(sky)
    assert d[9, 7] == 0.0 and d[10, 7] == 0.0 and d[30, 7] == 20.0 and d[0, 7] == 9.0
