from __future__ import annotations

import argparse

import numpy as np

from app.perf import perception
from stack.core import CameraFrame
from stack.core.messages import CameraIntrinsics


def test_perf_perception_quick_reports_the_product_metrics():
    parser = argparse.ArgumentParser()
    perception.add_arguments(parser)
    args = parser.parse_args(["--quick", "--no-network", "--worlds", "medium", "--calib-seeds", "1"])
    r = perception.run(args)
    for key in (
        "standin_oracle_absrel",
        "standin_oracle_delta1",
        "absrel",
        "phantom_removed_frac",
        "obstacle_kept_frac",
        "post_network_ms",
    ):
        assert np.isfinite(r[key]), key
    assert r["frames"] > 0
    assert 0.05 < r["standin_oracle_absrel"] < 0.15 and r["absrel"] < 0.12
    sob = r["detectors"]["sobel"]
    before, after = sob["phantom_points"]["unmasked"], sob["phantom_points"]["masked"]
    assert before > after > 0
    assert np.isclose(r["phantom_removed_frac"], 1 - after / before)
    ob_before, ob_after = sob["obstacle_points"]["unmasked"], sob["obstacle_points"]["masked"]
    assert ob_before >= ob_after > 0 and np.isclose(r["obstacle_kept_frac"], ob_after / ob_before)
    assert set(r["detectors"]) == set(perception.PAIRS)
    # the blur band's figure is the per-distance histogram's, and the histograms hold every phantom
    hist = sob["phantom_edge_px"]
    assert (sum(hist["unmasked"]), sum(hist["masked"])) == (before, after)
    band = perception.BLUR_BAND_PX
    in_u, in_m = sum(hist["unmasked"][: band + 1]), sum(hist["masked"][: band + 1])
    assert np.isclose(r["blur_phantom_removed_frac"], 1 - in_m / in_u)
    assert r["blur_target_met"] == (r["blur_phantom_removed_frac"] >= 0.8 and r["obstacle_kept_frac"] >= 0.9)
    # the attribution analyses live in tools/, outside the product's report
    assert "phantom_causes" not in r and "phantom_edge_bands" not in sob
    text = perception.format_text(r)
    assert "phantoms removed" in text and "where the sobel pair's phantoms lie" not in text
    assert "blur-band target" in text


def test_edge_bins_and_band_figures_on_a_known_step():
    depth = np.full((20, 40), 10.0, np.float32)
    depth[:, 20:] = 4.0  # a true discontinuity between columns 19 and 20
    frame = CameraFrame(
        t=0.0,
        frame="cam",
        rgb=np.zeros((20, 40, 3), np.uint8),
        depth=depth,
        intrinsics=CameraIntrinsics(width=40, height=20),
    )
    bins = perception.edge_bins(frame).reshape(20, 40)
    assert bins[5, 19] == 0 and bins[5, 16] == 3 and bins[5, 39] == 19
    flat = CameraFrame(
        t=0.0,
        frame="cam",
        rgb=frame.rgb,
        depth=np.full_like(depth, 10.0),
        intrinsics=CameraIntrinsics(width=40, height=20),
    )
    assert np.all(perception.edge_bins(flat) == perception.EDGE_BINS + 1)  # no discontinuity anywhere
    # 10 phantoms at 0-2 px (8 removed), 30 at 20 px (none removed): within 2 px 0.8 removed, 0.25 of all
    unmasked = np.zeros(perception.EDGE_BINS + 2, int)
    masked = unmasked.copy()
    unmasked[[0, 2, 20]] = (4, 6, 30)
    masked[[2, 20]] = (2, 30)
    removed, share = perception.band_figures(masked, unmasked, 2)
    assert np.isclose(removed, 0.8) and np.isclose(share, 0.25)
    assert np.isclose(perception.band_figures(masked, unmasked, 1)[0], 1.0)
    assert np.isclose(perception.band_figures(masked, unmasked, 30)[0], 0.2)


def test_perf_perception_has_no_research_options():
    parser = argparse.ArgumentParser()
    perception.add_arguments(parser)
    assert "--dilations" not in parser.format_help()
