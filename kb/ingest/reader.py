"""Reading ROS 2 MCAP logs strictly, or salvaging what is readable (``recover=True``).

Strict mode refuses a log at its first problem with an :class:`LogError` that names the problem and the
byte offset (or the message): empty file, not MCAP, an opcode that is not an MCAP record, a record whose
length runs past the end, a Footer anywhere but just before the closing magic, a missing closing magic,
a chunk whose CRC, size or compression is broken, a data-section CRC mismatch, a summary section whose
CRC does not match, whose records do not parse or that disagrees with the data section (statistics,
channels, schemas), a message that does not decode, a log time past 2^63 - 1 ns, log times going
backwards, a topic whose type cannot be known (no schema). Everything the official ``mcap`` reader
checks with ``validate_crcs=True`` is checked here too (tests/kb/ingest/test_damaged_logs.py runs both on
the same damaged files). Ingest reads the whole log before writing anything, so a refused log leaves the
store untouched.

Recover mode keeps every message that reads cleanly and counts what is lost. It reads the summary first
(when the end of the file is intact) for the channels and schemas a lost chunk declared and for the
chunk index; at a framing error (a broken opcode or length) it resynchronizes on the next chunk that
parses and passes its CRC, and it counts the messages it skipped from their MessageIndex records, so
message indices after the damage stay those of the intact file; a truncated file keeps the complete
messages of its cut-off chunk. The log's identity time (:attr:`LogReader.identity_time`) comes from the
summary or the first chunk's head, not from the first message read, so a salvaged copy is the same log.

The records are parsed here rather than through ``mcap.reader`` because errors must carry offsets and a
bad chunk must be skippable, and for speed: the file is memory-mapped and record heads and the messages
inside chunks are read with ``struct`` in place (mcap's stream reader makes a Python call per field,
which was a third of ingest time); the other record classes are mcap's own.
"""
from __future__ import annotations

import io
import mmap
import os
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, MessageIndex,
                          Schema, Statistics)
from mcap.stream_reader import CRCValidationError
from mcap_ros2.decoder import DecoderFactory

from kb.errors import InputError
from kb.ingest import cdr

MAGIC = b"\x89MCAP0\r\n"


class LogError(InputError):
    """A log that cannot be read as it is. ``str()`` is ``FILE: problem at offset N``."""

    def __init__(self, path: str, problem: str, offset: int | None = None) -> None:
        self.problem, self.offset = problem, offset
        super().__init__(problem if offset is None else f"{problem} at offset {offset}", source=path)


class LogMessage(NamedTuple):
    """One message record, undecoded. ``index`` is its position among all the log's messages (file order),
    ``channel_index`` its position among its channel's messages (``tidy:messageIndex``). A tuple rather
    than a dataclass: a 41-day memory makes ~50k of them, and a frozen dataclass costs ~3x to build."""

    index: int
    channel_index: int
    topic: str
    type: str
    log_time: int
    offset: int  # of the record, or of the chunk that holds it
    data: bytes
    channel_id: int


@dataclass
class ReadReport:
    """What a read kept and lost (recover mode); ``problems`` holds one line per thing lost."""

    messages: int = 0
    lost_messages: int = 0
    lost_bytes: int = 0
    lost_unknown: bool = False  # a truncated tail may have held messages nobody can count
    problems: list[str] = field(default_factory=list)

    @property
    def damaged(self) -> bool:
        return bool(self.problems)


class ReaderBase:
    """What every log reader does at a problem and with each message it keeps (``path``, ``recover``,
    ``report`` and the times are the reader's)."""

    path: str
    recover: bool
    report: ReadReport
    start_time: int | None   # the earliest log time kept
    first_time: int | None   # the log time of the first message read
    _last_time: int | None   # the latest log time kept: the log's end time

    def _keep(self, log_time: int) -> None:
        if self._last_time is None or log_time > self._last_time:
            self._last_time = log_time
        if self.first_time is None:
            self.first_time = log_time
        if self.start_time is None or log_time < self.start_time:
            self.start_time = log_time
        self.report.messages += 1

    def _fail(self, problem: str, offset: int | None = None, *, lost: int = 0,
              bytes_lost: int = 0, uncountable: bool = False) -> None:
        """Raise in strict mode; in recover mode record the loss and carry on."""
        if not self.recover:
            raise LogError(self.path, problem, offset)
        self.report.lost_messages += lost
        self.report.lost_bytes += bytes_lost
        self.report.lost_unknown |= uncountable
        self.report.problems.append(problem if offset is None else f"{problem} at offset {offset}")


