"""Generate settings/worlds/{easy,medium,hard}.yaml from the paper's extracted worlds.

Run once (the outputs are committed):  python scripts/generate_worlds.py [PATH/paper_worlds.json]
Source: ../shared/data/paper_worlds/paper_worlds.json (LARIAD/Offroad-Nav, MIT: settings/worlds/LICENSE).
"""

from __future__ import annotations

import base64
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "settings" / "worlds"
DEFAULT_SRC = ROOT.parent / "shared" / "data" / "paper_worlds" / "paper_worlds.json"

DESCRIPTIONS = {
    "easy": "Paper world 'easy': flat ground, 81 one-metre cubes, 4 walls.",
    "medium": (
        "Paper world 'medium': flat ground, 74 Douglas firs (42 with a trunk collider), 25 rocks, 4 walls, "
        "1 low (0.1 m) grass patch."
    ),
    "hard": "Paper world 'hard': +-1.5 m heightfield, 43 firs, 32 rocks, 17 high-grass patches, 4 walls.",
}


def _r(v: float, nd: int = 4) -> float:
    return round(float(v), nd)


def convert_obstacle(o: dict) -> dict | None:
    kind = o["kind"]
    pid = o["prim"].rsplit("/", 1)[-1]
    if kind in ("cube", "wall", "box"):
        return {
            "kind": kind,
            "id": f"{kind}_{pid}",
            "x": _r(o["x"]),
            "y": _r(o["y"]),
            "z": _r(o["z"]),
            "yaw": _r(o["yaw"], 5),
            "size": [_r(s) for s in o["size"]],
        }
    if kind == "tree":
        has_trunk = bool(o.get("trunk_active")) and "trunk_radius" in o
        cx, cy = o.get("trunk_center_xy", [o["x"], o["y"]])
        return {
            "kind": "tree",
            "id": f"tree_{pid}",
            "x": _r(cx),
            "y": _r(cy),
            "ground_z": _r(o.get("ground_z", 0.0)),
            # The collider radius is the trunk's widest section near the ground, as in the stage.
            "trunk_radius": _r(o["footprint_circle"]["radius"] if has_trunk else 0.0),
            "trunk_collider": has_trunk,
            "crown_radius": _r(o["crown_radius"]),
            "lowest_branch_z": _r(o["lowest_branch_z"]),
            "top_z": _r(o["top_z"]),
        }
    if kind == "rock":
        return {
            "kind": "rock",
            "id": f"rock_{pid}",
            "footprint": [[_r(x, 3), _r(y, 3)] for x, y in o["footprint"]],
            "ground_z": _r(o.get("ground_z", 0.0)),
            "height_above_ground": _r(o["height_above_ground"]),
        }
    raise ValueError(f"unknown obstacle kind {kind}")


def convert_world(name: str, w: dict) -> tuple[dict, np.ndarray | None]:
    terrain = w["terrain"]
    heights = None
    if terrain["type"] == "flat":
        e = terrain["extent_odom"]
        t = {
            "kind": "flat",
            "extent": [e["xmin"], e["xmax"], e["ymin"], e["ymax"]],
            "height": terrain["height"],
        }
    else:
        ny, nx = terrain["shape"]
        heights = np.frombuffer(base64.b64decode(terrain["heights_b64"]), dtype="<f4").reshape(ny, nx).copy()
        t = {
            "kind": "heightfield",
            "file": f"{name}_heightfield.npy",
            "origin": list(terrain["origin"]),
            "resolution": terrain["resolution"],
        }
    grass = []
    for g in w.get("grass", []):
        if not g.get("rendered"):
            continue
        cx, cy = g.get("bbox_center", [g["x"], g["y"]])[:2]
        grass.append(
            {
                "id": f"grass_{g['proto'].rsplit('/', 1)[-1]}",
                "x": _r(cx),
                "y": _r(cy),
                "yaw": _r(g["yaw"], 5),
                "size": [_r(g["size"][0]), _r(g["size"][1])],
                "ground_z": _r(g["ground_z"]),
                "height": _r(g["top_z"] - g["ground_z"]),
            }
        )
    refs = {}
    # A polyline drawn onto a goal cube is the one meant for that goal; one that merely ends near a goal
    # (medium has two for 20m) is used only when no cube-attached one exists.
    ordered = sorted(w.get("reference_paths", []), key=lambda rp: rp.get("goal_by_target_cube") is not None)
    for rp in ordered:
        goal = rp.get("goal_by_target_cube") or rp.get("nearest_goal")
        pts = rp.get("points_odom_reanchored") or rp["points_odom"]
        refs[goal] = {
            "points": [[_r(p[0], 3), _r(p[1], 3)] for p in pts],
            "reliable": bool(rp.get("reliable", False)),
            "note": rp.get("status", "hand-drawn in the stage (viewport measurement)")[:200],
        }
    spec = {
        "name": name,
        "description": DESCRIPTIONS[name],
        "terrain": t,
        "start": {"x": w["start"][0], "y": w["start"][1], "yaw": w["start_yaw"]},
        "goals": {k: {"x": v[0], "y": v[1]} for k, v in w["goals"].items()},
        "reference_paths": refs,
        "obstacles": [convert_obstacle(o) for o in w["obstacles"]],
        "grass": grass,
    }
    return spec, heights


def main(src: Path = DEFAULT_SRC, out: Path = OUT) -> None:
    """Write the world files (and heightfields, LICENSE) generated from ``src`` into ``out``."""
    data = json.loads(src.read_text())
    out.mkdir(parents=True, exist_ok=True)
    for name, w in data["worlds"].items():
        spec, heights = convert_world(name, w)
        header = (
            f"# Generated by scripts/generate_worlds.py from paper_worlds.json ({data['source']['repo']} "
            f"@ {data['source']['commit'][:7]}).\n"
            "# MIT licence: see LICENSE in this folder. Frame: odom (see README.md).\n"
        )
        (out / f"{name}.yaml").write_text(header + yaml.safe_dump(spec, sort_keys=False, width=120))
        if heights is not None:
            np.save(out / f"{name}_heightfield.npy", heights)
    shutil.copy(src.parent / "LICENSE", out / "LICENSE")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_SRC)
