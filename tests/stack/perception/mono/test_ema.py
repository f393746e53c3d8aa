from __future__ import annotations

import pytest

from stack.perception import ScaleShiftEMA


def test_ema_equation_weights_the_previous_value_by_alpha():
    ema = ScaleShiftEMA(alpha=0.8)
    assert ema.update(2.0, 1.0) == (2.0, 1.0)  # first sample initialises
    s, b = ema.update(4.0, -1.0)
    assert s == pytest.approx(0.8 * 2.0 + 0.2 * 4.0)
    assert b == pytest.approx(0.8 * 1.0 + 0.2 * -1.0)
    ema.alpha = 0.5  # live change
    s2, _ = ema.update(0.0, 0.0)
    assert s2 == pytest.approx(0.5 * s)
    ema.reset()
    assert ema.update(7.0, 3.0) == (7.0, 3.0)
    ema.alpha = 1.0
    with pytest.raises(ValueError):
        ema.update(1.0, 1.0)