class LogReader(ReaderBase):
    """Iterate a log's messages in file order; decode the ones a caller needs with :meth:`decode`."""

    def __init__(self, path: str | os.PathLike[str], *, recover: bool = False) -> None:
        self.path = str(path)
        self.recover = recover
        self.report = ReadReport()
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.start_time: int | None = None   # the earliest log time kept
        self.first_time: int | None = None   # the log time of the first message read
        self._stats_start: int | None = None  # the summary's message_start_time
        self._first_chunk_start: int | None = None  # of the file's first chunk, read before any damage
        self._factory = DecoderFactory()
        self._decoders: dict[int, Callable[[bytes], Any]] = {}
        self._values: dict[int, Callable[[bytes], Any]] = {}
        self._fast: dict[int, bool] = {}
        self._last_time: int | None = None  # the latest log time kept: the log's end time
        self._next_index = 0
        self._channel_counts: dict[int, int] = {}
        self._channel_last: dict[int, int] = {}
        self._untyped_reported: set[int] = set()
        self._typed: dict[int, tuple[str, str]] = {}  # channel id -> (topic, type), once both are known

    @property
    def end_time(self) -> int | None:
        return self._last_time

    @property
    def identity_time(self) -> int | None:
        """The log's start time as the file itself records it, the same for a damaged copy as for the
        intact file where the damage allows: the summary's statistics (message_start_time), else the first
        chunk's start time (its record head), else the first message read. For a log written in time
        order (every recorder; the simulated home) the three agree on the intact file."""
        for value in (self._stats_start, self._first_chunk_start, self.first_time):
            if value is not None:
                return value
        return None

    # -- reading ----------------------------------------------------------------------------------------
    def __iter__(self) -> Iterator[LogMessage]:
        size = os.path.getsize(self.path)
        if size == 0:
            raise LogError(self.path, "empty file (0 bytes), not an MCAP log")
        with open(self.path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            if buf[:len(MAGIC)] != MAGIC:
                # Salvage takes a damaged leading magic when the file still ends as an MCAP file does:
                # the records after it are as readable as in any other damaged log.
                if not (self.recover and size >= 2 * len(MAGIC) and buf[size - len(MAGIC):] == MAGIC):
                    raise LogError(self.path, "not an MCAP file (bad magic bytes)", 0)
                self._fail("damaged magic bytes", 0, bytes_lost=len(MAGIC))
            yield from self._records(buf, size)

    def _records(self, buf: mmap.mmap, size: int) -> Iterator[LogMessage]:
        """Top-level records, parsed in place (struct on the mapped file; mcap's stream reader costs a
        Python call per field). Strict mode checks every record's opcode and length, the chunk CRCs and
        sizes, the data-section CRC (over the bytes before ``DataEnd``), the summary section (its records,
        its CRC, its statistics against what was read), the Footer's place and the closing magic.

        Recover mode reads the summary first (from the end of the file, when that is intact) for the
        channels and schemas that a lost chunk may have declared and for the message counts; at a
        framing error it resynchronizes on the next chunk that parses and passes its CRC, and counts the
        messages of what it skipped from their message indexes."""
        summary = self._summary(buf, size)
        for record in summary.records if summary is not None else ():
            if isinstance(record, Statistics) and record.message_count:
                self._stats_start = record.message_start_time
        if summary is not None and self.recover:
            for record in summary.records:
                if isinstance(record, Schema):
                    self.schemas.setdefault(record.id, record)
                elif isinstance(record, Channel):
                    self.channels.setdefault(record.id, record)
        skipping_chunk_at: int | None = None
        counted_skip = False
        first = True
        data_end_at: int | None = None
        offset = len(MAGIC)
        while True:
            if offset >= size:
                self._fail("truncated: the file ends before the MCAP footer", offset, uncountable=True)
                break
            if size - offset < 9:
                self._fail("truncated inside a record header", offset, bytes_lost=size - offset,
                           uncountable=True)
                break
            opcode, length = _RECORD_HEAD(buf, offset)
            body_at = offset + 9
            problem = None
            if first and opcode != Opcode.HEADER:
                if not self.recover:
                    raise LogError(self.path, f"not an MCAP file (first record is {_opcode_name(opcode)}, "
                                              "not a Header)", offset)
                problem = f"damaged Header record (read as {_opcode_name(opcode)})"
            elif opcode not in _KNOWN_OPCODES:
                problem = f"{_opcode_name(opcode)} record: not an MCAP record (corrupted framing)"
            elif length > size - body_at:
                left = size - body_at
                problem = (f"truncated: {_opcode_name(opcode)} record of {length} bytes runs past the end "
                           f"of the file ({left} bytes left)")
                if summary is not None:  # the end is intact: the length is what is broken
                    problem = (f"corrupted {_opcode_name(opcode)} record: its length ({length} bytes) runs "
                               "past the end of the file")
            elif opcode == Opcode.FOOTER and body_at + length != size - len(MAGIC):
                problem = (f"Footer record {size - len(MAGIC) - body_at - length} bytes before the end of "
                           "the file (corrupted framing)")
            elif opcode in _DATA_OPCODES and data_end_at is not None:
                problem = f"{_opcode_name(opcode)} record after DataEnd, in the summary section"
            first = False
            if problem is not None:
                if not self.recover:
                    raise LogError(self.path, problem, offset)
                if opcode == Opcode.CHUNK and length > size - body_at and summary is None:
                    # A cut-off file: the chunk's head decompresses; keep its complete messages.
                    self._fail(problem, offset, bytes_lost=size - offset, uncountable=True)
                    yield from self._salvage_chunk(buf[body_at:size], offset)
                    break
                resume = self._resync(buf, size, offset, summary, problem)
                if resume is None:
                    break
                offset = resume
                continue
            here, offset = offset, body_at + length
            if skipping_chunk_at is not None and opcode != Opcode.MESSAGE_INDEX:
                # A log written without message indexes cannot say how much the chunk held.
                self.report.lost_unknown |= not counted_skip
                skipping_chunk_at = None
            if opcode == Opcode.MESSAGE_INDEX and skipping_chunk_at is None:
                continue  # only needed to count a skipped chunk; the data CRC covers it anyway
            if opcode == Opcode.DATA_END:
                crc_before = zlib.crc32(memoryview(buf)[:here])
            try:
                record = _parse(opcode, buf[body_at:offset] if length else b"")
                if isinstance(record, Message) and record.log_time > _MAX_TIME:
                    raise McapError(f"log time {record.log_time} ns is past the year 2262")
            except Exception as err:  # noqa: BLE001 - any parse failure of a record is corruption
                problem = f"corrupted {_opcode_name(opcode)} record ({_why(err)})"
                if opcode == Opcode.CHUNK and self.recover:  # its length may be what is broken
                    resume = self._resync(buf, size, here, summary, problem)
                    if resume is None:
                        break
                    offset = resume
                    continue
                self._fail(problem, here, bytes_lost=9 + length, lost=opcode == Opcode.MESSAGE)
                if opcode == Opcode.MESSAGE:
                    self._next_index += 1
                continue
            if isinstance(record, Header):
                self.header = record
            elif isinstance(record, Schema):
                if data_end_at is None:
                    self.schemas[record.id] = record
            elif isinstance(record, Channel):
                if data_end_at is None:
                    self.channels[record.id] = record
            elif isinstance(record, Message):
                m = self._message(record.channel_id, record.log_time, record.data, here)
                if m is not None:
                    yield m
            elif isinstance(record, Chunk):
                if self._first_chunk_start is None and not self.report.problems and self._next_index == 0:
                    self._first_chunk_start = record.message_start_time
                try:
                    inner = _chunk_records(record)
                except CRCValidationError as err:
                    self._fail(f"corrupted chunk (CRC mismatch: expected {err.expected:#010x}, "
                               f"computed {err.actual:#010x})", here, bytes_lost=9 + length)
                    skipping_chunk_at, counted_skip = here, False
                    continue
                except Exception as err:  # noqa: BLE001 - decompression or inner-record failure
                    self._fail(f"corrupted chunk ({_why(err)})", here, bytes_lost=9 + length)
                    skipping_chunk_at, counted_skip = here, False
                    continue
                for item in inner:
                    if type(item) is tuple:
                        if item[1] > _MAX_TIME:
                            self._fail(f"message {self._next_index} has a log time past the year 2262 "
                                       f"({item[1]} ns)", here, lost=1)
                            self._next_index += 1
                            self._channel_counts[item[0]] = self._channel_counts.get(item[0], 0) + 1
                            continue
                        m = self._message(item[0], item[1], item[2], here)
                        if m is not None:
                            yield m
                    elif isinstance(item, Schema):
                        self.schemas[item.id] = item
                    elif isinstance(item, Channel):
                        self.channels[item.id] = item
            elif isinstance(record, MessageIndex):
                # The index of a skipped chunk says how many messages it held: keep indices stable.
                n = len(record.records)
                counted_skip = True
                self._next_index += n
                self._channel_counts[record.channel_id] = self._channel_counts.get(record.channel_id, 0) + n
                self.report.lost_messages += n
            elif isinstance(record, DataEnd):
                data_end_at = here
                if record.data_section_crc not in (0, crc_before):
                    self._fail(f"data section CRC mismatch (expected {record.data_section_crc:#010x}, "
                               f"computed {crc_before:#010x}): the file is corrupted before this point",
                               here)
            elif isinstance(record, Footer):
                if data_end_at is None:
                    self._fail("the log has no DataEnd record before its Footer", here)
                break
        self._check_summary(summary)

    # -- the summary section ----------------------------------------------------------------------------
    def _summary(self, buf: mmap.mmap, size: int) -> "_Summary | None":
        """The summary section, read from the end of the file; None when there is none or (recover mode)
        when the end is damaged. Strict mode refuses a missing closing magic, a broken Footer, a summary
        whose CRC does not match or whose records do not parse."""
        footer_at = size - len(MAGIC) - 9 - 20
        if size < len(MAGIC) * 2 + 29 or buf[size - len(MAGIC):] != MAGIC:
            self._fail("truncated: the file does not end with the MCAP closing magic", max(size - len(MAGIC), 0),
                       uncountable=True) if not self.recover else None
            return None
        opcode, length = _RECORD_HEAD(buf, footer_at)
        if opcode != Opcode.FOOTER or length != 20:
            if not self.recover:
                raise LogError(self.path, "no Footer record before the closing magic", footer_at)
            return None
        footer = Footer.read(ReadDataStream(io.BytesIO(buf[footer_at + 9:footer_at + 29])))
        if footer.summary_start == 0:
            return _Summary(footer, [])
        if not (len(MAGIC) < footer.summary_start <= footer_at
                and (footer.summary_offset_start == 0
                     or footer.summary_start <= footer.summary_offset_start <= footer_at)):
            if not self.recover:
                raise LogError(self.path, f"the Footer points outside the file (summary at "
                                          f"{footer.summary_start})", footer_at)
            return None
        if footer.summary_crc != 0:
            crc = zlib.crc32(memoryview(buf)[footer.summary_start:footer_at + 9 + 16])
            if crc != footer.summary_crc:
                if not self.recover:
                    raise LogError(self.path, f"summary CRC mismatch (expected {footer.summary_crc:#010x}, "
                                              f"computed {crc:#010x})", footer.summary_start)
                return None
        records: list = []
        p = footer.summary_start
        while p < footer_at:
            opcode, length = _RECORD_HEAD(buf, p) if footer_at - p >= 9 else (0, 0)
            if opcode not in _KNOWN_OPCODES or p + 9 + length > footer_at:
                if not self.recover:
                    raise LogError(self.path, "corrupted summary section (a record runs past the Footer)", p)
                return None
            try:
                record = _summary_record(opcode, buf[p + 9:p + 9 + length])
            except Exception as err:  # noqa: BLE001 - a summary record that does not parse
                if not self.recover:
                    raise LogError(self.path, f"corrupted {_opcode_name(opcode)} record in the summary "
                                              f"({_why(err)})", p) from None
                return None
            if record is not None:
                records.append(record)
            p += 9 + length
        return _Summary(footer, records)

    def _check_summary(self, summary: "_Summary | None") -> None:
        """Strict mode: the summary agrees with the data section (statistics, schemas, channels)."""
        if summary is None:
            return
        for record in summary.records:
            if isinstance(record, Statistics):
                read = self._next_index
                if read != record.message_count:
                    if self.recover:
                        missing = record.message_count - read
                        if missing > 0 and self.report.lost_unknown:
                            # The summary counts what a damaged stretch held.
                            self.report.lost_messages += missing
                            self._next_index = record.message_count
                    else:
                        self._fail(f"the summary counts {record.message_count} messages, the data section "
                                   f"holds {read}")
            elif isinstance(record, Channel) and not self.recover:
                known = self.channels.get(record.id)
                if known is None or (known.topic, known.schema_id) != (record.topic, record.schema_id):
                    self._fail(f"the summary's channel {record.id} ({record.topic}) is not the data "
                               "section's")
            elif isinstance(record, Schema) and not self.recover:
                known = self.schemas.get(record.id)
                if known is None or (known.name, known.data) != (record.name, record.data):
                    self._fail(f"the summary's schema {record.id} ({record.name}) is not the data section's")

    def _resync(self, buf: mmap.mmap, size: int, at: int, summary: "_Summary | None", problem: str) -> int | None:
        """Recover mode, at a framing error at ``at``: record it and return the offset of the next chunk
        that reads (None: nothing readable after it), counting the messages skipped where their indexes
        say how many."""
        resume = self._next_chunk(buf, size, at + 1, summary)
        counted = self._count_skipped(buf, summary, at, resume)
        self._fail(problem + (f"; resynchronized at the chunk at offset {resume}" if resume is not None
                              else "; no readable chunk after it"), at,
                   bytes_lost=(resume if resume is not None else size) - at, uncountable=not counted)
        return resume

    def _next_chunk(self, buf: mmap.mmap, size: int, start: int, summary: "_Summary | None") -> int | None:
        """The offset of the first chunk at or after ``start`` that parses and passes its CRC (recover)."""
        if summary is not None:
            candidates: Iterator[int] = iter(sorted(r.chunk_start_offset for r in summary.records
                                                    if isinstance(r, ChunkIndex) and r.chunk_start_offset >= start))
        else:
            def scan() -> Iterator[int]:
                p = start
                while True:
                    p = buf.find(b"\x06", p)
                    if p < 0:
                        return
                    yield p
                    p += 1
            candidates = scan()
        for p in candidates:
            if size - p < 9:
                return None
            opcode, length = _RECORD_HEAD(buf, p)
            if opcode != Opcode.CHUNK or length < 40 or length > size - p - 9:
                continue
            try:
                chunk = _parse(Opcode.CHUNK, buf[p + 9:p + 9 + length])
                if not isinstance(chunk, Chunk) or chunk.uncompressed_crc == 0:
                    continue  # without a CRC a random hit cannot be told from a chunk
                _chunk_records(chunk)
            except Exception:  # noqa: BLE001 - not a chunk after all
                continue
            return p
        return None

    def _count_skipped(self, buf: mmap.mmap, summary: "_Summary | None", start: int, resume: int | None) -> bool:
        """Count the messages of the chunks between ``start`` and ``resume`` from their message indexes
        (the summary's chunk index says where those are), so that later messages keep the indices they
        have in the intact file. False when a skipped chunk cannot be counted."""
        if summary is None:
            return False
        end = resume if resume is not None else len(buf)
        skipped = [r for r in summary.records if isinstance(r, ChunkIndex) and start <= r.chunk_start_offset < end]
        if not skipped and resume is not None:
            return True
        for chunk in skipped:
            for channel_id, at in chunk.message_index_offsets.items():
                try:
                    opcode, length = _RECORD_HEAD(buf, at)
                    if opcode != Opcode.MESSAGE_INDEX:
                        return False
                    record = MessageIndex.read(ReadDataStream(io.BytesIO(buf[at + 9:at + 9 + length])))
                except Exception:  # noqa: BLE001 - the index is damaged too
                    return False
                n = len(record.records)
                self._next_index += n
                self._channel_counts[channel_id] = self._channel_counts.get(channel_id, 0) + n
                self.report.lost_messages += n
        return resume is not None

    def _salvage_chunk(self, partial: bytes, offset: int) -> Iterator[LogMessage]:
        if self._first_chunk_start is None and self._next_index == 0 and len(partial) >= 8:
            self._first_chunk_start = struct.unpack_from("<Q", partial)[0]  # the head survives the cut
        try:
            data = _partial_chunk_records(partial)
        except Exception:  # noqa: BLE001 - nothing readable in the chunk head
            return
        inner = ReadDataStream(io.BytesIO(data))
        while len(data) - inner.count >= 9:
            opcode, length = inner.read1(), inner.read8()
            if length > len(data) - inner.count:
                break
            try:
                record = _parse(opcode, inner.read(length) if length else b"")
            except Exception:  # noqa: BLE001 - the cut fell inside this record
                break
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Message):
                m = self._message(record.channel_id, record.log_time, record.data, offset)
                if m is not None:
                    yield m

    def _message(self, channel_id: int, log_time: int, data: bytes, offset: int) -> LogMessage | None:
        """The message as a :class:`LogMessage`, or None when it is lost (recover mode; strict raises)."""
        index = self._next_index
        self._next_index += 1
        channel_index = self._channel_counts.get(channel_id, 0)
        self._channel_counts[channel_id] = channel_index + 1
        known = self._typed.get(channel_id)
        if known is None:
            channel = self.channels.get(channel_id)
            if channel is None:
                self._fail(f"message {index} is on channel {channel_id}, which the log never declares",
                           offset, lost=1)
                return None
            schema = self.schemas.get(channel.schema_id)
            if schema is None or not schema.name:
                if channel.id not in self._untyped_reported or not self.recover:
                    self._untyped_reported.add(channel.id)
                    why = "no schema" if channel.schema_id == 0 else f"schema {channel.schema_id} is not in the log"
                    self._fail(f"topic {channel.topic} has an unknown type ({why}), message {index}", offset, lost=1)
                else:
                    self.report.lost_messages += 1
                return None
            known = self._typed[channel_id] = (channel.topic, schema.name)
        # MCAP does not promise one global time order (writers interleave topics), but a recorder receives
        # each topic in order: a channel whose log time goes backwards has a broken clock or was spliced.
        last = self._channel_last.get(channel_id)
        if last is not None and log_time < last:
            self._fail(f"log time goes backwards at message {index} on {known[0]} "
                       f"({log_time} ns < {last} ns)", offset, lost=1)
            return None
        self._channel_last[channel_id] = log_time
        self._keep(log_time)
        return LogMessage(index, channel_index, known[0], known[1], log_time, offset, data, channel_id)

    # -- decoding ---------------------------------------------------------------------------------------
    def fast_cdr(self, channel_id: int) -> bool:
        """True when the channel's messages are CDR in the standard (Humble) layout, so the hand-written
        decoders of :mod:`kb.ingest.cdr` (and ingest's shortcuts over raw bytes) apply."""
        fast = self._fast.get(channel_id)
        if fast is None:
            channel = self.channels[channel_id]
            schema = self.schemas[channel.schema_id]
            fast = self._fast[channel_id] = (channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
                                             and cdr.fits(cdr.canonical(schema.name),
                                                          schema.data.decode("utf-8", "replace")))
        return fast

    def values(self, message: LogMessage) -> Any | None:
        """The message as the plain values of :mod:`kb.ingest.cdr` (its types only), or None (recover mode)
        when it does not decode. The hand-written decoder serves a channel whose schema has the standard
        layout; any other goes through ``mcap_ros2`` and is converted."""
        try:
            fn = self._values.get(message.channel_id)
            if fn is None:
                fn = self._values[message.channel_id] = self._values_fn(message.channel_id)
            return fn(message.data)
        except Exception as err:  # noqa: BLE001 - CDR errors come as struct, index or value errors
            self._fail(f"message {message.index} on {message.topic} ({message.type}) does not decode "
                       f"({_why(err)})", message.offset, lost=1)
            self.report.messages -= 1
            return None

    def _values_fn(self, cid: int) -> Callable[[bytes], Any]:
        channel = self.channels[cid]
        schema = self.schemas[channel.schema_id]
        name = cdr.canonical(schema.name)
        fast = cdr.FAST.get(name) if self.fast_cdr(cid) else None
        convert = cdr.CONVERT.get(name, lambda decoded: decoded)  # CameraInfo, Image: same field names

        def values(data: bytes) -> Any:
            if fast is not None and len(data) > 1 and data[1] == 1:  # little endian: the common case
                return fast(data)
            return convert(self._decode_generic(cid, data))
        return values

    def _decode_generic(self, channel_id: int, data: bytes) -> Any:
        decoder = self._decoders.get(channel_id)
        if decoder is None:
            channel = self.channels[channel_id]
            schema = self.schemas[channel.schema_id]
            if channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
                raise McapError(f"encoding {channel.message_encoding}/{schema.encoding}, not cdr/ros2msg")
            decoder = self._factory.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise McapError("no ROS 2 decoder for its schema")
            self._decoders[channel_id] = decoder
        return decoder(data)

    def decode(self, message: LogMessage) -> Any | None:
        """The decoded ROS 2 message (``mcap_ros2``'s object), or None (recover mode) when it does not decode."""
        try:
            return self._decode_generic(message.channel_id, message.data)
        except Exception as err:  # noqa: BLE001 - CDR errors come as struct, index or value errors
            self._fail(f"message {message.index} on {message.topic} ({message.type}) does not decode "
                       f"({_why(err)})", message.offset, lost=1)
            self.report.messages -= 1
            return None


