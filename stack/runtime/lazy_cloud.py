"""A point cloud whose points are computed when first read.

The mono perception stage runs at 10 Hz but mapping reads clouds at 6 Hz: about 40 % of the clouds are
replaced before anyone reads them. Everything stateful (depth prediction, fit, smoothing) still runs on
every frame; only the pure last step (back-projection, labels) waits for a reader, so a cloud that is read
holds exactly what an eager one would.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from stack.core.messages import DepthView, PointCloud

#: ``make() -> (points (N, 3) float32, labels (N,) or None)``
CloudMaker = Callable[[], tuple[np.ndarray, np.ndarray | None]]


class LazyPointCloud(PointCloud):
    """A :class:`PointCloud` with ``points`` and ``labels`` from ``make`` on first access (thread-safe)."""

    def __init__(
        self,
        t: float,
        frame: str,
        source: str,
        info: dict,
        make: CloudMaker,
        *,
        depth_view: DepthView | None = None,
    ):
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "frame", frame)
        object.__setattr__(self, "source", source)
        object.__setattr__(self, "info", info)
        object.__setattr__(self, "depth_view", depth_view)
        object.__setattr__(self, "_make", make)
        object.__setattr__(self, "_data", None)
        object.__setattr__(self, "_lock", threading.Lock())

    def _get(self) -> tuple[np.ndarray, np.ndarray | None]:
        data = self._data
        if data is None:
            with self._lock:
                data = self._data
                if data is None:
                    data = self._make()
                    object.__setattr__(self, "_data", data)
                    object.__setattr__(self, "_make", None)
        return data

    def with_depth_view(self, view: DepthView | None) -> LazyPointCloud:
        """This cloud carrying ``view``; the points stay lazy and are computed once for both copies."""
        out = LazyPointCloud(self.t, self.frame, self.source, self.info, self._get, depth_view=view)
        if self._data is not None:
            object.__setattr__(out, "_data", self._data)
        return out

    @property
    def points(self) -> np.ndarray:  # type: ignore[override]
        return self._get()[0]

    @property
    def labels(self) -> np.ndarray | None:  # type: ignore[override]
        return self._get()[1]

    @property
    def materialized(self) -> bool:
        """True once the points were computed (read)."""
        return self._data is not None
