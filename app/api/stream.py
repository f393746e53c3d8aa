"""``WS /ws/costmap``: the one stream implementation, whichever process serves it.

The stream's parameters (layer, format, rate, from the query and from client messages) are parsed and
clamped by :class:`StreamOptions`; :func:`serve_costmap` runs one subscriber over a :class:`FrameSource`
(the stack's :class:`~app.service.frames.FrameCache`, or the front process's snapshots). A slow client
only ever gets the newest frame (nothing queues), one slower than ``send_timeout_s`` is dropped, and one
client address holds at most ``max_per_client`` streams.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from starlette.websockets import WebSocket, WebSocketDisconnect

log = logging.getLogger(__name__)

Layer = Literal["local", "global"]
Format = Literal["png", "raw"]
LAYERS: tuple[Layer, ...] = ("local", "global")
FORMATS: tuple[Format, ...] = ("png", "raw")
MIN_HZ = 0.5
MAX_HZ = 30.0
TOO_MANY = 1013  # WebSocket close code "try again later"


def clamp_rate(value: Any, fallback: float) -> float:
    """A frame rate in [MIN_HZ, MAX_HZ] from untrusted input; ``fallback`` for anything that is not a
    finite positive number (``nan``, ``inf``, ``-1``, ``"x"``, ``true``)."""
    if isinstance(value, bool):
        return fallback
    try:
        hz = float(value)
    except (TypeError, ValueError):
        return fallback
    if not math.isfinite(hz) or hz <= 0.0:
        return fallback
    return min(max(hz, MIN_HZ), MAX_HZ)


@dataclass
class StreamOptions:
    """What one subscriber asked for; every field always valid."""

    layer: Layer = "local"
    fmt: Format = "png"
    hz: float = 10.0

    @classmethod
    def from_query(cls, query: Mapping[str, str], default_hz: float) -> StreamOptions:
        """``?layer=&format=&rate=``; an unknown or missing value takes the default."""
        hz = clamp_rate(default_hz, 10.0)
        layer = query.get("layer")
        fmt = query.get("format")
        return cls(
            layer=layer if layer in LAYERS else "local",  # type: ignore[arg-type]
            fmt=fmt if fmt in FORMATS else "png",  # type: ignore[arg-type]
            hz=clamp_rate(query.get("rate"), hz),
        )

    def update(self, message: Any) -> None:
        """Apply a client message ``{"layer": ..., "format": ..., "rate": ...}``; bad values are ignored."""
        if not isinstance(message, dict):
            return
        if message.get("layer") in LAYERS:
            self.layer = message["layer"]
        if message.get("format") in FORMATS:
            self.fmt = message["format"]
        if "rate" in message:
            self.hz = clamp_rate(message["rate"], self.hz)

    @property
    def period(self) -> float:
        return 1.0 / self.hz


class FrameSource(Protocol):
    """Where a stream's frames come from."""

    async def frame(self, layer: Layer, fmt: Format) -> str | None:
        """The newest frame as JSON text, None before the first map."""

    def want(self, key: int, layer: Layer | None, fmt: Format | None) -> None:
        """Subscriber ``key`` now wants (layer, fmt); None, None when it leaves."""


class SubscriberLimit:
    """Counts the open streams of each client address."""

    def __init__(self, max_per_client: int):
        self.max_per_client = max_per_client
        self._open: dict[str, int] = {}
        self._lock = threading.Lock()

    def acquire(self, client: str) -> bool:
        with self._lock:
            if self._open.get(client, 0) >= self.max_per_client:
                return False
            self._open[client] = self._open.get(client, 0) + 1
            return True

    def release(self, client: str) -> None:
        with self._lock:
            left = self._open.get(client, 0) - 1
            if left > 0:
                self._open[client] = left
            else:
                self._open.pop(client, None)


async def serve_costmap(
    ws: WebSocket,
    source: FrameSource,
    *,
    default_hz: float,
    send_timeout_s: float,
    limit: SubscriberLimit,
) -> None:
    """Run one costmap subscriber until it leaves, stalls past ``send_timeout_s`` or the server stops."""
    client = ws.client.host if ws.client is not None else "?"
    if not limit.acquire(client):
        await ws.accept()
        await ws.close(code=TOO_MANY, reason=f"at most {limit.max_per_client} streams per client")
        return
    opts = StreamOptions.from_query(ws.query_params, default_hz)
    key = id(opts)
    try:
        await ws.accept()
        source.want(key, opts.layer, opts.fmt)

        async def reader() -> None:
            while True:
                msg = await ws.receive()
                if msg["type"] == "websocket.disconnect":
                    return
                with contextlib.suppress(ValueError, TypeError):
                    opts.update(json.loads(msg.get("text") or msg.get("bytes") or b"{}"))
                    source.want(key, opts.layer, opts.fmt)

        task = asyncio.create_task(reader())
        loop = asyncio.get_running_loop()
        try:
            while not task.done():
                t0 = loop.time()
                text = await source.frame(opts.layer, opts.fmt)
                if text is not None:
                    await asyncio.wait_for(ws.send_text(text), send_timeout_s)
                await asyncio.sleep(max(0.0, opts.period - (loop.time() - t0)))
        except (TimeoutError, WebSocketDisconnect, RuntimeError, ConnectionError, OSError) as err:
            log.debug("costmap stream closed: %r", err)
        finally:
            task.cancel()
            with contextlib.suppress(BaseException):
                await task
            with contextlib.suppress(Exception):
                await ws.close()
    finally:
        source.want(key, None, None)
        limit.release(client)
