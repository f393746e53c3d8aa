"""``SnapshotPublisher``: the stack side of the front process, a thread that ships pre-encoded snapshots.

Every ``1 / hz`` s it sends the encoded ``/status`` body, the stream overlay (robot, paths, goal, command)
and, for each (layer, format) a stream client of the front wants, the newest costmap image when its map
version changed. Messages go over a ``multiprocessing`` pipe; a slow front only slows this thread (the
stages never wait for it). Between two rounds it waits on the pipe, so an operator's stop or heartbeat from
the front (``("drive", "stop" | "heartbeat")``) reaches the stack as soon as it arrives.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from typing import Any

from app.api.drive import DriveActions
from app.service.frames import FrameCache
from app.service.status_cache import StatusCache

log = logging.getLogger(__name__)


def dumps(obj: Any) -> bytes:
    """Compact JSON bytes (the wire form of every snapshot)."""
    return json.dumps(obj, separators=(",", ":")).encode()


class SnapshotPublisher:
    """Thread that publishes ``status``, ``overlay`` and ``image`` messages on ``conn`` at ``hz``."""

    def __init__(
        self, conn: Any, frames: FrameCache, status: StatusCache, drive: DriveActions, hz: float = 20.0
    ):
        self.conn = conn
        self.frames = frames
        self.status = status
        self.drive = drive
        self.period = 1.0 / hz
        self.wanted: set[tuple[str, str]] = set()
        self._sent: dict[tuple[str, str], int] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="publisher", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def read_requests(self) -> None:
        """Apply every message the front has sent: stream wishes, stops and heartbeats."""
        while self.conn.poll(0):
            msg = self.conn.recv()
            if msg[0] == "want":
                self.wanted = {(str(a), str(b)) for a, b in msg[1]}
            elif msg == ("drive", "stop"):
                self.drive.stop()
            elif msg == ("drive", "heartbeat"):
                self.drive.heartbeat()
            else:
                log.warning("unknown message from the front: %r", msg[:1])

    def publish_once(self) -> None:
        """Read the front's requests, then send one round of snapshots."""
        self.read_requests()
        self.conn.send(("status", self.status.refresh()))
        if not self.wanted:
            return
        for layer, fmt in sorted(self.wanted):
            img = self.frames.image(layer, fmt)  # type: ignore[arg-type]
            if img is None or self._sent.get((layer, fmt)) == img[0]:
                continue
            version, body = img
            head = {"type": "costmap", "layer": layer, "format": fmt, "version": version}
            self.conn.send(("image", layer, fmt, version, dumps({**head, **body})))
            self._sent[(layer, fmt)] = version
        self.conn.send(("overlay", dumps(self.frames.overlay())))

    def _loop(self) -> None:
        due = time.monotonic() + self.period
        while not self._stop.is_set():
            try:
                if self.conn.poll(max(due - time.monotonic(), 0.0)):
                    self.read_requests()
                if time.monotonic() < due:
                    continue
                due = max(due + self.period, time.monotonic())
                self.publish_once()
            except (BrokenPipeError, EOFError, ConnectionError, OSError):
                log.info("front process gone: publisher stops")
                return
            except Exception:  # noqa: BLE001 - a bad snapshot must not end the stream
                log.exception("snapshot publish failed")
