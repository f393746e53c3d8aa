"""DDS: CDR encode / decode of a 128 x 512 PointCloud2 (2 MB) and its delivery over loopback DDS.

Codec: ``stack.ros2.msgs.PointCloud2`` (numpy path for ``data``) against the same type with Cyclone's
generic ``sequence<uint8>`` machine (``data`` a Python list), median ms of ``--repeats`` calls each way.
Delivery: a second process publishes ``--count`` clouds at ``--hz`` with the SENSOR profile (best effort,
keep last 5) on the loopback configuration; this process subscribes and counts what arrives, with the
latency from the publisher's stamp (wall clock, one machine) to the subscriber's callback.

JSON: ``{"codec": {"ours_serialize_ms", "ours_deserialize_ms", "generic_serialize_ms",
"generic_deserialize_ms", "bytes"}, "delivery": {"hz", "sent", "received", "latency_median_ms",
"latency_p99_ms", "domain_id"}}``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from app.perf._timing import median, time_ms

# stack.ros2 (and the DDS library) load when the benchmark runs, not whenever the CLI starts

ROOT = Path(__file__).resolve().parents[2]
TOPIC = "/perf_dds/points"


def _cloud(seed: int = 0):
    from stack.ros2.msgs import Header, PointCloud2, PointField

    names = ("x", "y", "z", "intensity", "t", "reflectivity", "ring", "ambient")
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32) for i, n in enumerate(names)]
    data = np.random.default_rng(seed).integers(0, 256, 128 * 512 * 32, dtype=np.uint8)
    return PointCloud2(
        header=Header(frame_id="lidar"), height=128, width=512, fields=fields, point_step=32,
        row_step=32 * 512, data=data, is_dense=True,
    )  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=20, help="timed calls per codec direction (ours)")
    parser.add_argument("--hz", type=float, default=10.0, help="publish rate of the delivery test")
    parser.add_argument("--count", type=int, default=50, help="clouds published in the delivery test")
    parser.add_argument("--domain", type=int, default=201, help="DDS domain id of the delivery test")
    parser.add_argument("--no-delivery", action="store_true", help="codec timings only")


def _codec(repeats: int) -> dict:
    from cyclonedds.idl import make_idl_struct

    from stack.ros2.msgs import PointCloud2

    # PointCloud2 with Cyclone's generic machines: a type of its own, same fields and type name
    generic_cls = make_idl_struct(
        "GenericPointCloud2", PointCloud2.__idl_typename__, dict(PointCloud2.__annotations__)
    )
    cloud = _cloud()
    raw = cloud.serialize()
    generic = generic_cls(**{f: getattr(cloud, f) for f in cloud.__dataclass_fields__})
    generic.data = cloud.data.tolist()
    assert generic.serialize() == raw  # same bytes on the wire
    few = max(3, repeats // 5)
    return {
        "bytes": len(raw),
        "ours_serialize_ms": median(time_ms(cloud.serialize, repeats=repeats)),
        "ours_deserialize_ms": median(time_ms(lambda: PointCloud2.deserialize(raw), repeats=repeats)),
        "generic_serialize_ms": median(time_ms(generic.serialize, repeats=few, warmup=1)),
        "generic_deserialize_ms": median(
            time_ms(lambda: generic_cls.deserialize(raw), repeats=few, warmup=1)
        ),
    }


def publish(domain_id: int, hz: float, count: int) -> None:
    """The publishing process: wait for a matched reader, then ``count`` clouds at ``hz``."""
    from stack.ros2.config import loopback_config
    from stack.ros2.msgs import PointCloud2
    from stack.ros2.node import Ros2Node, stamp
    from stack.ros2.qos import SENSOR

    with Ros2Node(loopback_config(domain_id), name="perf_dds_pub") as node:
        pub = node.publisher(TOPIC, PointCloud2, SENSOR)
        end = time.monotonic() + 20.0
        while pub.matched() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        clouds = [_cloud(i % 4) for i in range(4)]
        t0 = time.monotonic()
        for i in range(count):
            time.sleep(max(0.0, t0 + i / hz - time.monotonic()))
            c = clouds[i % 4]
            c.header.stamp = stamp(time.time())
            pub.publish(c)
        time.sleep(1.0)  # let the last fragments arrive before the participant goes


def _delivery(domain_id: int, hz: float, count: int) -> dict:
    from stack.ros2.config import loopback_config
    from stack.ros2.msgs import PointCloud2
    from stack.ros2.node import Ros2Node, to_seconds
    from stack.ros2.qos import SENSOR

    latencies: list[float] = []
    lock = threading.Lock()

    def on_cloud(msg: PointCloud2, _rx: float) -> None:
        with lock:
            latencies.append((time.time() - to_seconds(msg.header.stamp)) * 1000.0)

    with Ros2Node(loopback_config(domain_id), name="perf_dds_sub") as node:
        node.subscribe(TOPIC, PointCloud2, SENSOR, on_cloud)
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        code = f"from app.perf.dds import publish; publish({domain_id}, {hz}, {count})"
        subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=60 + count / hz)
        time.sleep(0.5)
    lat = np.asarray(latencies)
    return {
        "domain_id": domain_id,
        "hz": hz,
        "sent": count,
        "received": int(lat.size),
        "latency_median_ms": float(np.median(lat)) if lat.size else float("nan"),
        "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else float("nan"),
    }


def run(args: argparse.Namespace) -> dict:
    out = {"codec": _codec(args.repeats)}
    if not args.no_delivery:
        out["delivery"] = _delivery(args.domain, args.hz, args.count)
    return out


def format_text(result: dict) -> str:
    c = result["codec"]
    lines = [
        f"PointCloud2 128 x 512 x 32 B ({c['bytes'] / 1e6:.2f} MB), CDR median ms:",
        f"  ours (numpy)     serialize {c['ours_serialize_ms']:8.2f}   "
        f"deserialize {c['ours_deserialize_ms']:8.2f}",
        f"  Cyclone generic  serialize {c['generic_serialize_ms']:8.2f}   "
        f"deserialize {c['generic_deserialize_ms']:8.2f}",
    ]
    if "delivery" in result:
        d = result["delivery"]
        lines.append(
            f"loopback DDS, SENSOR QoS, {d['hz']:g} Hz: {d['received']} of {d['sent']} received, latency "
            f"median {d['latency_median_ms']:.1f} ms, p99 {d['latency_p99_ms']:.1f} ms"
        )
    return "\n".join(lines)
