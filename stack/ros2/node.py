"""A small ROS 2 participant over Cyclone DDS: publishers, subscriptions with callbacks, and what discovery
sees (endpoints, and publishers of a subscribed topic under another type, which DDS never matches).

ROS 2's wire conventions (:mod:`stack.ros2.names`): a topic ``/cmd_vel`` is the DDS topic ``rt/cmd_vel``; a
type ``geometry_msgs/msg/Twist`` is ``geometry_msgs::msg::dds_::Twist_`` (the message classes carry it).
The node announces itself on ``ros_discovery_info`` as ROS 2 participants do. Subscriptions are served by
one reader thread the node owns; callbacks get ``(msg, receive_monotonic_s)`` and an exception in one is
logged (rate-limited) and counted, never fatal.
"""

from __future__ import annotations

import logging
import re
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import GuardCondition, InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from stack.ros2.config import DdsConfig, cyclone_xml, interface_is_address
from stack.ros2.discovery import Endpoint, TypeMismatch, endpoint_from_dcps
from stack.ros2.domains import DOMAINS, delete_entity
from stack.ros2.msgs import Clock, Gid, NodeEntitiesInfo, ParticipantEntitiesInfo
from stack.ros2.names import dds_topic, ros_topic, ros_type, stamp, to_seconds
from stack.ros2.qos import LATCHED, Qos

log = logging.getLogger(__name__)

_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: where ROS 2 participants announce their nodes and the nodes' readers and writers (no ``rt/`` prefix)
GRAPH_TOPIC = "ros_discovery_info"
#: seconds between repeated logs of a failing callback
_LOG_EVERY_S = 10.0
#: samples taken from one reader before the others get their turn
_TAKE_MAX = 64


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
    decode_errors: int = 0  #: samples that arrived but did not decode (dropped)
    _last_log: float = field(default=-1e9, repr=False)

    def matched(self) -> int:
        """How many writers currently match this subscription's reader."""
        return len(self.reader.get_matched_publications())


class Publisher:
    """One writer: ``publish(msg)`` serialises and sends a message of its type."""

    def __init__(
        self, topic: str, msg_type: type[IdlStruct], qos: Qos, writer: DataWriter, node: Ros2Node
    ) -> None:
        self.topic, self.msg_type, self.qos = topic, msg_type, qos
        self._writer, self._node = writer, node
        self.published = 0

    def publish(self, msg: IdlStruct) -> None:
        """Send ``msg`` (TypeError if it is not of this publisher's type, RuntimeError once the node is
        closed)."""
        if not isinstance(msg, self.msg_type):
            raise TypeError(f"{self.topic}: publishes {self.msg_type.__name__}, got {type(msg).__name__}")
        if self._node.closed:
            raise RuntimeError(f"{self.topic}: node {self._node.name} is closed")
        self._writer.write(msg)
        self.published += 1

    def matched(self) -> int:
        """How many readers currently match this writer."""
        return len(self._writer.get_matched_subscriptions())


def _check_interface(interface: str | None) -> None:
    """A named interface must exist on this host (ValueError listing those that do)."""
    if interface is None or interface_is_address(interface):
        return
    names = [n for _, n in socket.if_nameindex()]
    if interface not in names:
        raise ValueError(f"dds.interface {interface!r}: no such network interface here ({', '.join(names)})")


def _gid(guid) -> Gid:
    """A DDS GUID (16 bytes) as ROS 2 Humble's 24-byte gid."""
    return Gid(data=guid.bytes + bytes(8))


