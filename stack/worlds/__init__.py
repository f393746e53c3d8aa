"""World files: format, validation, loading, footprints and occupancy rasterization."""

from __future__ import annotations

from stack.worlds.footprint import (
    SOLID_KINDS,
    FootprintKind,
    circle_polygon,
    collider_footprints,
    convex_hull,
    obstacle_footprints,
    rectangle_corners,
)
from stack.worlds.loader import (
    World,
    WorldFileError,
    list_worlds,
    load_world,
    parse_world,
    resolve_world_path,
)
from stack.worlds.rasterize import IncludeKind, OccupancyGrid, rasterize_colliders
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
    "SOLID_KINDS",
    "BoxObstacle",
    "FlatTerrain",
    "FootprintKind",
    "GrassPatch",
    "HeightfieldTerrain",
    "IncludeKind",
    "OccupancyGrid",
    "RockObstacle",
    "TreeObstacle",
    "World",
    "WorldFileError",
    "WorldSpec",
    "circle_polygon",
    "collider_footprints",
    "convex_hull",
    "list_worlds",
    "load_world",
    "obstacle_footprints",
    "parse_world",
    "rasterize_colliders",
    "rectangle_corners",
    "resolve_world_path",
]
