"""Drive an :class:`EKF` at its configured rate over a recorded or simulated measurement stream."""

from __future__ import annotations

from collections.abc import Iterable

from stack.localization.ekf import EKF, FilterState
from stack.localization.measurements import Measurement


def run_filter(
    stream: Iterable[tuple[float, str, Measurement]], ekf: EKF, *, rate_hz: float | None = None
) -> list[FilterState]:
    """Feed ``(arrival_time, sensor, measurement)`` items (in arrival order) and step the filter every
    ``1 / rate_hz`` s of arrival time (default: the config's frequency), as robot_localization's timer does.

    Returns the estimate at each tick (predicted to the tick time). Measurements keep their own stamps, so
    late ones go through the filter's history.
    """
    period = 1.0 / (rate_hz or ekf.config.frequency)
    track: list[FilterState] = []
    next_tick: float | None = None
    for arrival, sensor, meas in stream:
        if next_tick is None:
            next_tick = arrival + period
        while arrival > next_tick:
            track.append(ekf.step(next_tick))
            next_tick += period
        ekf.add(sensor, meas)
    if next_tick is not None:
        track.append(ekf.step(next_tick))
        last = ekf.last_pending_stamp()
        if last is not None:  # stamps later than the last arrival: flush them
            track.append(ekf.step(last))
    return track
