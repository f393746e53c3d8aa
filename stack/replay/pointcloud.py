"""sensor_msgs/PointCloud2 -> :class:`DecodedCloud`: any field layout, point step, row padding and
organisation; x / y / z of any numeric datatype (float32 and float64 in practice)."""

from __future__ import annotations

import numpy as np

from stack.core import LidarScan
from stack.replay.errors import RecordingError
from stack.replay.types import DecodedCloud

#: PointField datatype codes -> numpy dtypes.
POINTFIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
#: Field names read as intensity, first match wins.
INTENSITY_FIELDS = ("intensity", "i")
#: A uint8 field of this name is read as the points' SemanticClass labels (what the recorder writes).
LABEL_FIELD = "label"


def header_stamp(msg: object) -> float:
    """Header stamp of a message, in seconds."""
    s = msg.header.stamp
    return float(s.sec) + float(s.nanosec) * 1e-9


def _frame(msg: object) -> str:
    return str(msg.header.frame_id).lstrip("/")


def _as_bytes(data: object) -> bytes | memoryview:
    if isinstance(data, bytes | bytearray | memoryview):
        return data
    return np.ascontiguousarray(data, dtype=np.uint8).data


def decode_pointcloud2(msg: object, topic: str = "") -> DecodedCloud:
    """Decode a PointCloud2; NaN / inf points and points exactly at the origin are dropped and counted.

    Raises :class:`RecordingError` (``no_xyz``) when x, y or z is missing and (``bad_message``) when the
    declared sizes do not fit the data.
    """
    t = header_stamp(msg)
    fields = {f.name: f for f in msg.fields}
    if not all(n in fields for n in ("x", "y", "z")):
        raise RecordingError(topic, t, f"PointCloud2 without x/y/z fields (has {sorted(fields)})", "no_xyz")
    wanted = ["x", "y", "z"] + [n for n in INTENSITY_FIELDS if n in fields][:1]
    label_field = LABEL_FIELD if LABEL_FIELD in fields and int(fields[LABEL_FIELD].datatype) == 2 else None
    if label_field:
        wanted.append(label_field)
    endian = ">" if msg.is_bigendian else "<"
    step, width, height = int(msg.point_step), int(msg.width), int(msg.height)
    formats, offsets = [], []
    for n in wanted:
        f = fields[n]
        if int(f.datatype) not in POINTFIELD_DTYPES:
            raise RecordingError(topic, t, f"field {n!r} has unknown datatype {f.datatype}", "bad_message")
        dt = np.dtype(endian + POINTFIELD_DTYPES[int(f.datatype)])
        if int(f.offset) + dt.itemsize > step:
            raise RecordingError(
                topic, t, f"field {n!r} at offset {f.offset} overruns point_step {step}", "bad_message"
            )
        formats.append(dt)
        offsets.append(int(f.offset))
    row_step = int(getattr(msg, "row_step", 0)) or width * step
    raw = _as_bytes(msg.data)
    if row_step < width * step or len(raw) < row_step * height:
        raise RecordingError(
            topic,
            t,
            f"{len(raw)} data bytes do not hold {height} rows of {width} points "
            f"(point_step {step}, row_step {row_step})",
            "bad_message",
        )
    dtype = np.dtype({"names": wanted, "formats": formats, "offsets": offsets, "itemsize": step})
    rows = np.frombuffer(raw, dtype=np.uint8, count=row_step * height).reshape(height, row_step)
    packed = np.ascontiguousarray(rows[:, : width * step]).reshape(-1)
    pts_struct = np.frombuffer(packed.data, dtype=dtype, count=width * height)
    xyz = np.stack([pts_struct[n].astype(np.float64) for n in ("x", "y", "z")], axis=1)
    finite = np.all(np.isfinite(xyz), axis=1)
    zero = finite & np.all(xyz == 0.0, axis=1)
    keep = finite & ~zero
    has_intensity = len(wanted) > 3 and wanted[3] != label_field
    intensity = pts_struct[wanted[3]][keep].astype(np.float32) if has_intensity else None
    labels = pts_struct[label_field][keep].astype(np.uint8) if label_field else None
    scan = LidarScan(t=t, frame=_frame(msg), points=xyz[keep].astype(np.float32), labels=labels)
    return DecodedCloud(
        scan=scan,
        intensity=intensity,
        dropped_nonfinite=int(np.count_nonzero(~finite)),
        dropped_zero=int(np.count_nonzero(zero)),
    )
