"""Whether arming is required, the deadman in force, and that neither can be switched off live."""

from __future__ import annotations

import pytest

from stack.config import ParamError, StackConfig, apply_params, tunables
from stack.core.source_config import SourceConfig
from stack.runtime import arming_required, deadman_timeout


def _config(source: str = "sim", **safety) -> StackConfig:
    cfg = StackConfig.model_validate({"safety": safety})
    # a source kind this checkout may not ship yet: the rule only reads the name
    return cfg.model_copy(update={"source": SourceConfig.model_construct(kind=source)})


def test_the_source_decides_unless_the_config_says():
    assert not arming_required(_config("sim")) and not arming_required(_config("replay"))
    assert arming_required(_config("ros2"))
    assert not arming_required(_config("ros2", require_arm=False))
    assert arming_required(_config("sim", require_arm=True))


def test_deadman_defaults_to_one_second_only_where_arming_is_required():
    assert deadman_timeout(_config("sim")) is None
    assert deadman_timeout(_config("ros2")) == 1.0
    assert deadman_timeout(_config("ros2", heartbeat_timeout_s=0.3)) == 0.3
    assert deadman_timeout(_config("sim", heartbeat_timeout_s=2.0)) == 2.0


def test_require_arm_is_fixed_for_a_run():
    with pytest.raises(ParamError) as err:
        apply_params(StackConfig(), {"safety.require_arm": False})
    assert err.value.key == "safety.require_arm"
    assert "safety.require_arm" not in {t.key for t in tunables(StackConfig())}
    assert "safety.heartbeat_timeout_s" in {t.key for t in tunables(StackConfig())}


def test_navstack_arms_stops_and_keeps_require_arm_across_presets():
    from stack.config import load_preset
    from stack.runtime import NavStack
    from tests.app.fakes import fake_stages

    base = load_preset("sim-tuned", world="easy")
    config = base.model_copy(update={"safety": base.safety.model_copy(update={"require_arm": True})})
    nav = NavStack(config, world="easy", runner="stepped", stages=fake_stages(config))
    assert nav.drive_status() == {
        "required": True,
        "armed": False,
        "reason": "not_armed",
        "heartbeat_age_s": None,
        "heartbeat_timeout_s": 1.0,
    }
    nav.set_goal(5.0, 0.0)
    nav.runner.run_for(1.0)
    assert nav.latest("cmd").reason == "disarmed" and nav.status()["robot"]["x"] == 0.0
    nav.arm()
    for _ in range(8):  # 2 s of driving, renewed every 0.25 s
        nav.runner.run_for(0.25)
        nav.heartbeat()
    assert nav.status()["robot"]["x"] > 1.0 and nav.drive_status()["armed"]
    nav.use_preset("real-params")  # a preset never switches arming off
    assert nav.config.safety.require_arm is True and nav.config.name == "real-params"
    nav.stop_robot()
    assert nav.latest("cmd").v == 0.0  # at once, before any tick
    nav.runner.run_for(0.1)
    x = nav.status()["robot"]["x"]
    nav.runner.run_for(0.5)
    drive = nav.drive_status()
    assert (drive["armed"], drive["reason"]) == (False, "operator_stop") and nav.status()["robot"]["x"] == x
    assert nav.status()["drive"]["reason"] == "operator_stop"
