"""The robot model: derived geometry, validation, the planner-limit check and the command gate's clamp."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pydantic
import pytest
import yaml

from stack.config import ParamError, StackConfig, apply_params, load_preset
from stack.core import Pose3D, RobotModel, RobotState, VelocityCommand
from stack.core.robot import points_in_polygon
from stack.runtime import CommandGate, GoalStatus, LocalPlanSnapshot
from stack.runtime.mailbox import Sample
from stack.runtime.stage import Inputs

TRIANGLE = ((2.0, 0.0), (-1.0, 1.0), (-1.0, -1.0))
OFF_CENTRE = ((2.0, 1.0), (-0.5, 1.0), (-0.5, -1.0), (2.0, -1.0))


def test_default_robot_derives_todays_constants_exactly() -> None:
    """The consumers used to hold 1.9 x 1.2 m, +-0.95 / +-0.6, a 0.6 m inscribed radius and wheels at
    +-0.525 x +-0.3625: the derived values must be those floats bit for bit (the benchmark reproduces)."""
    r = RobotModel()
    assert (r.length, r.width) == (1.9, 1.2)
    assert (r.half_length, r.half_width) == (0.95, 0.6)
    assert r.inscribed_radius == 0.6
    assert r.circumscribed_radius == math.hypot(0.95, 0.6)
    wheels = [[0.525, 0.3625], [0.525, -0.3625], [-0.525, 0.3625], [-0.525, -0.3625]]
    assert r.wheel_offsets.tolist() == wheels
    assert r.is_centred_rectangle


def test_rectangle_samples_are_the_boundary_inclusive_grid() -> None:
    r = RobotModel()
    pts = r.footprint_samples(0.1)
    gx, gy = np.meshgrid(np.linspace(-0.95, 0.95, 20), np.linspace(-0.6, 0.6, 13))
    np.testing.assert_array_equal(pts, np.stack([gx.ravel(), gy.ravel()], axis=1))


def test_triangle_radii_by_hand() -> None:
    """Nearest edge (2, 0)-(-1, 1): |cross| / length = 2 / sqrt(10); farthest vertex (2, 0)."""
    r = RobotModel(footprint=TRIANGLE, wheel_base=0.5, track_width=0.5)
    assert r.inscribed_radius == pytest.approx(2.0 / math.sqrt(10.0), abs=1e-12)
    assert r.circumscribed_radius == 2.0
    assert (r.length, r.width, r.half_length, r.half_width) == (3.0, 2.0, 2.0, 1.0)
    assert not r.is_centred_rectangle
    pts = r.footprint_samples(0.1)
    assert points_in_polygon(pts, r.polygon).all()
    assert {(2.0, 0.0), (-1.0, 1.0), (-1.0, -1.0)} <= set(map(tuple, pts.tolist()))
    # every point of the triangle lies within one spacing of a sample
    probe = np.random.default_rng(0).uniform([-1, -1], [2, 1], size=(2000, 2))
    probe = probe[points_in_polygon(probe, r.polygon)]
    nearest = np.min(np.hypot(*(probe[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert nearest.max() <= 0.1


def test_off_centre_rectangle_radii_and_extents() -> None:
    r = RobotModel(footprint=OFF_CENTRE, wheel_base=0.8)
    assert r.inscribed_radius == 0.5  # the rear edge at x = -0.5
    assert r.circumscribed_radius == math.hypot(2.0, 1.0)
    assert (r.length, r.half_length, r.x_range) == (2.5, 2.0, (-0.5, 2.0))


def test_footprint_at_a_pose() -> None:
    placed = RobotModel().footprint_at(1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(placed, [[0.4, 2.95], [0.4, 1.05], [1.6, 1.05], [1.6, 2.95]], atol=1e-12)


@pytest.mark.parametrize(
    ("update", "message"),
    [
        ({"footprint": ((1.0, 0.0), (0.0, 1.0))}, "at least 3"),
        ({"footprint": ((1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0))}, "not a simple polygon"),
        ({"footprint": ((1.0, 0.5), (3.0, 0.5), (3.0, -0.5), (1.0, -0.5))}, "contain base_link"),
        ({"footprint": ((0.0, 0.5), (1.0, 0.5), (1.0, -0.5), (0.0, -0.5))}, "contain base_link"),
        ({"footprint": ((1.0, 1.0), (1.0, 1.0), (-1.0, 0.0))}, "repeats"),
        ({"footprint": ((11.0, 1.0), (-1.0, 1.0), (-1.0, -1.0))}, "within"),
        ({"footprint": ((float("nan"), 1.0), (-1.0, 1.0), (-1.0, -1.0))}, "finite"),
        ({"wheel_base": 3.0}, "wheel contacts"),
        ({"body_height": 0.4}, "body_height"),
        ({"base_height": -0.1}, "greater than 0"),
        ({"max_yaw_rate": 0.0}, "greater than 0"),
        ({"wheels": 4}, "Extra inputs"),
    ],
)
def test_invalid_robots_are_refused(update: dict, message: str) -> None:
    with pytest.raises(pydantic.ValidationError, match=message):
        RobotModel.model_validate({**RobotModel().model_dump(), **update})


def test_standalone_from_yaml_and_frozen() -> None:
    text = """
