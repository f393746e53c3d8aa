"""sensor_msgs/Image and CompressedImage -> :class:`CameraFrame` (colour, (H, W, 3) uint8 RGB) or
:class:`DepthImage` (16UC1 millimetres / 32FC1 metres -> float32 metres, NaN = no depth)."""

from __future__ import annotations

import cv2
import numpy as np

from stack.core import CameraFrame, CameraIntrinsics
from stack.replay.errors import RecordingError
from stack.replay.pointcloud import _as_bytes, _frame, header_stamp
from stack.replay.types import DepthImage

#: Colour encodings: channels and whether the channel order is BGR. 8UC1 / 8UC3 follow cv_bridge (BGR).
COLOUR_ENCODINGS = {
    "rgb8": (3, False),
    "rgba8": (4, False),
    "bgr8": (3, True),
    "bgra8": (4, True),
    "mono8": (1, False),
    "8uc1": (1, False),
    "8uc3": (3, True),
}
#: Depth encodings: numpy dtype and the factor to metres.
DEPTH_ENCODINGS = {"16uc1": ("u2", 1e-3), "mono16": ("u2", 1e-3), "32fc1": ("f4", 1.0)}


def default_intrinsics(width: int, height: int) -> CameraIntrinsics:
    """A 90-degree pinhole guess for images recorded without a CameraInfo."""
    return CameraIntrinsics(width, height, width / 2.0, width / 2.0, width / 2.0, height / 2.0)


def _to_rgb(buf: np.ndarray, bgr: bool) -> np.ndarray:
    if buf.ndim == 2 or buf.shape[2] == 1:
        return np.repeat(buf.reshape(buf.shape[0], buf.shape[1], 1), 3, axis=2)
    return np.ascontiguousarray(buf[:, :, 2::-1] if bgr else buf[:, :, :3])


def _depth_metres(values: np.ndarray, scale: float) -> np.ndarray:
    depth = values.astype(np.float32) * np.float32(scale)
    depth[~np.isfinite(depth) | (depth <= 0.0)] = np.nan
    return depth


def decode_image(
    msg: object, topic: str = "", intrinsics: CameraIntrinsics | None = None
) -> CameraFrame | DepthImage:
    """Decode a raw Image, honouring ``step`` padding and ``is_bigendian`` for 16 / 32-bit data."""
    t = header_stamp(msg)
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    enc = str(msg.encoding).lower()
    raw = _as_bytes(msg.data)
    if enc in COLOUR_ENCODINGS:
        c, bgr = COLOUR_ENCODINGS[enc]
        itemsize, dtype = 1, np.dtype(np.uint8)
    elif enc in DEPTH_ENCODINGS:
        code, scale = DEPTH_ENCODINGS[enc]
        dtype = np.dtype((">" if msg.is_bigendian else "<") + code)
        c, itemsize = 1, dtype.itemsize
    else:
        known = sorted(COLOUR_ENCODINGS) + sorted(DEPTH_ENCODINGS)
        raise RecordingError(
            topic, t, f"unknown image encoding {msg.encoding!r} (reads {known})", "unknown_encoding"
        )
    if step < w * c * itemsize or len(raw) < step * h:
        raise RecordingError(
            topic, t, f"{len(raw)} bytes do not hold {h} rows of step {step} for {w} px {enc}", "bad_message"
        )
    rows = np.frombuffer(raw, dtype=np.uint8, count=step * h).reshape(h, step)[:, : w * c * itemsize]
    pixels = np.frombuffer(np.ascontiguousarray(rows).data, dtype=dtype).reshape(h, w, c)
    if enc in DEPTH_ENCODINGS:
        return DepthImage(
            t=t, frame=_frame(msg), depth=_depth_metres(pixels[:, :, 0], scale), intrinsics=intrinsics
        )
    return CameraFrame(
        t=t, frame=_frame(msg), rgb=_to_rgb(pixels, bgr), intrinsics=intrinsics or default_intrinsics(w, h)
    )


def decode_compressed_image(
    msg: object, topic: str = "", intrinsics: CameraIntrinsics | None = None
) -> CameraFrame | DepthImage:
    """Decode a JPEG / PNG CompressedImage with OpenCV; a 16-bit single-channel PNG is depth in mm."""
    t = header_stamp(msg)
    fmt = str(msg.format).lower()
    if "compresseddepth" in fmt or not any(k in fmt for k in ("jpeg", "jpg", "png")):
        raise RecordingError(
            topic, t, f"unknown CompressedImage format {msg.format!r} (reads jpeg, png)", "unknown_encoding"
        )
    buf = np.frombuffer(_as_bytes(msg.data), dtype=np.uint8)
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
    if img is None:
        raise RecordingError(topic, t, f"{buf.size} bytes do not decode as {msg.format!r}", "decode_error")
    if img.dtype == np.uint16 and img.ndim == 2:
        return DepthImage(t=t, frame=_frame(msg), depth=_depth_metres(img, 1e-3), intrinsics=intrinsics)
    if img.dtype != np.uint8:
        img = (img / 257).astype(np.uint8) if img.dtype == np.uint16 else img.astype(np.uint8)
    h, w = img.shape[:2]
    # OpenCV decodes colour as BGR(A); "rgb8; jpeg compressed bgr8" style formats are still BGR once decoded
    return CameraFrame(
        t=t, frame=_frame(msg), rgb=_to_rgb(img, bgr=True), intrinsics=intrinsics or default_intrinsics(w, h)
    )
