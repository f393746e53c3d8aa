"""Write small ROS 1 / ROS 2 recordings with rosbags for the replay tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

TS2 = get_typestore(Stores.ROS2_HUMBLE)
TS1 = get_typestore(Stores.ROS1_NOETIC)


def header(t: float, frame: str, ros1: bool = False) -> object:
    ts = TS1 if ros1 else TS2
    stamp = ts.types["builtin_interfaces/msg/Time"](sec=int(t), nanosec=round((t - int(t)) * 1e9))
    if ros1:
        return ts.types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
    return ts.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def cloud(
    t: float,
    points: np.ndarray,
    *,
    dtype: str = "<f4",
    point_step: int | None = None,
    height: int = 1,
    row_pad: int = 0,
    intensity: np.ndarray | None = None,
    names=("x", "y", "z"),
    ros1: bool = False,
) -> object:
    """A PointCloud2 of (N, 3) points: ``dtype`` per coordinate, padding to ``point_step``, ``height`` rows
    with ``row_pad`` bytes after each, intensity as float32 after the coordinates."""
    ts = TS1 if ros1 else TS2
    size = np.dtype(dtype).itemsize
    fields = [(n, i * size, dtype) for i, n in enumerate(names)]
    if intensity is not None:
        fields.append(("intensity", 3 * size, "<f4"))
    natural = max(off + np.dtype(d).itemsize for _, off, d in fields)
    step = point_step or natural
    rec = np.zeros(
        len(points),
        dtype=np.dtype(
            {
                "names": [f[0] for f in fields],
                "formats": [f[2] for f in fields],
                "offsets": [f[1] for f in fields],
                "itemsize": step,
            }
        ),
    )
    for i, n in enumerate(names):
        rec[n] = points[:, i]
    if intensity is not None:
        rec["intensity"] = intensity
    width = len(points) // height
    rows = np.frombuffer(rec.tobytes(), np.uint8).reshape(height, width * step)
    data = np.hstack([rows, np.full((height, row_pad), 0xAB, np.uint8)]).reshape(-1)
    code = {"<f4": 7, "<f8": 8, ">f4": 7, ">f8": 8}
    PF = ts.types["sensor_msgs/msg/PointField"]
    return ts.types["sensor_msgs/msg/PointCloud2"](
        header=header(t, "os1", ros1),
        height=height,
        width=width,
        fields=[PF(name=n, offset=o, datatype=code[d], count=1) for n, o, d in fields],
        is_bigendian=dtype.startswith(">"),
        point_step=step,
        row_step=width * step + row_pad,
        data=data,
        is_dense=False,
    )


def image(t: float, pixels: np.ndarray, encoding: str, frame: str = "cam") -> object:
    arr = np.ascontiguousarray(pixels)
    h, w = arr.shape[:2]
    return TS2.types["sensor_msgs/msg/Image"](
        header=header(t, frame),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=arr.nbytes // h,
        data=np.frombuffer(arr.tobytes(), np.uint8),
    )


def write_ros2(path: Path, messages: list[tuple[str, str, float, object]]) -> Path:
    """A rosbag2 folder (MCAP storage) of (topic, msgtype, log time s, message); returns the folder."""
    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, msgtype, t, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS2)
            w.write(conns[topic], round(t * 1e9), TS2.serialize_cdr(msg, msgtype))
    return path


def write_ros1(path: Path, messages: list[tuple[str, str, float, object]]) -> Path:
    with Writer1(path) as w:
        conns = {}
        for topic, msgtype, t, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS1)
            w.write(conns[topic], round(t * 1e9), TS1.serialize_ros1(msg, msgtype))
    return path
