"""Logs as robots record them, read through the ``rosbags`` package: rosbag2 folders, SQLite and ROS 1 bags.

A rosbag2 *bag* is a folder with a ``metadata.yaml`` and one or more storage files (``ros2 bag record``
splits a long recording by size or duration; ``/tf_static`` is then only in the first file). The whole
folder is one log: one identity, one graph, its TF carried across its files. ``rosbags`` reads what
rosbag2 writes (MCAP and SQLite ``.db3`` storage, metadata versions up to 9, file compression
``.mcap.zstd``, per-message zstd compression) and ROS 1 ``.bag`` files (what a PR2 records), so those
formats are not read by hand here.

:class:`BagReader` offers what ingest uses of :class:`kb.ingest.reader.LogReader` (iteration as
:class:`LogMessage`, ``values``, ``report``, start and identity times, ``fast_cdr``), so the rest of
ingest is one code path for every format. A single ``.mcap`` file still goes through ``LogReader``, and a
rosbag2 folder of plain MCAP files through ``LogReader`` file after file (:class:`McapBagReader`): it is
~2.5x faster (benchmarks/ingest_formats.py) and it checks and salvages damaged files, which ``rosbags``
does not; tests/kb/ingest/test_bags.py checks the two agree on the same file and the same folder.

Decoding: a CDR message whose definition has the standard (Humble) layout is read by the hand-written
decoders of :mod:`kb.ingest.cdr`, like an MCAP's; any other (a ROS 1 message, another distribution's
layout) is deserialized by ``rosbags`` from the definition the bag carries and converted to the same
values. A bag that carries no definitions (old ``.db3`` bags) is read with the Humble definitions.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from kb.ingest import cdr, msgdefs
from kb.ingest.reader import LogError, LogMessage, LogReader, ReaderBase, ReadReport

METADATA = "metadata.yaml"
BAG_SUFFIXES = (".bag", ".db3")


def is_rosbag2_folder(path: str | os.PathLike[str]) -> bool:
    return Path(path, METADATA).is_file()


def is_bag(path: str | os.PathLike[str]) -> bool:
    """A log that :class:`BagReader` reads: a rosbag2 folder, a ROS 1 ``.bag`` or an SQLite ``.db3`` file."""
    p = Path(path)
    return is_rosbag2_folder(p) if p.is_dir() else p.suffix in BAG_SUFFIXES


def find_logs(folder: str | os.PathLike[str]) -> list[Path]:
    """Every log under a folder: rosbag2 folders (not entered: their files are parts of one log), and
    ``.mcap``, ``.bag`` and ``.db3`` files outside them, sorted by path. A folder that is itself a bag is
    that one log."""
    root = Path(folder)
    if is_rosbag2_folder(root):
        return [root]
    found: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        bags = [d for d in dirnames if is_rosbag2_folder(here / d)]
        found += [here / d for d in bags]
        dirnames[:] = sorted(d for d in dirnames if d not in bags and not d.startswith("."))
        found += [here / f for f in filenames if f.endswith((".mcap", *BAG_SUFFIXES))]
    return sorted(found)


def _ros1_camera_info(m: Any) -> SimpleNamespace:
    """ROS 1's CameraInfo names its matrices in capitals (``K``, ``D``); ingest reads ROS 2's names."""
    return SimpleNamespace(header=m.header, height=m.height, width=m.width, distortion_model=m.distortion_model,
                           d=getattr(m, "D", getattr(m, "d", ())), k=getattr(m, "K", getattr(m, "k", ())))


_ROS1_CONVERT: dict[str, Callable[[Any], Any]] = {"sensor_msgs/msg/CameraInfo": _ros1_camera_info}


class BagReader(ReaderBase):
    """Iterate a bag's messages (rosbag2 folder, ``.db3``, ROS 1 ``.bag``) as :class:`LogMessage`.

    ``index`` runs over the whole bag (all its files); ``channel_index`` counts per topic, so a split
    bag's message IRIs are those of the same recording unsplit. Errors are :class:`LogError`; with
    ``recover=True`` a bag that fails part way keeps what was read before (``rosbags`` cannot resume
    past damage) and reports the rest as lost."""

    def __init__(self, path: str | os.PathLike[str], *, recover: bool = False) -> None:
        self.path = str(path)
        self.recover = recover
        self.report = ReadReport()
        self.start_time: int | None = None
        self.first_time: int | None = None
        self._last_time: int | None = None
        self._ros1 = Path(path).suffix == ".bag" and not Path(path).is_dir()
        self._reader: Any = None
        self._typestore: Any = None
        self._connections: dict[int, Any] = {}
        self._values: dict[int, Callable[[bytes], Any]] = {}
        self._fast: dict[int, bool] = {}
        self._open()

    # -- opening ----------------------------------------------------------------------------------------
    def _open(self) -> None:
        from rosbags.rosbag1 import Reader as Reader1
        from rosbags.rosbag2 import Reader as Reader2

        try:
            reader = Reader1(Path(self.path)) if self._ros1 else Reader2(Path(self.path))
            reader.open()
        except FileNotFoundError as err:
            raise LogError(self.path, f"not a bag: {err}") from None
        except Exception as err:  # noqa: BLE001 - rosbags' ReaderError and whatever its storages raise
            raise LogError(self.path, f"not a readable {'ROS 1 bag' if self._ros1 else 'rosbag2 bag'} "
                                      f"({_why(err)})") from None
        self._reader = reader
        self._connections = {c.id: c for c in reader.connections}
        try:
            self._typestore = self._types()
        except Exception as err:  # noqa: BLE001 - a definition rosbags cannot parse
            reader.close()
            raise LogError(self.path, f"a message definition in the bag does not parse ({_why(err)})") from None
        start = reader.start_time if reader.message_count else None
        self._identity_time = start if start is not None and start < 2**63 - 1 else None

    def _types(self) -> Any:
        """A typestore of the definitions the bag carries; the Humble ones (with vision_msgs, from
        :mod:`kb.ingest.msgdefs`) for types it carries none of."""
        from rosbags.interfaces import MessageDefinitionFormat
        from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

        store = get_typestore(Stores.EMPTY)
        carried: dict = {}
        missing = set()
        for c in self._connections.values():
            if c.msgdef.format == MessageDefinitionFormat.MSG and c.msgdef.data:
                carried.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            elif c.msgdef.format == MessageDefinitionFormat.IDL and c.msgdef.data:
                carried.update(get_types_from_idl(c.msgdef.data))
            else:
                missing.add(c.msgtype)
        if missing:
            humble = dict(get_typestore(Stores.ROS2_HUMBLE).fielddefs)
            for name in missing:
                if name in humble or name in carried:
                    continue
                try:
                    text = msgdefs.schema_text(name)
                except KeyError:
                    continue  # decoded on demand, where it fails with the type named
                humble.update(get_types_from_msg(text, name))
            for name, value in humble.items():
                carried.setdefault(name, value)
        store.register(carried)
        return store

    # -- what ingest reads ------------------------------------------------------------------------------
    @property
    def end_time(self) -> int | None:
        return self._last_time

    @property
    def identity_time(self) -> int | None:
        """The bag's start as its metadata (rosbag2) or chunk index (ROS 1) records it."""
        return self._identity_time if self._identity_time is not None else self.first_time

    def __iter__(self) -> Iterator[LogMessage]:
        per_topic: dict[str, int] = {}
        last: dict[str, int] = {}
        index = 0
        try:
            for connection, log_time, data in self._reader.messages():
                topic = connection.topic
                channel_index = per_topic.get(topic, 0)
                per_topic[topic] = channel_index + 1
                i, index = index, index + 1
                before = last.get(topic)
                if before is not None and log_time < before:
                    self._fail(f"log time goes backwards at message {i} on {topic} ({log_time} ns < "
                               f"{before} ns)", lost=1)
                    continue
                last[topic] = log_time
                self._keep(log_time)
                yield LogMessage(i, channel_index, topic, connection.msgtype, log_time, 0, bytes(data),
                                 connection.id)
        except LogError:
            raise
        except Exception as err:  # noqa: BLE001 - rosbags' errors, zstd's, sqlite's
            expected = sum(c.msgcount for c in self._connections.values())
            self._fail(f"the bag stops reading after message {index} ({_why(err)})",
                       lost=max(expected - index, 0), uncountable=expected <= index)
        finally:
            self._reader.close()

    def fast_cdr(self, channel_id: int) -> bool:
        """True when the channel's messages are CDR in the standard layout (the hand-written decoders fit)."""
        fast = self._fast.get(channel_id)
        if fast is None:
            connection = self._connections[channel_id]
            name = cdr.canonical(connection.msgtype)
            text = connection.msgdef.data or (msgdefs.schema_text(name) if name in cdr.FAST else "")
            fast = self._fast[channel_id] = not self._ros1 and bool(text) and cdr.fits(name, text)
        return fast

    def values(self, message: LogMessage) -> Any | None:
        """As :meth:`LogReader.values`: the plain values of :mod:`kb.ingest.cdr`, or None (recover)."""
        try:
            fn = self._values.get(message.channel_id)
            if fn is None:
                fn = self._values[message.channel_id] = self._values_fn(message.channel_id)
            return fn(message.data)
        except Exception as err:  # noqa: BLE001 - serde errors of every kind
            self._fail(f"message {message.index} on {message.topic} ({message.type}) does not decode "
                       f"({_why(err)})", lost=1)
            self.report.messages -= 1
            return None

    def _values_fn(self, channel_id: int) -> Callable[[bytes], Any]:
        connection = self._connections[channel_id]
        name = cdr.canonical(connection.msgtype)
        fast = cdr.FAST.get(name) if self.fast_cdr(channel_id) else None
        convert = (_ROS1_CONVERT.get(name) if self._ros1 else None) or cdr.CONVERT.get(name, lambda m: m)
        store, msgtype = self._typestore, connection.msgtype
        deserialize = store.deserialize_ros1 if self._ros1 else store.deserialize_cdr

        def values(data: bytes) -> Any:
            if fast is not None and len(data) > 1 and data[1] == 1:
                return fast(data)
            return convert(deserialize(data, msgtype))
        return values


