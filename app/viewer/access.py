"""Which Viser clients may command the robot.

Every client of the 3D view sees the scene; only one whose WebSocket handshake carried the console's
session cookie (``POST /session`` with the token) from an allowed origin may set or cancel goals or change
a parameter. The decision is made once per connection, from the handshake headers, and every command
callback asks :meth:`ClientAccess.allowed` with the id of the client that sent it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from typing import Any

log = logging.getLogger(__name__)

Authorize = Callable[[Mapping[str, str]], bool]


def handshake_headers(server: Any, client_id: int) -> dict[str, str]:
    """The HTTP headers of a Viser client's WebSocket handshake, lower-case names (empty when Viser does
    not expose them, which leaves the client read-only)."""
    try:
        connection = server._websock_server._live_connections[client_id]
        return {k.lower(): v for k, v in connection.request.headers.raw_items()}
    except (AttributeError, KeyError, TypeError):
        log.warning("the 3D view cannot read client %s's handshake: it stays read-only", client_id)
        return {}


class ClientAccess:
    """The set of clients allowed to command, decided by ``authorize`` from the handshake headers."""

    def __init__(self, authorize: Authorize | None):
        self.authorize = authorize
        self._allowed: set[int] = set()
        self._lock = threading.Lock()

    def connected(self, server: Any, client_id: int) -> bool:
        """Decide for a new client; True when it may command."""
        ok = self.authorize is not None and bool(self.authorize(handshake_headers(server, client_id)))
        if ok:
            with self._lock:
                self._allowed.add(client_id)
        return ok

    def disconnected(self, client_id: int) -> None:
        with self._lock:
            self._allowed.discard(client_id)

    def allowed(self, client_id: int | None) -> bool:
        """True when ``client_id`` may command; a refusal is logged."""
        with self._lock:
            ok = client_id is not None and client_id in self._allowed
        if not ok:
            log.info("3D view: command from client %s without a session refused", client_id)
        return ok
