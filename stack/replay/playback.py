"""Play a recorded drive back as project types, in header-stamp order across topics.

A bad message never ends playback: it is reported (logged, rate-limited, and counted in
:class:`PlaybackReport`) and skipped. Reported: gaps, out-of-order and late stamps, unknown encodings,
PointCloud2 without x/y/z, undecodable payloads, unsupported types and a truncated file.
"""

from __future__ import annotations

import heapq
import logging
import statistics
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel, Field

from stack.core import CameraFrame
from stack.localization.measurements import GnssFix, ImuMeasurement, OdometryMeasurement
from stack.replay.camera import CameraModel, Undistorter, camera_model_from_ros
from stack.replay.convert import imu_from_ros, navsat_from_ros, odometry_from_ros
from stack.replay.errors import IssueKind, RecordingError
from stack.replay.image import decode_compressed_image, decode_image
from stack.replay.pointcloud import decode_pointcloud2, header_stamp
from stack.replay.storage import Recording, RecordingTruncated
from stack.replay.tf import TransformTree, transforms_from_ros
from stack.replay.types import DecodedCloud, DepthImage, TransformBatch

log = logging.getLogger(__name__)

PlaybackItem = (
    DecodedCloud
    | CameraFrame
    | DepthImage
    | CameraModel
    | ImuMeasurement
    | OdometryMeasurement
    | GnssFix
    | TransformBatch
)

#: ROS 2 type names (rosbags gives ROS 1 bags the same names) -> how their messages are read.
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
READ_TYPES = (
    "sensor_msgs/msg/PointCloud2",
    "sensor_msgs/msg/Image",
    "sensor_msgs/msg/CompressedImage",
    "sensor_msgs/msg/CameraInfo",
    "sensor_msgs/msg/Imu",
    "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/NavSatFix",
    *TF_TYPES,
)


class PlaybackConfig(BaseModel):
    """How playback orders messages and what it reports."""

    reorder_window_s: float = Field(
        0.5,
        ge=0.0,
        le=10.0,
        description="s; messages are held this long (in stamp time) so stamps out of order by less are "
        "yielded in order; a stamp older than what was already yielded is reported late and dropped",
    )
    gap_factor: float = Field(
        5.0, gt=1.0, le=1000.0, description="a topic silent for this many of its median periods is a gap"
    )
    min_gap_s: float = Field(0.5, ge=0.0, le=3600.0, description="s; shorter silences are never gaps")
    undistort: bool = Field(
        True, description="resample images of a camera with distortion to its rectified pinhole model"
    )
    tf_buffer_s: float = Field(30.0, gt=0.0, le=3600.0, description="s of history each dynamic tf edge keeps")
    tf_tolerance_s: float = Field(
        0.0, ge=0.0, le=1.0, description="s a tf lookup may reach past an edge's newest / oldest stamp"
    )
    log_interval_s: float = Field(
        5.0,
        ge=0.0,
        le=3600.0,
        description="s (wall time) between two log lines of the same issue kind on the same topic",
    )
    keep_issues: int = Field(1000, ge=0, le=1_000_000, description="issues kept in the report (all counted)")


@dataclass(frozen=True)
class PlaybackMessage:
    """One converted message: ``stamp`` = its header stamp (s; log time for tf_static), ``log_time`` =
    the recorder's receive time (s)."""

    stamp: float
    log_time: float
    topic: str
    msgtype: str
    item: PlaybackItem


@dataclass(frozen=True)
class PlaybackIssue:
    kind: IssueKind
    topic: str
    stamp: float | None
    reason: str

    def __str__(self) -> str:
        at = "unknown time" if self.stamp is None else f"t={self.stamp:.6f} s"
        return f"{self.kind}: {self.topic or '<file>'} at {at}: {self.reason}"


@dataclass
class PlaybackReport:
    """What playback read, yielded and skipped."""

    read: int = 0
    yielded: int = 0
    counts: Counter = field(default_factory=Counter)  #: (kind, topic) -> number of issues
    issues: list[PlaybackIssue] = field(default_factory=list)  #: the first ``keep_issues``
    dropped_points: Counter = field(default_factory=Counter)  #: topic -> NaN / zero points removed
    truncated: str | None = None

    def count(self, kind: IssueKind, topic: str | None = None) -> int:
        return sum(n for (k, t), n in self.counts.items() if k == kind and (topic is None or t == topic))


class _IssueLog:
    """Log the first issue of each (kind, topic), then at most one line per interval with the count."""

    def __init__(self, interval_s: float) -> None:
        self.interval_s = interval_s
        self._last: dict[tuple[str, str], float] = {}
        self._suppressed: Counter = Counter()

    def __call__(self, issue: PlaybackIssue) -> None:
        key = (issue.kind, issue.topic)
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self.interval_s:
            self._suppressed[key] += 1
            return
        more = self._suppressed.pop(key, 0)
        level = logging.INFO if issue.kind == "unsupported_type" else logging.WARNING
        log.log(level, "%s%s", issue, f" (+{more} more since the last line)" if more else "")
        self._last[key] = now


