"""The door: the access checks every public request passes, as one ASGI middleware.

Whichever process owns the public port (the front process, or the FastAPI app with ``--in-process-api``)
wraps its app in :func:`door_layers`, so the rules live here once:

- commands (any method but GET / HEAD / OPTIONS) need ``Authorization: Bearer <token>``, checked from the
  headers before one byte of the body is read; the operator's stop and heartbeat (whose bodies are never
  read) pass on right after that check, so nothing about a body can hold a stop back;
- reads need the token (or the viewer session cookie) when ``protect_reads``; the page, its static files
  and the API documents are always open (the page is where the operator types the token);
- a body larger than ``max_body_bytes`` gets 413: from ``Content-Length`` before reading, or while it
  streams in (chunked uploads);
- a WebSocket upgrade from a browser page of another origin is refused (same origin as the ``Host``
  header, or an allowed origin), and with ``protect_reads`` the stream needs ``?token=``, the bearer header
  or the session cookie.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import secrets
from collections.abc import Iterable
from http.cookies import CookieError, SimpleCookie
from typing import Any
from urllib.parse import parse_qs, urlsplit

from app.api.drive import BODYLESS_PATHS

log = logging.getLogger(__name__)

SESSION_COOKIE = "offroad_nav_session"
UNAUTHORIZED = "missing or invalid bearer token (header Authorization: Bearer <token>)"
OPEN_PATHS = frozenset({"/", "/docs", "/docs/oauth2-redirect", "/redoc", "/openapi.json", "/favicon.ico"})
OPEN_PREFIXES = ("/static/",)
READ_METHODS = frozenset({"GET", "HEAD"})


def token_ok(presented: str | None, token: str) -> bool:
    """Constant-time comparison of a presented token with the service's."""
    return presented is not None and secrets.compare_digest(presented.encode(), token.encode())


def bearer(headers: Iterable[tuple[bytes, bytes]]) -> str | None:
    """The credentials of an ``Authorization: Bearer ...`` header, None without one."""
    for k, v in headers:
        if k.lower() == b"authorization":
            scheme, _, cred = v.decode("latin-1").partition(" ")
            return cred.strip() if scheme.lower() == "bearer" else None
    return None


def session_value(token: str) -> str:
    """The session cookie's value: derived from the token (the token itself never sits in a cookie)."""
    return hmac.new(token.encode(), b"offroad-nav viewer session", hashlib.sha256).hexdigest()


def session_ok(cookie_header: str | None, token: str) -> bool:
    """True when a ``Cookie`` header carries the session derived from ``token``."""
    if not cookie_header:
        return False
    try:
        jar = SimpleCookie(cookie_header)
    except CookieError:
        return False
    morsel = jar.get(SESSION_COOKIE)
    return morsel is not None and secrets.compare_digest(morsel.value.encode(), session_value(token).encode())


def read_credentials_ok(raw_headers: list[tuple[bytes, bytes]], token: str) -> bool:
    """Whether raw ASGI ``headers`` carry what a protected read needs: the bearer token or the session
    cookie derived from it."""
    return token_ok(bearer(raw_headers), token) or session_ok(_raw_header(raw_headers, b"cookie"), token)


def session_cookie(token: str, *, secure: bool) -> str:
    """A ``Set-Cookie`` value for the session: HttpOnly, SameSite=Strict, Secure over TLS."""
    return f"{SESSION_COOKIE}={session_value(token)}; Path=/; HttpOnly; SameSite=Strict" + (
        "; Secure" if secure else ""
    )


def origin_allowed(origin: str | None, host: str | None, scheme: str, allowed: Iterable[str]) -> bool:
    """Same-origin (the ``Origin`` header's host:port equals the ``Host`` header) or an allowed origin; no
    ``Origin`` header at all is a non-browser client, which the token checks cover."""
    if origin is None:
        return True
    if origin in set(allowed):
        return True
    parts = urlsplit(origin)
    want = "https" if scheme in ("https", "wss") else "http"
    return parts.scheme == want and host is not None and parts.netloc.lower() == host.lower()


def _raw_header(raw_headers: Iterable[tuple[bytes, bytes]], name: bytes) -> str | None:
    for k, v in raw_headers:
        if k.lower() == name:
            return v.decode("latin-1")
    return None


def _header(scope: dict, name: bytes) -> str | None:
    return _raw_header(scope["headers"], name)


def _json_response(status: int, detail: str, extra: list[tuple[bytes, bytes]] | None = None) -> list[dict]:
    body = json.dumps({"detail": detail}).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        (b"connection", b"close"),
        *(extra or []),
    ]
    return [
        {"type": "http.response.start", "status": status, "headers": headers},
        {"type": "http.response.body", "body": body},
    ]


