"""Bags as rosbag2 and ROS 1 write them: the sim's own messages rewritten by ``rosbags``' writers (an
independent tool), each ingesting with the same detections as the unsplit MCAP they came from."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from kb.ingest import IngestOptions, build_log_graph, cdr, forget, ingest
from kb.ingest.bags import BagReader, McapBagReader, find_logs, open_bag
from kb.ingest.reader import LogError, LogReader
from kb.ingest.testing import write_bag
from kb.store import open_store

ROOT = Path(__file__).resolve().parents[3]


def normalized(built) -> set[str]:
    """The log's triples with its identity (log id, file name) taken out: what must not depend on the
    format the messages came in."""
    r = built.report
    text = built.ntriples.decode().replace(r.log_id, "LOG")  # in IRIs and labels; it ends in a 10-hex digest
    return {line for line in text.splitlines() if "#logFile>" not in line}


VARIANTS = {
    "split in 3 files": dict(split=3),
    "file-compressed": dict(compression="file"),
    "message-compressed": dict(compression="message"),
    "sqlite": dict(storage="sqlite3"),
    "sqlite, split and message-compressed": dict(storage="sqlite3", split=3, compression="message"),
    "ros1": dict(ros1=True),
}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_every_bag_format_gives_the_detections_of_the_unsplit_mcap(sim_log, labels, tmp_path, variant) -> None:
    reference = build_log_graph(sim_log, labels)
    assert reference.report.placed == reference.report.detections > 50
    bag = write_bag(sim_log, tmp_path / ("day.bag" if VARIANTS[variant].get("ros1") else "day"), **VARIANTS[variant])
    built = build_log_graph(bag, labels)
    assert (built.report.detections, built.report.placed, built.report.messages) == (
        reference.report.detections, reference.report.placed, reference.report.messages)
    assert normalized(built) == normalized(reference)


def test_a_split_bag_is_one_log_with_tf_static_from_its_first_file(sim_log, labels, tmp_path) -> None:
    from rosbags.rosbag2 import Reader

    bag = write_bag(sim_log, tmp_path / "split", split=3)
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 3
    static = []
    for f in files:  # each file read alone, as a bare MCAP
        with Reader(f) as r:
            static.append(sum(1 for c, _, _ in r.messages() if c.topic == "/tf_static"))
    assert static[0] > 0 and static[1:] == [0, 0]
    # Each later file alone places nothing (its camera frame hangs off /tf_static): refused, not written.
    with pytest.raises(LogError, match="never in its TF"):
        build_log_graph(files[1], labels)
    assert find_logs(tmp_path) == [bag]
    store = open_store("memory:")
    from tests.kb.ingest.conftest import load_ontology

    load_ontology(store)
    first = ingest(store, bag)
    again = ingest(store, bag)  # one identity: the graph is replaced, not doubled
    assert first.log_id == again.log_id and first.log_id.startswith("split-")
    assert [g.value for g in store.graphs() if "episodic" in g.value] == [first.graph]
    forget(store, bag)
    assert not [g for g in store.graphs() if "episodic" in g.value]


@pytest.mark.parametrize("form", ["an MCAP file", "a rosbag2 folder of 3 MCAP files"])
def test_the_fast_mcap_reader_and_rosbags_read_the_same_values(sim_log, tmp_path, form) -> None:
    """Every message; the values ingest places detections from (TF, detections, markers, the
    camera's intrinsics) equal, whichever decoder (ours, rosbags') produced them."""
    def seen(reader) -> list:
        out = []
        for m in reader:
            value = reader.values(m)
            if m.type.endswith("CameraInfo"):
                value = (value.header.frame_id, list(value.k), list(value.d), value.width, value.height)
            elif cdr.canonical(m.type) not in cdr.CONVERT:
                value = None  # not read by ingest (joint states)
            out.append((m.topic, m.channel_index, m.log_time, value))
        return out
    if form == "an MCAP file":
        fast, slow = LogReader(sim_log), BagReader(sim_log)
    else:
        bag = write_bag(sim_log, tmp_path / "split", split=3)
        fast, slow = open_bag(bag), BagReader(bag)
        assert isinstance(fast, McapBagReader)
    # rosbags yields in time order, our reader in file order: each topic's messages in the same order.
    ours, theirs = sorted(seen(fast), key=lambda m: m[:2]), sorted(seen(slow), key=lambda m: m[:2])
    assert ours == theirs and len(ours) > 100
    assert sum(v is not None for *_, v in ours) > 100
    assert fast.identity_time == slow.identity_time


def test_the_folder_of_a_single_mcap_bag_ingests_as_its_file_does(sim_log, labels, tmp_path) -> None:
    bag = write_bag(sim_log, tmp_path / "single")
    (storage_file,) = bag.glob("*.mcap")
    assert normalized(build_log_graph(bag, labels)) == normalized(build_log_graph(storage_file, labels))


def test_a_damaged_file_of_a_split_bag_is_salvaged_with_recover(sim_log, labels, tmp_path) -> None:
    bag = write_bag(sim_log, tmp_path / "split", split=3)
    last = sorted(bag.glob("*.mcap"))[-1]
    last.write_bytes(last.read_bytes()[: last.stat().st_size * 2 // 3])  # cut off, as a crash leaves it
    with pytest.raises(LogError, match="truncated"):
        build_log_graph(bag, labels)
    salvaged = build_log_graph(bag, labels, IngestOptions(recover=True))
    full = build_log_graph(sim_log, labels)
    assert salvaged.report.data_lost and 0 < salvaged.report.placed < full.report.placed
    assert salvaged.report.log_id == build_log_graph(write_bag(sim_log, tmp_path / "x" / "split", split=3),
                                                     labels).report.log_id


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tidykb.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)


def test_ingest_walks_a_folder_of_bags(sim_log, tmp_path) -> None:
    bags = tmp_path / "bags"
    write_bag(sim_log, bags / "robot_a" / "split", split=3)
    write_bag(sim_log, bags / "robot_a" / "sqlite", storage="sqlite3")
    write_bag(sim_log, bags / "pr2.bag", ros1=True)
    (bags / "plain.mcap").write_bytes(sim_log.read_bytes())
    store = tmp_path / "store"
    done = run_cli("--store", str(store), "ingest", str(bags))
    assert done.returncode == 0, done.stderr
    assert "ingested 4 of 4 logs" in done.stderr
    logs = run_cli("--store", str(store), "memory", "logs", "-f", "csv")
    assert logs.returncode == 0, logs.stderr
    names = logs.stdout
    for name in ("split", "sqlite", "pr2.bag", "plain.mcap"):
        assert name in names, names
    # A bag named by its folder or its metadata.yaml is the same log: its graph is replaced, not doubled.
    again = run_cli("--store", str(store), "ingest", str(bags / "robot_a" / "split" / "metadata.yaml"))
    assert again.returncode == 0, again.stderr
    assert run_cli("--store", str(store), "memory", "logs", "-f", "csv").stdout == names


def test_a_bag_whose_base_frame_tf_lacks_fails_naming_it_and_writes_nothing(sim_log, tmp_path) -> None:
    bag = write_bag(sim_log, tmp_path / "fetch", frames={"base_link": "base_footprint"})
    store = tmp_path / "store"
    done = run_cli("--store", str(store), "-q", "ingest", str(bag))
    assert done.returncode == 1
    assert "'base_link' never in its TF" in done.stderr
    assert "base_footprint" in done.stderr and "--base-frame" in done.stderr
    info = run_cli("--store", str(store), "info")
    assert "episodic" not in info.stdout
    fixed = run_cli("--store", str(store), "-q", "ingest", "--base-frame", "base_footprint", str(bag))
    assert fixed.returncode == 0, fixed.stderr
