"""The front process: the console's public port, in its own interpreter (its own GIL).

The stage threads are CPU-bound Python; in one process every request waits for the GIL, and on a loaded
machine the thread holding it may itself be waiting for a CPU, so ``GET /status`` stalled for hundreds of
milliseconds while the robot drove. This process answers the two polled paths, ``GET /status`` and
``WS /ws/costmap``, from the snapshots the stack's :class:`~app.service.publisher.SnapshotPublisher` ships
over a pipe, and forwards every other request unchanged to the FastAPI app on a loopback port of the stack
process (so the REST semantics, validation and OpenAPI stay in one place). ``/status`` with an ``Origin``
header (CORS) or with ``protect_reads`` is forwarded too.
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


class Snapshots:
    """The newest snapshots received from the stack (written by the pipe reader thread)."""

    def __init__(self) -> None:
        self.status: bytes | None = None
        self.overlay: bytes = b"{}"
        self.images: dict[tuple[str, str], tuple[int, bytes]] = {}
        self.changed = threading.Event()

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


class FrontApp:
    """ASGI app: ``/status`` and ``/ws/costmap`` from snapshots, everything else proxied to ``backend``."""

    def __init__(self, snaps: Snapshots, conn: Any, backend: str, opts: dict[str, Any]):
        self.snaps = snaps
        self.conn = conn
        self.backend = backend
        self.opts = opts
        self.client: Any = None
        self._wants: dict[int, tuple[str, str]] = {}
        self._send_lock = threading.Lock()

    def _publish_wants(self) -> None:
        with self._send_lock, contextlib.suppress(OSError):
            self.conn.send(("want", sorted(set(self._wants.values()))))

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        kind = scope["type"]
        if kind == "lifespan":
            await self._lifespan(receive, send)
        elif kind == "websocket" and scope["path"] == "/ws/costmap":
            await self._stream(scope, receive, send)
        elif (
            kind == "http"
            and scope["method"] == "GET"
            and scope["path"] == "/status"
            and not self.opts["protect_reads"]
            and self.snaps.status is not None
            and not any(k == b"origin" for k, _ in scope["headers"])
        ):
            body = self.snaps.status
            headers = [*_JSON, (b"content-length", str(len(body)).encode())]
            await send({"type": "http.response.start", "status": 200, "headers": headers})
            await send({"type": "http.response.body", "body": body})
        elif kind == "http":
            await self._proxy(scope, receive, send)

    async def _lifespan(self, receive: Any, send: Any) -> None:
        import httpx

        while True:
            msg = await receive()
            if msg["type"] == "lifespan.startup":
                self.client = httpx.AsyncClient(base_url=self.backend, timeout=60.0)
                await send({"type": "lifespan.startup.complete"})
            elif msg["type"] == "lifespan.shutdown":
                await self.client.aclose()
                await send({"type": "lifespan.shutdown.complete"})
                return

    async def _proxy(self, scope: dict, receive: Any, send: Any) -> None:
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
        url = scope["path"] + (("?" + scope["query_string"].decode()) if scope["query_string"] else "")
        try:
            r = await self.client.request(scope["method"], url, headers=headers, content=b"".join(chunks))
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
        """The costmap stream of ``app.api.routes.costmap.ws_costmap``, from the snapshots."""
        from urllib.parse import parse_qs

        query = {k: v[-1] for k, v in parse_qs(scope["query_string"].decode()).items()}
        if (await receive())["type"] != "websocket.connect":
            return
        if self.opts["protect_reads"] and query.get("token") != self.opts["token"]:
            await send({"type": "websocket.close", "code": 1008, "reason": "token required"})
            return
        await send({"type": "websocket.accept"})
        layer = query.get("layer") if query.get("layer") in ("local", "global") else "local"
        fmt = query.get("format") if query.get("format") in ("png", "raw") else "png"
        opts = {"layer": layer, "format": fmt}
        try:
            rate = float(query.get("rate") or self.opts["ws_hz"])
        except ValueError:
            rate = float(self.opts["ws_hz"])
        period = [1.0 / min(max(rate, 0.5), 30.0)]
        key = id(opts)
        self._wants[key] = (opts["layer"], opts["format"])
        self._publish_wants()

        async def reader() -> None:
            while True:
                msg = await receive()
                if msg["type"] == "websocket.disconnect":
                    return
                with contextlib.suppress(ValueError, TypeError, AttributeError):
                    m = json.loads(msg.get("text") or msg.get("bytes") or b"{}")
                    if m.get("layer") in ("local", "global"):
                        opts["layer"] = m["layer"]
                    if m.get("format") in ("png", "raw"):
                        opts["format"] = m["format"]
                    if isinstance(m.get("rate"), int | float) and m["rate"] > 0:
                        period[0] = 1.0 / min(max(float(m["rate"]), 0.5), 30.0)
                    self._wants[key] = (opts["layer"], opts["format"])
                    self._publish_wants()

        task = asyncio.create_task(reader())
        loop = asyncio.get_running_loop()
        timeout = float(self.opts["ws_send_timeout_s"])
        try:
            while not task.done():
                t0 = loop.time()
                entry = self.snaps.frame(opts["layer"], opts["format"])
                if entry is not None:
                    text = entry[1].decode()
                    await asyncio.wait_for(send({"type": "websocket.send", "text": text}), timeout)
                await asyncio.sleep(max(0.0, period[0] - (loop.time() - t0)))
        except (TimeoutError, OSError, RuntimeError) as err:
            log.debug("costmap stream closed: %r", err)
        finally:
            self._wants.pop(key, None)
            self._publish_wants()
            task.cancel()
            with contextlib.suppress(BaseException):
                await task
            with contextlib.suppress(Exception):
                await send({"type": "websocket.close", "code": 1000})


def main(conn: Any, host: str, port: int, backend: str, opts: dict[str, Any]) -> None:
    """Process entry point: serve until the stack sends ``stop`` or its end of the pipe closes."""
    import sys

    import uvicorn

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the stack process owns shutdown
    sys.setswitchinterval(0.001)
    snaps = Snapshots()
    app = FrontApp(snaps, conn, backend, opts)
    config = uvicorn.Config(
        app,
        host=host,
        port=port,
        log_level="warning",
        lifespan="on",
        ws="websockets-sansio",
        http="auto",  # httptools when installed
        loop="auto",  # uvloop when installed
        access_log=False,
        timeout_graceful_shutdown=2,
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
        bound = port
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
            conn.send(("exited",) if server.started else ("error", f"could not serve on {host}:{port}"))


if __name__ == "__main__":  # started by ``Service``: python -m app.service.front FD ARGS_JSON
    import sys
    from multiprocessing.connection import Connection

    _args = json.loads(sys.argv[2])
    main(Connection(int(sys.argv[1])), _args["host"], _args["port"], _args["backend"], _args["opts"])
