"""Per-frame latency of the real Depth Anything V2-S on ONNX Runtime at 644 x 364 (the frequency benchmark's
depth-network section).

The network comes from a checkpoint on disk when there is one (a Hugging Face folder or state dict, exported
to ONNX here, or an ``.onnx`` file used as it is), else it is the ViT-S architecture with random weights
(seed 0): the latency of a network does not depend on its weights, and the report says which it timed.
Nothing is downloaded.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.perf._timing import time_ms

#: The network input (width, height) the mono pipeline runs at on the robot's 640 x 360 camera.
INPUT_SIZE = (644, 364)


def _session(checkpoint: Path | None, tmp: Path, width: int, height: int) -> tuple[Any, str, float]:
    """(ONNX model, what its weights are, seconds spent exporting)."""
    from stack.perception.mono import DepthAnythingOnnx, export_onnx, network_input_size, vits_config
    from stack.perception.mono.depth_anything import load_torch_network

    if checkpoint is not None and checkpoint.suffix == ".onnx":
        return DepthAnythingOnnx(checkpoint), f"checkpoint {checkpoint}", 0.0
    if checkpoint is not None:
        net, weights = load_torch_network(checkpoint), f"checkpoint {checkpoint}"
    else:
        import torch
        from transformers import DepthAnythingForDepthEstimation

        torch.manual_seed(0)
        net = DepthAnythingForDepthEstimation(vits_config())
        weights = "random (seed 0; no checkpoint on disk)"
    w, h = network_input_size(width, height, INPUT_SIZE)
    t0 = time.perf_counter()
    path = export_onnx(net, tmp / "depth_anything_v2_s.onnx", width=w, height=h)
    return DepthAnythingOnnx(path), weights, time.perf_counter() - t0


def depth_network_timing(rgb: np.ndarray, *, frames: int, checkpoint: Path | None = None) -> dict[str, Any]:
    """Time ``frames`` predictions (after 2 untimed ones) on ``rgb`` ((H, W, 3) uint8, a camera frame):
    median / p95 ms, the Hz the median allows, the input size, the backend and what the weights are."""
    import onnxruntime as ort

    h, w = rgb.shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        model, weights, export_s = _session(checkpoint, Path(tmp), w, h)
        ms = time_ms(lambda: model.predict(rgb), repeats=frames, warmup=2)
    med = float(np.median(ms))
    return {
        "model": "Depth Anything V2-S (ViT-S)",
        "weights": weights,
        "onnxruntime": ort.__version__,
        "providers": ",".join(model.session.get_providers()),
        "intra_op_threads": model.session.get_session_options().intra_op_num_threads or "default (all cores)",
        "input": f"{model.size[0]}x{model.size[1]}",
        "image": f"{w}x{h}",
        "frames": frames,
        "export_s": round(export_s, 1),
        "ms_median": round(med, 1),
        "ms_p95": round(float(np.percentile(ms, 95)), 1),
        "hz": round(1000.0 / med, 2),
    }
