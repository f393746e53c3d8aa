"""Temporal smoothing of the (scale, shift) fit: an exponential moving average.

Convention (the released LARIAD/Offroad-Nav code, ``utils.ExponentialMovingAverage``):
``ema_t = alpha * ema_{t-1} + (1 - alpha) * x_t``, i.e. ``alpha`` weights the PREVIOUS value;
alpha = 0.8 keeps 80 % of the history each frame. The first sample initialises the average.
"""

from __future__ import annotations


class ScaleShiftEMA:
    """EMA over (scale, shift); ``alpha`` in [0, 1) may be changed live between updates."""

    def __init__(self, alpha: float = 0.8) -> None:
        self.alpha = alpha
        self.value: tuple[float, float] | None = None

    def update(self, scale: float, shift: float) -> tuple[float, float]:
        """Fold in one new fit; returns the smoothed (scale, shift)."""
        if not 0.0 <= self.alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {self.alpha}")
        if self.value is None:
            self.value = (float(scale), float(shift))
        else:
            a = self.alpha
            s0, b0 = self.value
            self.value = (a * s0 + (1.0 - a) * float(scale), a * b0 + (1.0 - a) * float(shift))
        return self.value

    def reset(self) -> None:
        """Forget the history (called when smoothing or the perception mode is toggled)."""
        self.value = None
