"""The fast message path writes exactly the bytes of the stock mcap Writer."""

from __future__ import annotations

import io

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from ca_biped.logs.fast_writer import FastMessageWriter, fast_path_available


def _messages(channels: list[int]) -> list[tuple[int, int, bytes, int, int]]:
    out = []
    for k in range(3000):
        channel = channels[k % 3]
        # Out-of-order times on one channel exercise the min/max bookkeeping.
        t = 10_000 + 1_000_000 * k + (500 if k % 7 == 0 else 0) - (800 if k % 11 == 0 else 0)
        out.append((channel, t, f'{{"k": {k}, "pad": "{"x" * (k % 50)}"}}'.encode(), t, k))
    return out


def _write(cls: type[Writer], chunk_size: int, batches: list[int] | None = None) -> bytes:
    """A file of 3000 messages: added one by one, or (``batches``: their sizes, cycled)
    with ``FastMessageWriter.add_messages``, with flushes between some batches."""
    out = io.BytesIO()
    w = cls(out, chunk_size=chunk_size, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
    w.start(profile="test", library="test")
    schema = w.register_schema("s", "jsonschema", b"{}")
    messages = _messages([w.register_channel(f"/c{i}", "json", schema) for i in range(3)])
    if batches is None:
        for message in messages:
            w.add_message(*message)
    else:
        assert isinstance(w, FastMessageWriter)
        start, k = 0, 0
        while start < len(messages):
            size = batches[k % len(batches)]
            w.add_messages(messages[start : start + size])
            start, k = start + size, k + 1
            if k % 5 == 0:
                w.flush()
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


@pytest.mark.parametrize("chunk_size", [4096, 1 << 20])
@pytest.mark.parametrize("batches", [[1], [7], [250, 3, 64], [3000]])
def test_bulk_adding_is_byte_identical(chunk_size: int, batches: list[int]) -> None:
    """add_messages writes what add_message writes message by message (chunks ending inside
    a batch included), and a flush between batches ends a chunk as it would between
    messages."""
    stock = io.BytesIO()
    w = Writer(stock, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    w.start(profile="test", library="test")
    schema = w.register_schema("s", "jsonschema", b"{}")
    messages = _messages([w.register_channel(f"/c{i}", "json", schema) for i in range(3)])
    start, k = 0, 0
    while start < len(messages):
        size = batches[k % len(batches)]
        for message in messages[start : start + size]:
            w.add_message(*message)
        start, k = start + size, k + 1
        if k % 5 == 0:
            w.flush()
    w.add_metadata("m", {"a": "b"})
    w.finish()
    assert _write(FastMessageWriter, chunk_size, batches) == stock.getvalue()


def test_fast_path_is_active_with_this_mcap() -> None:
    w = FastMessageWriter(io.BytesIO(), chunk_size=1024)
    assert fast_path_available(w)
