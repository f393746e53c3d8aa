"""ThreadedRunner: ready handshake, outputs flow, a failing stage is reported and restarted, clean stop."""

from __future__ import annotations

import threading
import time
from typing import Any

from stack.config import StackConfig, apply_params
from stack.runtime import Inputs, Stage, ThreadedRunner


def wait_for(cond, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.01)
    return False


class SlowSetup(Stage):
    name = "slow"
    outputs = ("slow",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.ready = False

    def rate_hz(self) -> float:
        return 50.0

    def setup(self) -> None:
        time.sleep(0.2)
        self.ready = True

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        return {"slow": t}


class Doubler(Stage):
    name = "doubler"
    inputs = ("slow",)
    outputs = ("double",)

    def rate_hz(self) -> float:
        return 100.0

    def triggers(self) -> tuple[str, ...]:
        return ("slow",)

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        return {"double": 2 * inputs["slow"]}


class Crashy(Stage):
    name = "crashy"
    outputs = ("crashy",)

    def __init__(self, config: StackConfig):
        super().__init__(config)
        self.calls = 0
        self.resets = 0

    def rate_hz(self) -> float:
        return 50.0

    def reset(self) -> None:
        self.resets += 1

    def step(self, inputs: Inputs, t: float) -> dict[str, Any]:
        self.calls += 1
        if self.calls == 3:
            raise ValueError("kaput")
        return {"crashy": self.calls}


def test_start_waits_for_setup_and_stop_joins_threads():
    cfg = apply_params(StackConfig(), {"runner.restart_backoff_s": 0.05})
    slow, dbl, crashy = SlowSetup(cfg), Doubler(cfg), Crashy(cfg)
    runner = ThreadedRunner([slow, dbl, crashy], cfg)
    runner.start(timeout=10)
    assert slow.ready  # the handshake: start() returned after setup()
    names = {t.name for t in threading.enumerate()}
    assert {"stage-slow", "stage-doubler", "stage-crashy"} <= names
    assert wait_for(lambda: runner.bus.latest("double") is not None)
    s = runner.bus["slow"].latest()
    assert wait_for(lambda: runner.bus.latest("double") >= 2 * s.value)
    # the crash is reported, then the stage is restarted and keeps producing
    assert wait_for(lambda: crashy.calls > 6 and runner.stats()["crashy"]["state"] == "running")
    stats = runner.stats()
    assert stats["crashy"]["errors"] == 1 and "kaput" in stats["crashy"]["last_error"]
    assert crashy.resets == 1
    assert stats["slow"]["steps"] > 0 and stats["slow"]["latency_ms"] is not None
    runner.stop()
    assert not runner.running
    names = {t.name for t in threading.enumerate()}
    assert not names & {"stage-slow", "stage-doubler", "stage-crashy"}
    assert runner.stats()["slow"]["state"] == "stopped"


def test_setup_failure_reported_then_retried():
    cfg = apply_params(StackConfig(), {"runner.restart_backoff_s": 0.05})

    class BadSetup(SlowSetup):
        name = "bad"
        tries = 0

        def setup(self) -> None:
            BadSetup.tries += 1
            if BadSetup.tries < 3:
                raise OSError("device busy")

    stage = BadSetup(cfg)
    runner = ThreadedRunner([stage], cfg)
    runner.start(timeout=5)
    assert runner.bus.latest("health").stages["bad"].state == "failed"
    assert wait_for(lambda: runner.stats()["bad"]["state"] == "running")
    runner.stop()
    assert BadSetup.tries == 3
