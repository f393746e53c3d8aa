"""What DDS discovery reports (the built-in DCPSPublication / DCPSSubscription topics), as project types."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

from cyclonedds.core import Policy

from stack.ros2.names import ros_topic, ros_type
from stack.ros2.qos import Durability, History, Reliability


@dataclass(frozen=True)
class Endpoint:
    """A reader or writer as DDS discovery reports it (ours included)."""

    topic: str  #: DDS topic name, ``rt/...`` for ROS topics
    type_name: str  #: DDS type name, ``pkg::msg::dds_::Type_`` for ROS types
    kind: Literal["pub", "sub"]
    reliability: Reliability
    durability: Durability | Literal["transient", "persistent"]
    history: History | None  #: None when the remote did not announce it
    depth: int | None  #: keep_last depth
    local: bool  #: created by this node's participant

    @property
    def ros_topic(self) -> str:
        return ros_topic(self.topic)

    @property
    def ros_type(self) -> str:
        return ros_type(self.type_name)


class TypeMismatch(NamedTuple):
    """A publisher on one of our subscribed topics under another type (DDS never delivers its samples)."""

    topic: str  #: ROS topic name
    our_type: str  #: ROS type name we subscribe with
    their_type: str  #: the type name the publisher announced (ROS form where it follows the convention)


def endpoint_from_dcps(ep, kind: Literal["pub", "sub"], local: bool) -> Endpoint:
    """A Cyclone ``DcpsEndpoint`` sample as an :class:`Endpoint`."""
    qos = ep.qos
    rel = qos[Policy.Reliability] if Policy.Reliability in qos else None
    dur = qos[Policy.Durability] if Policy.Durability in qos else None
    hist = qos[Policy.History] if Policy.History in qos else None
    # DDS defaults when a policy is not announced: readers best effort, writers reliable, volatile
    reliability = (
        ("reliable" if kind == "pub" else "best_effort")
        if rel is None
        else ("best_effort" if rel == Policy.Reliability.BestEffort else "reliable")
    )
    durability = {
        None: "volatile",
        Policy.Durability.Volatile: "volatile",
        Policy.Durability.TransientLocal: "transient_local",
        Policy.Durability.Transient: "transient",
        Policy.Durability.Persistent: "persistent",
    }[dur]
    if hist is None:
        history, depth = None, None
    elif hist == Policy.History.KeepAll:
        history, depth = "keep_all", None
    else:
        history, depth = "keep_last", hist.depth
    return Endpoint(ep.topic_name, ep.type_name, kind, reliability, durability, history, depth, local)
