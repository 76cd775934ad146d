"""The fast message path writes exactly the bytes of the stock mcap Writer."""

from __future__ import annotations

import io

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from ca_biped.logs.fast_writer import FastMessageWriter, fast_path_available


def _write(cls: type[Writer], chunk_size: int) -> bytes:
    out = io.BytesIO()
    w = cls(out, chunk_size=chunk_size, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
    w.start(profile="test", library="test")
    schema = w.register_schema("s", "jsonschema", b"{}")
    channels = [w.register_channel(f"/c{i}", "json", schema) for i in range(3)]
    for k in range(3000):
        channel = channels[k % 3]
        # Out-of-order times on one channel exercise the min/max bookkeeping.
        t = 10_000 + 1_000_000 * k + (500 if k % 7 == 0 else 0) - (800 if k % 11 == 0 else 0)
        w.add_message(channel, t, f'{{"k": {k}, "pad": "{"x" * (k % 50)}"}}'.encode(), t, k)
    w.add_metadata("m", {"a": "b"})
    w.finish()
    return out.getvalue()


@pytest.mark.parametrize("chunk_size", [4096, 1 << 20])
def test_fast_path_is_byte_identical(chunk_size: int) -> None:
    stock = _write(Writer, chunk_size)
    fast = _write(FastMessageWriter, chunk_size)
    assert fast == stock
    summary = make_reader(io.BytesIO(fast)).get_summary()
    assert summary is not None and summary.statistics.message_count == 3000


def test_fast_path_is_active_with_this_mcap() -> None:
    w = FastMessageWriter(io.BytesIO(), chunk_size=1024)
    assert fast_path_available(w)
