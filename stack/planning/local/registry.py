"""The local planners by name: ``planning.local.kind`` picks one, :func:`build_local_planner` builds it from
its own config section and wraps it in the shared recoveries. A new planner is one module and one
:func:`register_local_planner` line at the end of this file."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from stack.core.robot import RobotModel
from stack.planning.local.base import LocalPlanner

if TYPE_CHECKING:
    from stack.planning.local.recoveries import RecoveringPlanner

#: Builds a planner from its config section and the robot (``factory(section, robot=RobotModel)``); or
#: "package.module:Name" of such a callable, imported when first built (so registering imports nothing).
PlannerFactory = Callable[..., LocalPlanner] | str


@dataclass(frozen=True)
class PlannerEntry:
    """A registered planner: its factory and the dotted path of its config section in ``StackConfig``."""

    kind: str
    factory: PlannerFactory
    config_section: str

    def build(self, config: Any, robot: RobotModel) -> LocalPlanner:
        factory = self.factory
        if isinstance(factory, str):
            module, _, name = factory.partition(":")
            factory = getattr(importlib.import_module(module), name)
        return factory(config, robot=robot)


_REGISTRY: dict[str, PlannerEntry] = {}


def register_local_planner(kind: str, factory: PlannerFactory, config_section: str) -> None:
    """Make ``kind`` selectable as ``planning.local.kind``. ``factory(section_config) -> LocalPlanner``;
    ``config_section``: the dotted path of the planner's config in ``StackConfig`` (e.g. ``planning.teb``),
    handed to the factory and to ``set_config`` when it changes. Registering a kind again replaces it."""
    if not kind or not config_section:
        raise ValueError("a local planner needs a kind and a config section")
    _REGISTRY[kind] = PlannerEntry(kind, factory, config_section)


def unregister_local_planner(kind: str) -> None:
    """Remove ``kind`` (tests that register a planner of their own)."""
    _REGISTRY.pop(kind, None)


def local_planner_kinds() -> tuple[str, ...]:
    """The registered kinds, sorted."""
    return tuple(sorted(_REGISTRY))


def planner_entry(kind: str) -> PlannerEntry:
    """The entry of ``kind`` (``KeyError`` naming the known kinds when it is not registered)."""
    try:
        return _REGISTRY[kind]
    except KeyError:
        raise KeyError(
            f"unknown local planner {kind!r} (known: {', '.join(local_planner_kinds())})"
        ) from None


def planner_config(stack_config: Any) -> Any:
    """The config section of the planner ``stack_config.planning.local.kind`` selects."""
    node = stack_config
    for part in planner_entry(stack_config.planning.local.kind).config_section.split("."):
        node = getattr(node, part)
    return node


def build_local_planner(stack_config: Any) -> RecoveringPlanner:
    """The planner ``planning.local.kind`` names, built from its section and wrapped in the recoveries
    (``planning.local.recovery``), whose motions are checked with the robot's footprint."""
    from stack.planning.local.recoveries import RecoveringPlanner

    robot = stack_config.robot
    inner = planner_entry(stack_config.planning.local.kind).build(planner_config(stack_config), robot)
    return RecoveringPlanner(inner, stack_config.planning.local.recovery, robot=robot)


register_local_planner("teb", "stack.planning.teb:TEBPlanner", "planning.teb")
