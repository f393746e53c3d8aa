"""Open a recording (ROS 1 ``.bag``, ROS 2 bag folder, bare ``.mcap``) and iterate its raw messages.

``rosbags`` reads every format through its indexes. An MCAP file that lost its summary (a recorder that
crashed or a copy that was cut short) is read instead record by record with ``mcap``'s stream reader, up
to the last complete chunk; other truncated formats are reported and yield nothing.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RawMessage:
    """One serialised message: ``log_time`` (s) is the recorder's receive time."""

    topic: str
    msgtype: str
    log_time: float
    data: bytes


class RecordingTruncated(Exception):
    """The recording ends early; ``reason`` says where and why."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class Recording:
    """A recording's topics, types and raw messages, plus the deserialiser that matches them."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"recording {str(self.path)!r} does not exist")
        self.truncated: str | None = None  #: why the file is read without its index, when it is
        self._reader: AnyReader | None = None
        self._deserialize: Callable[[bytes, str], object] | None = None
        self.topics: dict[str, str] = {}
        try:
            reader = AnyReader([self.path])
            reader.open()
        except Exception as e:  # rosbags raises several types for damaged files
            if self.path.suffix != ".mcap":
                raise RecordingTruncated(f"{self.path.name} cannot be opened: {e}") from e
            self.truncated = (
                f"{self.path.name} has no valid summary ({e}); read up to its last complete chunk"
            )
            self._open_stream()
            return
        self._reader = reader
        self._deserialize = reader.deserialize
        self.topics = {c.topic: c.msgtype for c in reader.connections}

    def _open_stream(self) -> None:
        """A summary-less MCAP: schemas and channels are learnt while its records stream by."""
        self._typestore = get_typestore(Stores.EMPTY)
        self._registered: set[str] = set()
        self._deserialize = self._typestore.deserialize_cdr

    def _iter_stream(self) -> Iterator[RawMessage]:
        from mcap.exceptions import McapError
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader

        schemas: dict[int, Schema] = {}
        channels: dict[int, tuple[str, str]] = {}
        with self.path.open("rb") as f:
            try:
                for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                        if rec.encoding == "ros2msg" and rec.name not in self._registered:
                            self._registered.add(rec.name)
                            self._register(rec.name, rec.data.decode())
                    elif isinstance(rec, Channel):
                        name = schemas[rec.schema_id].name if rec.schema_id in schemas else ""
                        channels[rec.id] = (rec.topic, name)
                        self.topics[rec.topic] = name
                    elif isinstance(rec, Message) and rec.channel_id in channels:
                        topic, msgtype = channels[rec.channel_id]
                        yield RawMessage(topic, msgtype, rec.log_time * 1e-9, bytes(rec.data))
            except (McapError, EOFError, ValueError) as e:
                log.debug("stream read of %s stops: %r", self.path.name, e)

    def _register(self, name: str, text: str) -> None:
        """Register a ros2msg schema (the top type and the ``MSG:`` sections after it)."""
        sep = "=" * 80 + "\n"
        sections = text.split(sep)
        types = dict(get_types_from_msg(sections[0], name))
        for sec in sections[1:]:
            head, _, body = sec.partition("\n")
            sub = head.removeprefix("MSG: ").strip()
            if "/msg/" not in sub:
                sub = sub.replace("/", "/msg/", 1)
            types.update(get_types_from_msg(body, sub))
        self._typestore.register(types)

    def deserialize(self, data: bytes, msgtype: str) -> object:
        assert self._deserialize is not None
        return self._deserialize(data, msgtype)

    def messages(self, topics: set[str] | None = None) -> Iterator[RawMessage]:
        """Raw messages in the file's log-time order; raises :class:`RecordingTruncated` where a damaged
        file stops being readable (after yielding everything before it)."""
        if self._reader is None:
            yield from (m for m in self._iter_stream() if topics is None or m.topic in topics)
            return
        conns = [c for c in self._reader.connections if topics is None or c.topic in topics]
        last = None
        try:
            for conn, t_ns, raw in self._reader.messages(connections=conns):
                last = t_ns * 1e-9
                yield RawMessage(conn.topic, conn.msgtype, last, bytes(raw))
        except Exception as e:  # a chunk cut short or corrupt: everything before it was yielded
            at = "before the first message" if last is None else f"after log time {last:.6f} s"
            raise RecordingTruncated(f"{self.path.name} is unreadable {at}: {e}") from e

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
