from __future__ import annotations

import argparse

import numpy as np

from app.perf import perception


def test_perf_perception_quick_reports_the_issue_keys_and_where_phantoms_lie():
    parser = argparse.ArgumentParser()
    perception.add_arguments(parser)
    args = parser.parse_args(
        ["--quick", "--no-network", "--worlds", "medium", "--calib-seeds", "1", "--dilations", "30"]
    )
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
    # every phantom has one surface and one edge band, with and without the mask
    for split in ("phantom_surfaces", "phantom_edge_bands"):
        assert sum(v["unmasked"] for v in sob[split].values()) == before
        assert sum(v["masked"] for v in sob[split].values()) == after
        assert np.isclose(sum(v["share"] for v in sob[split].values()), 1.0)
    bands = sob["phantom_edge_bands"]
    # the mask acts at the borders: it removes far more of the points next to a true discontinuity
    assert bands["0-4px"]["points_removed_frac"] > 0.2
    assert bands[">12px"]["points_removed_frac"] < 0.02
    assert np.isclose(r["phantom_removed_bound_12px"], 1 - bands[">12px"]["share"])
    assert "where the sobel pair's phantoms lie" in perception.format_text(r)
    # a wider mask removes more phantoms and more of the true obstacle points
    wide = r["detectors"]["sobel_d30"]
    assert wide["phantom_removed_frac"] > sob["phantom_removed_frac"]
    assert wide["obstacle_kept_frac"] < sob["obstacle_kept_frac"] - 0.1
    assert "30 px: phantoms removed" in perception.format_text(r)
