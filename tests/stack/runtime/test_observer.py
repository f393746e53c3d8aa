"""The runners' observer hook: every step that ran and every publication, with its time and CPU cost."""

from __future__ import annotations

import time
from typing import Any

from stack.config import StackConfig
from stack.runtime import RunnerObserver, SteppedRunner, ThreadedRunner
from tests.stack.runtime.test_stepped import Echo, Flaky, Ticker


class Recorder(RunnerObserver):
    def __init__(self) -> None:
        self.steps: list[tuple[str, float, dict[str, Any], float]] = []
        self.published: list[tuple[str, Any, float]] = []

    def on_step(self, stage: str, t: float, outputs: dict[str, Any], cpu_s: float) -> None:
        self.steps.append((stage, t, dict(outputs), cpu_s))

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        self.published.append((topic, value, t))


class Burner(Ticker):
    """A ticker that spends a few milliseconds of CPU per step."""

    name = "burner"

    def step(self, inputs, t):
        end = time.thread_time() + 0.003
        while time.thread_time() < end:
            pass
        return super().step(inputs, t)


def test_stepped_observer_sees_steps_with_cpu_and_publications_when_visible() -> None:
    cfg = StackConfig()
    ticker, echo = Burner(cfg, 10.0), Echo(cfg, 100.0, 0.05)
    runner = SteppedRunner([ticker, echo], cfg)
    rec, removed = Recorder(), Recorder()
    runner.add_observer(rec)
    runner.add_observer(removed)
    runner.remove_observer(removed)
    runner.run_until(None, t_max=1.0)
    assert removed.steps == [] and removed.published == []
    ticks = [s for s in rec.steps if s[0] == "burner"]
    assert len(ticks) == ticker.n == 11
    assert all(s[3] >= 0.0025 for s in ticks)  # the step's own CPU time
    # the echo steps only on a fresh count: its skipped ticks (100 Hz against 10 Hz) are no steps
    echoes = [s for s in rec.steps if s[0] == "echo"]
    assert len(echoes) == len(echo.seen) <= 11
    assert [s[2]["echo"] for s in echoes] == [seen[1] for seen in echo.seen]
    # a publication is reported when it becomes visible: the echo's 50 ms latency after its step
    echo_pub = [p for p in rec.published if p[0] == "echo"]
    assert echo_pub and all(abs(p[2] - s[1] - 0.05) < 1e-9 for p, s in zip(echo_pub, echoes, strict=False))
    assert [p[1] for p in rec.published if p[0] == "count"] == [s[2]["count"] for s in ticks]


def test_stepped_observer_skips_the_failed_step() -> None:
    cfg = StackConfig()
    flaky = Flaky(cfg)
    runner = SteppedRunner([flaky], cfg)
    rec = Recorder()
    runner.add_observer(rec)
    runner.run_until(None, t_max=5.0)
    assert flaky.calls > 3
    assert [s[2]["flaky"] for s in rec.steps] == [n for n in range(1, flaky.calls + 1) if n != 3]


def test_threaded_observer_sees_steps_and_publications() -> None:
    cfg = StackConfig()
    ticker, echo = Ticker(cfg, 50.0), Echo(cfg, 200.0, 0.0)
    runner = ThreadedRunner([ticker, echo], cfg)
    rec = Recorder()
    runner.add_observer(rec)
    runner.start()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and sum(s[0] == "echo" for s in rec.steps) < 5:
        time.sleep(0.02)
    runner.stop()
    names = {s[0] for s in rec.steps}
    assert names == {"ticker", "echo"}
    assert sum(s[0] == "echo" for s in rec.steps) >= 5
    published = {p[0] for p in rec.published}
    assert {"count", "echo"} <= published
    assert all(s[3] >= 0.0 for s in rec.steps)


def test_the_operators_stop_reaches_the_observers_as_a_zero_command():
    from stack.config import load_preset
    from stack.runtime import NavStack
    from tests.app.fakes import fake_stages

    config = load_preset("sim-tuned")
    nav = NavStack(config, stages=fake_stages(config), runner="stepped")
    rec = Recorder()
    nav.runner.add_observer(rec)
    nav.stop_robot()
    cmds = [v for topic, v, _ in rec.published if topic == "cmd"]
    assert len(cmds) == 1 and (cmds[0].v, cmds[0].omega, cmds[0].reason) == (0.0, 0.0, "disarmed")
    assert nav.latest("cmd") is cmds[0]
