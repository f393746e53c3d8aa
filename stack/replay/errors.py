"""Errors of a recorded drive: one bad message names its topic, its stamp and what is wrong with it."""

from __future__ import annotations

from typing import Literal

#: What can be wrong with one message or with the recording itself.
IssueKind = Literal[
    "unknown_encoding",  # an Image / CompressedImage encoding the converters do not read
    "no_xyz",  # a PointCloud2 without x, y and z fields
    "bad_message",  # a message whose fields contradict each other (sizes, steps, datatypes)
    "decode_error",  # a payload the deserialiser could not read
    "gap",  # a topic was silent for much longer than its usual period
    "out_of_order",  # a topic's stamp went backwards (reordered when within the window)
    "late",  # a stamp older than what playback already yielded: dropped
    "truncated",  # the file ends early (no index / summary, or cut inside a record)
    "unsupported_type",  # a topic of a type no converter reads (reported once, skipped)
    "missing_transform",  # a tf lookup failed
]


class RecordingError(ValueError):
    """One message of a recording cannot be converted: ``topic``, header ``stamp`` (s) and ``reason``."""

    def __init__(self, topic: str, stamp: float | None, reason: str, kind: IssueKind = "bad_message"):
        self.topic = topic
        self.stamp = stamp
        self.reason = reason
        self.kind: IssueKind = kind
        at = "unknown time" if stamp is None else f"t={stamp:.6f} s"
        super().__init__(f"{topic or '<no topic>'} at {at}: {reason}")


class TransformError(LookupError):
    """A tf lookup that cannot be answered: names the two frames, the time and why."""

    def __init__(self, target: str, source: str, t: float | None, reason: str):
        self.target = target
        self.source = source
        self.t = t
        self.reason = reason
        at = "latest" if t is None else f"t={t:.6f} s"
        super().__init__(f"no transform {source!r} -> {target!r} at {at}: {reason}")
