"""sensor_msgs/CameraInfo -> :class:`CameraModel`, and plumb-bob undistortion with OpenCV (the remap built
once per distinct CameraInfo, then reused for every image)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stack.core import CameraFrame, CameraIntrinsics
from stack.replay.errors import RecordingError
from stack.replay.pointcloud import _frame, header_stamp
from stack.replay.types import DepthImage

#: Distortion models OpenCV's pinhole model reads (k1 k2 p1 p2 k3 [k4 k5 k6]).
PINHOLE_MODELS = ("plumb_bob", "rational_polynomial")


@dataclass(frozen=True)
class CameraModel:
    """A CameraInfo: ``K`` (3, 3), ``D`` (n,), ``R`` (3, 3) rectification, ``P`` (3, 4) projection."""

    t: float
    frame: str
    width: int
    height: int
    distortion_model: str
    K: np.ndarray
    D: np.ndarray
    R: np.ndarray
    P: np.ndarray

    @property
    def distorted(self) -> bool:
        return bool(self.D.size) and bool(np.any(self.D != 0.0))

    def intrinsics(self) -> CameraIntrinsics:
        """Intrinsics of the raw (distorted) image, from K."""
        K = self.K
        return CameraIntrinsics(self.width, self.height, K[0, 0], K[1, 1], K[0, 2], K[1, 2])

    def rectified_intrinsics(self) -> CameraIntrinsics:
        """Intrinsics of the undistorted image: P's left 3x3 (ROS convention), K when P is unset."""
        P = self.P if self.P[0, 0] > 0 and self.P[1, 1] > 0 else self.K
        return CameraIntrinsics(self.width, self.height, P[0, 0], P[1, 1], P[0, 2], P[1, 2])

    def key(self) -> bytes:
        """Identity of the calibration (same key = same undistortion maps)."""
        parts = (self.K, self.D, self.R, self.P, np.array([self.width, self.height], float))
        return self.distortion_model.encode() + b"".join(
            np.ascontiguousarray(p, float).tobytes() for p in parts
        )


def camera_model_from_ros(msg: object, topic: str = "") -> CameraModel:
    """Read a CameraInfo (ROS 2 lower-case ``k d r p`` or ROS 1 ``K D R P``)."""
    t = header_stamp(msg)

    def arr(name: str, shape: tuple[int, ...]) -> np.ndarray:
        v = getattr(msg, name.lower(), None)
        v = getattr(msg, name.upper()) if v is None else v
        a = np.asarray(v, dtype=float)
        if a.size != int(np.prod(shape)):
            raise RecordingError(topic, t, f"CameraInfo {name} has {a.size} values", "bad_message")
        return a.reshape(shape)

    D = np.asarray(getattr(msg, "d", None) if getattr(msg, "d", None) is not None else msg.D, float)
    K = arr("k", (3, 3))
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise RecordingError(topic, t, "CameraInfo with an uncalibrated K (fx or fy <= 0)", "bad_message")
    return CameraModel(
        t=t,
        frame=_frame(msg),
        width=int(msg.width),
        height=int(msg.height),
        distortion_model=str(msg.distortion_model),
        K=K,
        D=D.reshape(-1),
        R=arr("r", (3, 3)) if np.any(arr("r", (3, 3))) else np.eye(3),
        P=arr("p", (3, 4)),
    )


class Undistorter:
    """Undistorts images of the cameras it has seen; one pair of remap tables per distinct calibration."""

    def __init__(self, max_models: int = 8) -> None:
        self._maps: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.max_models = max_models
        self.builds = 0  #: how many map pairs were built (one per calibration, not per image)

    def _maps_for(self, model: CameraModel) -> tuple[np.ndarray, np.ndarray]:
        key = model.key()
        maps = self._maps.get(key)
        if maps is None:
            if len(self._maps) >= self.max_models:
                self._maps.pop(next(iter(self._maps)))
            new_K = model.rectified_intrinsics().matrix()
            maps = cv2.initUndistortRectifyMap(
                model.K, model.D, model.R, new_K, (model.width, model.height), cv2.CV_32FC1
            )
            self._maps[key] = maps
            self.builds += 1
        return maps

    def undistort(self, item: CameraFrame | DepthImage, model: CameraModel, topic: str = ""):
        """``item`` resampled to the rectified pinhole camera of ``model`` (nearest for depth, so no depth
        is invented across an edge); unchanged when the model has no distortion."""
        if model.distortion_model not in PINHOLE_MODELS:
            raise RecordingError(
                topic,
                item.t,
                f"distortion model {model.distortion_model!r} not read (reads {PINHOLE_MODELS})",
                "unknown_encoding",
            )
        img = item.depth if isinstance(item, DepthImage) else item.rgb
        if img.shape[:2] != (model.height, model.width):
            raise RecordingError(
                topic,
                item.t,
                f"image {img.shape[1]}x{img.shape[0]} but CameraInfo {model.width}x{model.height}",
                "bad_message",
            )
        intr = model.rectified_intrinsics()
        if model.distorted or not np.allclose(model.R, np.eye(3)):
            mx, my = self._maps_for(model)
            if isinstance(item, DepthImage):
                img = cv2.remap(img, mx, my, cv2.INTER_NEAREST, borderValue=float("nan"))
            else:
                img = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        if isinstance(item, DepthImage):
            return DepthImage(t=item.t, frame=item.frame, depth=img, intrinsics=intr)
        return CameraFrame(t=item.t, frame=item.frame, rgb=img, intrinsics=intr)
