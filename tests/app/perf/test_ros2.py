"""`perf ros2`: the latency matching on hand-made timelines, and the whole benchmark with tiny counts on
loopback DDS (timings are not asserted)."""

from __future__ import annotations

import argparse

import pytest

from app.perf import ros2
from tests.stack.ros2.conftest import SESSION_DOMAIN


def test_latencies_follow_each_scan_to_its_costmap_and_the_first_twist_after_its_plan():
    # wall = mono + 1000; the runner started at wall 1000 (runner time 0)
    clouds = [(5.0, 1000.0), (5.1, 1000.1), (5.2, 1000.2)]  # (stamp, publish wall)
    costmaps = [  # (header stamp = the service's receipt, a little late; watcher receipt wall, mono)
        (1000.012, 1000.040, 0.040),
        (1000.115, 1000.150, 0.150),
        (1000.350, 1000.380, 0.380),
    ]
    # (costmap runner time = the cloud's receipt, bus mono); the third map's newest cloud is 150 ms old
    maps = [(0.010, 0.030), (0.115, 0.140), (0.350, 0.360)]
    plans = [0.050, 0.145, 0.160]  # the second map's first plan is at 0.145
    cmds = [0.055, 0.170]
    twists = [0.050, 0.060, 0.100, 0.175]
    lat = ros2.latencies(
        clouds, costmaps, maps=maps, plans=plans, cmds=cmds, twists=twists,
        period=0.1, wall_minus_mono=1000.0, wall_of_runner=1000.0,
        scans={0.010: 0.015, 0.115: 0.120, 0.350: 0.355}, bus_clouds={0.010: 0.022},
    )  # fmt: skip
    assert lat["receipt"] == pytest.approx([10.0, 15.0])
    # where the time goes, keyed by the receipt time each value carries (the third map matched no scan)
    assert lat["scan"] == pytest.approx([15.0, 20.0]) and lat["cloud"] == pytest.approx([22.0])
    assert lat["plan"] == pytest.approx([50.0, 45.0]) and lat["cmd"] == pytest.approx([55.0, 70.0])
    assert lat["map"] == pytest.approx([30.0, 40.0])
    assert lat["costmap"] == pytest.approx([40.0, 50.0])
    # scan 0: plan 0.050 -> cmd 0.055 -> twist 0.060; scan 1: plan 0.145 -> cmd 0.170 -> twist 0.175
    assert lat["cmd_vel"] == pytest.approx([60.0, 75.0])

    # a map that the next map overtakes before any plan drove nothing of its own; a map whose costmap
    # never arrived (only the second map's did) has no latency
    lat = ros2.latencies(
        clouds, costmaps[1:2], maps=maps, plans=[0.145], cmds=cmds, twists=twists,
        period=0.1, wall_minus_mono=1000.0, wall_of_runner=1000.0,
    )  # fmt: skip
    assert lat["costmap"] == pytest.approx([50.0]) and lat["cmd_vel"] == pytest.approx([75.0])
    lat = ros2.latencies(
        clouds, costmaps, maps=maps, plans=[0.145], cmds=cmds, twists=twists,
        period=0.1, wall_minus_mono=1000.0, wall_of_runner=1000.0,
    )  # fmt: skip
    assert len(lat["costmap"]) == 2 and lat["cmd_vel"] == pytest.approx([75.0])


@pytest.mark.slow
def test_tiny_run_reports_latencies_and_the_sweep():
    parser = argparse.ArgumentParser()
    ros2.add_arguments(parser)
    args = parser.parse_args(
        ["--seconds", "3", "--warmup", "0", "--lidar", "16x128", "--sweep", "20", "--sweep-count", "6"]
        + ["--domain", str(SESSION_DOMAIN)]
    )
    result = ros2.run(args)
    lat = result["latency"]
    assert lat["scans"] >= 20 and lat["costmaps"] > 0, result
    assert lat["scan_to_costmap_ms"]["n"] > 0 and lat["scan_to_costmap_ms"]["median"] > 0, result
    assert lat["scan_to_costmap_ms"]["median"] >= lat["scan_to_receipt_ms"]["median"], result
    assert lat["cloud_bytes"] % 32 == 0  # 32-byte points
    (row,) = result["sweep"]
    assert row["hz"] == 20.0 and row["sent"] == 6 and 0 < row["received"] <= row["sent"], result
    text = ros2.format_text(result)
    assert "scan -> costmap" in text and "target median <= 50 ms" in text and "of 6 received" in text
    assert lat["map_to_costmap_ms"]["n"] == lat["scan_to_costmap_ms"]["n"] and "outputs' share" in text