class Door:
    """ASGI middleware: authentication, the body limit and the WebSocket Origin check (see the module)."""

    def __init__(
        self,
        app: Any,
        *,
        token: str,
        protect_reads: bool,
        max_body_bytes: int,
        allowed_origins: Iterable[str] = (),
    ):
        self.app = app
        self.token = token
        self.protect_reads = protect_reads
        self.max_body_bytes = max_body_bytes
        self.allowed_origins = tuple(allowed_origins)

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            await self._http(scope, receive, send)
        elif scope["type"] == "websocket":
            await self._websocket(scope, receive, send)
        else:
            await self.app(scope, receive, send)

    def _read_allowed(self, scope: dict) -> bool:
        return not self.protect_reads or read_credentials_ok(scope["headers"], self.token)

    async def _http(self, scope: dict, receive: Any, send: Any) -> None:
        method, path = scope["method"], scope["path"]
        open_path = path in OPEN_PATHS or path.startswith(OPEN_PREFIXES)
        if method == "OPTIONS" or (method in READ_METHODS and open_path):
            allowed = True
        elif method in READ_METHODS:
            allowed = self._read_allowed(scope)
        else:
            allowed = token_ok(bearer(scope["headers"]), self.token)
        if not allowed:
            for msg in _json_response(401, UNAUTHORIZED, [(b"www-authenticate", b"Bearer")]):
                await send(msg)
            return
        if method == "POST" and path in BODYLESS_PATHS:
            await self.app(scope, receive, send)
            return
        length = _header(scope, b"content-length")
        if length is not None:
            if not length.strip().isdigit():
                for msg in _json_response(400, "content-length: not a number"):
                    await send(msg)
                return
            if int(length) > self.max_body_bytes:
                for msg in _json_response(413, f"body: larger than {self.max_body_bytes} bytes"):
                    await send(msg)
                return
        await self._limited(scope, receive, send)

    async def _limited(self, scope: dict, receive: Any, send: Any) -> None:
        """Run the app with a receive that counts the body and answers 413 once it passes the limit."""
        seen = 0
        started = False
        refused = False

        async def guarded_send(msg: dict) -> None:
            nonlocal started
            if refused:
                return  # the 413 went out: nothing the app says afterwards reaches the client
            started = started or msg["type"] == "http.response.start"
            await send(msg)

        async def limited_receive() -> dict:
            nonlocal seen, refused
            msg = await receive()
            if msg["type"] == "http.request" and not refused:
                seen += len(msg.get("body", b""))
                if seen > self.max_body_bytes:
                    if not started:
                        for out in _json_response(413, f"body: larger than {self.max_body_bytes} bytes"):
                            await send(out)
                    refused = True
            if refused:
                return {"type": "http.disconnect"}
            return msg

        try:
            await self.app(scope, limited_receive, guarded_send)
        except Exception:
            if not refused:
                raise
            log.debug("request refused at %d bytes: the app's reaction to the disconnect ignored", seen)

    async def _websocket(self, scope: dict, receive: Any, send: Any) -> None:
        origin = _header(scope, b"origin")
        scheme = scope.get("scheme", "ws")
        if not origin_allowed(origin, _header(scope, b"host"), scheme, self.allowed_origins):
            log.info("WebSocket upgrade from origin %r refused", origin)
            await self._refuse(receive, send, "origin not allowed")
            return
        if self.protect_reads:
            query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            presented = (query.get("token") or [None])[-1]
            if not (token_ok(presented, self.token) or self._read_allowed(scope)):
                await self._refuse(receive, send, "token required")
                return
        await self.app(scope, receive, send)

    @staticmethod
    async def _refuse(receive: Any, send: Any, reason: str) -> None:
        if (await receive())["type"] == "websocket.connect":
            await send({"type": "websocket.close", "code": 1008, "reason": reason})


def door_layers(settings: Any, status_body: Any, drive: Any) -> list[tuple[type, dict[str, Any]]]:
    """The public middleware stack, innermost first: the ``/status`` and the stop / heartbeat fast paths,
    the door, CORS.

    ``status_body`` returns the encoded status (None when there is none yet); ``drive`` is the
    :class:`~app.api.drive.DriveActions` a stop or a heartbeat runs. The front process and the FastAPI app
    both build their public app from this list, so both doors are the same."""
    from fastapi.middleware.cors import CORSMiddleware

    from app.api.drive import DriveFastPath
    from app.api.fastpath import StatusFastPath

    origins = settings.origins()
    return [
        (StatusFastPath, {"body": status_body}),
        (DriveFastPath, {"actions": drive}),
        (
            Door,
            {
                "token": settings.token,
                "protect_reads": bool(settings.protect_reads),
                "max_body_bytes": settings.max_body_bytes,
                "allowed_origins": origins,
            },
        ),
        (
            CORSMiddleware,
            {
                "allow_origins": origins,
                "allow_methods": ["GET", "POST", "PUT", "PATCH", "DELETE"],
                "allow_headers": ["Authorization", "Content-Type"],
            },
        ),
    ]


def wrap(app: Any, layers: list[tuple[type, dict[str, Any]]]) -> Any:
    """``app`` inside ``layers`` (innermost first), as ``FastAPI.add_middleware`` would stack them."""
    for cls, kwargs in layers:
        app = cls(app, **kwargs)
    return app
