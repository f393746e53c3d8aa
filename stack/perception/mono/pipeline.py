"""The monocular perception stage: disparity -> edge mask -> sparse-point rescaling -> EMA -> point cloud."""

from __future__ import annotations

import logging
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from stack.core import CameraFrame, PointCloud, SparseDepthPoints
from stack.perception.mono.backproject import backproject
from stack.perception.mono.depth_model import DepthModel, predict_frame
from stack.perception.mono.edges import edge_mask
from stack.perception.mono.ema import ScaleShiftEMA
from stack.perception.mono.local_gain import GainField, fit_gain_field
from stack.perception.mono.rescale import (
    AffineFit,
    disparity_to_depth,
    fit_scale_shift,
    inverse_depth_sigma,
    sample_bilinear,
)

logger = logging.getLogger(__name__)


#: One side of the depth network's input (px): at least one 14 px patch, at most 146 patches (2044 px,
#: ~21k tokens, already minutes per frame on a CPU).
InputSide = Annotated[int, Field(ge=14, le=2044)]


class MonoPerceptionConfig(BaseModel):
    """Monocular depth path (the paper's: RANSAC rescaling, Sobel edge mask, EMA 0.8, 20 m range)."""

    model_config = ConfigDict(extra="forbid")

    depth_model: Literal["standin", "depth_anything_v2"] = Field(
        "standin", description="the simulator's stand-in (needs rendered depth) or the real network"
    )
    model_path: str | None = Field(
        None, description="local Depth Anything V2 folder / state dict / .onnx (never downloaded)"
    )
    input_size: InputSide | tuple[InputSide, InputSide] = Field(
        518,
        description="network input: shorter side (DA V2 rule) or exact (width, height), multiples of 14 "
        "(px, 14..2044)",
    )
    sparse_source: Literal["stcd", "external", "vins_sim"] = Field(
        "stcd", description="metric points: ground-truth corners (sim), external SLAM, simulated VINS"
    )
    edge_mask: bool = Field(True, description="exclude depth-discontinuity pixels from the fit and the cloud")
    edge_detector: Literal["sobel", "canny"] = Field("sobel", description="edge detector on the disparity")
    edge_dilation_px: int = Field(
        3, ge=0, le=30, description="dilation radius of the edge mask on both sides (px; the paper: 5)"
    )
    edge_log_disparity: bool = Field(
        True, description="detect edges on log(disparity) (relative gradient) instead of the raw disparity"
    )
    edge_threshold_scale: float = Field(
        1.0, gt=0.0, le=4.0, description="Sobel: multiple of Otsu's threshold on the gradient magnitude"
    )
    edge_far_side_px: int = Field(
        4,
        ge=0,
        le=30,
        description="extra dilation (px) on the far (lower-disparity) side of an edge only; 3 + 4 removes as "
        "many blur phantoms as the paper's symmetric 5 px and keeps ~2 % more obstacle points "
        "(perf perception); 0 with edge_dilation_px 5 is the paper's mask",
    )
    local_gain: bool = Field(
        True,
        description="correct the smooth error left by the affine fit with a local gain field regressed from "
        "the sparse points' residuals (beyond the paper; stack.perception.mono.local_gain)",
    )
    local_gain_sigma: float = Field(
        0.1, gt=0.0, le=1.0, description="gain field kernel sigma, as a fraction of the image width"
    )
    local_gain_prior: float = Field(
        2.0, ge=0.0, le=1000.0, description="gain field prior weight (in points) pulling it to no correction"
    )
    local_gain_max_log: float = Field(
        0.5, gt=0.0, le=3.0, description="residuals |log(ref / fit)| beyond this are not used in the field"
    )
    smoothing: bool = Field(True, description="EMA on (scale, shift) across frames")
    smoothing_alpha: float = Field(
        0.8, ge=0.0, lt=1.0, description="EMA weight of the PREVIOUS value: new = a*prev + (1-a)*fit"
    )
    max_depth: float = Field(20.0, gt=0.0, le=200.0, description="max depth of fit points and cloud (m)")
    min_points: int = Field(50, ge=2, le=10000, description="fewer valid sparse points: keep the last fit")
    ransac_iterations: int = Field(200, ge=1, le=10000, description="RANSAC two-point samples")
    ransac_rel_threshold: float = Field(
        0.1, gt=0.0, le=1.0, description="inlier if the rescaled inverse depth is within this relative error"
    )
    pixel_stride: int = Field(1, ge=1, le=16, description="back-project every n-th pixel in u and v")


