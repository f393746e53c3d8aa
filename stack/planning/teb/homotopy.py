"""Homotopy classes for the TEB: a winding-angle signature and a keypoint graph that proposes paths in
distinct topologies.

Signature: for each obstacle cluster (a representative point inside it) the total angle the path sweeps
around it. Two paths with the same ends are homotopic in the plane minus those points exactly when every
swept angle agrees (they then differ by a multiple of 2 pi otherwise); this is the winding form of the
H-signature of Bhattacharya et al. that teb_local_planner uses.

Exploration (like TEB's distinctive-topology graph): keypoints left and right of the clusters near the
start-goal corridor, edges forward along the corridor between collision-free keypoints, depth-first
enumeration of start-goal paths, one (the shortest) per class.
"""

from __future__ import annotations

import numba
import numpy as np

from stack.planning.teb.obstacles import ObstacleField


def winding_signature(path: np.ndarray, reps: np.ndarray) -> np.ndarray:
    """(M,) angle (rad) that the polyline ``path`` (K, 2) sweeps around each point of ``reps`` (M, 2)."""
    if len(reps) == 0 or len(path) < 2:
        return np.zeros(len(reps))
    rel = path[:, None, :] - reps[None, :, :]
    ang = np.arctan2(rel[..., 1], rel[..., 0])
    d = np.diff(ang, axis=0)
    d = (d + np.pi) % (2.0 * np.pi) - np.pi
    return d.sum(axis=0)


