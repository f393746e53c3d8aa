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

__all__ = [  # in the order of the modules above
    "backproject",
    "DepthAnythingOnnx",
    "DepthAnythingV2",
    "DepthModelNotFoundError",
    "export_onnx",
    "network_input_size",
    "preprocess",
    "vits_config",
    "DepthModel",
    "predict_frame",
    "edge_mask",
    "ScaleShiftEMA",
    "GainField",
    "fit_gain_field",
    "MonoPerception",
    "MonoPerceptionConfig",
    "build_depth_model",
    "AffineFit",
    "disparity_to_depth",
    "fit_scale_shift",
    "sample_bilinear",
    "VinsSimConfig",
    "VinsSimulatedSource",
    "external_points",
    "stcd_points",
    "SimulatedDepthConfig",
    "SimulatedDepthModel",
]
