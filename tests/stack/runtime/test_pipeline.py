"""The real pipeline under the SteppedRunner: a short goal in the easy world, and a live mode switch."""

from __future__ import annotations

import numpy as np
import pytest

from stack.config import apply_params, load_preset
from stack.runtime import SetConfig, SetGoal, SteppedRunner, build_stages


@pytest.mark.slow
def test_lidar_reaches_a_short_goal_and_switches_to_mono_within_one_cycle():
    # the benchmark's planning budget: TEB's wall-clock cut-off would make the drive depend on machine load
    config = apply_params(load_preset("sim-tuned", world="easy"), {"planning.teb.max_planning_time": 5.0})
    runner = SteppedRunner(build_stages(config, world="easy", seed=0), config)
    runner.submit("mission", SetGoal("g", 5.0, 0.0))
    result = runner.run_until(lambda r: r.goal_state() in ("succeeded", "aborted"), t_max=30.0)
    assert result.errors == []
    assert result.reason == "predicate" and result.goal.state == "succeeded", result.goal
    traj = result.trajectory
    assert np.isfinite(traj).all() and traj[-1, 1] > 3.5
    assert result.collision is None
    assert result.stages["mapping"]["steps"] > 10 and result.stages["local_planner"]["steps"] > 10
    # after success the gate holds the robot (from its next tick)
    runner.run_for(0.1)
    assert runner.latest("cmd").v == 0.0 and runner.latest("cmd").reason == "succeeded"

    mono = apply_params(config, {"perception.mode": "mono"})
    runner.broadcast(SetConfig(mono, 1))
    t_switch = runner.t
    runner.run_until(
        lambda r: (c := r.latest("cloud")) is not None and c.source == "mono", t_max=t_switch + 1.0
    )
    cloud = runner.bus["cloud"].latest()
    assert cloud.value.source == "mono" and len(cloud.value.points) > 100
    # one perception cycle in mono (10 Hz) plus the next camera frame (10 Hz) and the mono latency
    assert cloud.stamp - t_switch <= 0.1 + 0.1 + 1e-9
    perception = runner.stage("perception")
    assert perception.switches == 1 and perception.rate_hz() == 10.0