class Playback:
    """Iterate a recording as :class:`PlaybackMessage`s in stamp order.

    ``topics`` restricts what is read (default: every topic of a readable type). tf / tf_static go into
    :attr:`tf` as they are read, ahead of the reorder window, so a lookup at a yielded message's stamp
    sees the transforms around it; CameraInfo messages set the calibration of later images with the same
    frame id (and are yielded too). :attr:`report` fills while iterating.
    """

    def __init__(
        self, path: str | Path, topics: list[str] | None = None, config: PlaybackConfig | None = None
    ) -> None:
        self.path = Path(path)
        self.topics = None if topics is None else set(topics)
        self.config = config or PlaybackConfig()
        self.tf = TransformTree(self.config.tf_buffer_s, self.config.tf_tolerance_s)
        self.cameras: dict[str, CameraModel] = {}
        self.undistorter = Undistorter()
        self.report = PlaybackReport()
        self._log = _IssueLog(self.config.log_interval_s)
        self._periods: dict[str, deque[float]] = {}
        self._last_stamp: dict[str, float] = {}
        self._unsupported: set[str] = set()

    def issue(self, kind: IssueKind, topic: str, stamp: float | None, reason: str) -> None:
        """Record one issue (also used by consumers, e.g. for a failed tf lookup)."""
        item = PlaybackIssue(kind, topic, stamp, reason)
        self.report.counts[(kind, topic)] += 1
        if len(self.report.issues) < self.config.keep_issues:
            self.report.issues.append(item)
        self._log(item)

    def _convert(self, topic: str, msgtype: str, msg: object, log_time: float) -> tuple[float, PlaybackItem]:
        if msgtype in TF_TYPES:
            static = topic.endswith("tf_static")
            batch = transforms_from_ros(msg, static=static)
            self.tf.add_batch(batch)
            return (log_time if static else batch.t), batch
        if msgtype == "sensor_msgs/msg/PointCloud2":
            cloud = decode_pointcloud2(msg, topic)
            dropped = cloud.dropped_nonfinite + cloud.dropped_zero
            if dropped:
                self.report.dropped_points[topic] += dropped
            return cloud.scan.t, cloud
        if msgtype == "sensor_msgs/msg/CameraInfo":
            model = camera_model_from_ros(msg, topic)
            self.cameras[model.frame] = model
            return model.t, model
        if msgtype in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"):
            model = self.cameras.get(str(msg.header.frame_id).lstrip("/"))
            decode = decode_image if msgtype.endswith("/Image") else decode_compressed_image
            img = decode(msg, topic, model.intrinsics() if model else None)
            if model is not None and self.config.undistort:
                img = self.undistorter.undistort(img, model, topic)
            return img.t, img
        readers: dict[str, Callable[[object], PlaybackItem]] = {
            "sensor_msgs/msg/Imu": imu_from_ros,
            "nav_msgs/msg/Odometry": odometry_from_ros,
            "sensor_msgs/msg/NavSatFix": navsat_from_ros,
        }
        return header_stamp(msg), readers[msgtype](msg)

    def _track(self, topic: str, stamp: float) -> None:
        """Per-topic stamp checks: out of order, and gaps against the topic's median period."""
        last = self._last_stamp.get(topic)
        if last is None:
            self._last_stamp[topic] = stamp
            return
        dt = stamp - last
        if dt < 0.0:
            self.issue(
                "out_of_order", topic, stamp, f"stamp {stamp:.6f} s after {last:.6f} s on the same topic"
            )
            return
        periods = self._periods.setdefault(topic, deque(maxlen=50))
        if len(periods) >= 5:
            typical = statistics.median(periods)
            if dt > max(self.config.gap_factor * typical, self.config.min_gap_s):
                self.issue("gap", topic, last, f"no message for {dt:.3f} s (usual period {typical:.3f} s)")
        if dt > 0.0:
            periods.append(dt)
        self._last_stamp[topic] = stamp

    def __iter__(self) -> Iterator[PlaybackMessage]:
        try:
            recording = Recording(self.path)
        except RecordingTruncated as e:
            self.report.truncated = e.reason
            self.issue("truncated", "", None, e.reason)
            return
        with recording:
            if recording.truncated:
                self.report.truncated = recording.truncated
                self.issue("truncated", "", None, recording.truncated)
            yield from self._play(recording)

    def _play(self, recording: Recording) -> Iterator[PlaybackMessage]:
        heap: list[tuple[float, int, PlaybackMessage]] = []
        watermark = float("-inf")
        last_out = float("-inf")
        window = self.config.reorder_window_s
        seq = 0
        raw_iter = recording.messages(self.topics)
        while True:
            try:
                raw = next(raw_iter)
            except StopIteration:
                break
            except RecordingTruncated as e:
                self.report.truncated = e.reason
                self.issue("truncated", "", None, e.reason)
                break
            self.report.read += 1
            if raw.msgtype not in READ_TYPES:
                if raw.topic not in self._unsupported:
                    self._unsupported.add(raw.topic)
                    self.issue("unsupported_type", raw.topic, None, f"type {raw.msgtype!r} is not read")
                continue
            try:
                msg = recording.deserialize(raw.data, raw.msgtype)
            except Exception as e:  # rosbags raises assorted errors on a damaged payload
                self.issue("decode_error", raw.topic, raw.log_time, f"payload does not decode: {e!r}")
                continue
            try:
                stamp, item = self._convert(raw.topic, raw.msgtype, msg, raw.log_time)
            except RecordingError as e:
                self.issue(e.kind, raw.topic, e.stamp, e.reason)
                continue
            if stamp < last_out:
                self.issue(
                    "late",
                    raw.topic,
                    stamp,
                    f"{last_out - stamp:.3f} s older than messages already "
                    f"played (reorder window {window} s): dropped",
                )
                continue
            if not (isinstance(item, TransformBatch) and item.static):
                self._track(raw.topic, stamp)
            heapq.heappush(
                heap, (stamp, seq, PlaybackMessage(stamp, raw.log_time, raw.topic, raw.msgtype, item))
            )
            seq += 1
            watermark = max(watermark, stamp)
            while heap and heap[0][0] <= watermark - window:
                out = heapq.heappop(heap)[2]
                last_out = out.stamp
                self.report.yielded += 1
                yield out
        while heap:
            self.report.yielded += 1
            yield heapq.heappop(heap)[2]
