"""A faster per-message path for the ``mcap`` package's :class:`~mcap.writer.Writer`.

Everything about the file (header, schemas, channels, chunking, compression, message
indexes, statistics, summary, footer) stays the ``mcap`` package's. Only
``Writer.add_message`` is replaced by an equivalent that packs the Message record with one
``struct.pack`` call instead of six buffered writes and a seek-back, and
:meth:`FastMessageWriter.add_messages` adds many messages in one call (the rollout writer
adds a chunk's messages at once).

It reaches into the ``mcap`` writer's private state (name-mangled attributes of
``Writer`` and the ``ChunkBuilder``), so :func:`fast_path_available` checks that the
installed version has them, and ``tests/test_mcap_fast.py`` checks that the output is
byte-identical to the stock ``add_message``; when either fails the stock method is used.
"""

from __future__ import annotations

import itertools
import operator
import struct
from collections.abc import Sequence
from typing import Any

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

__all__ = ["FastMessageWriter", "fast_path_available"]


class _MessageIndex(MessageIndex):
    """A MessageIndex that writes itself with one ``struct.pack`` (the stock ``write`` makes
    two calls per message); the same bytes."""

    def write(self, stream: Any) -> None:
        records = self.records
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write(
            struct.pack(
                f"<HI{2 * len(records)}Q",
                self.channel_id,
                16 * len(records),
                *itertools.chain.from_iterable(records),
            )
        )
        stream.finish_record()


# opcode u8, record length u64, channel id u16, sequence u32, log time u64, publish time u64
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED_LENGTH = 2 + 4 + 8 + 8
_OPCODE_MESSAGE = int(Opcode.MESSAGE)
_LOG_TIME = operator.itemgetter(1)  # of an add_messages tuple
_DATA = operator.itemgetter(2)


def fast_path_available(writer: Writer) -> bool:
    """True when ``writer`` has the private state the fast path relies on."""
    builder = getattr(writer, "_Writer__chunk_builder", None)
    return (
        hasattr(writer, "_Writer__statistics")
        and isinstance(getattr(writer, "_Writer__chunk_size", None), int)
        and hasattr(writer, "_Writer__maybe_finalize_chunk")
        and builder is not None
        and all(
            hasattr(builder, name)
            for name in ("message_indices", "record_writer", "num_messages", "message_end_time")
        )
        and hasattr(builder.record_writer, "_buffer")
    )


class FastMessageWriter(Writer):
    """:class:`mcap.writer.Writer` with a leaner ``add_message`` and a bulk
    ``add_messages`` (same bytes out)."""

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
        self._add_one(channel_id, log_time, data, publish_time, sequence)

    def add_messages(
        self, messages: Sequence[tuple[int, int, bytes | memoryview, int, int]]
    ) -> None:
        """``add_message(channel_id, log_time, data, publish_time, sequence)`` for each
        tuple, in order: the same bytes. When the messages fit in the open chunk (the chunk
        cannot end among them) they are written with one write and the bookkeeping is done
        once; otherwise one by one."""
        if not self._fast:
            for channel_id, log_time, data, publish_time, sequence in messages:
                super().add_message(channel_id, log_time, bytes(data), publish_time, sequence)
            return
        if not messages:
            return
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        buffer = builder.record_writer._buffer
        offset = buffer.tell()
        size = (9 + _MESSAGE_FIXED_LENGTH) * len(messages) + sum(map(len, map(_DATA, messages)))
        if offset + size > self._Writer__chunk_size:  # type: ignore[attr-defined]
            for message in messages:
                self._add_one(*message)
            return
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        counts = stats.channel_message_counts
        indices = builder.message_indices
        pack = _MESSAGE_HEADER.pack
        parts: list[bytes | memoryview] = []
        for channel_id, log_time, data, publish_time, sequence in messages:
            index = indices.get(channel_id)
            if not index:
                index = indices[channel_id] = _MessageIndex(channel_id=channel_id, records=[])
            index.records.append((log_time, offset))
            length = _MESSAGE_FIXED_LENGTH + len(data)
            parts.append(
                pack(_OPCODE_MESSAGE, length, channel_id, sequence, log_time, publish_time)
            )
            parts.append(data)
            offset += 9 + length
            counts[channel_id] += 1
        buffer.write(b"".join(parts))
        # Statistics and the chunk builder's times, as Writer.add_message and
        # ChunkBuilder.add_message keep them message by message.
        times = list(map(_LOG_TIME, messages))
        first, last = min(times), max(times)
        if stats.message_count == 0 or first < stats.message_start_time:
            stats.message_start_time = first
        stats.message_end_time = max(stats.message_end_time, last)
        stats.message_count += len(messages)
        if builder.num_messages == 0 or first < builder.message_start_time:
            builder.message_start_time = first
        builder.message_end_time = max(builder.message_end_time, last)
        builder.num_messages += len(messages)

    def _add_one(
        self,
        channel_id: int,
        log_time: int,
        data: bytes | memoryview,
        publish_time: int,
        sequence: int,
    ) -> None:
        """One message, exactly as Writer.add_message adds it (the fast path)."""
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
            index = _MessageIndex(channel_id=channel_id, records=[])
            builder.message_indices[channel_id] = index
        offset = buffer.tell()
        index.records.append((log_time, offset))
        builder.num_messages += 1
        length = _MESSAGE_FIXED_LENGTH + len(data)
        buffer.write(
            _MESSAGE_HEADER.pack(
                _OPCODE_MESSAGE, length, channel_id, sequence, log_time, publish_time
            )
            + data
        )
        # Writer.__maybe_finalize_chunk ends the chunk once it exceeds chunk_size; calling it
        # only then (it checks again) saves a call per message.
        if offset + 9 + length > self._Writer__chunk_size:  # type: ignore[attr-defined]
            self._Writer__maybe_finalize_chunk()  # type: ignore[attr-defined]
