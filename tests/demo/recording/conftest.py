"""A short walk recorded once for the recording tests: its run and its page on disk."""

from __future__ import annotations

import base64
import re

import msgspec
import pytest
import zstandard

from dcm_stepping.demo.experiments.scenarios import scenario_config
from dcm_stepping.demo.recording.headless import record_scenario
from dcm_stepping.demo.recording.writer import write_recording

WALK_S = 4.0  # the first step lifts off before 2 s


@pytest.fixture(scope="session")
def walk_recording(tmp_path_factory):
    """(RecordedRun, path of its HTML page) of `walk` for `WALK_S` seconds."""
    recorded = record_scenario(scenario_config("walk", duration_s=WALK_S))
    path = tmp_path_factory.mktemp("recording") / "walk.html"
    write_recording(path, [recorded.track], "walk")
    return recorded, path


def recorded_messages(page: str) -> dict:
    """The recording inside a page written by `write_recording`, decoded as viser's client does:
    base64, then an 8-byte size and a zstd stream, then an 8-byte length and msgpack."""
    match = re.search(r'window\.__VISER_EMBED_DATA__="([A-Za-z0-9+/=]+)"', page)
    assert match is not None, "no embedded recording in the page"
    raw = base64.b64decode(match.group(1))
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=1 << 30)
    length = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8 : 8 + length])
