"""``/status`` as pre-encoded JSON, rebuilt at most every ``max_age_s``: many pollers cost one snapshot."""

from __future__ import annotations

import json
import threading
import time

from stack.runtime import NavStack


class StatusCache:
    """Thread-safe holder of the newest encoded ``NavStack.status()``, with the ``service`` fields (how
    the console is served: TLS, protected reads, the plain-HTTP warning) added."""

    def __init__(self, nav: NavStack, max_age_s: float = 0.05, *, service: dict | None = None):
        self.nav = nav
        self.max_age_s = max_age_s
        self.service = dict(service or {})
        self._lock = threading.Lock()
        self._stamp = -1e9
        self._body = b""

    def body(self) -> bytes:
        """The encoded status, at most ``max_age_s`` old."""
        now = time.monotonic()
        with self._lock:
            if now - self._stamp <= self.max_age_s:
                return self._body
        return self.refresh()

    def refresh(self) -> bytes:
        """Encode the status now (and keep it for ``body()``)."""
        status = self.nav.status()
        if self.service:
            status["service"] = self.service
        body = json.dumps(status, separators=(",", ":")).encode()
        with self._lock:
            self._stamp, self._body = time.monotonic(), body
        return body
