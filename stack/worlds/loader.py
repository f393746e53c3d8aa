"""Loading world files by name (``settings/worlds/NAME.yaml``) or path, with clear errors."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydantic import ValidationError

from stack.worlds.schema import BoxObstacle, FlatTerrain, RockObstacle, TreeObstacle, WorldSpec

#: Built-in worlds shipped with the project.
WORLDS_DIR = Path(__file__).resolve().parents[2] / "settings" / "worlds"


def _bilinear(
    grid: np.ndarray, origin: tuple[float, float], res: float, x: np.ndarray, y: np.ndarray
) -> np.ndarray:
    """Bilinear sample of ``grid`` (ny, nx) whose sample (i, j) lies at origin + (j, i) * res, clamped."""
    ny, nx = grid.shape
    fx = np.clip((x - origin[0]) / res, 0.0, nx - 1.0)
    fy = np.clip((y - origin[1]) / res, 0.0, ny - 1.0)
    j = np.minimum(np.floor(fx).astype(int), nx - 2)
    i = np.minimum(np.floor(fy).astype(int), ny - 2)
    ax = fx - j
    ay = fy - i
    h00 = grid[i, j]
    h01 = grid[i, j + 1]
    h10 = grid[i + 1, j]
    h11 = grid[i + 1, j + 1]
    return (h00 * (1 - ax) + h01 * ax) * (1 - ay) + (h10 * (1 - ax) + h11 * ax) * ay


class WorldFileError(ValueError):
    """A world file that cannot be read or does not validate; the message names the file and the field."""


@dataclass(frozen=True)
class World:
    """A validated world plus its loaded terrain heights.

    ``heights``: (ny, nx) float32 for a heightfield terrain, None for flat terrain.
    """

    spec: WorldSpec
    path: Path | None
    heights: np.ndarray | None = None
    _slope_deg: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.spec.name

    def extent(self) -> tuple[float, float, float, float]:
        """xmin, xmax, ymin, ymax of the terrain (m)."""
        t = self.spec.terrain
        if isinstance(t, FlatTerrain):
            return t.extent
        ny, nx = self.heights.shape
        return (
            t.origin[0],
            t.origin[0] + (nx - 1) * t.resolution,
            t.origin[1],
            t.origin[1] + (ny - 1) * t.resolution,
        )

    def ground_height(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Bilinear ground height at (x, y) (clamped to the heightfield's border); exact on the samples."""
        t = self.spec.terrain
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if isinstance(t, FlatTerrain):
            return np.full(np.broadcast(x, y).shape, t.height)
        return _bilinear(self.heights, t.origin, t.resolution, x, y)

    def ground_slope_deg(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Terrain slope (degrees from horizontal) at (x, y): bilinear in the heightfield's central-difference
        gradient; 0 on flat terrain."""
        t = self.spec.terrain
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if isinstance(t, FlatTerrain):
            return np.zeros(np.broadcast(x, y).shape)
        if self._slope_deg is None:
            gy, gx = np.gradient(self.heights.astype(float), t.resolution)
            object.__setattr__(self, "_slope_deg", np.degrees(np.arctan(np.hypot(gx, gy))))
        return _bilinear(self._slope_deg, t.origin, t.resolution, x, y)

    def counts(self) -> dict[str, int]:
        """Number of obstacles per kind, trees with a trunk collider, and grass patches."""
        out: dict[str, int] = {}
        for o in self.spec.obstacles:
            out[o.kind] = out.get(o.kind, 0) + 1
        out["trees_with_trunk"] = sum(
            1
            for o in self.spec.obstacles
            if isinstance(o, TreeObstacle) and o.trunk_collider and o.trunk_radius > 0
        )
        out["grass"] = len(self.spec.grass)
        return out

    def colliders(self) -> list[BoxObstacle | TreeObstacle | RockObstacle]:
        """Obstacles the robot collides with (boxes, walls, trunks with a collider, rocks)."""
        return [
            o
            for o in self.spec.obstacles
            if not isinstance(o, TreeObstacle) or (o.trunk_collider and o.trunk_radius > 0)
        ]


def list_worlds() -> list[str]:
    """Names of the built-in worlds."""
    return sorted(p.stem for p in WORLDS_DIR.glob("*.yaml"))


def resolve_world_path(name_or_path: str | Path) -> Path:
    """A built-in world name or a path to a world file -> the file's path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.exists():
            raise WorldFileError(f"{p}: no such world file")
        if not p.is_file():  # a folder, or a device that would be read forever
            raise WorldFileError(f"{p}: not a regular file")
        return p
    candidate = WORLDS_DIR / f"{name_or_path}.yaml"
    if candidate.exists():
        return candidate
    raise WorldFileError(
        f"unknown world {str(name_or_path)!r}: built-in worlds are {list_worlds()}, or give a path"
    )


def _field_path(data: object, loc: tuple) -> tuple[str, str]:
    """Dotted field path of a pydantic error location, without the discriminator tags pydantic inserts
    (``obstacles.3.cube.size`` -> ``obstacles.3.size``), and the id of the enclosing item if any."""
    parts: list[str] = []
    node = data
    item_id = ""
    for key in loc:
        if isinstance(node, dict) and key not in node and node.get("kind") == key:
            continue  # tag of a discriminated union
        parts.append(str(key))
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            node = None
        if isinstance(node, dict) and isinstance(node.get("id"), str):
            item_id = node["id"]
    return ".".join(parts), item_id


def _format_validation_error(path: Path, err: ValidationError, data: object) -> str:
    lines = []
    for e in err.errors():
        field_path, item_id = _field_path(data, tuple(e["loc"]))
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] in ("union_tag_invalid", "union_tag_not_found"):
            field_path = f"{field_path}.kind" if field_path else "kind"
        where = f" (id {item_id!r})" if item_id else ""
        lines.append(f"  {field_path or '(root)'}{where}: {msg}")
    return f"{path}: invalid world file:\n" + "\n".join(lines)


def parse_world(data: dict, *, path: Path | None = None, base_dir: Path | None = None) -> World:
    """Validate a world dictionary and load its heightfield (relative to ``base_dir``)."""
    label = path or Path("<world>")
    try:
        spec = WorldSpec.model_validate(data)
    except ValidationError as err:
        raise WorldFileError(_format_validation_error(label, err, data)) from None
    heights = None
    if spec.terrain.kind == "heightfield":
        hpath = Path(spec.terrain.file)
        if not hpath.is_absolute():
            hpath = (base_dir or Path.cwd()) / hpath
        try:
            heights = np.load(hpath).astype(np.float32)
        except (OSError, ValueError) as err:
            raise WorldFileError(f"{label}: terrain.file: cannot read heightfield {hpath}: {err}") from None
        if heights.ndim != 2 or min(heights.shape) < 2 or not np.all(np.isfinite(heights)):
            raise WorldFileError(
                f"{label}: terrain.file: heightfield must be a finite 2-D array, got {heights.shape}"
            )
    return World(spec=spec, path=path, heights=heights)


def load_world(name_or_path: str | Path) -> World:
    """Load and validate a world by built-in name or file path."""
    path = resolve_world_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise WorldFileError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise WorldFileError(f"{path}: a world file must be a mapping at the top level")
    return parse_world(data, path=path, base_dir=path.parent)
