"""Depth Anything V2 through ``transformers`` (``DepthAnythingForDepthEstimation``), with an ONNX Runtime
backend. Weights are only ever read from a local path: nothing is downloaded at run time."""

from __future__ import annotations

import json
import logging
import math
import warnings
from pathlib import Path

import cv2
import numpy as np

logger = logging.getLogger(__name__)

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
PATCH = 14

InputSize = int | tuple[int, int]

_MISSING_HELP = (
    "Depth Anything V2 weights not found at {path!s}. Put the Hugging Face model folder of "
    "depth-anything/Depth-Anything-V2-Small-hf there (config.json + model.safetensors), or a "
    ".safetensors/.pt state dict in transformers' layout, or an .onnx file from "
    "`offroad-nav model export-onnx`, and point "
    "perception.mono.model_path at it; without weights use depth_model: standin (simulation only)."
)


class DepthModelNotFoundError(FileNotFoundError):
    """The configured model path does not exist; the message says what to put where."""


#: File types ``model_path`` may name (a folder needs ``config.json`` and one of the weight files).
MODEL_SUFFIXES = (".safetensors", ".pt", ".pth", ".bin", ".onnx")


def _check_weights_file(path: Path) -> None:
    """A weights file whose header reads as its format's: safetensors' JSON header, a torch zip or
    pickle, an ONNX graph (weights stored outside the graph are not opened)."""
    if path.suffix not in MODEL_SUFFIXES:
        raise ValueError(f"{path}: not a model file (expected one of {', '.join(MODEL_SUFFIXES)})")
    if not path.is_file():
        raise ValueError(f"{path}: not a regular file")
    with path.open("rb") as fh:
        head = fh.read(8)
        if path.suffix == ".safetensors":
            n = int.from_bytes(head, "little") if len(head) == 8 else 0
            try:
                if not 0 < n <= 100_000_000 or not isinstance(json.loads(fh.read(n)), dict):
                    raise ValueError
            except ValueError:
                raise ValueError(f"{path}: not a safetensors file (unreadable header)") from None
            return
    if path.suffix == ".onnx":
        import onnx

        try:
            onnx.load(str(path), load_external_data=False)
        except Exception as err:  # noqa: BLE001 - onnx raises protobuf's DecodeError among others
            raise ValueError(f"{path}: not an ONNX model ({type(err).__name__})") from None
        return
    if not (head.startswith(b"PK\x03\x04") or head[:1] == b"\x80"):
        raise ValueError(f"{path}: not a torch state dict (neither a torch zip nor a pickle)")


