"""A faster per-message path for the ``mcap`` package's :class:`~mcap.writer.Writer`.

Everything about the file (header, schemas, channels, chunking, zstd compression, message
indexes, statistics, summary, footer) stays the ``mcap`` package's. Only
``Writer.add_message`` is replaced by an equivalent that packs the Message record with one
``struct.pack`` call instead of six buffered writes and a seek-back; at the log rate that
call is most of the logging cost.

It reaches into the ``mcap`` writer's private state (name-mangled attributes of
``Writer`` and the ``ChunkBuilder``), so :func:`fast_path_available` checks that the
installed version has them, and ``tests/test_mcap_fast.py`` checks that the output is
byte-identical to the stock ``add_message``; when either fails the stock method is used.
"""

from __future__ import annotations

import struct
from typing import Any

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

__all__ = ["FastMessageWriter", "fast_path_available"]

# opcode u8, record length u64, channel id u16, sequence u32, log time u64, publish time u64
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED_LENGTH = 2 + 4 + 8 + 8
_OPCODE_MESSAGE = int(Opcode.MESSAGE)


def fast_path_available(writer: Writer) -> bool:
    """True when ``writer`` has the private state the fast path relies on."""
    builder = getattr(writer, "_Writer__chunk_builder", None)
    return (
        hasattr(writer, "_Writer__statistics")
        and hasattr(writer, "_Writer__maybe_finalize_chunk")
        and builder is not None
        and all(
            hasattr(builder, name)
            for name in ("message_indices", "record_writer", "num_messages", "message_end_time")
        )
        and hasattr(builder.record_writer, "_buffer")
    )


class FastMessageWriter(Writer):
    """:class:`mcap.writer.Writer` with a leaner ``add_message`` (same bytes out)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._fast = fast_path_available(self)

    def add_message(
        self,
        channel_id: int,
        log_time: int,
        data: bytes,
        publish_time: int,
        sequence: int = 0,
    ) -> None:
        if not self._fast:
            super().add_message(channel_id, log_time, data, publish_time, sequence)
            return
        # Statistics, as Writer.add_message keeps them.
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        # The chunk builder's bookkeeping, as ChunkBuilder.add_message keeps it.
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        if builder.num_messages == 0 or log_time < builder.message_start_time:
            builder.message_start_time = log_time
        if log_time > builder.message_end_time:
            builder.message_end_time = log_time
        buffer = builder.record_writer._buffer
        index = builder.message_indices.get(channel_id)
        if not index:
            index = MessageIndex(channel_id=channel_id, records=[])
            builder.message_indices[channel_id] = index
        index.records.append((log_time, buffer.tell()))
        builder.num_messages += 1
        buffer.write(
            _MESSAGE_HEADER.pack(
                _OPCODE_MESSAGE,
                _MESSAGE_FIXED_LENGTH + len(data),
                channel_id,
                sequence,
                log_time,
                publish_time,
            )
        )
        buffer.write(data)
        self._Writer__maybe_finalize_chunk()  # type: ignore[attr-defined]
