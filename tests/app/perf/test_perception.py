from __future__ import annotations

import argparse

import numpy as np

from app.perf import perception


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
    # the attribution analyses live in tools/, outside the product's report
    assert "phantom_causes" not in r and "phantom_edge_bands" not in sob
    text = perception.format_text(r)
    assert "phantoms removed" in text and "where the sobel pair's phantoms lie" not in text


def test_perf_perception_has_no_research_options():
    parser = argparse.ArgumentParser()
    perception.add_arguments(parser)
    assert "--dilations" not in parser.format_help()