def check_model_files(model_path: str | Path) -> None:
    """Check, without building the network, that ``model_path`` names what :func:`load_torch_network` or
    :class:`DepthAnythingOnnx` loads: a Hugging Face folder (``config.json`` holding an object, plus
    ``model.safetensors`` or ``pytorch_model.bin``) or a weights file whose header reads as its format's.
    ``DepthModelNotFoundError`` when it does not exist, ``ValueError`` otherwise."""
    path = Path(model_path).expanduser()
    if not path.exists():
        raise DepthModelNotFoundError(f"{path}: no such file or folder")
    if not path.is_dir():
        _check_weights_file(path)
        return
    config = path / "config.json"
    try:
        ok = isinstance(json.loads(config.read_text()), dict)
    except (OSError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{config}: missing or not a JSON object (not a Hugging Face model folder)")
    weights = [path / n for n in ("model.safetensors", "pytorch_model.bin") if (path / n).exists()]
    if not weights:
        raise ValueError(f"{path}: no model.safetensors or pytorch_model.bin in the folder")
    _check_weights_file(weights[0])


def network_input_size(width: int, height: int, input_size: InputSize = 518) -> tuple[int, int]:
    """(width, height) of the network input, multiples of 14.

    An int is Depth Anything V2's own rule (``infer_image(input_size=518)``): keep the aspect ratio, the
    shorter side becomes at least ``input_size`` (640 x 360 -> 924 x 518). A (width, height) pair is used as
    given, rounded to multiples of 14 (644 x 364 as on the robot's TensorRT engine).
    """
    if isinstance(input_size, int):
        scale = input_size / min(width, height)
        return (
            max(PATCH, math.ceil(width * scale / PATCH) * PATCH),
            max(PATCH, math.ceil(height * scale / PATCH) * PATCH),
        )
    w, h = input_size
    return max(PATCH, round(w / PATCH) * PATCH), max(PATCH, round(h / PATCH) * PATCH)


def preprocess(rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (1, 3, h, w) float32: bicubic resize to ``size`` = (w, h), ImageNet norm."""
    img = (
        cv2.resize(np.ascontiguousarray(rgb), size, interpolation=cv2.INTER_CUBIC).astype(np.float32) / 255.0
    )
    img = (img - IMAGENET_MEAN) / IMAGENET_STD
    return np.ascontiguousarray(img.transpose(2, 0, 1)[None])


def postprocess(pred: np.ndarray, width: int, height: int) -> np.ndarray:
    """Network output (h, w) -> disparity (height, width) float32, bilinear."""
    pred = np.asarray(pred, dtype=np.float32).reshape(pred.shape[-2], pred.shape[-1])
    return cv2.resize(pred, (width, height), interpolation=cv2.INTER_LINEAR)


def vits_config():
    """A ``DepthAnythingConfig`` with Depth Anything V2 Small's architecture (DINOv2 ViT-S/14 backbone:
    hidden 384, 12 layers, 6 heads; DPT head 48/96/192/384, fusion 64) for random-weight benchmarks."""
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(
        hidden_size=384,
        num_hidden_layers=12,
        num_attention_heads=6,
        intermediate_size=1536,
        image_size=518,
        patch_size=PATCH,
        out_indices=[3, 6, 9, 12],
        reshape_hidden_states=False,
        apply_layernorm=True,
    )
    return DepthAnythingConfig(
        backbone_config=backbone,
        neck_hidden_sizes=[48, 96, 192, 384],
        reassemble_hidden_size=384,
        fusion_hidden_size=64,
        head_hidden_size=32,
        patch_size=PATCH,
    )


def load_torch_network(model_path: str | Path):
    """``DepthAnythingForDepthEstimation`` from a local Hugging Face folder (``config.json`` + weights) or a
    state-dict file (.safetensors / .pt / .pth / .bin, transformers' key layout, ViT-S architecture)."""
    from transformers import DepthAnythingForDepthEstimation

    path = Path(model_path).expanduser()
    if not path.exists():
        raise DepthModelNotFoundError(_MISSING_HELP.format(path=path))
    if path.is_dir():
        if not (path / "config.json").exists():
            raise DepthModelNotFoundError(_MISSING_HELP.format(path=path / "config.json"))
        return DepthAnythingForDepthEstimation.from_pretrained(str(path), local_files_only=True)
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        state = load_file(str(path))
    else:
        import torch

        state = torch.load(str(path), map_location="cpu", weights_only=True)
        state = state.get("state_dict", state) if isinstance(state, dict) else state
    net = DepthAnythingForDepthEstimation(vits_config())
    missing, unexpected = net.load_state_dict(state, strict=False)
    if missing:
        raise ValueError(
            f"{path}: not a transformers Depth Anything V2 Small state dict ({len(missing)} missing "
            f"keys, e.g. {missing[:3]}); convert the original checkpoint with transformers' conversion "
            "script first"
        )
    if unexpected:
        logger.warning("%s: %d unexpected keys ignored", path, len(unexpected))
    return net


class DepthAnythingV2:
    """Depth Anything V2 (transformers). ``predict(rgb)`` -> disparity (H, W) float32 at the image's size.

    ``device``: "auto" picks CUDA when available (then FP16), else CPU (FP32). ``network`` may be given
    directly (tests, benchmarks with random weights) instead of ``model_path``.
    """

    def __init__(
        self,
        model_path: str | Path | None = None,
        *,
        input_size: InputSize = 518,
        device: str = "auto",
        fp16: bool | None = None,
        network=None,
    ) -> None:
        import torch

        if network is None:
            if model_path is None:
                raise DepthModelNotFoundError(_MISSING_HELP.format(path="(no model_path configured)"))
            network = load_torch_network(model_path)
        if device == "auto":
            device = "cuda" if torch.cuda.is_available() else "cpu"
        self.device = torch.device(device)
        self.fp16 = (self.device.type == "cuda") if fp16 is None else bool(fp16)
        if self.fp16 and self.device.type == "cpu":
            raise ValueError("FP16 inference is for CUDA only")
        self.dtype = torch.float16 if self.fp16 else torch.float32
        self.network = network.to(self.device, dtype=self.dtype).eval()
        self.input_size = input_size
        self.name = "depth_anything_v2" + ("_fp16" if self.fp16 else "")

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB -> disparity (H, W) float32 (relative, larger = closer)."""
        import torch

        h, w = rgb.shape[:2]
        x = preprocess(rgb, network_input_size(w, h, self.input_size))
        with torch.inference_mode():
            t = torch.from_numpy(x).to(self.device, dtype=self.dtype)
            pred = self.network(pixel_values=t).predicted_depth
        return postprocess(pred.float().cpu().numpy()[0], w, h)


def export_onnx(network, out: str | Path, *, width: int, height: int, opset: int = 17) -> Path:
    """Export ``network`` (a ``DepthAnythingForDepthEstimation``) for a fixed (1, 3, height, width) input
    (multiples of 14) to ``out``; input ``pixel_values``, output ``predicted_depth`` (1, height, width)."""
    import torch

    if width % PATCH or height % PATCH:
        raise ValueError(f"input {width} x {height} must be multiples of {PATCH}")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    net = network.float().cpu().eval()
    x = torch.zeros(1, 3, height, width)
    with warnings.catch_warnings():  # the tracer's notes on shape-dependent Python branches (fixed size here)
        warnings.simplefilter("ignore")
        _export(torch, net, x, out, opset)
    return out


def _export(torch, net, x, out: Path, opset: int) -> None:
    torch.onnx.export(
        net,
        (x,),
        str(out),
        dynamo=False,
        input_names=["pixel_values"],
        output_names=["predicted_depth"],
        opset_version=opset,
    )


class DepthAnythingOnnx:
    """Depth Anything V2 on ONNX Runtime from an exported ``.onnx`` file (fixed input size, read from it)."""

    def __init__(
        self, model_path: str | Path, *, providers: list[str] | None = None, threads: int = 0
    ) -> None:
        import onnxruntime as ort

        path = Path(model_path).expanduser()
        if not path.exists():
            raise DepthModelNotFoundError(_MISSING_HELP.format(path=path))
        opts = ort.SessionOptions()
        if threads:
            opts.intra_op_num_threads = threads
        self.session = ort.InferenceSession(
            str(path), sess_options=opts, providers=providers or ["CPUExecutionProvider"]
        )
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        self.size = (int(inp.shape[3]), int(inp.shape[2]))  # (w, h)
        self.name = "depth_anything_v2_onnx"

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB -> disparity (H, W) float32."""
        h, w = rgb.shape[:2]
        pred = self.session.run(None, {self.input_name: preprocess(rgb, self.size)})[0]
        return postprocess(pred[0], w, h)
