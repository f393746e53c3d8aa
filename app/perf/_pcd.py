"""A small reader of PCD v0.7 files (``ascii``, ``binary``, ``binary_compressed`` with LZF) for benchmarks."""

from __future__ import annotations

from pathlib import Path

import numpy as np

_TYPES = {("F", 4): np.float32, ("F", 8): np.float64, ("U", 1): np.uint8, ("U", 2): np.uint16,
          ("U", 4): np.uint32, ("I", 1): np.int8, ("I", 2): np.int16, ("I", 4): np.int32}  # fmt: skip


def lzf_decompress(data: bytes, size: int) -> bytes:
    """Decompress LZF (liblzf's format): literal runs and back-references into the output."""
    out = bytearray(size)
    i = o = 0
    n = len(data)
    while i < n:
        ctrl = data[i]
        i += 1
        if ctrl < 32:  # literal run of ctrl + 1 bytes
            length = ctrl + 1
            out[o : o + length] = data[i : i + length]
            i += length
            o += length
            continue
        length = ctrl >> 5
        if length == 7:
            length += data[i]
            i += 1
        ref = o - ((ctrl & 0x1F) << 8) - data[i] - 1
        i += 1
        length += 2
        if ref + length <= o:
            out[o : o + length] = out[ref : ref + length]
        else:  # overlapping copy: byte by byte
            for k in range(length):
                out[o + k] = out[ref + k]
        o += length
    if o != size:
        raise ValueError(f"LZF stream decompressed to {o} bytes, expected {size}")
    return bytes(out)


def read_pcd(path: str | Path) -> dict[str, np.ndarray]:
    """Fields of a PCD file as 1-D arrays (``{"x": ..., "y": ..., "z": ...}`` for an xyz cloud)."""
    raw = Path(path).read_bytes()
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = raw.index(b"\n", pos)
        line = raw[pos:end].decode("ascii").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        header[key.upper()] = values
        if key.upper() == "DATA":
            break
    names = header["FIELDS"]
    sizes = [int(s) for s in header["SIZE"]]
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(names))]
    dtypes = [_TYPES[(t, s)] for t, s in zip(header["TYPE"], sizes, strict=True)]
    n = int(header["POINTS"][0])
    mode = header["DATA"][0]
    body = raw[pos:]
    if mode == "ascii":
        table = np.loadtxt(body.decode("ascii").splitlines(), ndmin=2)
        return {name: table[:, k].astype(dt) for k, (name, dt) in enumerate(zip(names, dtypes, strict=True))}
    if mode == "binary":
        record = np.dtype(
            [(nm, dt, (c,)) if c > 1 else (nm, dt) for nm, dt, c in zip(names, dtypes, counts, strict=True)]
        )
        arr = np.frombuffer(body, dtype=record, count=n)
        return {nm: np.array(arr[nm]) for nm in names}
    if mode != "binary_compressed":
        raise ValueError(f"unsupported PCD DATA mode {mode!r}")
    compressed, size = np.frombuffer(body[:8], dtype="<u4")
    data = lzf_decompress(body[8 : 8 + int(compressed)], int(size))
    out = {}
    offset = 0
    for nm, dt, s, c in zip(
        names, dtypes, sizes, counts, strict=True
    ):  # column-major: one field after another
        out[nm] = np.frombuffer(data, dtype=dt, count=n * c, offset=offset).copy()
        offset += n * s * c
    return out
