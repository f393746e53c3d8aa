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


def test_the_all_terrain_preset_is_real_params_with_the_terrain_mechanisms_and_no_world_values():
    real, at = load_preset("real-params"), load_preset("all-terrain")
    assert at.name == "all-terrain"
    assert at.ground.csf.adaptive and at.ground.csf.footprint_check == "recover"
    assert at.mapping.costmap.slope_cost and at.planning.local.manoeuvre.enabled
    assert at.mapping.elevation.overhang_clearance == 0.3
    assert real.mapping.elevation.overhang_clearance is None
    assert not real.ground.csf.adaptive and not real.planning.local.manoeuvre.enabled
    # everything else is real-params' (the sections it does not name, and the keys it leaves in those it does)
    assert at.planning.teb == real.planning.teb
    assert at.mapping.elevation.model_copy(update={"overhang_clearance": None}) == real.mapping.elevation
    assert at.ground.csf.rigidness == real.ground.csf.rigidness == 3
    # no per-world values: the hard world loads the same configuration as any other
    assert load_preset("all-terrain", world="hard") == load_preset("all-terrain", world="easy")


def test_a_preset_with_a_base_merges_over_it_section_by_section(tmp_path):
    (tmp_path / "soft.yaml").write_text("base: sim-tuned\nground:\n  csf:\n    rigidness: 2\n")
    soft = load_preset(tmp_path / "soft.yaml", world="hard")
    assert soft.name == "soft" and soft.ground.csf.rigidness == 2
    # the base's own keys of that section stay, and its world overrides do not apply
    assert soft.ground.csf.cloth_resolution == 0.15 and soft.ground.csf.time_step == 0.3
    (tmp_path / "softer.yaml").write_text("base: soft.yaml\nmapping:\n  costmap:\n    thresholds: [0.4]\n")
    softer = load_preset(tmp_path / "softer.yaml")
    assert softer.ground.csf.rigidness == 2 and softer.mapping.costmap.thresholds == [0.4]


def test_a_preset_base_that_is_missing_or_loops_is_refused_naming_it(tmp_path):
    (tmp_path / "a.yaml").write_text("base: nope\n")
    with pytest.raises(ParamError, match="no preset 'nope'") as err:
        load_preset(tmp_path / "a.yaml")
    assert err.value.key == "base"
    (tmp_path / "b.yaml").write_text("base: c.yaml\n")
    (tmp_path / "c.yaml").write_text("base: b.yaml\n")
    with pytest.raises(ParamError, match="loops"):
        load_preset(tmp_path / "b.yaml")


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