class MonoPerception:
    """Stateful (EMA, last fit) monocular stage. ``config`` may be replaced live between frames."""

    def __init__(self, config: MonoPerceptionConfig | None, depth_model: DepthModel) -> None:
        self.config = config or MonoPerceptionConfig()
        self.depth_model = depth_model
        self.ema = ScaleShiftEMA(self.config.smoothing_alpha)
        self.last: tuple[float, float] | None = None
        self._smoothing_was = self.config.smoothing
        #: metric depth (H, W) of the last processed frame (inf = no point), for viewers and evaluation
        self.last_depth: np.ndarray | None = None
        self._rng = np.random.default_rng(0)
        #: the last frame's local gain field (None: off, or no residuals)
        self.last_gain: GainField | None = None
        self._points: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the fit history (mode toggled, SLAM re-initialised)."""
        self.ema.reset()
        self.last = None

    def fit(self, disparity: np.ndarray, sparse: SparseDepthPoints | None, edges: np.ndarray | None) -> dict:
        """Update the (scale, shift) estimate from sparse points; returns the fit's info entries."""
        cfg = self.config
        if cfg.smoothing != self._smoothing_was:
            self.ema.reset()
            self._smoothing_was = cfg.smoothing
        self.ema.alpha = cfg.smoothing_alpha
        info: dict = {"n_sparse": 0, "n_points": 0, "n_inliers": 0, "fit_kept_previous": False}
        self._points = None
        fit: AffineFit | None = None
        if sparse is not None and len(sparse.depth):
            uv = np.asarray(sparse.uv, dtype=np.float64).reshape(-1, 2)
            d = np.asarray(sparse.depth, dtype=np.float64).reshape(-1)
            info["n_sparse"] = len(d)
            disp = sample_bilinear(disparity, uv)
            ok = np.isfinite(disp) & np.isfinite(d) & (d > 0) & (d < cfg.max_depth)
            if edges is not None and ok.any():
                h, w = edges.shape
                r = np.clip(np.rint(uv[ok, 1]).astype(int), 0, h - 1)
                c = np.clip(np.rint(uv[ok, 0]).astype(int), 0, w - 1)
                on_edge = np.zeros(len(d), bool)
                on_edge[np.flatnonzero(ok)] = edges[r, c]
                info["n_on_edges"] = int(on_edge.sum())
                ok &= ~on_edge
            info["n_points"] = int(ok.sum())
            self._points = (uv[ok], disp[ok], d[ok])
            if ok.sum() >= cfg.min_points:
                fit = fit_scale_shift(
                    disp[ok],
                    1.0 / d[ok],
                    iterations=cfg.ransac_iterations,
                    rel_threshold=cfg.ransac_rel_threshold,
                    rng=self._rng,
                )
        if fit is None:
            info["fit_kept_previous"] = True
            info["reason"] = (
                "no sparse points"
                if info["n_sparse"] == 0
                else f"{info['n_points']} valid points < {cfg.min_points}"
                if info["n_points"] < cfg.min_points
                else "RANSAC found no positive-scale model"
            )
            return info
        info.update(n_inliers=fit.n_inliers, raw_scale=fit.scale, raw_shift=fit.shift)
        self.last = self.ema.update(fit.scale, fit.shift) if cfg.smoothing else (fit.scale, fit.shift)
        return info

    def _gain(self, shape: tuple[int, int], scale: float, shift: float) -> GainField | None:
        """The local gain field of this frame's fit points' residuals against (scale, shift)."""
        if self._points is None:
            return None
        cfg = self.config
        uv, disp, d = self._points
        pred = scale * disp + shift
        with np.errstate(divide="ignore", invalid="ignore"):
            resid = np.where(pred > 0, np.log((1.0 / d) / pred), np.nan)
        return fit_gain_field(
            uv,
            resid,
            shape,
            sigma_px=cfg.local_gain_sigma * shape[1],
            prior_weight=cfg.local_gain_prior,
            max_abs_log=cfg.local_gain_max_log,
        )

    def _inverse_depth_sigma(self, scale: float, shift: float, gain: np.ndarray | None) -> float | None:
        """Robust sigma (1/m) of this frame's metric points' inverse-depth residuals against the final
        model (fit, smoothing and local gain applied): the per-frame noise the map's fusion uses."""
        if self._points is None:
            return None
        uv, disp, d = self._points
        pred = scale * disp + shift
        if gain is not None:
            pred = pred * sample_bilinear(gain, uv)
        return inverse_depth_sigma(d, pred)

    def depth(self, frame: CameraFrame, sparse: SparseDepthPoints | None) -> tuple[np.ndarray | None, dict]:
        """Metric depth (H, W) float32 (inf = no depth; edge pixels removed when masking) and info."""
        cfg = self.config
        disparity = predict_frame(self.depth_model, frame)
        bad = ~np.isfinite(disparity)
        info: dict = {"model": self.depth_model.name}
        if bad.any():  # inf -> NaN, once for the mask, the fit and the depth: no edge, no depth there
            info["n_nonfinite_disparity"] = int(bad.sum())
            disparity = np.where(bad, np.float32(np.nan), disparity)
        edges = None
        if cfg.edge_mask:
            edges = edge_mask(
                disparity,
                detector=cfg.edge_detector,
                dilation_px=cfg.edge_dilation_px,
                log_disparity=cfg.edge_log_disparity,
                threshold_scale=cfg.edge_threshold_scale,
                far_side_px=cfg.edge_far_side_px,
            )
            info["edge_frac"] = float(edges.mean())
        info.update(self.fit(disparity, sparse, edges))
        if self.last is None:
            info["empty"] = "no metric fit yet"
            return None, info
        scale, shift = self.last
        info.update(scale=scale, shift=shift)
        self.last_gain = self._gain(disparity.shape, scale, shift) if cfg.local_gain else None
        gain = None
        if self.last_gain is not None:
            gain = self.last_gain.full()
            info["gain_points"] = self.last_gain.n_points
            info["gain_abs_log_max"] = float(np.abs(self.last_gain.log_gain).max())
        sigma = self._inverse_depth_sigma(scale, shift, gain)
        if sigma is not None:
            info["inv_depth_sigma"] = sigma
        depth = disparity_to_depth(disparity, scale, shift, max_depth=cfg.max_depth, gain=gain)
        if edges is not None:
            depth[edges] = np.inf
        return depth, info

    def process(
        self, frame: CameraFrame, sparse: SparseDepthPoints | None, T_odom_cam: np.ndarray
    ) -> PointCloud:
        """One camera frame -> PointCloud (N, 3) float32 in odom (``T_odom_cam``: optical frame -> odom).

        ``info``: model, scale, shift, n_points (valid sparse points), fit_kept_previous, n_out,
        inv_depth_sigma (the residual sigma of the metric points, 1/m; the map's noise model), ...
        """
        cfg = self.config
        depth, info = self.depth(frame, sparse)
        self.last_depth = depth
        if depth is None:
            logger.debug("mono frame t=%.3f: %s", frame.t, info.get("reason"))
            return PointCloud(frame.t, "odom", np.zeros((0, 3), np.float32), "mono", None, info)
        pts, idx = backproject(
            depth, frame.intrinsics, T_odom_cam, max_depth=cfg.max_depth, stride=cfg.pixel_stride
        )
        labels = None if frame.labels is None else np.asarray(frame.labels).reshape(-1)[idx]
        info["n_out"] = int(len(pts))
        return PointCloud(frame.t, "odom", pts, "mono", labels, info)


def build_depth_model(config: MonoPerceptionConfig, **kwargs) -> DepthModel:
    """The depth model a config names: the stand-in, or Depth Anything V2 from ``model_path`` (an ``.onnx``
    path selects the ONNX Runtime backend)."""
    if config.depth_model == "standin":
        from stack.perception.mono.standin import SimulatedDepthModel

        return SimulatedDepthModel(**kwargs)
    from stack.perception.mono.depth_anything import DepthAnythingOnnx, DepthAnythingV2

    if config.model_path and config.model_path.endswith(".onnx"):
        return DepthAnythingOnnx(config.model_path, **kwargs)
    return DepthAnythingV2(config.model_path, input_size=config.input_size, **kwargs)
