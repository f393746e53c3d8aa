"""What the frequency benchmark records on a running service, and the statistics it derives.

:class:`StepRecorder` is a runner observer (``runner.add_observer``): for every stage step that ran it keeps
the step's wall time and CPU time and whether it produced an output; for every sensor sample (``scan``,
``frame``) and costmap (``map``) published it keeps the moment it was seen. The functions below turn those
records into per-stage rates and latencies over a measurement window, and into the sensor -> costmap chain
("end to end"): a costmap names the sensor sample it was built from by its stamp (``MapSnapshot.output.t``
is the cloud's stamp, which is the scan's or the camera frame's), so each costmap is matched exactly to the
sample behind it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.runtime import RunnerObserver

#: Topics whose publications carry a sensor sample (stamp ``value.t``) that mapping turns into a costmap.
SENSOR_TOPICS = ("scan", "frame")


@dataclass(frozen=True)
class StepRecord:
    """One stage step: runner time ``t`` it began, wall and CPU seconds it took, whether it produced."""

    t: float
    wall_s: float
    cpu_s: float
    produced: bool


@dataclass
class LiveRecords:
    """Everything a :class:`StepRecorder` saw (filled on the stage threads)."""

    steps: dict[str, list[StepRecord]] = field(default_factory=dict)
    #: topic -> [(runner time seen, sample stamp)]
    sensor: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    #: [(runner time seen, stamp of the sensor sample behind the costmap)]
    maps: list[tuple[float, float]] = field(default_factory=list)


class StepRecorder(RunnerObserver):
    """Records every step and every sensor / costmap publication, timed with ``clock`` (the runner's)."""

    def __init__(self, clock: Callable[[], float]):
        self.clock = clock
        self.records = LiveRecords()
        self._lock = threading.Lock()

    def on_step(self, stage: str, t: float, outputs: dict[str, Any], cpu_s: float) -> None:
        # the runner calls this right after the step returns: now - t is the step's wall time
        rec = StepRecord(t, max(self.clock() - t, 0.0), cpu_s, bool(outputs))
        with self._lock:
            self.records.steps.setdefault(stage, []).append(rec)

    def on_publish(self, topic: str, value: Any, t: float) -> None:  # noqa: ARG002 - t is the step's start
        if topic in SENSOR_TOPICS:
            with self._lock:
                self.records.sensor.setdefault(topic, []).append((self.clock(), float(value.t)))
        elif topic == "map":
            with self._lock:
                self.records.maps.append((self.clock(), float(value.output.t)))


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _ms(value: float | None) -> float | None:
    return None if value is None else round(value * 1000.0, 2)


def stage_stats(steps: list[StepRecord], t0: float, t1: float) -> dict[str, Any]:
    """A stage's figures over the window ``[t0, t1)`` of runner time: ``hz`` (outputs per second),
    ``outputs``, ``steps`` (steps that ran, with or without output), median / p95 wall ms and median CPU ms of
    the steps that produced an output, and ``max_hz_from_step`` (1 / median wall time)."""
    window = [s for s in steps if t0 <= s.t < t1]
    produced = [s for s in window if s.produced]
    wall = [s.wall_s for s in produced]
    med = _percentile(wall, 50)
    return {
        "hz": round(len(produced) / max(t1 - t0, 1e-9), 2),
        "outputs": len(produced),
        "steps": len(window),
        "step_ms_median": _ms(med),
        "step_ms_p95": _ms(_percentile(wall, 95)),
        "cpu_ms_median": _ms(_percentile([s.cpu_s for s in produced], 50)),
        "max_hz_from_step": None if not med else round(1.0 / med, 1),
    }


def chain_stats(records: LiveRecords, topic: str, t0: float, t1: float) -> dict[str, Any]:
    """The ``topic`` -> costmap chain over ``[t0, t1)``: ``hz`` is the number of distinct ``topic`` samples
    whose costmap was published in the window, per second (mapping steps only on a new cloud and perception
    only on a new sample, so each costmap stands for one sample); ``latency_ms_*`` from the sample's
    publication to its costmap's; ``sensor_hz`` the samples published; ``reached`` the fraction of those that
    became a costmap, in the window or after it (the rest were superseded while perception or mapping was
    busy)."""
    seen = {stamp: when for when, stamp in records.sensor.get(topic, [])}
    published = [stamp for when, stamp in records.sensor.get(topic, []) if t0 <= when < t1]
    maps = [(when, stamp) for when, stamp in records.maps if t0 <= when < t1 and stamp in seen]
    stamps = {stamp for _, stamp in maps}
    mapped = {stamp for _, stamp in records.maps}  # a sample near t1 may reach its costmap after t1
    latency = [when - seen[stamp] for when, stamp in maps]
    span = max(t1 - t0, 1e-9)
    return {
        "topic": topic,
        "hz": round(len(stamps) / span, 2),
        "costmaps": len(maps),
        "sensor_hz": round(len(published) / span, 2),
        "reached": None if not published else round(len(mapped & set(published)) / len(published), 3),
        "latency_ms_median": _ms(_percentile(latency, 50)),
        "latency_ms_p95": _ms(_percentile(latency, 95)),
    }
