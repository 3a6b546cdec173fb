"""Damaged logs, made from logs written by the real mcap writer: strict ingest refuses every damage that the
official ``mcap`` reader detects (and more: opcodes, the Footer's place, the closing magic), with one line
and the store untouched; --recover resynchronizes after the damage, keeps the log's identity and the
identities of the messages that survive."""
from __future__ import annotations

import struct
from pathlib import Path

import pytest

from kb.ingest import IngestOptions, LogError, LogReader, ingest, log_identity
from kb.ingest.testing import (LogWriter, official_reader_accepts, store_snapshot, top_level_records,
                               write_patrol_log)

CHUNK, FOOTER = 0x06, 0x02
DETECTION = "https://w3id.org/tidykb/id/detection/"


@pytest.fixture
def log(tmp_path: Path, objects) -> Path:
    path = tmp_path / "patrol.mcap"
    write_patrol_log(path, objects, chunk_size=4096)
    return path


def chunks(data: bytes) -> list[tuple[int, int, int]]:
    return [r for r in top_level_records(data) if r[1] == CHUNK]


def damaged_variants(data: bytes) -> dict[str, bytes]:
    cs = chunks(data)
    c1, _, l1 = cs[1]
    out = {}
    flip = bytearray(data)
    flip[c1] = FOOTER  # the case: a chunk's opcode turned into a Footer
    out["chunk opcode -> Footer"] = bytes(flip)
    unknown = bytearray(data)
    unknown[c1] = 0x7F
    out["chunk opcode -> unknown"] = bytes(unknown)
    private = bytearray(data)
    private[c1] = 0x86
    out["chunk opcode -> private range"] = bytes(private)
    out["no closing magic"] = data[:-8]
    zero = bytearray(data)
    zero[c1 + 1:c1 + 9] = b"\0" * 8
    out["zeroed chunk length"] = bytes(zero)
    body = bytearray(data)
    body[c1 + 9 + l1 - 7] ^= 0x55
    out["byte flipped in a chunk"] = bytes(body)
    footer_at = len(data) - 8 - 29
    summary_start = struct.unpack_from("<Q", data, footer_at + 9)[0]
    summ = bytearray(data)
    summ[summary_start + 20] ^= 0x01
    out["byte flipped in the summary"] = bytes(summ)
    out["trailing garbage"] = data + b"\0" * 16
    for cut in (len(data) // 7, len(data) // 2, len(data) - 20):
        out[f"truncated at {cut}"] = data[:cut]
    return out


def test_strict_ingest_refuses_every_damage_the_official_reader_detects_and_more(kb_store, log, tmp_path):
    assert official_reader_accepts(log)
    assert sum(1 for _ in LogReader(log)) > 0
    before = store_snapshot(kb_store)
    missed_by_official = []
    for name, data in damaged_variants(log.read_bytes()).items():
        path = tmp_path / "damaged.mcap"
        path.write_bytes(data)
        if official_reader_accepts(path):
            missed_by_official.append(name)
        with pytest.raises(LogError) as info:
            ingest(kb_store, path)
        message = str(info.value)
        assert "\n" not in message and message.startswith(f"{path}: ") and len(message) < 400, (name, message)
        assert store_snapshot(kb_store) == before, name
    # Ours is stricter where the official reader skips what it does not know.
    assert "chunk opcode -> unknown" in missed_by_official or "chunk opcode -> private range" in missed_by_official


def test_a_chunk_turned_into_a_footer_is_refused_not_read_as_an_empty_log(kb_store, log, tmp_path):
    data = bytearray(log.read_bytes())
    data[chunks(bytes(data))[0][0]] = FOOTER
    path = tmp_path / "footer.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(LogError, match="Footer record .* before the end of the file"):
        ingest(kb_store, path)


def test_recover_resynchronizes_after_a_zeroed_length_and_keeps_identities(kb_store, log, tmp_path, intact):
    full, full_ids = intact(log)
    data = bytearray(log.read_bytes())
    c1 = chunks(bytes(data))[1][0]
    data[c1 + 1:c1 + 9] = b"\0" * 8
    damaged = tmp_path / "copy" / log.name
    damaged.parent.mkdir()
    damaged.write_bytes(bytes(data))
    report = ingest(kb_store, damaged, IngestOptions(recover=True))
    assert report.log_id == full.log_id  # the same log, damaged
    assert report.data_lost and not report.read.lost_unknown
    assert report.read.messages + report.read.lost_messages == full.read.messages
    # Far more than what comes before the damage survives: every chunk after it.
    assert report.placed > full.placed * 0.8
    kept = {q.subject.value for q in kb_store.quads() if q.subject.value.startswith(DETECTION)}
    assert kept < full_ids and len(kept) == report.placed
    assert len([g for g in kb_store.graphs() if "episodic" in g.value]) == 1
    # A clean ingest of the intact file afterwards replaces the salvage: still one graph.
    ingest(kb_store, log)
    assert len([g for g in kb_store.graphs() if "episodic" in g.value]) == 1
    assert {q.subject.value for q in kb_store.quads() if q.subject.value.startswith(DETECTION)} == full_ids


def test_losing_the_first_chunk_keeps_the_log_identity_and_its_channels(kb_store, log, tmp_path):
    """The first chunk declares the channels; the summary repeats them, so later messages still count."""
    full = ingest(kb_store, log)
    data = bytearray(log.read_bytes())
    c0, _, l0 = chunks(bytes(data))[0]
    data[c0 + 9 + l0 - 7] ^= 0x55  # its CRC no longer matches
    damaged = tmp_path / "copy" / log.name
    damaged.parent.mkdir()
    damaged.write_bytes(bytes(data))
    reader = LogReader(damaged, recover=True)
    for _ in reader:
        pass
    assert log_identity(damaged, reader.identity_time).log_id == full.log_id
    # Every later message is read (its channel comes from the summary); only the first chunk's are lost,
    # counted by its message indexes.
    assert not any("never declares" in line for line in reader.report.problems), reader.report.problems
    assert reader.report.messages + reader.report.lost_messages == full.read.messages
    assert reader.report.messages > full.read.messages * 0.8 and not reader.report.lost_unknown
    # Its static transforms are lost with it, so nothing is placed: the salvage is refused, naming the
    # frame, and the full log's graph stays as it was.
    before = store_snapshot(kb_store)
    with pytest.raises(LogError, match="'camera_optical_frame' never in its TF"):
        ingest(kb_store, damaged, IngestOptions(recover=True))
    assert store_snapshot(kb_store) == before


def test_a_log_time_of_2_to_the_63_is_refused_or_dropped_not_a_traceback(kb_store, tmp_path, objects):
    path = tmp_path / "future.mcap"

    def plant(log: LogWriter, t0: int) -> None:
        log.write_raw("/episode", "std_msgs/String", b"\0\1\0\0\5\0\0\0late\0", 2**63)

    write_patrol_log(path, objects, extra=plant)
    with pytest.raises(LogError, match="2262"):
        ingest(kb_store, path)
    report = ingest(kb_store, path, IngestOptions(recover=True))
    assert report.data_lost and report.placed > 0


@pytest.mark.parametrize("fraction", [0.02, 0.1, 0.3, 0.6])
def test_a_salvage_of_a_log_cut_inside_its_only_chunk_is_the_same_log_or_refused(kb_store, tmp_path, objects,
                                                                                  fraction, intact):
    """A log of one chunk (as the simulated home writes them) cut short: --recover keeps the log's identity
    (from the chunk's head), or refuses when nothing is readable; never a second graph for the log."""
    log = tmp_path / "one-chunk.mcap"
    write_patrol_log(log, objects, chunk_size=1 << 20)
    assert len(chunks(log.read_bytes())) == 1
    full, _ = intact(log)
    data = log.read_bytes()
    cut = tmp_path / "copy" / log.name
    cut.parent.mkdir()
    cut.write_bytes(data[:int(len(data) * fraction)])
    try:
        report = ingest(kb_store, cut, IngestOptions(recover=True))
        assert report.log_id == full.log_id and report.read.messages > 0
    except LogError as err:
        assert "nothing in the log could be read" in str(err) or "not an MCAP file" in str(err)
    ingest(kb_store, log)  # the intact file replaces the salvage
    assert len([g for g in kb_store.graphs() if "episodic" in g.value]) == 1


@pytest.mark.parametrize("where", ["leading magic", "Header opcode", "Header length"])
def test_recover_reads_past_a_damaged_start_of_file(kb_store, log, tmp_path, where, intact):
    """The magic and the Header hold no message: a salvage of a log whose first bytes are damaged keeps
    every message (strict ingest refuses it), under the intact log's identity."""
    full, full_ids = intact(log)
    data = bytearray(log.read_bytes())
    header_at = top_level_records(bytes(data))[0][0]
    if where == "leading magic":
        data[2] ^= 0x20
    elif where == "Header opcode":
        data[header_at] = 0x9D
    else:
        data[header_at + 1:header_at + 9] = b"\0" * 8
    damaged = tmp_path / "copy" / log.name
    damaged.parent.mkdir()
    damaged.write_bytes(bytes(data))
    with pytest.raises(LogError):
        ingest(kb_store, damaged)
    report = ingest(kb_store, damaged, IngestOptions(recover=True))
    assert report.log_id == full.log_id and report.data_lost
    assert report.placed == full.placed
    assert {q.subject.value for q in kb_store.quads() if q.subject.value.startswith(DETECTION)} == full_ids
    assert len([g for g in kb_store.graphs() if "episodic" in g.value]) == 1


def test_recover_still_refuses_a_file_that_is_no_mcap_log(kb_store, tmp_path):
    path = tmp_path / "notes.mcap"
    path.write_bytes(b"just some text, not a log at all" * 10)
    with pytest.raises(LogError, match="not an MCAP file"):
        ingest(kb_store, path, IngestOptions(recover=True))
