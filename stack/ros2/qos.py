"""QoS profiles per endpoint, as ROS 2 tools expect them.

A DDS reader and writer match only when the writer offers at least what the reader requests: a best-effort
writer never reaches a reliable reader (ros2_control's ``cmd_vel`` reader), a volatile writer never reaches
a transient-local reader (RViz's map display). Every profile uses XCDR1, the encoding ROS 2 Humble speaks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from cyclonedds.core import Policy
from cyclonedds.qos import Qos as CycloneQos
from cyclonedds.util import duration

Reliability = Literal["reliable", "best_effort"]
Durability = Literal["volatile", "transient_local"]
History = Literal["keep_last", "keep_all"]

#: How long a reliable writer may block on a full history (rmw_cyclonedds' default).
_MAX_BLOCKING_MS = 100


@dataclass(frozen=True)
class Qos:
    """One endpoint's quality of service: reliability, durability and history (with its depth)."""

    reliability: Reliability
    durability: Durability
    depth: int = 10
    history: History = "keep_last"

    def __post_init__(self) -> None:
        if self.history == "keep_last" and not 1 <= self.depth <= 10_000:
            raise ValueError(f"depth {self.depth}: keep_last needs a depth of 1..10000")

    def to_cyclone(self) -> CycloneQos:
        """The Cyclone DDS QoS of a reader or writer with this profile."""
        reliability = (
            Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=_MAX_BLOCKING_MS))
            if self.reliability == "reliable"
            else Policy.Reliability.BestEffort
        )
        durability = (
            Policy.Durability.TransientLocal
            if self.durability == "transient_local"
            else Policy.Durability.Volatile
        )
        keep_all = self.history == "keep_all"
        history = Policy.History.KeepAll if keep_all else Policy.History.KeepLast(self.depth)
        return CycloneQos(
            reliability,
            durability,
            history,
            Policy.DataRepresentation(use_cdrv0_representation=True, use_xcdrv2_representation=False),
        )


#: Sensor data (ROS 2's ``SensorDataQoS``): best effort, volatile, keep last 5.
SENSOR = Qos("best_effort", "volatile", 5)
#: Velocity commands: reliable (ros2_control's reader is), volatile, keep last 1 (only the newest matters).
COMMAND = Qos("reliable", "volatile", 1)
#: Latched state (maps, costmaps, tf_static): reliable, transient local, keep last 1, so a late subscriber
#: such as RViz's map display gets the current one at once.
LATCHED = Qos("reliable", "transient_local", 1)
#: Everything else (paths, goals, diagnostics, tf): reliable, volatile, keep last 10 (ROS 2's default).
RELIABLE = Qos("reliable", "volatile", 10)
