"""The fast CDR path for the large byte arrays of ROS 2 messages.

Cyclone's Python binding encodes a ``sequence<uint8>`` element by element through ``struct`` (~100 ms for a
2 MB PointCloud2) and decodes it into a Python list. :func:`use_numpy_octets` swaps the machine of such a
field for one that writes the buffer of a numpy array in one copy and decodes into a numpy array viewing the
received bytes. The wire layout is unchanged: a 4-byte-aligned uint32 length, then the raw octets (CDR,
XCDR1 and XCDR2 alike), so the type information and what a ROS 2 peer sees are exactly those of the
generic field.
"""

from __future__ import annotations

import numpy as np
from cyclonedds.idl import IdlStruct, types
from cyclonedds.idl._machinery import PlainCdrV2SequenceOfPrimitiveMachine

#: struct code of the generic machine -> (IDL element type, numpy dtype)
_OCTETS = {"B": (types.uint8, np.uint8), "b": (types.int8, np.int8)}


class _NumpyOctetsMachine(PlainCdrV2SequenceOfPrimitiveMachine):
    """``sequence<uint8|int8>`` to and from numpy; key scanning is inherited from the generic machine."""

    def __init__(self, code: str) -> None:
        idl_type, dtype = _OCTETS[code]
        super().__init__(idl_type)
        self.dtype = np.dtype(dtype)

    def serialize(self, buffer, value, serialize_kind=None, key_enabled=None) -> None:  # noqa: ARG002
        if isinstance(value, np.ndarray):
            raw = np.ascontiguousarray(value).reshape(-1).view(np.uint8)
        elif isinstance(value, bytes | bytearray | memoryview):
            raw = np.frombuffer(value, dtype=np.uint8)
        else:
            raw = np.asarray(value, dtype=self.dtype).view(np.uint8)
        buffer.align(4)
        buffer.write("I", 4, raw.size)
        buffer.write_bytes(memoryview(raw))

    def deserialize(self, buffer, deserialize_kind=None, key_enabled=None) -> np.ndarray:  # noqa: ARG002
        buffer.align(4)
        n = buffer.read("I", 4)
        pos = buffer.tell()
        if pos + n > len(buffer._bytes):
            raise ValueError(f"CDR: an octet sequence of {n} bytes runs past the end of the sample")
        out = np.frombuffer(buffer._bytes, dtype=self.dtype, count=n, offset=pos)
        buffer.seek(pos + n)
        return out

    def default_initialize(self) -> np.ndarray:
        return np.zeros(0, dtype=self.dtype)


def use_numpy_octets(cls: type[IdlStruct], field: str) -> type[IdlStruct]:
    """Make ``cls.field`` (a top-level ``sequence[uint8]`` or ``sequence[int8]``) encode from and decode to
    a 1-D numpy array (any C-contiguous array, bytes or an int list is accepted when writing)."""
    idl = cls.__idl__
    idl.populate()
    old = idl.v1_machine.members_machines[field]
    if not isinstance(old, PlainCdrV2SequenceOfPrimitiveMachine) or old.code not in _OCTETS:
        raise TypeError(f"{cls.__name__}.{field} is not a sequence of uint8 / int8")
    for machine in (idl.v1_machine, idl.v2_machine):
        machine.members_machines[field] = _NumpyOctetsMachine(old.code)
    return cls