class McapBagReader(ReaderBase):
    """A rosbag2 folder of plain MCAP files (no file or message compression), read file after file by
    :class:`LogReader`: the fast path, and damaged files are checked and salvaged (``recover``) as a single
    ``.mcap`` is. Messages are numbered as :class:`BagReader` numbers them (``channel_index`` per topic
    over the whole bag; ``channel_id`` one per topic and type), and the identity time is the metadata's,
    so the bag is the same log whichever reader reads it."""

    def __init__(self, path: str | os.PathLike[str], metadata: dict, *, recover: bool = False) -> None:
        self.path = str(path)
        self.recover = recover
        self.report = ReadReport()
        self.files = [Path(path) / Path(f).name for f in metadata["relative_file_paths"]]
        missing = [str(f) for f in self.files if not f.is_file()]
        if missing:
            raise LogError(self.path, f"files that metadata.yaml lists are missing: {', '.join(missing)}")
        start = metadata.get("starting_time", {}).get("nanoseconds_since_epoch")
        self._identity_time = start if metadata.get("message_count") and isinstance(start, int) else None
        self._readers: list[LogReader] = []
        self._ids: dict[tuple[str, str], int] = {}       # (topic, type) -> the bag's channel id
        self._local: dict[int, tuple[LogReader, int]] = {}  # the bag's channel id -> the file's reader and id

    @property
    def start_time(self) -> int | None:
        times = [r.start_time for r in self._readers if r.start_time is not None]
        return min(times) if times else None

    @property
    def first_time(self) -> int | None:
        return next((r.first_time for r in self._readers if r.first_time is not None), None)

    @property
    def end_time(self) -> int | None:
        times = [r.end_time for r in self._readers if r.end_time is not None]
        return max(times) if times else None

    @property
    def identity_time(self) -> int | None:
        return self._identity_time if self._identity_time is not None else self.first_time

    def __iter__(self) -> Iterator[LogMessage]:
        per_topic: dict[str, int] = {}
        index = 0
        for file in self.files:
            reader = LogReader(file, recover=self.recover)
            reader.report = self.report  # one account of what the bag kept and lost
            self._readers.append(reader)
            for m in reader:
                key = (m.topic, m.type)
                cid = self._ids.setdefault(key, len(self._ids) + 1)
                self._local[cid] = (reader, m.channel_id)
                channel_index = per_topic.get(m.topic, 0)
                per_topic[m.topic] = channel_index + 1
                yield m._replace(index=index, channel_index=channel_index, channel_id=cid)
                index += 1

    def fast_cdr(self, channel_id: int) -> bool:
        reader, local = self._local[channel_id]
        return reader.fast_cdr(local)

    def values(self, message: LogMessage) -> Any | None:
        reader, local = self._local[message.channel_id]
        return reader.values(message._replace(channel_id=local))


def open_bag(path: str | os.PathLike[str], *, recover: bool = False) -> "BagReader | McapBagReader":
    """The reader of a bag: :class:`McapBagReader` for a rosbag2 folder of plain MCAP files (faster; see
    benchmarks/ingest_formats.py), else :class:`BagReader` (``rosbags``)."""
    import yaml

    if is_rosbag2_folder(path):
        try:
            # libyaml where PyYAML has it: the pure-Python parser took half the time of a one-file bag.
            loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
            info = yaml.load(Path(path, METADATA).read_text(), Loader=loader)["rosbag2_bagfile_information"]
            plain = (info["storage_identifier"] == "mcap" and str(info.get("compression_mode") or "none").lower()
                     in ("", "none") and all(str(f).endswith(".mcap") for f in info["relative_file_paths"]))
        except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
            plain = False  # rosbags reads it and says what is wrong
        if plain:
            return McapBagReader(path, info, recover=recover)
    return BagReader(path, recover=recover)


def _why(err: BaseException) -> str:
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text}" if text else type(err).__name__
