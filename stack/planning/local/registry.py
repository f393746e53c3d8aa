"""The local planners by name: ``planning.local.kind`` picks one, :func:`build_local_planner` builds it from
its own config section and wraps it in the shared recoveries. A new planner is one module and one
:func:`register_local_planner` line at the end of this file."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from stack.core.robot import RobotModel
from stack.planning.local.base import InflationLaw, LocalPlanner

if TYPE_CHECKING:
    from stack.planning.local.recoveries import RecoveringPlanner

#: Builds a planner from its config section and the robot (``factory(section, robot=RobotModel)``); or
#: "package.module:Name" of such a callable, imported when first built (so registering imports nothing).
PlannerFactory = Callable[..., LocalPlanner] | str


#: Which local costmap a planner reads: the map's cost layers as marked (``raw``: lethal cells and unknown,
#: TEB builds its own obstacle field from them) or inflated by the robot (``inflated``, Nav2's
#: InflationLayer: a cost critic that reads a cell's cost).
CostmapKind = Literal["raw", "inflated"]


@dataclass(frozen=True)
class PlannerEntry:
    """A registered planner: its factory, the dotted path of its config section in ``StackConfig`` and the
    local costmap it reads. A planner of the inflated costmap is also handed the inflation law
    (``inflation=InflationLaw``): what a cost means in metres from a lethal cell."""

    kind: str
    factory: PlannerFactory
    config_section: str
    costmap: CostmapKind = "raw"
    #: (section key, robot field): the key's magnitude may not exceed the robot's limit (a negative reverse
    #: speed or deceleration is compared by its magnitude)
    limits: tuple[tuple[str, str], ...] = ()

    def build(self, config: Any, robot: RobotModel, inflation: InflationLaw | None = None) -> LocalPlanner:
        factory = self.factory
        if isinstance(factory, str):
            module, _, name = factory.partition(":")
            factory = getattr(importlib.import_module(module), name)
        if self.costmap == "inflated":
            return factory(config, robot=robot, inflation=inflation)
        return factory(config, robot=robot)



def inflation_law(stack_config: Any) -> InflationLaw:
    """The inflation of ``stack_config``'s costmaps for its robot."""
    from stack.mapping.costmap import inflation_radius

    inscribed = stack_config.robot.inscribed_radius
    ccfg = stack_config.mapping.costmap
    return InflationLaw(inscribed, inflation_radius(ccfg, inscribed), ccfg.cost_scaling_factor)


_REGISTRY: dict[str, PlannerEntry] = {}


def register_local_planner(
    kind: str,
    factory: PlannerFactory,
    config_section: str,
    *,
    costmap: CostmapKind = "raw",
    limits: tuple[tuple[str, str], ...] = (),
) -> None:
    """Make ``kind`` selectable as ``planning.local.kind``. ``factory(section_config, robot=RobotModel)``
    (and ``inflation=InflationLaw`` with ``costmap="inflated"``) ``-> LocalPlanner``;
    ``config_section``: the dotted path of the planner's config in ``StackConfig`` (e.g. ``planning.teb``),
    handed to the factory and to ``set_config`` when it changes; ``limits``: (section key, RobotModel
    field) pairs that ``StackConfig`` keeps within the robot's limits. Registering a kind again replaces
    it."""
    if not kind or not config_section:
        raise ValueError("a local planner needs a kind and a config section")
    _REGISTRY[kind] = PlannerEntry(kind, factory, config_section, costmap, tuple(limits))


def registered_planners() -> tuple[PlannerEntry, ...]:
    """Every registered entry, by kind."""
    return tuple(_REGISTRY[k] for k in local_planner_kinds())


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
    (``planning.local.recovery``) and the manoeuvres (``planning.local.manoeuvre``), whose motions are
    checked with the robot's footprint."""
    from stack.planning.local.recoveries import RecoveringPlanner

    robot = stack_config.robot
    entry = planner_entry(stack_config.planning.local.kind)
    inner = entry.build(planner_config(stack_config), robot, inflation_law(stack_config))
    local = stack_config.planning.local
    return RecoveringPlanner(inner, local.recovery, robot=robot, manoeuvre=local.manoeuvre)


register_local_planner(
    "teb",
    "stack.planning.teb:TEBPlanner",
    "planning.teb",
    limits=(
        ("max_vel_x", "max_vel_forward"),
        ("max_vel_x_backwards", "max_vel_backward"),
        ("max_vel_theta", "max_yaw_rate"),
        ("acc_lim_x", "max_acc_linear"),
        ("acc_lim_theta", "max_acc_angular"),
    ),
)
register_local_planner(
    "mppi",
    "stack.planning.mppi:MPPIPlanner",
    "planning.mppi",
    costmap="inflated",
    limits=(
        ("vx_max", "max_vel_forward"),
        ("vx_min", "max_vel_backward"),
        ("wz_max", "max_yaw_rate"),
        ("ax_max", "max_acc_linear"),
        ("ax_min", "max_acc_linear"),
        ("az_max", "max_acc_angular"),
    ),
)
