"""StackConfig: presets, world overrides, dotted-key validation (atomic), tunables."""

from __future__ import annotations

import pytest

from stack.config import ParamError, StackConfig, apply_params, get_param, list_presets, load_preset, tunables


def test_presets_load_with_world_overrides():
    assert {"sim-tuned", "real-params"} <= set(list_presets())
    easy = load_preset("sim-tuned", world="easy")
    hard = load_preset("sim-tuned", world="hard")
    real = load_preset("real-params", world="hard")
    assert get_param(easy, "ground.csf.rigidness") == 6
    assert get_param(hard, "ground.csf.rigidness") == 1
    assert get_param(hard, "ground.csf.slope_smooth") is True
    assert get_param(real, "ground.csf.cloth_resolution") == 0.5
    assert get_param(real, "planning.teb.max_vel_x") == 1.5
    assert easy.name == "sim-tuned"
    assert load_preset("real-params", mode="mono").perception.mode == "mono"


def test_unknown_preset():
    with pytest.raises(FileNotFoundError, match="no preset"):
        load_preset("nope")


def test_apply_params_sets_values_and_returns_a_new_config():
    cfg = load_preset("sim-tuned")
    new = apply_params(cfg, {"ground.csf.rigidness": 2, "runner.planning_hz": 10, "perception.mode": "mono"})
    assert get_param(new, "ground.csf.rigidness") == 2
    assert new.runner.planning_hz == 10.0 and new.perception.mode == "mono"
    assert get_param(cfg, "ground.csf.rigidness") == 6 and cfg.perception.mode == "lidar"


@pytest.mark.parametrize(
    ("params", "key"),
    [
        ({"ground.csf.nope": 1}, "ground.csf.nope"),
        ({"nope": 1}, "nope"),
        ({"runner": 1}, "runner"),
        ({"runner.planning_hz": 0.0}, "runner.planning_hz"),
        ({"runner.global_tick_hz": 99}, "runner.global_tick_hz"),
        ({"perception.mode": "radar"}, "perception.mode"),
        ({"safety.cmd_timeout_s": "soon"}, "safety.cmd_timeout_s"),
        ({"name": "x"}, "name"),
    ],
)
def test_apply_params_rejects_naming_the_key(params, key):
    cfg = StackConfig()
    with pytest.raises(ParamError) as err:
        apply_params(cfg, params)
    assert err.value.key == key
    assert key in str(err.value)


def test_apply_params_is_atomic():
    cfg = StackConfig()
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {"runner.planning_hz": 10, "runner.mission_hz": -1})
    assert err.value.key == "runner.mission_hz"
    assert cfg.runner.planning_hz == 12.0


def test_get_param_unknown():
    with pytest.raises(ParamError):
        get_param(StackConfig(), "runner.nope")


def test_tunables_carry_bounds_choices_and_descriptions():
    cfg = load_preset("sim-tuned")
    by_key = {t.key: t for t in tunables(cfg)}
    mode = by_key["perception.mode"]
    assert mode.type == "choice" and mode.choices == ("lidar", "mono") and mode.value == "lidar"
    hz = by_key["safety.cmd_timeout_s"]
    assert (hz.type, hz.ge, hz.le) == ("float", 0.0, 5.0)
    assert hz.description
    assert by_key["safety.max_recoveries"].type == "int"
    assert by_key["runner.render_inactive_sensor"].type == "bool"
    assert by_key["ground.csf.rigidness"].value == 6
    assert "name" not in by_key
    # every leaf is reachable with get_param and round-trips through apply_params
    for t in tunables(cfg):
        assert get_param(cfg, t.key) == t.value
    assert apply_params(cfg, {t.key: t.value for t in tunables(cfg)}) == cfg
