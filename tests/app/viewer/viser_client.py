"""A minimal Viser client for tests: speaks the 3D view's WebSocket protocol (msgpack messages, the
``viser-v<version>`` subprotocol) the way the browser client does, so a test drives the viewer's real
callbacks rather than calling its methods."""

from __future__ import annotations

import asyncio

import msgspec
import viser
import websockets
from viser import _messages


def encode(message: _messages.Message) -> bytes:
    return msgspec.msgpack.encode(message.as_serializable_dict())


def camera() -> bytes:
    """The camera report the browser sends first: Viser counts a client as connected from it on."""
    return encode(
        _messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0),
            position=(0.0, 0.0, 20.0),
            fov=1.0,
            near=0.01,
            far=1000.0,
            image_height=480,
            image_width=640,
            look_at=(0.0, 0.0, 0.0),
            up_direction=(0.0, 0.0, 1.0),
        )
    )


def gui_update(handle, value) -> bytes:
    """A control moved (or a button pressed: ``value=True``) in the browser."""
    return encode(_messages.GuiUpdateMessage(uuid=handle._impl.uuid, updates={"value": value}))


def scene_click(origin: tuple[float, float, float], direction: tuple[float, float, float]) -> bytes:
    """A click in the scene: the camera ray through the clicked pixel."""
    return encode(
        _messages.ScenePointerMessage(
            event_type="click",
            ray_origin=origin,
            ray_direction=direction,
            screen_pos=((0.5, 0.5),),
            modifier=None,
        )
    )


async def _send(url: str, messages: list[bytes], headers: dict[str, str] | None, origin: str | None) -> None:
    async with websockets.connect(
        url,
        subprotocols=[websockets.Subprotocol(f"viser-v{viser.__version__}")],
        additional_headers=headers,
        origin=websockets.Origin(origin) if origin else None,
        max_size=None,
    ) as ws:
        await asyncio.wait_for(ws.recv(), 10)  # the scene's first messages: the server handles ours now
        await ws.send(camera())
        await asyncio.sleep(0.2)
        for m in messages:
            await ws.send(m)
        await asyncio.sleep(0.5)  # callbacks run on viser's thread pool


def send(
    url: str, messages: list[bytes], *, headers: dict[str, str] | None = None, origin: str | None = None
) -> None:
    """Connect to ``url`` as a browser would, send ``messages``, give the callbacks time, disconnect."""
    asyncio.run(asyncio.wait_for(_send(url, messages, headers, origin), 30))