_RECORD_HEAD = struct.Struct("<BQ").unpack_from
_KNOWN_OPCODES = frozenset(int(o) for o in Opcode)
_DATA_OPCODES = frozenset({Opcode.MESSAGE, Opcode.CHUNK, Opcode.MESSAGE_INDEX, Opcode.DATA_END})
# Log times are kept as int64 nanoseconds (numpy, xsd:dateTime): 2^63 - 1 ns is in the year 2262.
_MAX_TIME = 2**63 - 1


@dataclass
class _Summary:
    footer: Footer
    records: list


def _summary_record(opcode: int, body: bytes) -> object | None:
    cls = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.STATISTICS: Statistics,
           Opcode.CHUNK_INDEX: ChunkIndex}.get(opcode)
    return cls.read(ReadDataStream(io.BytesIO(body))) if cls is not None else None
_MESSAGE_HEAD = struct.Struct("<HIQQ").unpack_from  # channel id, sequence, log time, publish time


def _chunk_records(chunk: Chunk) -> list:
    """A chunk's records, all or none (an error raises): messages as ``(channel id, log time, data)``
    tuples, schemas and channels as mcap records. The CRC of the uncompressed records is checked."""
    if chunk.compression == "zstd":
        import zstandard

        data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise McapError(f"unsupported compression {chunk.compression!r}")
    if chunk.uncompressed_crc != 0:
        crc = zlib.crc32(data)
        if crc != chunk.uncompressed_crc:
            raise CRCValidationError(expected=chunk.uncompressed_crc, actual=crc, record=chunk)
    out: list = []
    p, n = 0, len(data)
    while p < n:
        if n - p < 9:
            raise McapError("chunk ends inside a record header")
        opcode, length = _RECORD_HEAD(data, p)
        body, end = p + 9, p + 9 + length
        if end > n:
            raise McapError(f"{_opcode_name(opcode)} record runs past the end of its chunk")
        if opcode == Opcode.MESSAGE:
            if length < 22:
                raise McapError("Message record shorter than its fields")
            channel_id, _, log_time, _ = _MESSAGE_HEAD(data, body)
            out.append((channel_id, log_time, data[body + 22:end]))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            out.append(_parse(opcode, data[body:end]))
        p = end
    return out