def same_class(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two signatures (same obstacle set) denote the same homotopy class."""
    if a.shape != b.shape:
        return False
    return bool(np.all(np.abs(a - b) < np.pi))


def _segments_clear(
    field: ObstacleField,
    a: np.ndarray,
    b: np.ndarray,
    clearance: float,
    *,
    skip_near: np.ndarray,
    skip_r: float,
) -> np.ndarray:
    """(A, B) whether the segments a_i -> b_j keep ``clearance`` from obstacles (samples within ``skip_r`` of
    ``skip_near`` are not checked: the robot may start close to an obstacle)."""
    t = np.linspace(0.0, 1.0, 12)
    pts = a[:, None, None, :] + t[None, None, :, None] * (b[None, :, None, :] - a[:, None, None, :])
    d = field.distance(pts)
    near = np.hypot(pts[..., 0] - skip_near[0], pts[..., 1] - skip_near[1]) < skip_r
    return np.all((d >= clearance) | near, axis=2)


def keypoint_graph(
    start: np.ndarray,
    goal: np.ndarray,
    field: ObstacleField,
    *,
    clearance: float,
    keypoint_offset: float,
    corridor_width: float,
    max_obstacles: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The graph the candidate paths run on: ``(nodes (M, 2): start, keypoints, goal; adjacency (M, M) bool:
    clear segments that advance along the start-goal axis; each node's projection on that axis)``, or None
    where only the straight line is a candidate (no obstacle cluster near it, or start and goal coincide)."""
    if len(field.centroids) == 0 or max_obstacles == 0:
        return None
    axis = goal - start
    length = float(np.hypot(*axis))
    if length < 1e-6:
        return None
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
        return None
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
    return nodes, clear & forward, proj


def explore_paths(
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
    clusters (:func:`keypoint_graph`), shortest first, one per homotopy class."""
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
    order = np.argsort(proj)
    far_first = np.ascontiguousarray(order[::-1])  # few keypoints first: more distinct paths before the cap
    flat, offsets = _enumerate_paths(adj, far_first, max_paths)
    rel = nodes[:, None, :] - field.reps[None, :, :]
    ang = np.arctan2(rel[..., 1], rel[..., 0])  # as winding_signature computes it, node by node
    lengths, sigs = _measure_paths(nodes, ang, flat, offsets)
    keep = _distinct(np.argsort(lengths, kind="stable"), sigs)
    return [nodes[flat[offsets[q] : offsets[q + 1]]] for q in keep]


def _enumerate_paths(adj, far_first, max_paths):  # pragma: no cover - compiled
    """Depth-first enumeration of the paths from node 0 to the last node along ``adj`` (a DAG), children
    in ``far_first`` order, at most ``max_paths``: (the paths' node indices end to end, offsets (Q + 1,))."""
    n = adj.shape[0]
    goal = n - 1
    reach = np.zeros(n, dtype=np.bool_)
    reach[goal] = True
    for i in far_first:  # nodes furthest along first: their successors are settled
        if not reach[i]:
            for j in range(n):
                if adj[i, j] and reach[j]:
                    reach[i] = True
                    break
    flat = np.empty(max_paths * n, dtype=np.int64)
    offsets = np.zeros(max_paths + 1, dtype=np.int64)
    trail = np.empty(n, dtype=np.int64)
    nxt = np.zeros(n, dtype=np.int64)
    count, depth, used = 0, 0, 0
    trail[0] = 0
    while depth >= 0 and count < max_paths:
        i = trail[depth]
        if i == goal:
            flat[used : used + depth + 1] = trail[: depth + 1]
            used += depth + 1
            count += 1
            offsets[count] = used
            depth -= 1
            continue
        advanced = False
        while nxt[depth] < n:
            j = far_first[nxt[depth]]
            nxt[depth] += 1
            if adj[i, j] and reach[j]:
                depth += 1
                trail[depth] = j
                nxt[depth] = 0
                advanced = True
                break
        if not advanced:
            depth -= 1
    return flat[:used], offsets[: count + 1]


def _pairwise_sum(a):  # pragma: no cover - compiled
    """numpy's sum of a contiguous float64 vector: in order below 8 elements, else 8 running sums."""
    n = a.shape[0]
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r = a[:8].copy()
    i = 8
    while i < n - (n % 8):
        for j in range(8):
            r[j] += a[i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[i]
        i += 1
    return res


def _measure_paths(nodes, ang, flat, offsets):  # pragma: no cover - compiled
    """Length (as ``polyline_length``) and winding signature (as ``winding_signature``, from the nodes'
    angles ``ang`` (N, M) around the obstacle representatives) of each path."""
    Q, M = offsets.shape[0] - 1, ang.shape[1]
    lengths = np.empty(Q)
    sigs = np.zeros((Q, M))
    for q in range(Q):
        p = flat[offsets[q] : offsets[q + 1]]
        n = p.shape[0] - 1
        seg = np.empty(n)
        for k in range(n):
            dx = nodes[p[k + 1], 0] - nodes[p[k], 0]
            dy = nodes[p[k + 1], 1] - nodes[p[k], 1]
            seg[k] = np.sqrt(dx * dx + dy * dy)
        lengths[q] = _pairwise_sum(seg)
        if M == 1:  # numpy then sums the single column as a vector
            for k in range(n):
                seg[k] = (ang[p[k + 1], 0] - ang[p[k], 0] + np.pi) % (2.0 * np.pi) - np.pi
            sigs[q, 0] = _pairwise_sum(seg)
        else:  # row by row
            for k in range(n):
                for m in range(M):
                    sigs[q, m] += (ang[p[k + 1], m] - ang[p[k], m] + np.pi) % (2.0 * np.pi) - np.pi
    return lengths, sigs


def _distinct(order, sigs):  # pragma: no cover - compiled
    """Paths in ``order`` whose signature is in no class of an earlier kept one (``same_class``)."""
    keep = np.empty(order.shape[0], dtype=np.int64)
    kept = 0
    for q in order:
        new = True
        for t in range(kept):
            same = True
            for m in range(sigs.shape[1]):
                if not abs(sigs[q, m] - sigs[keep[t], m]) < np.pi:
                    same = False
                    break
            if same:
                new = False
                break
        if new:
            keep[kept] = q
            kept += 1
    return keep[:kept]


_enumerate_paths = numba.njit(cache=True, nogil=True)(_enumerate_paths)
_pairwise_sum = numba.njit(cache=True, nogil=True)(_pairwise_sum)
_measure_paths = numba.njit(cache=True, nogil=True)(_measure_paths)
_distinct = numba.njit(cache=True, nogil=True)(_distinct)
