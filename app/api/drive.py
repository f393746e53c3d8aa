"""``POST /drive/stop`` and ``POST /drive/heartbeat``: the one responder, a pure-ASGI fast path.

A stop must never wait on anything that could fail, so these two paths are answered here, behind the door
(which has checked the bearer token from the headers): no routing, no dependencies, and the body is never
read (the door does not bound or parse it either, see :data:`BODYLESS_PATHS`). What a stop or a heartbeat
does is a :class:`DriveActions`: in the stack process the ``NavStack`` itself (:class:`NavDriveActions`), in
the front process a message on the pipe to the stack (:class:`PipeDriveActions`), read there at once by the
snapshot publisher. The FastAPI routes of the same paths document them and answer the same bytes.
"""

from __future__ import annotations

import json
import logging
import threading
from typing import Any, Protocol

log = logging.getLogger(__name__)

STOP_PATH = "/drive/stop"
HEARTBEAT_PATH = "/drive/heartbeat"
#: Command paths whose body is never read: the door checks the token and passes them on without a look
#: at ``Content-Length`` or the body.
BODYLESS_PATHS = frozenset({STOP_PATH, HEARTBEAT_PATH})
#: What a stop leaves, whatever the robot did before: disarmed by the operator.
STOPPED = {"armed": False, "reason": "operator_stop"}
_HEADERS = [(b"content-type", b"application/json"), (b"cache-control", b"no-store")]


class DriveUnavailable(RuntimeError):
    """The stack could not be told (its process is gone)."""


class DriveActions(Protocol):
    """What ``POST /drive/stop`` and ``POST /drive/heartbeat`` do."""

    def stop(self) -> None:
        """Zero the velocity now and disarm."""

    def heartbeat(self) -> None:
        """Renew the operator's deadman."""


class NavDriveActions:
    """The stack process's actions: straight to the ``NavStack``."""

    def __init__(self, nav: Any):
        self.nav = nav

    def stop(self) -> None:
        self.nav.stop_robot()

    def heartbeat(self) -> None:
        self.nav.heartbeat()


class PipeDriveActions:
    """The front process's actions: a ``("drive", "stop" | "heartbeat")`` message to the stack."""

    def __init__(self, conn: Any, send_lock: threading.Lock):
        self.conn = conn
        self.send_lock = send_lock

    def _send(self, what: str) -> None:
        try:
            with self.send_lock:
                self.conn.send(("drive", what))
        except OSError as err:
            raise DriveUnavailable(f"stack not reachable: {err!r}") from None

    def stop(self) -> None:
        self._send("stop")

    def heartbeat(self) -> None:
        self._send("heartbeat")


def drive_request(actions: DriveActions, path: str) -> tuple[int, bytes]:
    """Run the action of ``path`` (one of :data:`BODYLESS_PATHS`): (HTTP status, JSON body or b"")."""
    try:
        if path == STOP_PATH:
            actions.stop()
            return 200, json.dumps(STOPPED).encode()
        actions.heartbeat()
        return 204, b""
    except DriveUnavailable as err:
        log.error("%s not delivered: %s", path, err)
        return 503, json.dumps({"detail": str(err)}).encode()


class DriveFastPath:
    """ASGI middleware: ``POST`` on :data:`BODYLESS_PATHS` -> ``actions``; anything else -> the app."""

    def __init__(self, app: Any, actions: DriveActions):
        self.app = app
        self.actions = actions

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "http" and scope["method"] == "POST" and scope["path"] in BODYLESS_PATHS:
            status, body = drive_request(self.actions, scope["path"])
            headers = [*_HEADERS, (b"content-length", str(len(body)).encode())] if body else []
            await send({"type": "http.response.start", "status": status, "headers": headers})
            await send({"type": "http.response.body", "body": body})
            return
        await self.app(scope, receive, send)
