"""Wire compatibility of every ROS 2 message type against rosbags' CDR codec (an independent implementation
of ROS 2's message encoding): our bytes decode with rosbags to the same values, rosbags' bytes decode with
ours to the same values, and the two encodings are byte-identical."""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Nodetype

from stack.ros2.msgs import MESSAGE_TYPES, OccupancyGrid, PointCloud2, ros_type_name

TS = get_typestore(Stores.ROS2_HUMBLE)
_NP = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
    "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}  # fmt: skip
_INT_RANGE = {
    "byte": (0, 127), "char": (0, 127), "int8": (-128, 127), "uint8": (0, 255), "int16": (-32768, 32767),
    "uint16": (0, 65535), "int32": (-(2**31), 2**31 - 1), "uint32": (0, 2**32 - 1),
}  # fmt: skip
# ``byte`` (IDL octet) is one byte on the wire either way; rosbags reads it signed, ours unsigned: 0..127
_FLOATS = [math.nan, math.inf, -math.inf, -0.0, 1e300, -2.5e-310, 3.14159, 0.1]


def _value(rng: random.Random, base: str):
    if base == "string":
        return rng.choice(["", "a", "odom", "base_link_é", "x" * rng.randint(1, 9)])
    if base == "bool":
        return rng.random() < 0.5
    if base == "float64":
        return rng.choice(_FLOATS)
    if base == "float32":
        return float(np.float32(rng.choice([*_FLOATS[:4], 0.05, -1.25e4])))
    lo, hi = _INT_RANGE[base]
    return rng.choice([lo, hi, rng.randint(lo, hi)])


def _sample(name: str, rng: random.Random, empty: bool):
    """One of our messages of ``name`` with random, alignment-unfriendly contents (or all defaults)."""
    cls = MESSAGE_TYPES[name]
    if empty:
        return cls()
    kw = {}
    for fname, (node, desc) in TS.fielddefs[name][1]:
        if node == Nodetype.BASE:
            kw[fname] = _value(rng, desc[0])
        elif node == Nodetype.NAME:
            kw[fname] = _sample(desc, rng, False)
        else:
            (sub_node, sub_desc), length = desc
            n = length if node == Nodetype.ARRAY else rng.choice([0, 1, 3, 5])
            if sub_node == Nodetype.NAME:
                kw[fname] = [_sample(sub_desc, rng, rng.random() < 0.3) for _ in range(n)]
            elif sub_desc[0] in ("uint8", "int8") and node == Nodetype.SEQUENCE:
                n = rng.choice([1, 3, 7, 513])
                kw[fname] = np.array([_value(rng, sub_desc[0]) for _ in range(n)], dtype=_NP[sub_desc[0]])
            else:
                kw[fname] = [_value(rng, sub_desc[0]) for _ in range(n)]
    return cls(**kw)


def _to_rosbags(name: str, msg):
    kw = {}
    for fname, (node, desc) in TS.fielddefs[name][1]:
        v = getattr(msg, fname)
        if node == Nodetype.NAME:
            kw[fname] = _to_rosbags(desc, v)
        elif node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (sub_node, sub_desc), _ = desc
            if sub_node == Nodetype.NAME:
                kw[fname] = [_to_rosbags(sub_desc, x) for x in v]
            else:
                kw[fname] = np.asarray(list(v) if isinstance(v, bytes) else v, dtype=_NP[sub_desc[0]])
        else:
            kw[fname] = v
    return TS.types[name](**kw)


def _plain(v):
    if dataclasses.is_dataclass(v):  # rosbags' classes also carry the constants and __msgtype__ as fields
        names = [f.name for f in dataclasses.fields(v) if not f.name.isupper() and f.name != "__msgtype__"]
        return {n: _plain(getattr(v, n)) for n in names}
    if isinstance(v, bytes):  # Cyclone decodes a fixed uint8 array (Gid.data) as bytes
        return list(v)
    if isinstance(v, np.ndarray | list | tuple):
        return [_plain(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
    return a == b and type(a) is type(b)


def test_every_ros_type_is_covered_with_rosidl_field_order():
    assert set(MESSAGE_TYPES) <= set(TS.fielddefs)
    for name, cls in MESSAGE_TYPES.items():
        assert ros_type_name(cls) == name
        assert cls.__idl_typename__ == f"{name.split('/')[0]}::msg::dds_::{name.split('/')[-1]}_"
        assert [f.name for f in dataclasses.fields(cls)] == [f for f, _ in TS.fielddefs[name][1]], name


@pytest.mark.parametrize("empty", [False, True], ids=["filled", "defaults"])
@pytest.mark.parametrize("name", sorted(MESSAGE_TYPES))
def test_bytes_match_rosbags_both_ways(name, empty):
    cls = MESSAGE_TYPES[name]
    for seed in range(1 if empty else 4):
        msg = _sample(name, random.Random(f"{name}{seed}"), empty)
        ours = msg.serialize()
        theirs = bytes(TS.serialize_cdr(_to_rosbags(name, msg), name))
        # rosbags pads the sample to 4 bytes (as a DDS writer does); the payloads are otherwise identical
        assert theirs[: len(ours)] == ours and len(theirs) - len(ours) < 4
        assert _same(_plain(TS.deserialize_cdr(ours, name)), _plain(msg))
        back = cls.deserialize(theirs)
        assert _same(_plain(back), _plain(msg))


@pytest.mark.parametrize("cls", [PointCloud2, OccupancyGrid], ids=lambda c: c.__name__)
def test_octet_fields_decode_to_numpy_and_accept_bytes_and_shaped_arrays(cls):
    dtype = np.int8 if cls is OccupancyGrid else np.uint8
    grid = (np.arange(12) * 37 - 6).astype(dtype).reshape(3, 4)
    from_array = cls(data=grid).serialize()
    assert cls.deserialize(from_array).data.dtype == dtype
    np.testing.assert_array_equal(cls.deserialize(from_array).data, grid.reshape(-1))
    assert cls(data=grid.tobytes()).serialize() == from_array
    assert cls(data=grid.reshape(-1).tolist()).serialize() == from_array
    # a structured (non-byte) array goes out as its raw bytes
    pts = np.zeros(3, dtype=[("x", "<f4"), ("i", "u1")])
    pts["x"] = [1.0, -2.0, np.nan]
    assert cls.deserialize(cls(data=pts).serialize()).data.tobytes() == pts.tobytes()


def test_truncated_octet_sequence_is_refused():
    raw = PointCloud2(data=np.arange(100, dtype=np.uint8)).serialize()
    with pytest.raises(Exception, match="past the end|unpack|buffer"):
        PointCloud2.deserialize(raw[:-60])
