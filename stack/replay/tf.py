"""A time-aware transform tree (tf2's buffer, for recorded drives): static edges, dynamic edges
interpolated by stamp (linear translation, SLERP rotation), ``lookup(target, source, t)``."""

from __future__ import annotations

import bisect
import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from stack.replay.errors import TransformError
from stack.replay.pointcloud import header_stamp
from stack.replay.types import StampedTransform, TransformBatch

log = logging.getLogger(__name__)


@dataclass
class _Edge:
    """Transforms of ``child`` in ``parent``: one static one, or stamps sorted ascending."""

    parent: str
    static: StampedTransform | None = None
    times: list[float] = field(default_factory=list)
    items: list[StampedTransform] = field(default_factory=list)

    def at(self, t: float | None, child: str, tolerance: float) -> np.ndarray:
        if self.static is not None:
            return self.static.matrix()
        if not self.times:
            raise TransformError(self.parent, child, t, "the edge has no transform yet")
        if t is None:
            return self.items[-1].matrix()
        t0, t1 = self.times[0], self.times[-1]
        if t < t0 - tolerance or t > t1 + tolerance:
            raise TransformError(
                self.parent,
                child,
                t,
                f"edge {self.parent!r} -> {child!r} is buffered over [{t0:.6f}, {t1:.6f}] s only",
            )
        t = min(max(t, t0), t1)
        k = bisect.bisect_left(self.times, t)
        if k < len(self.times) and self.times[k] == t:
            return self.items[k].matrix()
        a_item, b_item = self.items[k - 1], self.items[k]
        a = (t - a_item.t) / (b_item.t - a_item.t)
        T = np.eye(4)
        T[:3, 3] = (1.0 - a) * a_item.translation + a * b_item.translation
        # spherical interpolation of the rotation along the short arc
        T[:3, :3] = Slerp([0.0, 1.0], Rotation.from_quat([a_item.rotation, b_item.rotation]))(a).as_matrix()
        return T


class TransformTree:
    """Frames connected by static and time-stamped edges (each child has one parent, as in tf2).

    ``buffer_s``: how much history each dynamic edge keeps behind its newest stamp; ``tolerance_s``: how far
    outside an edge's buffered interval a lookup may reach (answered with the nearest end, no
    extrapolation).
    """

    def __init__(self, buffer_s: float = 30.0, tolerance_s: float = 0.0) -> None:
        self.buffer_s = buffer_s
        self.tolerance_s = tolerance_s
        self._edges: dict[str, _Edge] = {}

    @property
    def frames(self) -> set[str]:
        return set(self._edges) | {e.parent for e in self._edges.values()}

    def add(self, tf: StampedTransform) -> None:
        """Insert one transform (static or dynamic; stamps may arrive in any order)."""
        edge = self._edges.get(tf.child)
        if edge is None or edge.parent != tf.parent:
            if edge is not None:
                log.warning(
                    "frame %r changes parent %r -> %r at t=%.6f s", tf.child, edge.parent, tf.parent, tf.t
                )
            edge = self._edges[tf.child] = _Edge(parent=tf.parent)
        if tf.static:
            edge.static, edge.times, edge.items = tf, [], []
            return
        k = bisect.bisect_right(edge.times, tf.t)
        if k > 0 and edge.times[k - 1] == tf.t:
            edge.items[k - 1] = tf
        else:
            edge.times.insert(k, tf.t)
            edge.items.insert(k, tf)
        cut = bisect.bisect_left(edge.times, edge.times[-1] - self.buffer_s)
        if cut > 0:
            del edge.times[:cut], edge.items[:cut]

    def add_batch(self, batch: TransformBatch) -> None:
        for tf in batch.transforms:
            self.add(tf)

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._edges:
            chain.append(self._edges[chain[-1]].parent)
            if len(chain) > 1000:
                raise TransformError(frame, frame, None, "the tree has a cycle")
        return chain

    def _to_ancestor(self, chain: list[str], upto: int, t: float | None) -> np.ndarray:
        """Transform chain[0] -> chain[upto] (product of the edges on the way up)."""
        T = np.eye(4)
        for child in chain[:upto]:
            T = self._edges[child].at(t, child, self.tolerance_s) @ T
        return T

    def lookup(self, target: str, source: str, t: float | None = None) -> np.ndarray:
        """4x4 transform mapping points in ``source`` to ``target`` at time ``t`` (None: each edge's latest).

        Raises :class:`TransformError` naming both frames and the time when a frame is unknown, the two are
        not connected, or an edge on the way has no transform at ``t``.
        """
        known = self.frames
        for f in (target, source):
            if f not in known:
                raise TransformError(
                    target, source, t, f"frame {f!r} is not in the tree (has {sorted(known)})"
                )
        up_s, up_t = self._chain(source), self._chain(target)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise TransformError(
                target, source, t, f"the frames are in two trees (roots {up_s[-1]!r}, {up_t[-1]!r})"
            )
        try:
            s_up = self._to_ancestor(up_s, up_s.index(common), t)
            t_up = self._to_ancestor(up_t, up_t.index(common), t)
        except TransformError as e:
            raise TransformError(target, source, t, e.reason) from None
        return np.linalg.solve(t_up, s_up) if up_t.index(common) else s_up


def transforms_from_ros(msg: object, *, static: bool) -> TransformBatch:
    """tf2_msgs/TFMessage (ROS 2, or tf/tfMessage of ROS 1) -> :class:`TransformBatch`."""
    out = []
    for ts in msg.transforms:
        tr, q = ts.transform.translation, ts.transform.rotation
        quat = np.array([q.x, q.y, q.z, q.w], dtype=float)
        n = float(np.linalg.norm(quat))
        out.append(
            StampedTransform(
                t=header_stamp(ts),
                parent=str(ts.header.frame_id).lstrip("/"),
                child=str(ts.child_frame_id).lstrip("/"),
                translation=np.array([tr.x, tr.y, tr.z], dtype=float),
                rotation=quat / n if n > 1e-9 else np.array([0.0, 0.0, 0.0, 1.0]),
                static=static,
            )
        )
    return TransformBatch(t=max((x.t for x in out), default=0.0), transforms=tuple(out), static=static)
