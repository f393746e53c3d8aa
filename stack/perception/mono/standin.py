"""The simulator's stand-in for a monocular depth foundation model.

From the rendered ground-truth depth it makes the mistakes such a network makes, so that the pipeline meets
them in simulation: an affine-invariant disparity (unknown scale and shift drifting over time), depth
discontinuities blurred over several pixels (back-projection then puts phantom points between an object and
its background, what the edge mask removes), a wider blur on grass, a smooth low-frequency relative error and
per-frame pixel noise. Defaults are calibrated so that, after an oracle affine alignment, the error matches
Depth Anything V2 ViT-S's published zero-shot KITTI figures (AbsRel ~0.08, delta1 ~0.93): over 80 frames of
11 drives in the medium and hard worlds and 4 seeds, AbsRel 0.080 / delta1 0.928 (medium 0.078 / 0.929,
hard 0.082 / 0.928; one seed's set varies by about +-0.005 / +-0.01). A Laplace error could not match both
figures at once (at AbsRel 0.08 it gave delta1 ~0.945): the heavier tail (``lowfreq_tail`` 1.5) does.
The border blur measures 6.0 px (10-90 %) across an ideal vertical step and 6.0-6.7 px median on the
rendered frames' vertical depth steps (``border_width_px``); see ``offroad-nav perf perception``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.special import ndtr

from stack.core import CameraFrame, SemanticClass

#: 10-90 % rise of a Gaussian-blurred step = 2.563 sigma.
_RISE_PER_SIGMA = 2.563


class SimulatedDepthConfig(BaseModel):
    """Every error the stand-in injects, one parameter each."""

    model_config = ConfigDict(extra="forbid")

    scale: float = Field(25.0, gt=0.0, le=1e4, description="initial disparity units per 1/m (unknown to us)")
    shift: float = Field(0.8, ge=-100.0, le=100.0, description="initial disparity offset (unknown to us)")
    scale_drift_std: float = Field(
        0.02, ge=0.0, le=1.0, description="per-frame random walk std of log(scale)"
    )
    shift_drift_std: float = Field(
        0.05, ge=0.0, le=10.0, description="per-frame random walk std of the shift"
    )
    drift_reversion: float = Field(
        0.05, ge=0.0, le=1.0, description="per-frame pull of scale and shift back to their initial values"
    )
    edge_blur_px: float = Field(
        6.0, ge=0.0, le=50.0, description="10-90 % width of the blurred border at a depth discontinuity (px)"
    )
    grass_blur_px: float = Field(14.0, ge=0.0, le=80.0, description="same width on and around grass (px)")
    lowfreq_rel_scale: float = Field(
        0.051,
        ge=0.0,
        le=1.0,
        description="mean |log error| of the smooth relative error of inverse depth; heavy-tailed marginal "
        "(mostly right, some regions badly wrong, as a network is), see lowfreq_tail",
    )
    lowfreq_tail: float = Field(
        1.5,
        ge=0.5,
        le=3.0,
        description="tail exponent p of that marginal: |e| = b' * E**p with E ~ Exp(1), b' set so that the "
        "mean stays lowfreq_rel_scale; 1 = Laplace, > 1 = heavier tails (fewer pixels wrong, those more so)",
    )
    lowfreq_cells: int = Field(
        6, ge=1, le=64, description="cells across the image width of the low-frequency error field"
    )
    lowfreq_time_corr: float = Field(
        0.9, ge=0.0, le=1.0, description="frame-to-frame correlation of the low-frequency error field"
    )
    noise_rel_std: float = Field(0.015, ge=0.0, le=1.0, description="per-pixel, per-frame relative noise std")
    reference_width: int = Field(640, ge=16, le=8192, description="image width the pixel widths refer to")
    seed: int = Field(0, description="random seed of the drift and noise")


class SimulatedDepthModel:
    """Stand-in depth model: ``predict_frame(frame)`` uses ``frame.depth`` and ``frame.labels``."""

    name = "standin"

    def __init__(self, config: SimulatedDepthConfig | None = None) -> None:
        self.config = config or SimulatedDepthConfig()
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Restart the drift, the error field and the noise stream."""
        self.rng = np.random.default_rng(self.config.seed if seed is None else seed)
        self.scale = self.config.scale
        self.shift = self.config.shift
        self._field: np.ndarray | None = None

    def predict(
        self, rgb: np.ndarray, *, depth: np.ndarray | None = None, labels: np.ndarray | None = None
    ) -> np.ndarray:
        """Disparity (H, W) float32 from ground truth ``depth`` (H, W) z-depth, inf = sky; an image alone is
        not enough for the stand-in."""
        if depth is None:
            raise ValueError(
                "SimulatedDepthModel needs the rendered ground-truth depth: call predict_frame(frame)"
            )
        return self._disparity(np.asarray(depth, dtype=np.float32), labels)

    def predict_frame(self, frame: CameraFrame) -> np.ndarray:
        """Disparity (H, W) float32 for a simulated camera frame."""
        return self.predict(frame.rgb, depth=frame.depth, labels=frame.labels)

    def _step_drift(self) -> None:
        cfg = self.config
        r = cfg.drift_reversion
        log_s = np.log(self.scale) + self.rng.normal(0.0, cfg.scale_drift_std)
        log_s = (1 - r) * log_s + r * np.log(cfg.scale)
        self.scale = float(np.exp(log_s))
        self.shift = float((1 - r) * (self.shift + self.rng.normal(0.0, cfg.shift_drift_std)) + r * cfg.shift)

    def _lowfreq(self, h: int, w: int) -> np.ndarray:
        cfg = self.config
        nx = cfg.lowfreq_cells
        ny = max(1, round(nx * h / w))
        fresh = self.rng.standard_normal((ny + 2, nx + 2)).astype(np.float32)
        if self._field is None or self._field.shape != fresh.shape:
            self._field = fresh
        else:
            rho = cfg.lowfreq_time_corr
            self._field = rho * self._field + np.sqrt(1.0 - rho * rho) * fresh
        # cubic upsampling of a coarse grid (one cell of margin each side) = a smooth field
        big = cv2.resize(self._field, (w + 2 * w // nx, h + 2 * h // ny), interpolation=cv2.INTER_CUBIC)
        ox, oy = w // nx, h // ny
        g = big[oy : oy + h, ox : ox + w]
        # Gaussian field -> |e| = b' E**p, E ~ Exp(1) (p = 1: Laplace), through the normal CDF; mean |e| = b
        # (in place: the same operations as the plain expressions, without their temporaries)
        u = ndtr(g / max(float(g.std()), 1e-6))
        u -= 0.5
        e = np.abs(u)
        e *= -2.0
        e += 1e-7
        np.log1p(e, out=e)
        np.negative(e, out=e)
        np.maximum(e, 0.0, out=e)
        p = cfg.lowfreq_tail
        if p != 1.0:
            e **= p
        b = cfg.lowfreq_rel_scale / math.gamma(p + 1.0)
        out = np.sign(u)
        out *= b
        out *= e
        return out.astype(np.float32, copy=False)  # the field is float64 after its first update

    def _disparity(self, depth: np.ndarray, labels: np.ndarray | None) -> np.ndarray:
        cfg = self.config
        h, w = depth.shape
        px = w / cfg.reference_width
        self._step_drift()
        finite = np.isfinite(depth) & (depth > 0)
        inv = np.zeros((h, w), np.float32)  # sky -> 0
        np.divide(np.float32(1.0), depth, out=inv, where=finite)
        lowfreq = self._lowfreq(h, w)
        inv *= np.exp(lowfreq, out=lowfreq)
        inv = _blur(inv, cfg.edge_blur_px * px)
        if labels is not None and cfg.grass_blur_px > 0:
            grass = (labels == SemanticClass.GRASS).astype(np.float32)
            if grass.any():
                weight = _blur(grass, cfg.grass_blur_px * px)
                weight *= 2.0
                np.clip(weight, 0.0, 1.0, out=weight)
                blurred = _blur(inv, cfg.grass_blur_px * px)
                blurred *= weight
                mixed = 1 - weight
                mixed *= inv
                mixed += blurred
                inv = mixed  # (1 - weight) * inv + weight * blurred
        noise = self.rng.standard_normal((h, w), dtype=np.float32)
        noise *= np.float32(cfg.noise_rel_std)
        noise += 1.0
        inv *= noise
        inv *= self.scale
        inv += self.shift
        return inv

def _blur(img: np.ndarray, width_px: float) -> np.ndarray:
    """Gaussian blur whose 10-90 % step rise is ``width_px``."""
    if width_px <= 0:
        return img
    sigma = width_px / _RISE_PER_SIGMA
    return cv2.GaussianBlur(img, (0, 0), sigmaX=sigma, sigmaY=sigma, borderType=cv2.BORDER_REFLECT)
