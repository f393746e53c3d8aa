"""The world file format (YAML), validated with pydantic.

A world is written in its ``odom`` frame: x forward from the robot start, y left, z up, metres, yaw in
radians CCW. Heights (``z``, ``ground_z``, ``top_z``...) are absolute odom z, not above the local ground.
See ``settings/worlds/README.md`` for a hand-written example.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Point2 = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FlatTerrain(_Strict):
    """A horizontal plane at ``height`` over a rectangle."""

    kind: Literal["flat"] = "flat"
    extent: tuple[float, float, float, float] = Field(
        description="xmin, xmax, ymin, ymax of the ground plane (m, odom)"
    )
    height: float = Field(0.0, description="ground height (m)")

    @field_validator("extent")
    @classmethod
    def _ordered(cls, v: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if not (v[0] < v[1] and v[2] < v[3]):
            raise ValueError("extent must be xmin < xmax, ymin < ymax")
        return v


class HeightfieldTerrain(_Strict):
    """A regular grid of ground heights read from a ``.npy`` file of shape (ny, nx), float32.

    Sample (i, j) lies at x = origin[0] + j * resolution, y = origin[1] + i * resolution.
    """

    kind: Literal["heightfield"] = "heightfield"
    file: str = Field(description="path of the .npy heights, relative to the world file")
    origin: Point2 = Field(description="odom (x, y) of sample [0][0] (m)")
    resolution: float = Field(gt=0.0, description="sample spacing (m)")


Terrain = Annotated[FlatTerrain | HeightfieldTerrain, Field(discriminator="kind")]


class BoxObstacle(_Strict):
    """A solid box: ``cube`` (benchmark cubes), ``box`` (generic) or ``wall`` (arena walls). Collider."""

    kind: Literal["cube", "box", "wall"]
    id: str
    x: float
    y: float
    z: float = Field(description="centre height (m, odom)")
    yaw: float = 0.0
    size: tuple[float, float, float] = Field(description="edge lengths along the box's x, y, z (m)")

    @field_validator("size")
    @classmethod
    def _positive(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if min(v) <= 0:
            raise ValueError("all sizes must be > 0")
        return v


class TreeObstacle(_Strict):
    """A conifer: a trunk cylinder (the only collider, if ``trunk_collider``) and a crown cone from
    ``lowest_branch_z`` to ``top_z`` that sensors see but the robot does not collide with."""

    kind: Literal["tree"] = "tree"
    id: str
    x: float = Field(description="trunk centre x (m)")
    y: float = Field(description="trunk centre y (m)")
    ground_z: float = Field(0.0, description="ground height at the trunk (m)")
    trunk_radius: float = Field(ge=0.0, le=2.0, description="trunk radius (m); 0 = no trunk")
    trunk_collider: bool = Field(True, description="whether the trunk exists and collides")
    crown_radius: float = Field(gt=0.0, le=10.0, description="crown radius at its base (m)")
    lowest_branch_z: float = Field(description="height of the crown's base (m, odom)")
    top_z: float = Field(description="tree top height (m, odom)")

    @model_validator(mode="after")
    def _heights(self) -> TreeObstacle:
        if self.top_z <= self.lowest_branch_z:
            raise ValueError("top_z must be above lowest_branch_z")
        if self.top_z <= self.ground_z:
            raise ValueError("top_z must be above ground_z")
        return self


class RockObstacle(_Strict):
    """A rock: a closed solid from its convex ``footprint`` up to ``ground_z + height_above_ground``."""

    kind: Literal["rock"] = "rock"
    id: str
    footprint: list[Point2] = Field(min_length=3, description="convex hull (x, y) of the visible part (m)")
    ground_z: float = Field(0.0, description="local ground height under the rock (m)")
    height_above_ground: float = Field(gt=0.0, description="top above ground_z (m)")


Obstacle = Annotated[BoxObstacle | TreeObstacle | RockObstacle, Field(discriminator="kind")]


class GrassPatch(_Strict):
    """High grass: a penetrable box seen by sensors, never a collider."""

    id: str
    x: float
    y: float
    yaw: float = 0.0
    size: tuple[float, float] = Field(description="footprint edge lengths (m)")
    ground_z: float = Field(0.0, description="ground height under the patch (m)")
    height: float = Field(gt=0.0, description="grass height above ground_z (m)")


class StartPose(_Strict):
    """Robot start pose on the ground."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


class Goal(_Strict):
    """A named navigation goal."""

    x: float
    y: float


class ReferencePath(_Strict):
    """A reference polyline (x, y) for a goal; ``reliable`` false when only approximate."""

    points: list[Point2] = Field(min_length=2)
    reliable: bool = True
    note: str = ""


class GeneratorInfo(_Strict):
    """How a procedural world was made (``offroad-nav world generate``): regenerating ``family`` from
    ``seed`` with ``params`` gives the same world."""

    family: str = Field(description="procedural family (stack.worlds.generate.FAMILIES)")
    seed: int = Field(
        description="seed the world was generated from: requested_seed, or the seed derived from it when the "
        "world of requested_seed was not feasible for the robot"
    )
    requested_seed: int = Field(description="seed the user asked for")
    attempt: int = Field(0, ge=0, description="how many derived seeds were discarded before this one")
    params: dict[str, float] = Field(default_factory=dict, description="the family's parameters, as used")


class WorldSpec(_Strict):
    """A whole simulated world."""

    name: str
    description: str = ""
    terrain: Terrain
    obstacles: list[Obstacle] = Field(default_factory=list)
    grass: list[GrassPatch] = Field(default_factory=list)
    start: StartPose = Field(default_factory=StartPose)
    goals: dict[str, Goal] = Field(default_factory=dict)
    reference_paths: dict[str, ReferencePath] = Field(default_factory=dict)
    generator: GeneratorInfo | None = None

    @model_validator(mode="after")
    def _consistent(self) -> WorldSpec:
        ids = [o.id for o in self.obstacles] + [g.id for g in self.grass]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"duplicate ids: {dup[:5]}")
        unknown = set(self.reference_paths) - set(self.goals)
        if unknown:
            raise ValueError(f"reference_paths for unknown goals: {sorted(unknown)}")
        return self
