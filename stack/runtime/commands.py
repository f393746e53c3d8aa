"""The command surface both runners share: look up a stage, queue commands, read the bus."""

from __future__ import annotations

from typing import Any

from stack.runtime.mailbox import Bus
from stack.runtime.slot import StageSlot
from stack.runtime.stage import Stage


class RunnerCommands:
    """Mixin for a runner with ``slots: list[StageSlot]`` and ``bus: Bus``."""

    slots: list[StageSlot]
    bus: Bus

    def stage(self, name: str) -> Stage:
        """The stage called ``name``."""
        for s in self.slots:
            if s.name == name:
                return s.stage
        raise KeyError(name)

    def submit(self, stage_name: str, command: Any) -> None:
        """Queue a command for one stage (applied before its next step; thread-safe)."""
        self.stage(stage_name).submit(command)

    def broadcast(self, command: Any) -> None:
        """Queue a command for every stage."""
        for s in self.slots:
            s.stage.submit(command)

    def latest(self, name: str) -> Any:
        """The newest visible value of mailbox ``name``."""
        return self.bus.latest(name)
