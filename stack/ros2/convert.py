"""rosbags message objects -> the DDS message types, so the recorder's encoders (``stack.recording``) serve
the live topics too: one encoding of each stack type, whether it goes to an MCAP file or onto DDS."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np


def to_idl(msg: Any, types: Mapping[str, type]) -> Any:
    """A rosbags message (``__msgtype__`` = ``pkg/msg/Type``) as the class ``types`` holds for its type,
    field by field (nested messages and sequences too). uint8 / int8 arrays stay numpy (the DDS types'
    fast path); other arrays become lists."""
    cls = types[msg.__msgtype__]
    kwargs = {}
    for f in dataclasses.fields(cls):
        if not f.init or f.name.startswith("__") or f.name.isupper():
            continue
        kwargs[f.name] = _value(getattr(msg, f.name), types)
    return cls(**kwargs)


def _value(v: Any, types: Mapping[str, type]) -> Any:
    if hasattr(v, "__msgtype__"):
        return to_idl(v, types)
    if isinstance(v, np.ndarray):
        return v if v.dtype in (np.uint8, np.int8) else v.tolist()
    if isinstance(v, list | tuple):
        return [_value(x, types) for x in v]
    return v
