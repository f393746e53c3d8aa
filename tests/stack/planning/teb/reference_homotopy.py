"""The homotopy exploration's pure-Python formulation, for the tests: the compiled enumeration, lengths,
signatures and class filter of :func:`stack.planning.teb.homotopy.explore_paths` must give the same paths."""

from __future__ import annotations

import numpy as np

from stack.core.geometry import polyline_length
from stack.planning.teb.homotopy import _segments_clear, same_class, winding_signature
from stack.planning.teb.obstacles import ObstacleField


def explore_paths_reference(
    start: np.ndarray,
    goal: np.ndarray,
    field: ObstacleField,
    *,
    clearance: float,
    keypoint_offset: float,
    corridor_width: float,
    max_obstacles: int,
    max_paths: int = 200,
) -> list[np.ndarray]:
    """Candidate polylines (K, 2) from ``start`` to ``goal`` (2,) through keypoints beside the obstacle
    clusters, shortest first, one per homotopy class."""
    if len(field.centroids) == 0 or max_obstacles == 0:
        return [np.vstack([start, goal])]
    axis = goal - start
    length = float(np.hypot(*axis))
    if length < 1e-6:
        return [np.vstack([start, goal])]
    u = axis / length
    n = np.array([-u[1], u[0]])
    rel = field.centroids - start
    along = rel @ u
    lateral = rel @ n
    # Distance from each cluster (disc) to the start-goal segment.
    seg_d = np.hypot(lateral, np.clip(along, 0.0, length) - along) - field.radii
    cand = np.nonzero((seg_d < corridor_width) & (along > -1.0) & (along < length + 1.0))[0]
    cand = cand[np.argsort(seg_d[cand])][:max_obstacles]
    if len(cand) == 0:
        return [np.vstack([start, goal])]
    # Three keypoints per side (before, beside, after the cluster) so that the straight edges can bend
    # around it instead of cutting its corner.
    off = (field.radii[cand] + keypoint_offset)[:, None]
    c = field.centroids[cand]
    kps = np.concatenate(
        [c + side * off * n + f * off * u for side in (1.0, -1.0) for f in (-0.75, 0.0, 0.75)]
    )
    ok = field.distance(kps) >= clearance
    kps = kps[ok]
    nodes = np.vstack([start, kps, goal])
    proj = (nodes - start) @ u
    proj[0], proj[-1] = -np.inf, np.inf
    clear = _segments_clear(field, nodes, nodes, clearance, skip_near=start, skip_r=1.2 * clearance + 0.5)
    forward = proj[None, :] > proj[:, None]
    adj = clear & forward
    goal_i = len(nodes) - 1
    paths: list[list[int]] = []
    order = np.argsort(proj)
    far_first = order[::-1]  # few keypoints first: more distinct paths before the cap

    def dfs(i: int, trail: list[int]) -> None:
        if len(paths) >= max_paths:
            return
        if i == goal_i:
            paths.append(trail.copy())
            return
        for j in far_first:
            if adj[i, j]:
                trail.append(int(j))
                dfs(int(j), trail)
                trail.pop()

    reach = np.zeros(len(nodes), dtype=bool)
    reach[goal_i] = True
    for i in order[::-1]:
        reach[i] = reach[i] or bool(np.any(adj[i] & reach))
    adj &= reach[None, :]
    dfs(0, [0])
    polys = [nodes[p] for p in paths]
    polys.sort(key=polyline_length)
    out: list[np.ndarray] = []
    sigs: list[np.ndarray] = []
    for p in polys:
        s = winding_signature(p, field.reps)
        if not any(same_class(s, q) for q in sigs):
            out.append(p)
            sigs.append(s)
    return out
