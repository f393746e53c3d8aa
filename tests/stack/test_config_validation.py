"""apply_params / tunables semantics: section keys, exact bounds, every leaf bounded, the depth model path
checked before a change is accepted, the maps' memory budget, strict JSON values."""

from __future__ import annotations

import json
import math

import pytest

from stack.config import ParamError, StackConfig, apply_params, load_preset, tunables


@pytest.fixture
def cfg() -> StackConfig:
    return load_preset("sim-tuned", world="easy")


def test_a_section_key_is_refused_and_resets_nothing(cfg):
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"planning.teb": {"max_vel_x": 4}})
    assert err.value.key == "planning.teb" and "section" in str(err.value)
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"planning.teb.max_vel_x": 1.0, "mapping": {}})
    assert err.value.key == "mapping"
    assert apply_params(cfg, {"planning.teb.max_vel_x": 1.0}).planning.teb == cfg.planning.teb.model_copy(
        update={"max_vel_x": 1.0}
    )


def test_exclusive_bounds_are_reported_as_exclusive(cfg):
    t = {t.key: t for t in tunables(cfg)}
    assert t["safety.cmd_timeout_s"].ge == 0.0 and t["safety.cmd_timeout_s"].exclusive_min
    assert not t["safety.cmd_timeout_s"].exclusive_max
    assert not t["runner.planning_hz"].exclusive_min
    with pytest.raises(ParamError):
        apply_params(cfg, {"safety.cmd_timeout_s": 0.0})
    assert apply_params(cfg, {"runner.planning_hz": t["runner.planning_hz"].ge})


def test_every_numeric_tunable_is_bounded(cfg):
    unbounded = [
        t.key for t in tunables(cfg) if t.type in ("float", "int") and (t.ge is None or t.le is None)
    ]
    assert unbounded == []
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"perception.mono.input_size": 10**9})
    assert {k for k, _ in err.value.errors} == {"perception.mono.input_size"}
    assert apply_params(cfg, {"perception.mono.input_size": (644, 364)}).perception.mono.input_size == (
        644,
        364,
    )


def _hf_folder(path, *, weights: bytes | None = None):
    path.mkdir()
    (path / "config.json").write_text(json.dumps({"model_type": "depth_anything"}))
    header = json.dumps({"w": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]}}).encode()
    body = weights if weights is not None else len(header).to_bytes(8, "little") + header + b"\0" * 4
    (path / "model.safetensors").write_bytes(body)
    return path


def test_model_path_is_checked_before_the_change_is_accepted(cfg, tmp_path):
    good = _hf_folder(tmp_path / "da2")
    new = apply_params(cfg, {"perception.mono.model_path": str(good), "runner.planning_hz": 9.0})
    assert new.perception.mono.model_path == str(good)
    bad = {
        "missing": tmp_path / "nope",
        "empty folder": tmp_path / "empty",
        "garbage weights": _hf_folder(tmp_path / "garbage", weights=b"\xff" * 64),
        "text file": tmp_path / "notes.txt",
        "truncated onnx": tmp_path / "m.onnx",
    }
    bad["empty folder"].mkdir()
    bad["text file"].write_text("hello")
    bad["truncated onnx"].write_bytes(b"\x08\x07\x12\x04garbage")
    for why, path in bad.items():
        with pytest.raises(ParamError) as err:
            apply_params(cfg, {"perception.mono.model_path": str(path), "runner.planning_hz": 9.0})
        assert err.value.key == "perception.mono.model_path", why
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"perception.mono.depth_model": "depth_anything_v2"})
    assert err.value.key == "perception.mono.model_path"


def test_map_memory_budget_names_both_keys(cfg):
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"mapping.costmap.global_length": 1000.0, "mapping.elevation.resolution": 0.02})
    keys = {k for k, _ in err.value.errors}
    assert keys == {"mapping.costmap.global_length", "mapping.elevation.resolution"}
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"mapping.elevation.length": 200.0, "mapping.elevation.resolution": 0.05})
    assert {k for k, _ in err.value.errors} >= {"mapping.elevation.length", "mapping.elevation.resolution"}
    assert apply_params(cfg, {"mapping.costmap.global_length": 1000.0, "mapping.elevation.resolution": 0.5})


def test_strict_values_are_json_numbers(cfg):
    for bad in ("2", True, 2.5, None):
        with pytest.raises(ParamError):
            apply_params(cfg, {"ground.csf.rigidness": bad}, strict=True)
    for bad in (math.nan, math.inf, "0.3", False):
        with pytest.raises(ParamError):
            apply_params(cfg, {"safety.cmd_timeout_s": bad}, strict=True)
    assert apply_params(cfg, {"ground.csf.rigidness": 2}, strict=True).ground.csf.rigidness == 2
    assert apply_params(cfg, {"safety.cmd_timeout_s": 1}, strict=True).safety.cmd_timeout_s == 1.0
    new = apply_params(cfg, {"perception.mono.input_size": [644, 364]}, strict=True)
    assert new.perception.mono.input_size == (644, 364)
