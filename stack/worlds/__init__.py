"""World files: format, validation and loading."""

from stack.worlds.loader import World, WorldFileError, list_worlds, load_world, parse_world, resolve_world_path
from stack.worlds.schema import (
    BoxObstacle,
    FlatTerrain,
    GrassPatch,
    HeightfieldTerrain,
    RockObstacle,
    TreeObstacle,
    WorldSpec,
)

__all__ = [
    "BoxObstacle",
    "FlatTerrain",
    "GrassPatch",
    "HeightfieldTerrain",
    "RockObstacle",
    "TreeObstacle",
    "World",
    "WorldFileError",
    "WorldSpec",
    "list_worlds",
    "load_world",
    "parse_world",
    "resolve_world_path",
]
