"""Monocular path: depth models, sparse metric points, rescaling, edge masking, smoothing, back-projection."""

from __future__ import annotations

from stack.perception.mono.backproject import backproject
from stack.perception.mono.depth_anything import (
    DepthAnythingOnnx,
    DepthAnythingV2,
    DepthModelNotFoundError,
    export_onnx,
    network_input_size,
    preprocess,
    vits_config,
)
from stack.perception.mono.depth_model import DepthModel, predict_frame
from stack.perception.mono.edges import edge_mask
from stack.perception.mono.ema import ScaleShiftEMA
from stack.perception.mono.local_gain import GainField, fit_gain_field
from stack.perception.mono.pipeline import MonoPerception, MonoPerceptionConfig, build_depth_model
from stack.perception.mono.rescale import AffineFit, disparity_to_depth, fit_scale_shift, sample_bilinear
from stack.perception.mono.sparse import VinsSimConfig, VinsSimulatedSource, external_points, stcd_points
from stack.perception.mono.standin import SimulatedDepthConfig, SimulatedDepthModel

__all__ = [
    "AffineFit",
    "DepthAnythingOnnx",
    "DepthAnythingV2",
    "DepthModel",
    "DepthModelNotFoundError",
    "GainField",
    "MonoPerception",
    "MonoPerceptionConfig",
    "ScaleShiftEMA",
    "SimulatedDepthConfig",
    "SimulatedDepthModel",
    "VinsSimConfig",
    "VinsSimulatedSource",
    "backproject",
    "build_depth_model",
    "disparity_to_depth",
    "edge_mask",
    "export_onnx",
    "external_points",
    "fit_gain_field",
    "fit_scale_shift",
    "network_input_size",
    "predict_frame",
    "preprocess",
    "sample_bilinear",
    "stcd_points",
    "vits_config",
]
