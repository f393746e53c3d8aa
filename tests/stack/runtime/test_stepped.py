"""SteppedRunner: rates, latencies, triggers, determinism, failure restart, command application."""

from __future__ import annotations

from typing import Any

import pytest

from stack.config import StackConfig, apply_params
from stack.runtime import Inputs, SetConfig, Stage, SteppedRunner


class Ticker(Stage):
    """Publishes an increasing counter at ``hz``."""

    name = "ticker"
    outputs = ("count",)

    def __init__(self, config: StackConfig, hz: float = 10.0):
        super().__init__(config)
        self.hz = hz
        self.n = 0

    def rate_hz(self) -> float:
        return self.hz

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        self.n += 1
        return {"count": (t, self.n)}


class Echo(Stage):
    """Copies ``count`` to ``echo`` (triggered by it) with a simulated latency; records what it saw."""

    name = "echo"
    inputs = ("count",)
    outputs = ("echo",)

    def __init__(self, config: StackConfig, hz: float = 100.0, latency: float = 0.05):
        super().__init__(config)
        self.hz, self.latency = hz, latency
        self.seen: list[tuple[float, Any, float]] = []

    def rate_hz(self) -> float:
        return self.hz

    def latency_s(self) -> float:
        return self.latency

    def triggers(self) -> tuple[str, ...]:
        return ("count",)

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        self.seen.append((t, inputs["count"], inputs.age("count")))
        return {"echo": inputs["count"]}


class Flaky(Stage):
    """Raises on its 3rd step, then works."""

    name = "flaky"
    outputs = ("flaky",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.calls = 0
        self.resets = 0

    def rate_hz(self) -> float:
        return 10.0

    def reset(self) -> None:
        self.resets += 1

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        self.calls += 1
        if self.calls == 3:
            raise RuntimeError("boom")
        return {"flaky": self.calls}


class RateFromConfig(Stage):
    """Rate read from the config (like perception, whose rate follows the mode)."""

    name = "cfg"
    outputs = ("cfg",)

    def rate_hz(self) -> float:
        return self.config.runner.planning_hz

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        return {"cfg": self.config.runner.planning_hz}


def test_rates_and_latency_in_simulated_time():
    cfg = StackConfig()
    ticker, echo = Ticker(cfg, 10.0), Echo(cfg, 100.0, 0.05)
    runner = SteppedRunner([ticker, echo], cfg)
    result = runner.run_until(None, t_max=2.0)
    assert result.reason == "t_max"
    assert ticker.n == 21  # t = 0, 0.1, ..., 2.0
    # the echo runs only when a new count is visible, and never sees one younger than nothing
    assert len(echo.seen) == 21 or len(echo.seen) == 20
    ages = [age for _, _, age in echo.seen]
    assert max(ages) < 0.01 + 1e-9  # 100 Hz tick: a new count is picked up within one tick
    # the echo's output lands 50 ms after its step
    sample = runner.bus["echo"].latest()
    assert sample.value[1] == echo.seen[-1][1][1] or result.t_end - echo.seen[-1][0] < 0.05
    assert result.stages["ticker"]["hz"] == pytest.approx(10.0, rel=0.01)


def test_latency_delays_visibility():
    cfg = StackConfig()
    ticker, echo = Ticker(cfg, 1.0), Echo(cfg, 1000.0, 0.3)
    runner = SteppedRunner([ticker, echo], cfg)
    runner.run_until(None, t_max=0.29)
    assert runner.bus["echo"].latest() is None
    runner.run_until(None, t_max=0.31)
    assert runner.bus["echo"].latest().value == (0.0, 1)
    assert runner.bus["echo"].latest().stamp == 0.0  # stamped with the producing step's time


def test_predicate_stops_the_run_and_run_continues():
    cfg = StackConfig()
    ticker = Ticker(cfg, 20.0)
    runner = SteppedRunner([ticker], cfg)
    r1 = runner.run_until(lambda r: ticker.n >= 5, t_max=10.0)
    assert r1.reason == "predicate" and ticker.n == 5 and r1.t_end == pytest.approx(0.2)
    r2 = runner.run_for(1.0)
    assert r2.reason == "t_max" and ticker.n == 5 + 20


def test_deterministic():
    def run():
        cfg = StackConfig()
        ticker, echo = Ticker(cfg, 7.0), Echo(cfg, 33.0, 0.021)
        runner = SteppedRunner([ticker, echo], cfg)
        runner.run_until(None, t_max=3.0)
        return echo.seen

    assert run() == run()


def test_failure_is_reported_and_stage_restarted():
    cfg = StackConfig()
    flaky = Flaky(cfg)
    runner = SteppedRunner([flaky], cfg)
    result = runner.run_until(None, t_max=2.0)
    assert [e[1] for e in result.errors] == ["flaky"]
    assert "boom" in result.errors[0][2]
    assert flaky.resets == 1
    assert result.stages["flaky"]["state"] == "running"
    assert result.stages["flaky"]["errors"] == 1
    assert flaky.calls > 5  # it kept running after the restart
    health = runner.bus["health"].latest().value
    assert health.failed() == []


def test_failure_raises_when_asked():
    cfg = StackConfig()
    runner = SteppedRunner([Flaky(cfg)], cfg, raise_errors=True)
    with pytest.raises(RuntimeError, match="boom"):
        runner.run_until(None, t_max=2.0)


def test_config_change_applies_between_steps_and_changes_rate():
    cfg = StackConfig()
    stage = RateFromConfig(cfg)
    runner = SteppedRunner([stage], cfg)
    runner.run_until(None, t_max=1.0)
    steps_before = stage.config_version, runner.stats()["cfg"]["steps"]
    new = apply_params(cfg, {"runner.planning_hz": 2.0})
    stage.submit(SetConfig(new, 1))
    runner.run_until(None, t_max=3.0)
    assert steps_before == (0, 13)  # 12 Hz over [0, 1]
    assert stage.config_version == 1
    assert runner.bus.latest("cfg") == 2.0
    assert runner.stats()["cfg"]["steps"] - 13 in (4, 5)  # 2 Hz over (1, 3]
