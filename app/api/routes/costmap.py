"""``GET /costmap`` (PNG or raw) and ``WS /ws/costmap`` (a stream that drops frames for slow clients)."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import logging
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request, Response, WebSocket, WebSocketDisconnect, status

from app.api.deps import Read

log = logging.getLogger(__name__)
router = APIRouter(tags=["costmap"])

LayerQ = Annotated[
    Literal["local", "global"], Query(description="local (raw, robot-centric) or global (inflated)")
]
FormatQ = Annotated[
    Literal["png", "raw"], Query(description="png (colours) or raw (uint8 values + metadata)")
]


@router.get(
    "/costmap",
    dependencies=[Read],
    responses={200: {"content": {"image/png": {}}}, 503: {"description": "no map yet"}},
)
def get_costmap(request: Request, layer: LayerQ = "local", format: FormatQ = "png") -> Response:  # noqa: A002
    """The newest costmap. PNG: north-up colours, geometry in ``X-Costmap-*`` headers. Raw: JSON with
    ``data`` (zlib + base64 uint8, Nav2 values, row 0 = min y), ``resolution``, ``origin``, ``frame``,
    ``stamp``."""
    entry = request.app.state.frames.image(layer, format)
    if entry is None:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, "no costmap yet")
    _, body = entry
    headers = {
        "X-Costmap-Resolution": str(body["resolution"]),
        "X-Costmap-Origin": f"{body['origin'][0]},{body['origin'][1]}",
        "X-Costmap-Frame": body["frame"],
        "X-Costmap-Stamp": str(body["stamp"]),
        "X-Costmap-Size": f"{body['width']}x{body['height']}",
        "Cache-Control": "no-store",
    }
    if format == "png":
        return Response(base64.b64decode(body["png"]), media_type="image/png", headers=headers)
    return Response(json.dumps(body), media_type="application/json", headers=headers)


@router.websocket("/ws/costmap")
async def ws_costmap(
    ws: WebSocket, layer: str = "local", format: str = "png", rate: float | None = None
) -> None:  # noqa: A002
    """JSON frames ``{type: "costmap", layer, width, height, resolution, origin, png | data, robot,
    global_path, band, candidates, goal, cmd}`` at ``rate`` Hz (default the service's ``ws_hz``); ``version``
    tells whether the image changed. The client may send ``{"rate": hz, "layer": ..., "format": ...}`` at any
    time. A slow client only ever gets the newest frame (nothing queues), and one slower than
    ``ws_send_timeout_s`` is dropped: the stack never waits for a socket."""
    settings = ws.app.state.settings
    frames = ws.app.state.frames
    if settings.protect_reads and ws.query_params.get("token") != settings.token:
        await ws.close(code=1008, reason="token required")
        return
    await ws.accept()
    opts = {
        "layer": layer if layer in ("local", "global") else "local",
        "format": format if format in ("png", "raw") else "png",
    }
    period = [1.0 / min(max(rate or settings.ws_hz, 0.5), 30.0)]

    async def receive() -> None:
        while True:
            msg = json.loads(await ws.receive_text())
            if msg.get("layer") in ("local", "global"):
                opts["layer"] = msg["layer"]
            if msg.get("format") in ("png", "raw"):
                opts["format"] = msg["format"]
            if isinstance(msg.get("rate"), int | float) and msg["rate"] > 0:
                period[0] = 1.0 / min(max(float(msg["rate"]), 0.5), 30.0)

    reader = asyncio.create_task(receive())
    loop = asyncio.get_running_loop()
    try:
        while not reader.done():
            t0 = loop.time()
            # the image is encoded once per map version for all clients: off the event loop when it is new
            layer, fmt = opts["layer"], opts["format"]
            if frames.cached(layer, fmt):
                entry = frames.frame(layer, fmt)
            else:
                entry = await asyncio.to_thread(frames.frame, layer, fmt)
            if entry is not None:  # the image is encoded once per map version; the overlay is always fresh
                await asyncio.wait_for(ws.send_text(json.dumps(entry[1])), settings.ws_send_timeout_s)
            await asyncio.sleep(max(0.0, period[0] - (loop.time() - t0)))
    except (TimeoutError, WebSocketDisconnect, RuntimeError, ConnectionError) as err:
        log.debug("costmap stream closed: %r", err)
    finally:
        reader.cancel()
        with contextlib.suppress(BaseException):
            await reader
        with contextlib.suppress(Exception):
            await ws.close()
