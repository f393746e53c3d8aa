"""The front process: the console's one public listener, in its own interpreter (its own GIL).

The stage threads are CPU-bound Python; in one process every request waits for the GIL, and on a loaded
machine the thread holding it may itself be waiting for a CPU, so ``GET /status`` stalled for hundreds of
milliseconds while the robot drove. This process answers the two polled paths, ``GET /status`` and
``WS /ws/costmap``, from the snapshots the stack's :class:`~app.service.publisher.SnapshotPublisher` ships
over a pipe, with the same code the FastAPI app would use (:mod:`app.api.fastpath`, :mod:`app.api.stream`);
proxies the 3D view (the Viser server listens on loopback only) at ``/viewer/``; and forwards every other
request, raw path and all, to the FastAPI app on a loopback port of the stack process (so the REST
semantics, validation and OpenAPI stay in one place). In front of all of it sits the door
(:mod:`app.api.door`): the token checked before a body is read, the body limit, the WebSocket Origin
check, CORS; and TLS when a certificate is configured.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import signal
import threading
from typing import Any

log = logging.getLogger(__name__)

_HOP = {"connection", "keep-alive", "transfer-encoding", "content-length", "content-encoding", "host"}
_JSON = [(b"content-type", b"application/json"), (b"cache-control", b"no-store")]
#: Methods a retry cannot double: repeated, they leave the same state (RFC 9110 section 9.2.2).
IDEMPOTENT = frozenset({"GET", "HEAD", "OPTIONS", "PUT", "DELETE"})
VIEWER_PREFIX = "/viewer"


class Snapshots:
    """The newest snapshots received from the stack (written by the pipe reader thread)."""

    def __init__(self) -> None:
        self.status: bytes | None = None
        self.overlay: bytes = b"{}"
        self.images: dict[tuple[str, str], tuple[int, bytes]] = {}

    def apply(self, msg: tuple) -> None:
        kind = msg[0]
        if kind == "status":
            self.status = msg[1]
        elif kind == "overlay":
            self.overlay = msg[1]
        elif kind == "image":
            _, layer, fmt, version, body = msg
            self.images[(layer, fmt)] = (version, body)

    def frame(self, layer: str, fmt: str) -> tuple[int, bytes] | None:
        """(version, JSON text) of the newest image merged with the newest overlay."""
        img = self.images.get((layer, fmt))
        if img is None:
            return None
        overlay = self.overlay
        if len(overlay) <= 2:
            return img
        return img[0], img[1][:-1] + b"," + overlay[1:]


class SnapshotFrames:
    """The stream's :class:`~app.api.stream.FrameSource` over the snapshots; subscribers' wishes go back
    to the stack, which then ships those images."""

    def __init__(self, snaps: Snapshots, conn: Any, send_lock: threading.Lock):
        self.snaps = snaps
        self.conn = conn
        self.send_lock = send_lock
        self._wants: dict[int, tuple[str, str]] = {}

    async def frame(self, layer: str, fmt: str) -> str | None:
        entry = self.snaps.frame(layer, fmt)
        return None if entry is None else entry[1].decode()

    def want(self, key: int, layer: str | None, fmt: str | None) -> None:
        if layer is None or fmt is None:
            self._wants.pop(key, None)
        else:
            self._wants[key] = (layer, fmt)
        with self.send_lock, contextlib.suppress(OSError):
            self.conn.send(("want", sorted(set(self._wants.values()))))


class Backend:
    """The HTTP client to one loopback backend. After a transport error or a 5xx answer its pooled
    connections are not used again: the next request opens a fresh pool, and the old one is closed once
    its last request is done."""

    def __init__(self, base_url: str, timeout: float = 60.0):
        self.base_url = base_url
        self.timeout = timeout
        self._client: Any = None
        self._busy: dict[int, int] = {}
        self._closing: set[asyncio.Task] = set()

    def _current(self) -> Any:
        if self._client is None:
            import httpx

            self._client = httpx.AsyncClient(base_url=self.base_url, timeout=self.timeout)
            self._busy[id(self._client)] = 0
        return self._client

    def _done(self, client: Any, *, failed: bool) -> None:
        if failed and client is self._client:
            self._client = None  # no request goes out on these connections again
        self._busy[id(client)] -= 1
        if client is not self._client and self._busy[id(client)] == 0:
            del self._busy[id(client)]
            task = asyncio.get_running_loop().create_task(client.aclose())
            self._closing.add(task)
            task.add_done_callback(self._closing.discard)

    async def request(self, method: str, url: str, *, headers: list, content: bytes) -> Any:
        """One request; a transport error of an idempotent request (or of one that never reached the
        backend) is retried once on a fresh connection."""
        import httpx

        for attempt in (0, 1):
            client = self._current()
            self._busy[id(client)] += 1
            try:
                response = await client.request(method, url, headers=headers, content=content)
            except httpx.TransportError as err:
                self._done(client, failed=True)
                retry = attempt == 0 and (method in IDEMPOTENT or isinstance(err, httpx.ConnectError))
                log.info("backend %s %s failed (%r)%s", method, url, err, ": retrying" if retry else "")
                if not retry:
                    raise
                continue
            self._done(client, failed=response.status_code >= 500)
            return response
        raise AssertionError("unreachable: the second attempt returns or raises")

    async def aclose(self) -> None:
        if self._client is not None:
            await self._client.aclose()
            self._client = None


class FrontApp:
    """ASGI app behind the door: ``/ws/costmap`` from snapshots, ``/viewer/`` to the Viser server,
    everything else (``/status`` included when no snapshot has come yet) proxied to ``backend``."""

    def __init__(
        self, snaps: Snapshots, conn: Any, backend: str, settings: Any, viser_port: int | None = None
    ):
        from app.api.drive import PipeDriveActions
        from app.api.stream import SubscriberLimit

        self.snaps = snaps
        self.conn = conn
        self.settings = settings
        self.viser_port = viser_port
        self._send_lock = threading.Lock()
        self.frames = SnapshotFrames(snaps, conn, self._send_lock)
        self.drive = PipeDriveActions(conn, self._send_lock)
        self.limit = SubscriberLimit(settings.max_streams_per_client)
        self.backend = Backend(backend)
        self.viewer = None if viser_port is None else Backend(f"http://127.0.0.1:{viser_port}")

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        kind = scope["type"]
        path = scope.get("path", "")
        viewer = path == VIEWER_PREFIX or path.startswith(VIEWER_PREFIX + "/")
        if kind == "lifespan":
            await self._lifespan(receive, send)
        elif kind == "websocket" and path == "/ws/costmap":
            await self._stream(scope, receive, send)
        elif kind == "websocket" and viewer and self.viser_port is not None:
            await self._viewer_socket(scope, receive, send)
        elif kind == "websocket":
            if (await receive())["type"] == "websocket.connect":
                await send({"type": "websocket.close", "code": 1008, "reason": "no such stream"})
        elif kind == "http" and viewer and self.viewer is not None:
            if path == VIEWER_PREFIX:
                await send(
                    {"type": "http.response.start", "status": 307, "headers": [(b"location", b"/viewer/")]}
                )
                await send({"type": "http.response.body", "body": b""})
                return
            await self._proxy(scope, receive, send, self.viewer, strip=VIEWER_PREFIX)
        elif kind == "http":
            await self._proxy(scope, receive, send, self.backend)

    async def _lifespan(self, receive: Any, send: Any) -> None:
        while True:
            msg = await receive()
            if msg["type"] == "lifespan.startup":
                await send({"type": "lifespan.startup.complete"})
            elif msg["type"] == "lifespan.shutdown":
                await self.backend.aclose()
                if self.viewer is not None:
                    await self.viewer.aclose()
                await send({"type": "lifespan.shutdown.complete"})
                return

    async def _proxy(self, scope: dict, receive: Any, send: Any, backend: Backend, strip: str = "") -> None:
        """Forward one request with its raw (still percent-encoded) path, so the backend routes exactly
        what the client sent; the body is already bounded by the door."""
        import httpx

        chunks = []
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            chunks.append(msg.get("body", b""))
            if not msg.get("more_body"):
                break
        headers = [(k, v) for k, v in scope["headers"] if k.decode().lower() not in _HOP]
        raw = scope.get("raw_path") or scope["path"].encode()
        raw = raw[len(strip) :] if strip and raw.startswith(strip.encode()) else raw
        url = raw.decode("latin-1") + (
            ("?" + scope["query_string"].decode("latin-1")) if scope["query_string"] else ""
        )
        try:
            r = await backend.request(scope["method"], url, headers=headers, content=b"".join(chunks))
        except httpx.HTTPError as err:
            body = json.dumps({"detail": f"stack not reachable: {err!r}"}).encode()
            await send({"type": "http.response.start", "status": 502, "headers": _JSON})
            await send({"type": "http.response.body", "body": body})
            return
        out = [(k.encode(), v.encode()) for k, v in r.headers.multi_items() if k.lower() not in _HOP]
        out.append((b"content-length", str(len(r.content)).encode()))
        await send({"type": "http.response.start", "status": r.status_code, "headers": out})
        await send({"type": "http.response.body", "body": r.content})

    async def _stream(self, scope: dict, receive: Any, send: Any) -> None:
        from starlette.websockets import WebSocket

        from app.api.stream import serve_costmap

        s = self.settings
        await serve_costmap(
            WebSocket(scope, receive, send),
            self.frames,
            default_hz=s.ws_hz,
            send_timeout_s=s.ws_send_timeout_s,
            limit=self.limit,
        )

    async def _viewer_socket(self, scope: dict, receive: Any, send: Any) -> None:
        """Relay the 3D view's WebSocket to the loopback Viser server. The door has checked the Origin;
        the relay presents the Viser server's own origin and the client's cookie, from which the viewer
        decides whether this client may command."""
        import websockets
        from websockets.typing import Origin, Subprotocol

        if (await receive())["type"] != "websocket.connect":
            return
        cookie = next((v.decode("latin-1") for k, v in scope["headers"] if k.lower() == b"cookie"), None)
        target = f"ws://127.0.0.1:{self.viser_port}/"
        try:
            upstream = await websockets.connect(
                target,
                origin=Origin(f"http://127.0.0.1:{self.viser_port}"),
                subprotocols=[Subprotocol(p) for p in scope.get("subprotocols", [])] or None,
                additional_headers={"Cookie": cookie} if cookie else None,
                max_size=None,
                compression=None,
                open_timeout=10,
            )
        except (OSError, websockets.WebSocketException, TimeoutError) as err:
            log.info("3D view not reachable: %r", err)
            await send({"type": "websocket.close", "code": 1011, "reason": "3D view not reachable"})
            return
        await send({"type": "websocket.accept", "subprotocol": upstream.subprotocol})

        async def down() -> None:
            async for message in upstream:
                key = "bytes" if isinstance(message, bytes) else "text"
                await send({"type": "websocket.send", key: message})

        async def up() -> None:
            while True:
                msg = await receive()
                if msg["type"] == "websocket.disconnect":
                    return
                data = msg.get("bytes")
                await upstream.send(data if data is not None else msg.get("text", ""))

        tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in tasks:
                task.cancel()
            with contextlib.suppress(BaseException):
                await asyncio.gather(*tasks, return_exceptions=True)
            with contextlib.suppress(Exception):
                await upstream.close()
            with contextlib.suppress(Exception):
                await send({"type": "websocket.close", "code": 1000})


def public_app(app: FrontApp) -> Any:
    """The front app inside the door (the same layers the FastAPI app has; a stop or a heartbeat goes to
    the stack over the pipe)."""
    from app.api.door import door_layers, wrap

    return wrap(app, door_layers(app.settings, lambda: app.snaps.status, app.drive))


def main(conn: Any) -> None:
    """Process entry point: read the settings from the pipe, serve until the stack sends ``stop`` or its
    end of the pipe closes."""
    import sys

    import uvicorn

    from app.service.server import tls_options
    from app.service.settings import ServiceSettings

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the stack process owns shutdown
    sys.setswitchinterval(0.001)
    first = conn.recv()
    if first[0] != "args":
        raise RuntimeError(f"front process: expected the settings first, got {first[0]!r}")
    args = first[1]
    settings = ServiceSettings(**args["settings"])
    snaps = Snapshots()
    app = FrontApp(snaps, conn, args["backend"], settings, args.get("viser_port"))
    config = uvicorn.Config(
        public_app(app),
        host=settings.host,
        port=settings.port,
        log_level="warning",
        lifespan="on",
        ws="websockets-sansio",
        http="auto",  # httptools when installed
        loop="auto",  # uvloop when installed
        access_log=False,
        timeout_graceful_shutdown=2,
        **tls_options(settings),
    )
    server = uvicorn.Server(config)
    server.install_signal_handlers = lambda: None  # type: ignore[method-assign]

    def pipe_reader() -> None:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                break
            if msg[0] == "stop":
                break
            snaps.apply(msg)
        server.should_exit = True

    threading.Thread(target=pipe_reader, name="front-pipe", daemon=True).start()

    done = threading.Event()

    def announce() -> None:
        while not server.started and not done.is_set():
            threading.Event().wait(0.02)
        bound = settings.port
        for srv in getattr(server, "servers", []) or []:
            for sock in srv.sockets:
                bound = int(sock.getsockname()[1])
        if server.started:
            with app._send_lock, contextlib.suppress(OSError):
                conn.send(("ready", bound))

    threading.Thread(target=announce, name="front-announce", daemon=True).start()
    try:
        server.run()
    finally:
        done.set()
        with app._send_lock, contextlib.suppress(OSError):
            failed = ("error", f"could not serve on {settings.host}:{settings.port}")
            conn.send(("exited",) if server.started else failed)


if __name__ == "__main__":  # started by ``Service``: python -m app.service.front FD (settings on the pipe)
    import sys
    from multiprocessing.connection import Connection

    main(Connection(int(sys.argv[1])))
