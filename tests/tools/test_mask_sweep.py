"""tools.mask_sweep: the grid of mask variants and its argument checks (no frames rendered)."""

from __future__ import annotations

import pytest

from app.perf import perception
from tools import mask_sweep


def test_grid_names_every_variant_and_runs_the_default_as_sobel():
    args = mask_sweep.build_parser().parse_args(["--thresholds", "0.5,1", "--dilations", "3,7"])
    grid = mask_sweep.variants(args)
    assert list(grid) == ["sobel", "t0.5_d3_f4", "t0.5_d7_f4", "t1_d7_f4"]  # t1_d3_f4 is the default
    assert grid["sobel"] == perception.PIPELINES["sobel"]
    v = grid["t0.5_d7_f4"]
    assert (v.edge_threshold_scale, v.edge_dilation_px, v.edge_far_side_px) == (0.5, 7, 4)


@pytest.mark.parametrize("argv", [["--thresholds", "0"], ["--dilations", "31"], ["--far-sides", ""]])
def test_out_of_range_values_are_refused(argv):
    with pytest.raises(SystemExit):
        mask_sweep.build_parser().parse_args(argv)
