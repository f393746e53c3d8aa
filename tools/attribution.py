"""Where the monocular cloud's phantom points come from: by cause, by the surface their pixel shows and by the
pixel's distance from the nearest true depth discontinuity.

Each phantom (``app.perf.perception``'s definition) is attributed to a cause by its pixel's twin in the
blur-free stand-in (same random stream, same scale and shift, same local gain): a twin that is no phantom
means the blur made it (``grass_blur`` inside the grass-blur zone, else ``border_blur``), otherwise
``depth_error`` (the low-frequency error, the noise and their effect on the fit). Where the phantoms lie: the
true surface their pixel shows (terrain, grass, crown, the world's boundary walls, other solids) and the
pixel's distance from the nearest true depth discontinuity (0-4, 4-12, beyond 12 px), with the share of all
points the mask removes in each band; a phantom beyond 12 px shows the interior of a surface, out of any edge
mask's reach.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.perf._depth_metrics import DISCONTINUITY_RATIO, discontinuity_distance_px
from app.perf._phantom_geometry import ObstacleGeometry
from app.perf.perception import MAX_DEPTH, NO_POINT, PHANTOM, pixel_status
from stack.core import CameraFrame, SemanticClass
from stack.perception import MonoPerception, SimulatedDepthConfig, SimulatedDepthModel
from stack.perception.mono import disparity_to_depth
from stack.worlds import World

#: Why a phantom exists: the border blur, the grass blur, or plain depth error (low-frequency + noise + fit).
CAUSES = ("border_blur", "grass_blur", "depth_error")
#: Where a phantom's pixel lies: the true surface it shows (the world's boundary walls apart from the other
#: solids, as they fill many frames) ...
SURFACES = {
    "terrain": (SemanticClass.NONE, SemanticClass.TERRAIN),
    "grass": (SemanticClass.GRASS,),
    "crown": (SemanticClass.CROWN,),
    "wall": (SemanticClass.WALL,),
    "solid": (SemanticClass.CUBE, SemanticClass.TRUNK, SemanticClass.ROCK),
}
#: ... and its distance from the nearest true depth discontinuity (px, 640 x 360): the border blur reaches
#: about 7 px (3 sigma of the 6 px 10-90 % rise), the default Sobel mask about 10; beyond 12 px no edge mask
#: can reach a point.
EDGE_BANDS = {"0-4px": (0.0, 4.0), "4-12px": (4.0, 12.0), ">12px": (12.0, np.inf)}


def pixel_places(frame: CameraFrame) -> tuple[np.ndarray, np.ndarray]:
    """Flat per-pixel indices into SURFACES (the true surface) and EDGE_BANDS (distance from the nearest
    true depth discontinuity)."""
    lut = np.zeros(max(SemanticClass) + 1, np.int64)
    for i, classes in enumerate(SURFACES.values()):
        lut[list(classes)] = i
    surface = lut[np.asarray(frame.labels).ravel()]
    dist = discontinuity_distance_px(frame.depth, min_ratio=DISCONTINUITY_RATIO).ravel()
    edges = [lo for lo, _ in list(EDGE_BANDS.values())[1:]]
    return surface, np.digitize(dist, edges)


def grass_zone(frame: CameraFrame, cfg: SimulatedDepthConfig) -> np.ndarray:
    """Flat bool (H*W): pixels the stand-in's grass blur reaches (its blend weight > 1 %)."""
    grass = (frame.labels == SemanticClass.GRASS).astype(np.float32)
    if not grass.any() or cfg.grass_blur_px <= 0:
        return np.zeros(grass.size, bool)
    sigma = cfg.grass_blur_px * frame.rgb.shape[1] / cfg.reference_width / 2.563
    return (cv2.GaussianBlur(grass, (0, 0), sigma, sigma) * 2.0 > 0.01).ravel()


def count_keys() -> tuple[str, ...]:
    """The keys ``PhantomAttribution.counts`` returns."""
    return (
        *CAUSES,
        *(f"surface_{k}" for k in SURFACES),
        *(f"{w}_{k}" for w in ("band", "points_band") for k in EDGE_BANDS),
    )


class PhantomAttribution:
    """A ``FrameAnalysis`` of ``app.perf.perception.evaluate_world``: per pipeline, phantoms by cause,
    phantoms by surface, and phantoms and points by edge band."""

    def __init__(self, world: World, cfg: SimulatedDepthConfig) -> None:
        self.geo = ObstacleGeometry(world)
        self.cfg = cfg
        # same seed and random stream, no blur: the per-pixel twin that attributes phantoms to the blur
        self.sharp = SimulatedDepthModel(cfg.model_copy(update={"edge_blur_px": 0.0, "grass_blur_px": 0.0}))
        self._sharp_disparity: np.ndarray | None = None
        self._zone = self._surface = self._band = np.zeros(0)

    def start_frame(self, frame: CameraFrame) -> None:
        self._sharp_disparity = self.sharp.predict_frame(frame)
        self._zone = grass_zone(frame, self.cfg)
        self._surface, self._band = pixel_places(frame)

    def counts(
        self,
        status: np.ndarray,
        depth: np.ndarray | None,
        info: dict,
        pipe: MonoPerception,
        frame: CameraFrame,
    ) -> dict[str, int]:
        if depth is None:
            return dict.fromkeys(count_keys(), 0)
        gain = None if pipe.last_gain is None else pipe.last_gain.full()
        twin = disparity_to_depth(
            self._sharp_disparity, info["scale"], info["shift"], max_depth=MAX_DEPTH, gain=gain
        )
        st_sharp = pixel_status(self.geo, np.where(np.isfinite(depth), twin, np.inf), frame)
        ph = status == PHANTOM
        blur = ph & (st_sharp != PHANTOM)
        out = {
            "border_blur": int((blur & ~self._zone).sum()),
            "grass_blur": int((blur & self._zone).sum()),
            "depth_error": int((ph & (st_sharp == PHANTOM)).sum()),
        }
        n = np.bincount(self._surface[ph], minlength=len(SURFACES))
        out |= {f"surface_{k}": int(n[i]) for i, k in enumerate(SURFACES)}
        n = np.bincount(self._band[ph], minlength=len(EDGE_BANDS))
        pts = np.bincount(self._band[status != NO_POINT], minlength=len(EDGE_BANDS))
        out |= {f"band_{k}": int(n[i]) for i, k in enumerate(EDGE_BANDS)}
        out |= {f"points_band_{k}": int(pts[i]) for i, k in enumerate(EDGE_BANDS)}
        return out
