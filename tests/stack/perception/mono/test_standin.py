from __future__ import annotations

import numpy as np
import pytest

from stack.perception import SimulatedDepthConfig, SimulatedDepthModel


@pytest.mark.parametrize("tail", [1.0, 1.5])
def test_lowfreq_error_has_the_configured_mean_and_heavier_tails(tail):
    cfg = SimulatedDepthConfig(lowfreq_rel_scale=0.05, lowfreq_tail=tail, lowfreq_cells=64)
    e = np.concatenate([SimulatedDepthModel(cfg.model_copy(update={"seed": s}))._lowfreq(360, 640).ravel()
                        for s in range(3)])  # fmt: skip
    assert np.all(np.isfinite(e))
    assert np.mean(np.abs(e)) == pytest.approx(0.05, rel=0.1)
    # share of pixels beyond the delta1 bound (|log error| > log 1.25): Laplace exp(-0.223 / b) = 1.2 %,
    # p = 1.5: exp(-(0.223 / b')^(2/3)) with b' = b / Gamma(2.5) = 3.8 %
    beyond = np.mean(np.abs(e) > np.log(1.25))
    expected = 0.012 if tail == 1.0 else 0.038
    assert beyond == pytest.approx(expected, rel=0.35)