class Ros2Node:
    """A DDS participant speaking ROS 2: ``subscribe``, ``publisher``, ``endpoints``, ``type_mismatches``."""

    def __init__(self, config: DdsConfig, name: str = "offroad_nav") -> None:
        if not _NODE_NAME.fullmatch(name):
            raise ValueError(f"node name {name!r}: letters, digits and _, not starting with a digit")
        _check_interface(config.interface)
        self.config, self.name = config, name
        self._domain_id = config.domain_id
        DOMAINS.acquire(config.domain_id, cyclone_xml(config))
        try:
            self._participant = DomainParticipant(config.domain_id)
        except Exception:
            DOMAINS.release(config.domain_id)
            raise
        self._lock = threading.Lock()
        self._closed = False
        self._topics: dict[str, Topic] = {}
        self._subs: list[Subscription] = []
        self._pubs: list[Publisher] = []
        self._sim_time: float = 0.0
        try:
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
            graph = Topic(self._participant, GRAPH_TOPIC, ParticipantEntitiesInfo)
            self._graph = DataWriter(self._participant, graph, qos=LATCHED.to_cyclone())
            self._announce()
        except Exception:
            delete_entity(self._participant)
            DOMAINS.release(config.domain_id)
            raise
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
        self._announce()
        return sub

    def publisher(self, topic: str, msg_type: type[IdlStruct], qos: Qos) -> Publisher:
        """A writer of ``msg_type`` on ``topic`` with ``qos``."""
        t = self._topic(topic, msg_type)
        pub = Publisher(topic, msg_type, qos, DataWriter(self._participant, t, qos=qos.to_cyclone()), self)
        with self._lock:
            self._pubs.append(pub)
        self._announce()
        return pub

    def _announce(self) -> None:
        """Tell the ROS 2 graph this participant holds node ``name`` with these readers and writers."""
        with self._lock:
            readers = [_gid(s.reader.guid) for s in self._subs]
            writers = [_gid(p._writer.guid) for p in self._pubs]
        node = NodeEntitiesInfo(
            node_namespace="/", node_name=self.name, reader_gid_seq=readers, writer_gid_seq=writers
        )
        info = ParticipantEntitiesInfo(gid=_gid(self._participant.guid), node_entities_info_seq=[node])
        self._graph.write(info)

    # -- the reader thread -------------------------------------------------------------------------------

    def _serve(self) -> None:
        while True:
            self._waitset.wait(1_000_000_000)
            self._wake.set(False)
            with self._lock:
                if self._closed:
                    return
                subs = list(self._subs)
            for sub in subs:
                self._drain(sub)
                if self._closed:  # closed from a callback: the readers are gone
                    return

    def _drain(self, sub: Subscription) -> None:
        # one sample per take, so a sample that does not decode costs only itself
        for _ in range(_TAKE_MAX):
            try:
                samples = sub.reader.take(N=1, condition=sub.condition)
            except Exception:  # already taken off the reader: count it and go on
                if self._closed:
                    return
                sub.decode_errors += 1
                self._log_failure(sub, "a sample did not decode")
                continue
            if not samples:
                return
            msg = samples[0]
            if not isinstance(msg, sub.msg_type):  # dispose / unregister notifications carry no data
                continue
            sub.received += 1
            try:
                sub.callback(msg, time.monotonic())
            except Exception:
                sub.callback_errors += 1
                self._log_failure(sub, "its callback raised")

    def _log_failure(self, sub: Subscription, what: str) -> None:
        now = time.monotonic()
        if now - sub._last_log >= _LOG_EVERY_S:
            sub._last_log = now
            failures = sub.callback_errors + sub.decode_errors
            log.exception("%s: %s (%d failures so far)", sub.topic, what, failures)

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
                    out.append(endpoint_from_dcps(ep, kind, ep.participant_key == me))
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

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Stop the reader thread and delete the participant (and every reader and writer)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._wake.set(True)
        if threading.current_thread() is not self._thread:  # close() from a callback: the thread ends itself
            self._thread.join(timeout=5.0)
        delete_entity(self._participant)
        DOMAINS.release(self._domain_id)

    def __enter__(self) -> Ros2Node:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


__all__ = [
    "GRAPH_TOPIC",
    "Endpoint",
    "Publisher",
    "Ros2Node",
    "Subscription",
    "TypeMismatch",
    "dds_topic",
    "ros_topic",
    "ros_type",
    "stamp",
    "to_seconds",
]
