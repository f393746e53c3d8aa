"""``SnapshotPublisher``: the stack side of the front process, a thread that ships pre-encoded snapshots.

Every ``1 / hz`` s it sends the encoded ``/status`` body, the stream overlay (robot, paths, goal, command)
and, for each (layer, format) a stream client of the front wants, the newest costmap image when its map
version changed. Messages go over a ``multiprocessing`` pipe; a slow front only slows this thread (the
stages never wait for it). A second thread reads what the front sends: the stream's wishes, and an
operator's stop or heartbeat (``("drive", "stop" | "heartbeat")``), run as soon as it arrives (never behind
a snapshot being encoded). Both threads keep the API's priority (``app.service.priority``).
"""

from __future__ import annotations

import json
import logging
import threading
from typing import Any

from app.api.drive import DriveActions
from app.service.frames import FrameCache
from app.service.status_cache import StatusCache

log = logging.getLogger(__name__)


#: The thread that reads the front's messages (kept at the API's priority) and how long it waits at most
#: before it looks at the stop flag again.
READER_THREAD = "front-requests"
READ_POLL_S = 0.1


def dumps(obj: Any) -> bytes:
    """Compact JSON bytes (the wire form of every snapshot)."""
    return json.dumps(obj, separators=(",", ":")).encode()


class SnapshotPublisher:
    """Thread that publishes ``status``, ``overlay`` and ``image`` messages on ``conn`` at ``hz``, and the
    thread that reads the front's messages (``drive``: what a stop or a heartbeat runs)."""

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
        self._threads: list[threading.Thread] = []

    def start(self) -> None:
        self._threads = [
            threading.Thread(target=self._loop, name="publisher", daemon=True),
            threading.Thread(target=self._read_loop, name=READER_THREAD, daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout)
        self._threads = []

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
        """Send one round of snapshots."""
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
        while not self._stop.wait(self.period):
            try:
                self.publish_once()
            except (BrokenPipeError, EOFError, ConnectionError, OSError):
                log.info("front process gone: publisher stops")
                return
            except Exception:  # noqa: BLE001 - a bad snapshot must not end the stream
                log.exception("snapshot publish failed")

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                if self.conn.poll(READ_POLL_S):
                    self.read_requests()
            except (BrokenPipeError, EOFError, ConnectionError, OSError):
                log.info("front process gone: request reader stops")
                return
            except Exception:  # noqa: BLE001 - a failed request must not end the reader
                log.exception("front request failed")
