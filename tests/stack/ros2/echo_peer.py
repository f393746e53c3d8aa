"""A second DDS participant in its own process for the loopback tests: it echoes every PointCloud2 it
receives on ``/ros2wire_test/cloud_out`` back on ``/ros2wire_test/cloud_back`` until its stdin closes.

Usage: ``python echo_peer.py DOMAIN_ID`` (prints ``ready`` once its endpoints exist).
"""

from __future__ import annotations

import sys

from stack.ros2.config import loopback_config
from stack.ros2.msgs import PointCloud2
from stack.ros2.node import Ros2Node
from stack.ros2.qos import RELIABLE


def main() -> None:
    with Ros2Node(loopback_config(int(sys.argv[1])), name="echo_peer") as node:
        back = node.publisher("/ros2wire_test/cloud_back", PointCloud2, RELIABLE)
        node.subscribe("/ros2wire_test/cloud_out", PointCloud2, RELIABLE, lambda msg, _rx: back.publish(msg))
        sys.stdout.write("ready\n")
        sys.stdout.flush()
        sys.stdin.read()


if __name__ == "__main__":
    main()
