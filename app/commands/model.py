"""`offroad-nav model export-onnx`: export Depth Anything V2 to ONNX for the ONNX Runtime backend."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from app.commands import UsageError

logger = logging.getLogger(__name__)


def _export(args: argparse.Namespace) -> int:
    from stack.perception.mono import export_onnx, network_input_size, vits_config
    from stack.perception.mono.depth_anything import DepthModelNotFoundError, load_torch_network

    if args.random_vits:
        import torch
        from transformers import DepthAnythingForDepthEstimation

        torch.manual_seed(0)
        net = DepthAnythingForDepthEstimation(vits_config())
    elif args.model_dir:
        if not Path(args.model_dir).expanduser().exists():
            raise UsageError(f"--model-dir {args.model_dir}: no such folder or file")
        try:
            net = load_torch_network(args.model_dir)
        except (DepthModelNotFoundError, ValueError) as err:
            raise UsageError(str(err)) from None
    else:
        raise UsageError("give --model-dir DIR (local weights) or --random-vits")
    w, h = network_input_size(args.width, args.height, (args.width, args.height))
    out = export_onnx(net, args.out, width=w, height=h)
    print(f"exported {out} for a 1x3x{h}x{w} input")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("model", help="depth-network utilities")
    msub = parser.add_subparsers(dest="model_command", required=True)
    p = msub.add_parser("export-onnx", help="export Depth Anything V2 to an ONNX file (fixed input size)")
    p.add_argument("--model-dir", help="local Hugging Face folder or state dict of Depth Anything V2")
    p.add_argument("--random-vits", action="store_true", help="a randomly initialised ViT-S (benchmarks)")
    p.add_argument("--out", required=True, help="output .onnx path")
    p.add_argument("--width", type=int, default=644, help="input width (rounded to a multiple of 14)")
    p.add_argument("--height", type=int, default=364, help="input height (rounded to a multiple of 14)")
    p.set_defaults(func=_export)
