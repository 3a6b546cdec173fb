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
bad chunk must be skippable; the record classes and the chunk decompression are mcap's own.
"""
from __future__ import annotations

import io
import os
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, MessageIndex, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from kb.errors import InputError
from kb.ingest import cdr

MAGIC = b"\x89MCAP0\r\n"


class LogError(InputError):
    """A log that cannot be read as it is. ``str()`` is ``FILE: problem at offset N``."""

    def __init__(self, path: str, problem: str, offset: int | None = None) -> None:
        self.problem, self.offset = problem, offset
        super().__init__(problem if offset is None else f"{problem} at offset {offset}", source=path)


@dataclass(frozen=True)
class LogMessage:
    """One message record, undecoded. ``index`` is its position among all the log's messages (file order),
    ``channel_index`` its position among its channel's messages (``tidy:messageIndex``)."""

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
        with open(self.path, "rb") as fh:
            stream = ReadDataStream(fh, calculate_crc=True)
            magic = stream.read(min(len(MAGIC), size))
            if magic != MAGIC:
                raise LogError(self.path, "not an MCAP file (bad magic bytes)", 0)
            yield from self._records(stream, size)

    def _records(self, stream: ReadDataStream, size: int) -> Iterator[LogMessage]:
        skipping_chunk_at: int | None = None
        counted_skip = False
        first = True
        while True:
            offset = stream.count
            crc_before = stream.checksum()
            if offset >= size:
                self._fail("truncated: the file ends before the MCAP footer", offset, uncountable=True)
                return
            if size - offset < 9:
                self._fail("truncated inside a record header", offset, bytes_lost=size - offset,
                           uncountable=True)
                return
            opcode, length = stream.read1(), stream.read8()
            if length > size - stream.count:
                name = _opcode_name(opcode)
                left = size - stream.count
                self._fail(f"truncated: {name} record of {length} bytes runs past the end of the file "
                           f"({left} bytes left)", offset, bytes_lost=size - offset, uncountable=True)
                if opcode == Opcode.CHUNK and left > 0:
                    # Recover mode: the chunk's head decompresses; keep its complete messages.
                    yield from self._salvage_chunk(stream.read(left), offset)
                return
            body = stream.read(length) if length else b""
            if first:
                first = False
                if opcode != Opcode.HEADER:
                    raise LogError(self.path, f"not an MCAP file (first record is {_opcode_name(opcode)}, "
                                              "not a Header)", offset)
            if skipping_chunk_at is not None and opcode != Opcode.MESSAGE_INDEX:
                # A log written without message indexes cannot say how much the chunk held.
                self.report.lost_unknown |= not counted_skip
                skipping_chunk_at = None
            try:
                record = _parse(opcode, body)
            except Exception as err:  # noqa: BLE001 - any parse failure of a record is corruption
                self._fail(f"corrupted {_opcode_name(opcode)} record ({_why(err)})", offset,
                           bytes_lost=9 + length, uncountable=opcode == Opcode.CHUNK)
                continue
            if isinstance(record, Header):
                self.header = record
            elif isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Message):
                yield from self._message(record, offset)
            elif isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except CRCValidationError as err:
                    self._fail(f"corrupted chunk (CRC mismatch: expected {err.expected:#010x}, "
                               f"computed {err.actual:#010x})", offset, bytes_lost=9 + length)
                    skipping_chunk_at, counted_skip = offset, False
                    continue
                except Exception as err:  # noqa: BLE001 - decompression or inner-record failure
                    self._fail(f"corrupted chunk ({_why(err)})", offset, bytes_lost=9 + length)
                    skipping_chunk_at, counted_skip = offset, False
                    continue
                for item in inner:
                    if isinstance(item, Schema):
                        self.schemas[item.id] = item
                    elif isinstance(item, Channel):
                        self.channels[item.id] = item
                    elif isinstance(item, Message):
                        yield from self._message(item, offset)
            elif isinstance(record, MessageIndex):
                if skipping_chunk_at is not None:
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
                               offset)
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
                yield from self._message(record, offset)

    def _message(self, msg: Message, offset: int) -> Iterator[LogMessage]:
        index = self._next_index
        self._next_index += 1
        channel_index = self._channel_counts.get(msg.channel_id, 0)
        self._channel_counts[msg.channel_id] = channel_index + 1
        channel = self.channels.get(msg.channel_id)
        if channel is None:
            self._fail(f"message {index} is on channel {msg.channel_id}, which the log never declares",
                       offset, lost=1)
            return
        schema = self.schemas.get(channel.schema_id)
        if schema is None or not schema.name:
            if channel.id not in self._untyped_reported or not self.recover:
                self._untyped_reported.add(channel.id)
                why = "no schema" if channel.schema_id == 0 else f"schema {channel.schema_id} is not in the log"
                self._fail(f"topic {channel.topic} has an unknown type ({why}), message {index}", offset, lost=1)
            else:
                self.report.lost_messages += 1
            return
        # MCAP does not promise one global time order (writers interleave topics), but a recorder receives
        # each topic in order: a channel whose log time goes backwards has a broken clock or was spliced.
        last = self._channel_last.get(msg.channel_id)
        if last is not None and msg.log_time < last:
            self._fail(f"log time goes backwards at message {index} on {channel.topic} "
                       f"({msg.log_time} ns < {last} ns)", offset, lost=1)
            return
        self._channel_last[msg.channel_id] = msg.log_time
        if self._last_time is None or msg.log_time > self._last_time:
            self._last_time = msg.log_time
        if self.first_time is None:
            self.first_time = msg.log_time
        if self.start_time is None or msg.log_time < self.start_time:
            self.start_time = msg.log_time
        self.report.messages += 1
        yield LogMessage(index, channel_index, channel.topic, schema.name, msg.log_time, offset, msg.data, channel.id)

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
