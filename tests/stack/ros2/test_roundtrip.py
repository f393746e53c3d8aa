"""A 2 MB PointCloud2 (128 x 512 points of 32 bytes) over loopback DDS to a participant in another process
and back, and that process's endpoints as discovery announces them."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from stack.ros2.msgs import Header, PointCloud2, PointField
from stack.ros2.node import Ros2Node, stamp
from stack.ros2.qos import RELIABLE

ROOT = Path(__file__).resolve().parents[3]
PEER = Path(__file__).with_name("echo_peer.py")


def _cloud() -> PointCloud2:
    rng = np.random.default_rng(7)
    names = ("x", "y", "z", "intensity", "t", "reflectivity", "ring", "ambient")
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32) for i, n in enumerate(names)]
    data = rng.integers(0, 256, size=128 * 512 * 32, dtype=np.uint8)
    return PointCloud2(
        header=Header(stamp=stamp(1_700_000_000.123456789), frame_id="os_sensor"),
        height=128, width=512, fields=fields, is_bigendian=False, point_step=32, row_step=32 * 512,
        data=data, is_dense=True,
    )  # fmt: skip


def _wait(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def test_cloud_round_trip_between_two_processes(dds_config):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    peer = subprocess.Popen(
        [sys.executable, str(PEER), str(dds_config.domain_id)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, text=True,
    )  # fmt: skip
    try:
        assert peer.stdout.readline().strip() == "ready"
        with Ros2Node(dds_config) as node:
            got: list[tuple[PointCloud2, float]] = []
            arrived = threading.Event()

            def on_back(msg: PointCloud2, rx: float) -> None:
                got.append((msg, rx))
                arrived.set()

            sub = node.subscribe("/ros2wire_test/cloud_back", PointCloud2, RELIABLE, on_back)
            out = node.publisher("/ros2wire_test/cloud_out", PointCloud2, RELIABLE)

            def peer_seen() -> bool:
                remote = [e for e in node.endpoints() if not e.local]
                return (
                    {("pub", "rt/ros2wire_test/cloud_back"), ("sub", "rt/ros2wire_test/cloud_out")}
                    <= {(e.kind, e.topic) for e in remote}
                    and out.matched() == 1
                    and sub.matched() == 1
                )

            assert _wait(peer_seen, 10.0), "the peer's endpoints were not discovered over loopback"
            remote = {(e.kind, e.topic): e for e in node.endpoints() if not e.local}
            echo = remote[("pub", "rt/ros2wire_test/cloud_back")]
            assert echo.type_name == "sensor_msgs::msg::dds_::PointCloud2_"
            assert (echo.reliability, echo.durability, echo.history, echo.depth) == (
                "reliable", "volatile", "keep_last", 10,
            )  # fmt: skip

            cloud = _cloud()
            sent = time.monotonic()
            out.publish(cloud)
            assert arrived.wait(10.0), "no echo of the 2 MB cloud came back"
            back, rx = got[0]
            assert rx >= sent
            assert isinstance(back.data, np.ndarray) and back.data.dtype == np.uint8
            assert back.data.tobytes() == cloud.data.tobytes()
            assert (back.height, back.width, back.point_step, back.row_step) == (128, 512, 32, 32 * 512)
            assert back.header == cloud.header and back.fields == cloud.fields and back.is_dense
    finally:
        peer.stdin.close()
        peer.wait(timeout=10)
    assert peer.returncode == 0