footprint: [[0.5, 0.4], [-0.5, 0.4], [-0.5, -0.4], [0.5, -0.4]]
base_height: 0.2
body_height: 0.6
wheel_base: 0.6
track_width: 0.5
"""
    r = RobotModel.model_validate(yaml.safe_load(text))
    assert (r.length, r.width, r.inscribed_radius) == (1.0, 0.8, 0.4)
    with pytest.raises(pydantic.ValidationError):
        r.base_height = 0.3  # type: ignore[misc]


def test_presets_fit_the_default_robot() -> None:
    for name in ("sim-tuned", "real-params"):
        assert load_preset(name).robot == RobotModel()


@pytest.mark.parametrize(
    ("key", "robot_field"),
    [
        ("planning.teb.max_vel_x", "max_vel_forward"),
        ("planning.teb.max_vel_x_backwards", "max_vel_backward"),
        ("planning.teb.max_vel_theta", "max_yaw_rate"),
        ("planning.teb.acc_lim_x", "max_acc_linear"),
        ("planning.teb.acc_lim_theta", "max_acc_angular"),
        ("planning.mppi.vx_max", "max_vel_forward"),
        ("planning.mppi.vx_min", "max_vel_backward"),
        ("planning.mppi.wz_max", "max_yaw_rate"),
        ("planning.mppi.ax_max", "max_acc_linear"),
        ("planning.mppi.ax_min", "max_acc_linear"),
        ("planning.mppi.az_max", "max_acc_angular"),
    ],
)
def test_planner_limits_above_the_robots_are_refused_naming_the_key(key: str, robot_field: str) -> None:
    """Every registered local planner's limits, a negative reverse speed or deceleration by magnitude."""
    cfg = StackConfig()
    sign = -1.0 if key.endswith(("vx_min", "ax_min")) else 1.0
    limit = sign * getattr(cfg.robot, robot_field)
    assert apply_params(cfg, {key: limit}).planning.teb is not None  # equal is fine
    with pytest.raises(ParamError) as err:
        apply_params(cfg, {key: limit + sign * 0.1})
    assert err.value.key == key and robot_field in str(err.value)


def test_a_slower_robot_refuses_the_default_planner() -> None:
    with pytest.raises(pydantic.ValidationError) as err:
        StackConfig(robot=RobotModel(max_vel_forward=1.0))
    locs = {e["loc"] for e in err.value.errors()}
    assert ("planning", "teb", "max_vel_x") in locs and ("planning", "mppi", "vx_max") in locs


def test_the_robot_is_not_a_live_tunable() -> None:
    with pytest.raises(ParamError) as err:
        apply_params(StackConfig(), {"robot.base_height": 0.5})
    assert err.value.key == "robot.base_height"


@dataclass(frozen=True)
class _Plan:
    cmd: VelocityCommand
    status: str = "ok"


def _gate_command(v: float, omega: float) -> VelocityCommand:
    plan = LocalPlanSnapshot(0.9, "g", _Plan(VelocityCommand(0.9, v, omega)))
    samples = {
        "local_plan": Sample(plan, 0.9, 1),
        "goal": Sample(GoalStatus("g", 5.0, 0.0, "odom", 1.0, "active", 0.0), 0.9, 1),
        "cloud": Sample(object(), 0.9, 1),
        "state": Sample(RobotState(0.95, Pose3D()), 0.95, 1),
        "health": None,
    }
    gate = CommandGate(StackConfig())
    return gate.step(Inputs(samples, 1.0, frozenset()), 1.0)["cmd"]


@pytest.mark.parametrize(
    ("v", "omega", "expect"),
    [(9.0, 3.0, (5.0, 2.0)), (-2.0, -5.0, (-0.5, -2.0)), (1.2, -0.3, (1.2, -0.3))],
)
def test_gate_clamps_commands_to_the_robots_limits(v: float, omega: float, expect: tuple) -> None:
    cmd = _gate_command(v, omega)
    assert (cmd.v, cmd.omega) == expect
