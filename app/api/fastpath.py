"""A pure-ASGI fast path for ``GET /status``.

The stage threads are CPU-bound Python, so every Python-level step of a request waits for the GIL; the
full FastAPI route (routing, dependencies, response model) multiplies those waits. Pollers hit /status the
most, so it is answered here from the pre-encoded snapshot. The FastAPI route of the same path stays for
the OpenAPI schema and is what runs when reads are token-protected.
"""

from __future__ import annotations

from typing import Any

from app.service.status_cache import StatusCache

_HEADERS = [(b"content-type", b"application/json"), (b"cache-control", b"no-store")]


class StatusFastPath:
    """ASGI middleware: ``GET /status`` -> cached bytes; anything else -> the wrapped app."""

    def __init__(self, app: Any, cache: StatusCache, *, enabled: bool = True):
        self.app = app
        self.cache = cache
        self.enabled = enabled

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if (
            self.enabled
            and scope["type"] == "http"
            and scope["method"] == "GET"
            and scope["path"] == "/status"
        ):
            body = self.cache.body()
            headers = [*_HEADERS, (b"content-length", str(len(body)).encode())]
            await send({"type": "http.response.start", "status": 200, "headers": headers})
            await send({"type": "http.response.body", "body": body})
            return
        await self.app(scope, receive, send)
