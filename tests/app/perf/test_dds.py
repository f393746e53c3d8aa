"""`perf dds` runs and reports both codecs on the same 2 MB cloud (timings are not asserted)."""

from __future__ import annotations

import argparse

from app.perf import dds


def test_codec_report():
    parser = argparse.ArgumentParser()
    dds.add_arguments(parser)
    result = dds.run(parser.parse_args(["--repeats", "3", "--no-delivery"]))
    assert result["codec"]["bytes"] > 128 * 512 * 32
    assert "delivery" not in result
    text = dds.format_text(result)
    assert "ours (numpy)" in text and "Cyclone generic" in text
