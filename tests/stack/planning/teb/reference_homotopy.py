"""The homotopy exploration's pure-Python formulation, for the tests: on the same keypoint graph, the compiled
enumeration, lengths, signatures and class filter of :func:`stack.planning.teb.homotopy.explore_paths` must
give the same paths."""

from __future__ import annotations

import numpy as np

from stack.core.geometry import polyline_length
from stack.planning.teb.homotopy import keypoint_graph, same_class, winding_signature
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
    graph = keypoint_graph(
        start,
        goal,
        field,
        clearance=clearance,
        keypoint_offset=keypoint_offset,
        corridor_width=corridor_width,
        max_obstacles=max_obstacles,
    )
    if graph is None:
        return [np.vstack([start, goal])]
    nodes, adj, proj = graph
    adj = adj.copy()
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
