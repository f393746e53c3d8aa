"""The stage contract: a pure object with ``step(inputs, t) -> outputs``, its config and a rate.

Stages never lock, sleep or spawn threads: a runner (threaded or stepped) decides when ``step`` runs.
A config change or an operator command is queued with :meth:`Stage.submit` and applied by the stage
itself between two steps (:meth:`Stage.apply_pending`), so algorithms never see a value change mid-step.
"""

from __future__ import annotations

import math
import queue
from dataclasses import dataclass
from typing import Any

from stack.config import StackConfig
from stack.runtime.mailbox import Sample


@dataclass(frozen=True)
class SetConfig:
    """Replace the stage's view of the stack config (``version`` increases with every accepted change)."""

    config: StackConfig
    version: int


@dataclass(frozen=True)
class ResetStage:
    """Drop internal state (map, plans, smoothing); the source also reloads ``world`` with ``seed``."""

    world: Any = None
    seed: int | None = None


class Inputs:
    """What a stage sees at time ``t``: the newest sample of each of its inputs."""

    def __init__(self, samples: dict[str, Sample | None], t: float, fresh: frozenset[str]):
        self._samples = samples
        self.t = t
        self.fresh = fresh

    def __getitem__(self, name: str) -> Any:
        s = self._samples.get(name)
        return None if s is None else s.value

    def get(self, name: str, default: Any = None) -> Any:
        s = self._samples.get(name)
        return default if s is None else s.value

    def sample(self, name: str) -> Sample | None:
        return self._samples.get(name)

    def age(self, name: str) -> float:
        """Seconds since the producing step of ``name`` (inf when never published)."""
        s = self._samples.get(name)
        return math.inf if s is None else self.t - s.stamp

    def is_fresh(self, name: str) -> bool:
        """True when ``name`` changed since this stage's previous step."""
        return name in self.fresh


class Stage:
    """Base class of the pipeline's stages.

    Subclasses set ``name``, ``inputs``, ``outputs`` and implement :meth:`step`; ``triggers`` (a subset of
    the inputs) makes the runner skip a tick when none of them changed since the previous step.
    """

    name: str = "stage"
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()

    def __init__(self, config: StackConfig):
        self.config = config
        self.config_version = 0
        self.now = 0.0  # runner time of the current tick (commands are applied at this time)
        self._commands: queue.SimpleQueue = queue.SimpleQueue()

    # -- scheduling -------------------------------------------------------------------------------
    def rate_hz(self) -> float:
        """How often the runner ticks this stage (may depend on the config, e.g. the perception mode)."""
        raise NotImplementedError

    def work_period_s(self) -> float:
        """The interval at which the stage's real work is due (default: its tick period). The threaded
        runner's watchdog judges "slow" against the longer of this and the tick period: a stage that ticks
        often only to notice an event (the global planner, for a blocked path) but plans at a lower rate is
        not slow while each plan fits its own period."""
        return 1.0 / self.rate_hz()

    def latency_s(self) -> float:
        """Simulated compute time: the stepped runner publishes the output this long after the tick."""
        return 0.0

    def triggers(self) -> tuple[str, ...]:
        """Inputs whose change makes a tick worth a step (empty: step on every tick)."""
        return ()

    # -- lifecycle --------------------------------------------------------------------------------
    def setup(self) -> None:
        """Heavy initialisation (simulator, networks); runs in the stage's own thread."""

    def reset(self) -> None:
        """Drop internal state; also used to restart a stage after it raised."""
        self.setup()

    # -- commands ---------------------------------------------------------------------------------
    def submit(self, command: Any) -> None:
        """Queue a command (thread-safe); it is applied before the next step."""
        self._commands.put(command)

    def apply_pending(self, t: float) -> None:
        """Apply every queued command, in order (called by the runner between two steps at time ``t``)."""
        self.now = t
        while True:
            try:
                command = self._commands.get_nowait()
            except queue.Empty:
                return
            self.handle(command)

    def handle(self, command: Any) -> None:
        """Apply one command; subclasses extend this for their own commands."""
        if isinstance(command, SetConfig):
            old = self.config
            self.config = command.config
            self.config_version = command.version
            self.configure(old, command.config)
        elif isinstance(command, ResetStage):
            self.on_reset(command)

    def configure(self, old: StackConfig, new: StackConfig) -> None:
        """React to a config change (rebuild what depends on the changed section)."""

    def on_reset(self, command: ResetStage) -> None:
        """React to a reset command (default: :meth:`reset`)."""
        self.reset()

    # -- work -------------------------------------------------------------------------------------
    def step(self, inputs: Inputs, t: float) -> dict[str, Any] | None:
        """Compute outputs (a dict keyed by names of ``outputs``; missing keys are not published)."""
        raise NotImplementedError

    def info(self) -> dict[str, Any]:
        """Stage-specific status fields (plain data) for ``/status``."""
        return {}