def _parse(opcode: int, body: bytes) -> object | None:
    cls = {Opcode.HEADER: Header, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.CHUNK: Chunk,
           Opcode.MESSAGE_INDEX: MessageIndex, Opcode.DATA_END: DataEnd, Opcode.FOOTER: Footer}.get(opcode)
    if opcode == Opcode.MESSAGE:
        return Message.read(ReadDataStream(io.BytesIO(body)), len(body))
    if cls is None:
        return None  # statistics, indexes, attachments, metadata: not needed to ingest
    record = cls.read(ReadDataStream(io.BytesIO(body)))
    return record


def _partial_chunk_records(partial: bytes) -> bytes:
    """As much of a cut-off chunk's records as decompresses (zstd and lz4 frames stream)."""
    head = ReadDataStream(io.BytesIO(partial))
    head.read8(), head.read8(), head.read8(), head.read4()  # start, end, uncompressed size, crc
    compression = head.read_prefixed_string()
    head.read8()  # records length, as written for the whole chunk
    data = partial[head.count:]
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompressobj().decompress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    return data


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.title().replace("_", "")
    except ValueError:
        return f"unknown (opcode {opcode:#04x})"


def _why(err: BaseException) -> str:
    if isinstance(err, (EndOfFile, struct.error)):
        return "record shorter than its fields"
    text = str(err).splitlines()[0] if str(err) else type(err).__name__
    return f"{type(err).__name__}: {text}" if not isinstance(err, McapError) else text
