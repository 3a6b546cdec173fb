"""Each kind of damaged log is refused with one line naming the problem and where, and the store is
left exactly as it was (isomorphic dump before and after); --recover salvages and counts."""
from __future__ import annotations

from pathlib import Path

import pytest

from kb.ingest import IngestOptions, LogError, ingest
from kb.ingest.testing import top_level_records, write_patrol_log
from kb.ingest.testing import store_snapshot as snapshot

CHUNK = 0x06


@pytest.fixture
def good_log(tmp_path: Path, objects) -> Path:
    path = tmp_path / "good.mcap"
    write_patrol_log(path, objects, chunk_size=4096)
    return path


@pytest.fixture
def populated(kb_store, good_log, tmp_path, objects):
    """A store with the ontology and one ingested log: the refused file must not touch either."""
    other = tmp_path / "other.mcap"
    write_patrol_log(other, objects[:1])
    ingest(kb_store, other)
    return kb_store


def _refused(store, path: Path, expected: str) -> LogError:
    before = snapshot(store)
    with pytest.raises(LogError) as info:
        ingest(store, path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert expected in message
    assert snapshot(store) == before
    return info.value


def test_garbage_file(populated, tmp_path):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(b"this is not a robot log at all, just text\n" * 20)
    err = _refused(populated, path, "not an MCAP file (bad magic bytes) at offset 0")
    assert err.offset == 0


def test_empty_file(populated, tmp_path):
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    _refused(populated, path, "empty file")


def test_truncated_file(populated, good_log, tmp_path):
    path = tmp_path / "cut.mcap"
    path.write_bytes(good_log.read_bytes()[: good_log.stat().st_size // 2])
    err = _refused(populated, path, "truncated")
    assert "at offset" in str(err) and err.offset is not None


def test_corrupted_chunk(populated, good_log, tmp_path):
    chunks = [r for r in top_level_records(good_log.read_bytes()) if r[1] == CHUNK]
    assert len(chunks) > 3
    offset, _, length = chunks[2]
    data = bytearray(good_log.read_bytes())
    for i in range(offset + 9 + length // 2, offset + 9 + length // 2 + 8):
        data[i] ^= 0xFF
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(data))
    err = _refused(populated, path, "corrupted chunk")
    assert err.offset == offset


def test_message_that_does_not_decode(populated, tmp_path, objects):
    path = tmp_path / "undecodable.mcap"

    def plant(log, t0):  # a Detection3DArray whose payload is a CDR header and then nonsense
        log.write_raw("/detections", "vision_msgs/msg/Detection3DArray", b"\x00\x01\x00\x00\xff\xff\xff\x7f", t0)

    write_patrol_log(path, objects, extra=plant)
    _refused(populated, path, "message 0 on /detections (vision_msgs/msg/Detection3DArray) does not decode")


def test_log_times_out_of_order(populated, tmp_path, objects):
    path = tmp_path / "backwards.mcap"

    def plant(log, t0):
        log.episode(t0 + 10**9, "start", "early")
        log.episode(t0, "start", "time went backwards")

    write_patrol_log(path, objects, extra=plant, episodes=False)
    _refused(populated, path, "log time goes backwards at message 1 on /episode")


def test_topic_of_unknown_type(populated, tmp_path, objects):
    path = tmp_path / "untyped.mcap"
    write_patrol_log(path, objects, extra=lambda log, t0: log.write_raw("/mystery", None, b"\x00\x01\x00\x00", t0))
    _refused(populated, path, "topic /mystery has an unknown type (no schema)")


def test_unknown_topics_are_skipped_and_counted(kb_store, tmp_path, objects):
    path = tmp_path / "extra-topic.mcap"

    def plant(log, t0):
        for i in range(3):
            log.write("/chatter", "std_msgs/msg/String", {"data": "hello"}, t0 - 10 + i)

    write_patrol_log(path, objects, extra=plant)
    report = ingest(kb_store, path)
    assert report.unknown_topics == {"/chatter": 3}
    assert report.placed > 0 and not report.data_lost


def test_recover_truncated_keeps_the_readable_part(populated, good_log, tmp_path):
    full = ingest(populated, good_log)
    path = tmp_path / "cut.mcap"
    path.write_bytes(good_log.read_bytes()[: good_log.stat().st_size * 2 // 3])
    report = ingest(populated, path, IngestOptions(recover=True))
    assert report.data_lost and report.read.lost_unknown
    assert 0 < report.placed < full.placed
    assert 0 < report.read.messages < full.read.messages
    assert "truncated" in report.read.problems[0]


def test_recover_corrupted_chunk_keeps_later_messages_and_their_indices(populated, good_log, tmp_path, intact):
    full, full_ids = intact(good_log, "https://w3id.org/tidykb/id/detection/good-")
    chunks = [r for r in top_level_records(good_log.read_bytes()) if r[1] == CHUNK]
    offset, _, length = chunks[2]
    data = bytearray(good_log.read_bytes())
    data[offset + 9 + length - 5] ^= 0xFF
    path = tmp_path / "good.mcap"  # same name and start time: the same log, damaged
    path.write_bytes(bytes(data))
    report = ingest(populated, path, IngestOptions(recover=True))
    assert report.read.lost_messages > 0 and not report.read.lost_unknown
    assert report.read.messages + report.read.lost_messages == full.read.messages
    kept_ids = {q.subject.value for q in populated.quads() if q.subject.value.startswith(
        "https://w3id.org/tidykb/id/detection/good-")}
    assert kept_ids < full_ids  # same IRIs for the messages that survived
    assert len(kept_ids) == report.placed


def test_recover_cannot_salvage_a_non_mcap_file(populated, tmp_path):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(b"\x00" * 100)
    before = snapshot(populated)
    with pytest.raises(LogError, match="not an MCAP file"):
        ingest(populated, path, IngestOptions(recover=True))
    assert snapshot(populated) == before
