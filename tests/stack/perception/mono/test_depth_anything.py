from __future__ import annotations

import numpy as np
import pytest

from stack.perception.mono import (
    DepthAnythingOnnx,
    DepthAnythingV2,
    DepthModelNotFoundError,
    MonoPerceptionConfig,
    build_depth_model,
    export_onnx,
    network_input_size,
    preprocess,
)

torch = pytest.importorskip("torch")
transformers = pytest.importorskip("transformers")


@pytest.fixture(scope="module")
def tiny_dir(tmp_path_factory):
    """A tiny randomly initialised Depth Anything (DINOv2 hidden 32, 2 layers) saved as a local folder."""
    from transformers import DepthAnythingConfig, DepthAnythingForDepthEstimation, Dinov2Config

    torch.manual_seed(0)
    backbone = Dinov2Config(
        hidden_size=32,
        num_hidden_layers=2,
        num_attention_heads=2,
        intermediate_size=64,
        out_indices=[1, 2],
        reshape_hidden_states=False,
    )
    cfg = DepthAnythingConfig(
        backbone_config=backbone,
        neck_hidden_sizes=[16, 32],
        reassemble_factors=[4, 2],
        reassemble_hidden_size=32,
        fusion_hidden_size=16,
        head_hidden_size=8,
    )
    path = tmp_path_factory.mktemp("da_tiny")
    DepthAnythingForDepthEstimation(cfg).save_pretrained(path)
    return path


def test_input_sizes_follow_depth_anything_rules():
    assert network_input_size(640, 360, 518) == (924, 518)
    assert network_input_size(640, 360, (644, 364)) == (644, 364)
    assert network_input_size(640, 360, (640, 360)) == (644, 364)
    x = preprocess(np.full((36, 64, 3), 255, np.uint8), (28, 14))
    assert x.shape == (1, 3, 14, 28) and x.dtype == np.float32
    np.testing.assert_allclose(
        x[0, :, 0, 0], (1 - np.array([0.485, 0.456, 0.406])) / [0.229, 0.224, 0.225], rtol=1e-5
    )


def test_local_model_predicts_disparity_at_image_resolution(tiny_dir):
    model = DepthAnythingV2(tiny_dir, input_size=(140, 84), device="cpu")
    assert model.device.type == "cpu" and not model.fp16 and model.name == "depth_anything_v2"
    rgb = np.random.default_rng(0).integers(0, 255, (90, 160, 3), dtype=np.uint8)
    disp = model.predict(rgb)
    assert disp.shape == (90, 160) and disp.dtype == np.float32 and np.all(np.isfinite(disp))
    with pytest.raises(ValueError):
        DepthAnythingV2(tiny_dir, device="cpu", fp16=True)


def test_missing_weights_say_what_to_put_where(tmp_path):
    with pytest.raises(DepthModelNotFoundError, match="Depth-Anything-V2-Small-hf"):
        DepthAnythingV2(tmp_path / "nope")
    with pytest.raises(DepthModelNotFoundError, match="config.json"):
        DepthAnythingV2(tmp_path)
    with pytest.raises(DepthModelNotFoundError):
        build_depth_model(MonoPerceptionConfig(depth_model="depth_anything_v2"))


def test_onnx_export_matches_torch(tiny_dir, tmp_path):
    from transformers import DepthAnythingForDepthEstimation

    net = DepthAnythingForDepthEstimation.from_pretrained(str(tiny_dir), local_files_only=True).eval()
    path = export_onnx(net, tmp_path / "tiny.onnx", width=112, height=70)
    onnx_model = build_depth_model(
        MonoPerceptionConfig(depth_model="depth_anything_v2", model_path=str(path))
    )
    assert isinstance(onnx_model, DepthAnythingOnnx) and onnx_model.size == (112, 70)
    torch_model = DepthAnythingV2(network=net, input_size=(112, 70), device="cpu")
    rgb = np.random.default_rng(1).integers(0, 255, (60, 100, 3), dtype=np.uint8)
    np.testing.assert_allclose(onnx_model.predict(rgb), torch_model.predict(rgb), rtol=1e-3, atol=1e-4)
