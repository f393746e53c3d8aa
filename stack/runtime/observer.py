"""The runners' observer hook: see every stage step and every published value without touching a stage.

A benchmark's CPU accounting, a diagnosis of one episode or a recorder registers an observer with
``runner.add_observer(obs)``; both runners then call, for every stage step that ran (a tick skipped for
want of fresh input is no step),

- ``obs.on_step(stage, t, outputs, cpu_s)``: ``stage`` the stage's name, ``t`` the runner time of the step,
  ``outputs`` the mailbox values it produced (possibly empty), ``cpu_s`` the CPU seconds the step took on
  its thread (other threads' and processes' load does not count);
- ``obs.on_publish(topic, value, t)`` for each output, at the runner time ``t`` it becomes visible on the
  bus (the stepped runner publishes a stage's outputs ``stage.latency_s()`` after its step).

Observers are called on the stage's thread in the threaded runner (keep them quick and thread-safe); an
exception they raise propagates to the runner. Subclass :class:`RunnerObserver` and override what you need.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from stack.runtime.mailbox import Bus


class RunnerObserver:
    """An observer that ignores everything: subclass it and override ``on_step`` and / or ``on_publish``."""

    def on_step(self, stage: str, t: float, outputs: dict[str, Any], cpu_s: float) -> None:
        """A step of ``stage`` ran at runner time ``t``, produced ``outputs``, took ``cpu_s`` CPU seconds."""

    def on_publish(self, topic: str, value: Any, t: float) -> None:
        """``value`` became the latest of mailbox ``topic`` at runner time ``t``."""


class Observable:
    """The observer registry both runners share."""

    _observers: tuple[RunnerObserver, ...] = ()
    bus: Bus

    def add_observer(self, observer: RunnerObserver) -> None:
        """Call ``observer`` on every step and publication from now on."""
        self._observers = (*self._observers, observer)

    def remove_observer(self, observer: RunnerObserver) -> None:
        """Stop calling ``observer`` (a no-op when it was not added)."""
        self._observers = tuple(o for o in self._observers if o is not observer)

    def _notify_step(self, stage: str, t: float, outputs: dict[str, Any], cpu_s: float) -> None:
        for o in self._observers:
            o.on_step(stage, t, outputs, cpu_s)

    def _notify_publish(self, topic: str, value: Any, t: float) -> None:
        for o in self._observers:
            o.on_publish(topic, value, t)

    def publish(self, topic: str, value: Any, t: float) -> None:
        """Put ``value`` on mailbox ``topic`` at runner time ``t`` and tell the observers: a value published
        outside a stage's step (the operator's stop, the watchdog's zero for a stalled gate) reaches them as
        a stage's output does."""
        self.bus[topic].put(value, t)
        self._notify_publish(topic, value, t)
