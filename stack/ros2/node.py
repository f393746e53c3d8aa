"""A small ROS 2 participant over Cyclone DDS: publishers, subscriptions with callbacks, and what discovery
sees (endpoints, and publishers of a subscribed topic under another type, which DDS never matches).

ROS 2's wire conventions: a topic ``/cmd_vel`` is the DDS topic ``rt/cmd_vel``; a type
``geometry_msgs/msg/Twist`` is ``geometry_msgs::msg::dds_::Twist_`` (the message classes carry it).
Subscriptions are served by one reader thread the node owns; callbacks get ``(msg, receive_monotonic_s)``
and an exception in one is logged (rate-limited) and counted, never fatal.
"""

from __future__ import annotations

import logging
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import (
    GuardCondition,
    InstanceState,
    Policy,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from stack.ros2.config import DdsConfig, cyclone_xml
from stack.ros2.msgs import Clock, Time
from stack.ros2.qos import Durability, History, Qos, Reliability

log = logging.getLogger(__name__)

#: ROS 2 prefixes DDS topics of ROS topics with ``rt/``.
TOPIC_PREFIX = "rt/"
_ROS_NAME = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")
#: seconds between repeated logs of a failing callback
_LOG_EVERY_S = 10.0
#: samples taken per reader and wake-up
_TAKE_MAX = 64


def dds_topic(topic: str) -> str:
    """``/cmd_vel`` (or ``cmd_vel``) -> ``rt/cmd_vel``; ValueError naming the topic if it is no ROS name."""
    if not _ROS_NAME.fullmatch(topic):
        raise ValueError(f"topic {topic!r}: not a ROS 2 topic name (e.g. /points or /camera/image_raw)")
    return TOPIC_PREFIX + topic.lstrip("/")


def ros_topic(dds_name: str) -> str:
    """``rt/cmd_vel`` -> ``/cmd_vel``; other DDS topics unchanged."""
    return "/" + dds_name[len(TOPIC_PREFIX) :] if dds_name.startswith(TOPIC_PREFIX) else dds_name


def ros_type(dds_type: str) -> str:
    """``geometry_msgs::msg::dds_::Twist_`` -> ``geometry_msgs/msg/Twist``; other names unchanged."""
    parts = dds_type.split("::")
    if len(parts) == 4 and parts[2] == "dds_" and parts[3].endswith("_"):
        return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
    return dds_type


def stamp(t: float) -> Time:
    """Seconds (wall or sim clock) -> ``builtin_interfaces/Time`` (floor to the nanosecond)."""
    ns = round(t * 1e9)
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def to_seconds(t: Time) -> float:
    """``builtin_interfaces/Time`` -> seconds."""
    return t.sec + t.nanosec * 1e-9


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


@dataclass
class Subscription:
    """One subscription: its reader, its callback and what it has received."""

    topic: str
    msg_type: type[IdlStruct]
    qos: Qos
    callback: Callable[[IdlStruct, float], None]
    reader: DataReader
    condition: ReadCondition
    received: int = 0  #: samples delivered to the callback
    callback_errors: int = 0  #: callbacks that raised
    _last_log: float = field(default=-1e9, repr=False)

    def matched(self) -> int:
        """How many writers currently match this subscription's reader."""
        return len(self.reader.get_matched_publications())


class Publisher:
    """One writer: ``publish(msg)`` serialises and sends a message of its type."""

    def __init__(self, topic: str, msg_type: type[IdlStruct], qos: Qos, writer: DataWriter) -> None:
        self.topic, self.msg_type, self.qos = topic, msg_type, qos
        self._writer = writer
        self.published = 0

    def publish(self, msg: IdlStruct) -> None:
        """Send ``msg`` (TypeError if it is not of this publisher's type)."""
        if not isinstance(msg, self.msg_type):
            raise TypeError(f"{self.topic}: publishes {self.msg_type.__name__}, got {type(msg).__name__}")
        self._writer.write(msg)
        self.published += 1

    def matched(self) -> int:
        """How many readers currently match this writer."""
        return len(self._writer.get_matched_subscriptions())


class _Domains:
    """One Cyclone domain per domain id and process, shared by the nodes configured identically."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._open: dict[int, tuple[str, Domain, int]] = {}

    def acquire(self, domain_id: int, xml: str) -> None:
        with self._lock:
            if domain_id in self._open:
                have, dom, n = self._open[domain_id]
                if have != xml:
                    raise ValueError(
                        f"DDS domain {domain_id} is already open in this process with another configuration"
                    )
                self._open[domain_id] = (have, dom, n + 1)
            else:
                self._open[domain_id] = (xml, Domain(domain_id, xml), 1)

    def release(self, domain_id: int) -> None:
        with self._lock:
            xml, dom, n = self._open[domain_id]
            if n > 1:
                self._open[domain_id] = (xml, dom, n - 1)
            else:
                del self._open[domain_id]
                _delete(dom)


_DOMAINS = _Domains()


def _delete(entity: object) -> None:
    """Delete a Cyclone entity now (and its children); idempotent, as its finaliser is."""
    entity.__del__()


class Ros2Node:
    """A DDS participant speaking ROS 2: ``subscribe``, ``publisher``, ``endpoints``, ``type_mismatches``."""

    def __init__(self, config: DdsConfig, name: str = "offroad_nav") -> None:
        self.config, self.name = config, name
        self._domain_id = config.domain_id
        _DOMAINS.acquire(config.domain_id, cyclone_xml(config))
        try:
            self._participant = DomainParticipant(config.domain_id)
        except Exception:
            _DOMAINS.release(config.domain_id)
            raise
        self._lock = threading.Lock()
        self._closed = False
        self._topics: dict[str, Topic] = {}
        self._subs: list[Subscription] = []
        self._pubs: list[Publisher] = []
        alive = SampleState.Any | ViewState.Any | InstanceState.Alive
        self._discovery = {
            kind: (reader, ReadCondition(reader, alive))
            for kind, reader in (
                ("pub", BuiltinDataReader(self._participant, BuiltinTopicDcpsPublication)),
                ("sub", BuiltinDataReader(self._participant, BuiltinTopicDcpsSubscription)),
            )
        }
        self._waitset = WaitSet(self._participant)
        self._wake = GuardCondition(self._participant)
        self._waitset.attach(self._wake)
        self._sim_time: float = 0.0
        self._thread = threading.Thread(target=self._serve, name=f"ros2-{name}", daemon=True)
        self._thread.start()
        if config.use_sim_time:
            self.subscribe("/clock", Clock, Qos("best_effort", "volatile", 1), self._on_clock)
        log.info("ROS 2 node %s on DDS domain %d", name, config.domain_id)

    # -- endpoints ---------------------------------------------------------------------------------------

    def _topic(self, topic: str, msg_type: type[IdlStruct]) -> Topic:
        name = dds_topic(topic)
        with self._lock:
            if self._closed:
                raise RuntimeError(f"node {self.name} is closed")
            have = self._topics.get(name)
            if have is None:
                have = self._topics[name] = Topic(self._participant, name, msg_type)
            elif have.data_type is not msg_type:
                raise ValueError(
                    f"topic {topic}: already used with {have.data_type.__name__}, not {msg_type.__name__}"
                )
            return have

    def subscribe(
        self,
        topic: str,
        msg_type: type[IdlStruct],
        qos: Qos,
        callback: Callable[[IdlStruct, float], None],
    ) -> Subscription:
        """Call ``callback(msg, receive_monotonic_s)`` from the node's reader thread for every sample."""
        t = self._topic(topic, msg_type)
        reader = DataReader(self._participant, t, qos=qos.to_cyclone())
        cond = ReadCondition(reader, SampleState.NotRead | ViewState.Any | InstanceState.Any)
        sub = Subscription(topic, msg_type, qos, callback, reader, cond)
        with self._lock:
            self._subs.append(sub)
        self._waitset.attach(cond)
        return sub

    def publisher(self, topic: str, msg_type: type[IdlStruct], qos: Qos) -> Publisher:
        """A writer of ``msg_type`` on ``topic`` with ``qos``."""
        t = self._topic(topic, msg_type)
        pub = Publisher(topic, msg_type, qos, DataWriter(self._participant, t, qos=qos.to_cyclone()))
        with self._lock:
            self._pubs.append(pub)
        return pub

    # -- the reader thread -------------------------------------------------------------------------------

    def _serve(self) -> None:
        while True:
            self._waitset.wait(1_000_000_000)
            with self._lock:
                if self._closed:
                    return
                subs = list(self._subs)
            self._wake.set(False)
            for sub in subs:
                self._drain(sub)

    def _drain(self, sub: Subscription) -> None:
        try:
            samples = sub.reader.take(N=_TAKE_MAX, condition=sub.condition)
        except Exception:  # a sample that does not decode: Cyclone has already dropped it from the reader
            sub.callback_errors += 1
            self._log_failure(sub, "a sample did not decode")
            return
        now = time.monotonic()
        for msg in samples:
            if not isinstance(msg, sub.msg_type):  # dispose / unregister notifications carry no data
                continue
            sub.received += 1
            try:
                sub.callback(msg, now)
            except Exception:
                sub.callback_errors += 1
                self._log_failure(sub, "its callback raised")

    def _log_failure(self, sub: Subscription, what: str) -> None:
        now = time.monotonic()
        if now - sub._last_log >= _LOG_EVERY_S:
            sub._last_log = now
            log.exception("%s: %s (%d failures so far)", sub.topic, what, sub.callback_errors)

    def _on_clock(self, msg: Clock, _rx: float) -> None:
        self._sim_time = to_seconds(msg.clock)

    def now(self) -> float:
        """The node's clock (s): the newest ``/clock`` with ``use_sim_time`` (0 before the first), else the
        wall clock."""
        return self._sim_time if self.config.use_sim_time else time.time()

    # -- discovery ---------------------------------------------------------------------------------------

    def endpoints(self) -> list[Endpoint]:
        """Every reader and writer discovery currently knows on this domain, ours included (Cyclone's own
        built-in ``DCPS*`` readers left out)."""
        me = self._participant.guid
        out = []
        for kind, (reader, cond) in self._discovery.items():
            for ep in reader.read(N=100_000, condition=cond):
                if not ep.topic_name.startswith("DCPS"):
                    out.append(_endpoint(ep, kind, ep.participant_key == me))
        return out

    def type_mismatches(self) -> list[TypeMismatch]:
        """Remote publishers on a topic we subscribe to, announced under a type name other than ours."""
        with self._lock:
            ours = {dds_topic(s.topic): (s.topic, s.msg_type.__idl_typename__) for s in self._subs}
        found = set()
        for ep in self.endpoints():
            if ep.kind == "pub" and ep.topic in ours and ep.type_name != ours[ep.topic][1]:
                topic, type_name = ours[ep.topic]
                found.add(TypeMismatch(topic, ros_type(type_name), ros_type(ep.type_name)))
        return sorted(found)

    # -- shutdown ----------------------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the reader thread and delete the participant (and every reader and writer)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._wake.set(True)
        self._thread.join(timeout=5.0)
        _delete(self._participant)
        _DOMAINS.release(self._domain_id)

    def __enter__(self) -> Ros2Node:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _endpoint(ep, kind: Literal["pub", "sub"], local: bool) -> Endpoint:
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
