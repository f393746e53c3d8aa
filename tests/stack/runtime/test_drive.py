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
