"""The depth-model interface shared by the real network and the simulator's stand-in."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from stack.core import CameraFrame


@runtime_checkable
class DepthModel(Protocol):
    """A monocular relative-depth model.

    ``predict(rgb)``: (H, W, 3) uint8 -> affine-invariant disparity (H, W) float32 at the image's resolution
    (larger = closer; unknown scale and shift). ``name`` says which model ran (reported in the cloud's info).
    """

    name: str

    def predict(self, rgb: np.ndarray) -> np.ndarray: ...


def predict_frame(model: DepthModel, frame: CameraFrame) -> np.ndarray:
    """Run ``model`` on a camera frame; models that need more than the image (the simulator's stand-in uses
    the rendered depth) expose ``predict_frame(frame)`` and get the whole frame."""
    fn = getattr(model, "predict_frame", None)
    if callable(fn):
        return np.asarray(fn(frame), dtype=np.float32)
    return np.asarray(model.predict(frame.rgb), dtype=np.float32)
