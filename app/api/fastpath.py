"""``GET /status``: the one responder, a pure-ASGI fast path over pre-encoded bytes.

The stage threads are CPU-bound Python, so every Python-level step of a request waits for the GIL; the
full FastAPI route (routing, dependencies, response model) multiplies those waits. Pollers hit /status the
most, so the public app answers it here, behind the door (which has already checked the token when reads
are protected), from whatever holds the newest encoded status: the :class:`~app.service.status_cache.
StatusCache` in the stack process, the pipe's latest snapshot in the front process. The FastAPI route of
the same path only documents it in the OpenAPI schema and returns the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

_HEADERS = [(b"content-type", b"application/json"), (b"cache-control", b"no-store")]


class StatusFastPath:
    """ASGI middleware: ``GET /status`` -> ``body()``; anything else (or no body yet) -> the wrapped app."""

    def __init__(self, app: Any, body: Callable[[], bytes | None]):
        self.app = app
        self.body = body

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "http" and scope["method"] in ("GET", "HEAD") and scope["path"] == "/status":
            body = self.body()
            if body is not None:
                headers = [*_HEADERS, (b"content-length", str(len(body)).encode())]
                await send({"type": "http.response.start", "status": 200, "headers": headers})
                await send({"type": "http.response.body", "body": b"" if scope["method"] == "HEAD" else body})
                return
        await self.app(scope, receive, send)
