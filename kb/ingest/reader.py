"""Reading ROS 2 MCAP logs strictly, or salvaging what is readable (``recover=True``).

Strict mode refuses a log at its first problem with an :class:`LogError` that names the problem and the
byte offset (or the message): empty file, not MCAP, truncated, a chunk whose CRC or compression is
broken, a data-section CRC mismatch, a message that does not decode, log times going backwards, a topic
whose type cannot be known (no schema). Ingest reads the whole log before writing anything, so a refused
log leaves the store untouched.

Recover mode keeps every message that reads cleanly and counts what is lost: it stops at a truncation,
skips a corrupted chunk (its message count comes from the MessageIndex records that follow it, so message
indices after it stay those of the intact file), and drops undecodable or out-of-order messages and the
messages of untyped topics.

The records are parsed here rather than through ``mcap.reader`` because errors must carry offsets and a
bad chunk must be skippable, and for speed: the file is memory-mapped and record heads and the messages
inside chunks are read with ``struct`` in place (mcap's stream reader makes a Python call per field,
which was a third of ingest time); the other record classes are mcap's own. Message indexes are parsed
only to count the messages of a skipped chunk (the data-section CRC covers them anyway).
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
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, MessageIndex, Schema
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


class LogReader:
    """Iterate a log's messages in file order; decode the ones a caller needs with :meth:`decode`."""

    def __init__(self, path: str | os.PathLike[str], *, recover: bool = False) -> None:
        self.path = str(path)
        self.recover = recover
        self.report = ReadReport()
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.start_time: int | None = None   # the earliest log time kept
        self.first_time: int | None = None   # the log time of the first message in the file (its identity)
        self._factory = DecoderFactory()
        self._decoders: dict[int, Callable[[bytes], Any]] = {}
        self._values: dict[int, Callable[[bytes], Any]] = {}
        self._last_time: int | None = None  # the latest log time kept: the log's end time
        self._next_index = 0
        self._channel_counts: dict[int, int] = {}
        self._channel_last: dict[int, int] = {}
        self._untyped_reported: set[int] = set()
        self._typed: dict[int, tuple[str, str]] = {}  # channel id -> (topic, type), once both are known

    @property
    def end_time(self) -> int | None:
        return self._last_time

    # -- errors -----------------------------------------------------------------------------------------
    def _fail(self, problem: str, offset: int | None = None, *, lost: int = 0,
              bytes_lost: int = 0, uncountable: bool = False) -> None:
        """Raise in strict mode; in recover mode record the loss and carry on."""
        if not self.recover:
            raise LogError(self.path, problem, offset)
        self.report.lost_messages += lost
        self.report.lost_bytes += bytes_lost
        self.report.lost_unknown |= uncountable
        self.report.problems.append(problem if offset is None else f"{problem} at offset {offset}")

    # -- reading ----------------------------------------------------------------------------------------
    def __iter__(self) -> Iterator[LogMessage]:
        size = os.path.getsize(self.path)
        if size == 0:
            raise LogError(self.path, "empty file (0 bytes), not an MCAP log")
        with open(self.path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            if buf[:len(MAGIC)] != MAGIC:
                raise LogError(self.path, "not an MCAP file (bad magic bytes)", 0)
            yield from self._records(buf, size)

    def _records(self, buf: mmap.mmap, size: int) -> Iterator[LogMessage]:
        """Top-level records, parsed in place (struct on the mapped file; mcap's stream reader costs a
        Python call per field). The data-section CRC is computed over the bytes before ``DataEnd``."""
        skipping_chunk_at: int | None = None
        counted_skip = False
        first = True
        offset = len(MAGIC)
        while True:
            if offset >= size:
                self._fail("truncated: the file ends before the MCAP footer", offset, uncountable=True)
                return
            if size - offset < 9:
                self._fail("truncated inside a record header", offset, bytes_lost=size - offset,
                           uncountable=True)
                return
            opcode, length = _RECORD_HEAD(buf, offset)
            body_at = offset + 9
            if length > size - body_at:
                name = _opcode_name(opcode)
                left = size - body_at
                self._fail(f"truncated: {name} record of {length} bytes runs past the end of the file "
                           f"({left} bytes left)", offset, bytes_lost=size - offset, uncountable=True)
                if opcode == Opcode.CHUNK and left > 0:
                    # Recover mode: the chunk's head decompresses; keep its complete messages.
                    yield from self._salvage_chunk(buf[body_at:size], offset)
                return
            here, offset = offset, body_at + length
            if first:
                first = False
                if opcode != Opcode.HEADER:
                    raise LogError(self.path, f"not an MCAP file (first record is {_opcode_name(opcode)}, "
                                              "not a Header)", here)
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
            except Exception as err:  # noqa: BLE001 - any parse failure of a record is corruption
                self._fail(f"corrupted {_opcode_name(opcode)} record ({_why(err)})", here,
                           bytes_lost=9 + length, uncountable=opcode == Opcode.CHUNK)
                continue
            if isinstance(record, Header):
                self.header = record
            elif isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Message):
                m = self._message(record.channel_id, record.log_time, record.data, here)
                if m is not None:
                    yield m
            elif isinstance(record, Chunk):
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
                if record.data_section_crc not in (0, crc_before):
                    self._fail(f"data section CRC mismatch (expected {record.data_section_crc:#010x}, "
                               f"computed {crc_before:#010x}): the file is corrupted before this point",
                               here)
            elif isinstance(record, Footer):
                return

    def _salvage_chunk(self, partial: bytes, offset: int) -> Iterator[LogMessage]:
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
        if self._last_time is None or log_time > self._last_time:
            self._last_time = log_time
        if self.first_time is None:
            self.first_time = log_time
        if self.start_time is None or log_time < self.start_time:
            self.start_time = log_time
        self.report.messages += 1
        return LogMessage(index, channel_index, known[0], known[1], log_time, offset, data, channel_id)

    # -- decoding ---------------------------------------------------------------------------------------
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
        standard = (channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
                    and cdr.fits(name, schema.data.decode("utf-8", "replace")))
        fast = cdr.FAST.get(name) if standard else None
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
