"""``offroad-nav model export-onnx``: a tiny Depth Anything network saved with ``save_pretrained`` exports
to an ONNX file that ONNX Runtime runs, with the network's own output."""

from __future__ import annotations

import numpy as np

from app.cli import main

WIDTH, HEIGHT = 56, 42  # multiples of the 14 px patch


def _tiny_network():
    import torch
    from transformers import DepthAnythingConfig, DepthAnythingForDepthEstimation, Dinov2Config

    backbone = Dinov2Config(
        hidden_size=32,
        num_hidden_layers=4,
        num_attention_heads=2,
        intermediate_size=64,
        image_size=56,
        patch_size=14,
        out_indices=[1, 2, 3, 4],
        reshape_hidden_states=False,
        apply_layernorm=True,
    )
    config = DepthAnythingConfig(
        backbone_config=backbone,
        neck_hidden_sizes=[8, 16, 32, 32],
        reassemble_hidden_size=32,
        fusion_hidden_size=16,
        head_hidden_size=8,
        patch_size=14,
    )
    torch.manual_seed(0)
    return DepthAnythingForDepthEstimation(config).eval()


def test_export_onnx_from_a_saved_model_runs_in_onnxruntime(tmp_path, capsys):
    import onnxruntime as ort
    import torch

    net = _tiny_network()
    model_dir = tmp_path / "tiny-depth-anything"
    net.save_pretrained(model_dir)
    out = tmp_path / "tiny.onnx"
    argv = ["model", "export-onnx", "--model-dir", str(model_dir), "--out", str(out)]
    assert main([*argv, "--width", str(WIDTH), "--height", str(HEIGHT)]) == 0
    assert f"1x3x{HEIGHT}x{WIDTH}" in capsys.readouterr().out
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["pixel_values"]
    x = np.random.default_rng(0).normal(size=(1, 3, HEIGHT, WIDTH)).astype(np.float32)
    (depth,) = session.run(["predicted_depth"], {"pixel_values": x})
    assert depth.shape == (1, HEIGHT, WIDTH)
    # the exported graph computes what the saved network computes
    with torch.no_grad():
        expected = net(pixel_values=torch.from_numpy(x)).predicted_depth.numpy()
    np.testing.assert_allclose(depth, expected, rtol=1e-4, atol=1e-5)


def test_export_onnx_refuses_a_folder_without_a_model(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    code = main(["model", "export-onnx", "--model-dir", str(empty), "--out", str(tmp_path / "x.onnx")])
    assert code == 2 and "config.json" in capsys.readouterr().err
    assert not (tmp_path / "x.onnx").exists()


def test_export_onnx_names_a_missing_model_dir(tmp_path, capsys):
    out = tmp_path / "x.onnx"
    code = main(["model", "export-onnx", "--model-dir", str(tmp_path / "nope"), "--out", str(out)])
    assert code == 2 and "nope" in capsys.readouterr().err
