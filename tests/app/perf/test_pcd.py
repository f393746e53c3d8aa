"""The benchmarks' PCD reader and its LZF decompressor."""

from __future__ import annotations

import numpy as np
import pytest

from app.perf._pcd import lzf_decompress, read_pcd


def test_lzf_literals_and_overlapping_back_references() -> None:
    # literal "abc", then a back-reference of length 7 at distance 3 (overlapping): "abcabcabca"
    stream = bytes([2]) + b"abc" + bytes([(5 << 5) | 0, 2])
    assert lzf_decompress(stream, 10) == b"abcabcabca"
    with pytest.raises(ValueError):
        lzf_decompress(stream, 11)


def test_ascii_pcd(tmp_path) -> None:
    path = tmp_path / "a.pcd"
    path.write_text(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"
    )
    cloud = read_pcd(path)
    np.testing.assert_array_equal(cloud["y"], [2.0, 5.0])
    assert cloud["x"].dtype == np.float32


def test_isprs_binary_compressed_sample(shared_data) -> None:
    folder = shared_data / "real" / "isprs_filtertest"
    cloud = read_pcd(folder / "samp11-utm.pcd")
    ground = read_pcd(folder / "samp11-utm-ground.pcd")
    assert len(cloud["x"]) == 38010 and len(ground["z"]) == 21786
    assert 5.12e5 < cloud["x"].min() < cloud["x"].max() < 5.13e5  # UTM 32U eastings
    assert 200.0 < cloud["z"].min() < cloud["z"].max() < 500.0
