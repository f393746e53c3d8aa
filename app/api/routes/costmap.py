"""``GET /costmap`` (PNG or raw) and ``WS /ws/costmap`` (a stream that drops frames for slow clients)."""

from __future__ import annotations

import asyncio
import base64
import json
import logging
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request, Response, WebSocket, status

from app.api.deps import Read
from app.api.stream import Format, Layer, serve_costmap
from app.service.frames import FrameCache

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


class CacheFrames:
    """The stream's frames from the stack's own :class:`~app.service.frames.FrameCache`: the image is
    encoded once per map version for every client, off the event loop when it is new."""

    def __init__(self, frames: FrameCache):
        self.frames = frames

    async def frame(self, layer: Layer, fmt: Format) -> str | None:
        if self.frames.cached(layer, fmt):
            entry = self.frames.frame(layer, fmt)
        else:
            entry = await asyncio.to_thread(self.frames.frame, layer, fmt)
        return None if entry is None else json.dumps(entry[1])

    def want(self, key: int, layer: Layer | None, fmt: Format | None) -> None:
        """Nothing to do: the cache encodes what is asked for."""


@router.websocket("/ws/costmap")
async def ws_costmap(ws: WebSocket) -> None:
    """JSON frames ``{type: "costmap", layer, width, height, resolution, origin, png | data, robot,
    global_path, band, candidates, goal, cmd}``. Query: ``layer`` (local | global), ``format`` (png | raw),
    ``rate`` (Hz, clamped to [0.5, 30]; default the service's ``ws_hz``); ``version`` tells whether the
    image changed. The client may send ``{"rate": hz, "layer": ..., "format": ...}`` at any time. With
    protected reads it needs ``?token=`` (or the bearer header or the session cookie)."""
    state = ws.app.state
    settings = state.settings
    await serve_costmap(
        ws,
        CacheFrames(state.frames),
        default_hz=settings.ws_hz,
        send_timeout_s=settings.ws_send_timeout_s,
        limit=state.stream_limit,
    )
