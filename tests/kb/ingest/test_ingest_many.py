"""Batched ingest (``ingest_many``, what ``tidykb ingest`` runs): concurrent batch writes give the same store
as one log at a time, a refused log among good ones is reported and not written, progress is reported
once per log, and the CLI keeps per-file errors to one line and exits 3 after a recovery."""
from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from kb import graphs
from kb.errors import InputError
from kb.ingest import IngestReport, LogError, ingest, ingest_many
from kb.ingest.testing import Patrol, store_snapshot, write_patrol_log
from kb.store import open_store
from tidykb.cli import main

ROOT = Path(__file__).resolve().parents[3]
DAY = 86_400 * 10**9


@pytest.fixture
def logs(tmp_path, objects) -> list[Path]:
    folder = tmp_path / "logs"
    folder.mkdir()
    paths = []
    for i in range(5):
        path = folder / f"day-{i:02d}.mcap"
        write_patrol_log(path, objects, patrol=Patrol(start_ns=1_709_280_000 * 10**9 + i * DAY, duration_s=8.0))
        paths.append(path)
    return paths


def _fresh(tmp_path: Path, name: str):
    from .conftest import load_ontology

    store = open_store(tmp_path / name)
    load_ontology(store)
    return store


def test_batched_concurrent_writes_equal_one_log_at_a_time(tmp_path, logs, monkeypatch) -> None:
    ingest_mod = importlib.import_module("kb.ingest.ingest")
    monkeypatch.setattr(ingest_mod, "_BATCH_TRIPLES", 50)  # one write per log, two at a time
    one_by_one = _fresh(tmp_path, "a")
    for path in logs:
        ingest(one_by_one, path)
    batched = _fresh(tmp_path, "b")
    seen = []
    results = ingest_many(batched, logs + [logs[0]], progress=lambda i, r: seen.append((i, r)))
    assert all(isinstance(r, IngestReport) for r in results)
    assert sorted(i for i, _ in seen) == list(range(len(logs) + 1))
    assert all(results[i] is r for i, r in seen)
    assert store_snapshot(batched) == store_snapshot(one_by_one)
    batched.close()
    reopened = open_store(tmp_path / "b")  # what reached the disk
    assert store_snapshot(reopened) == store_snapshot(one_by_one)
    reopened.close()
    one_by_one.close()


def test_a_refused_log_among_good_ones(tmp_path, logs) -> None:
    bad = logs[2].with_name("day-02-cut.mcap")
    bad.write_bytes(logs[2].read_bytes()[:3000])
    store = _fresh(tmp_path, "s")
    results = ingest_many(store, [logs[0], bad, logs[1]])
    assert isinstance(results[1], LogError) and "truncated" in str(results[1])
    written = {g for g in store.graphs() if g.value.startswith(graphs.EPISODIC_PREFIX)}
    assert written == {graphs.episodic(r.log_id) for r in (results[0], results[2])}
    store.close()


def test_cli_ingests_a_folder_with_one_error_line_per_bad_file(tmp_path, logs, capsys) -> None:
    location = str(tmp_path / "cli-store")
    assert main(["--store", location, "-q", "load", "-g", "ontology", str(ROOT / "ontologies/tidy.ttl")]) == 0
    bad = logs[0].parent / "day-99-garbage.mcap"
    bad.write_bytes(b"not a log\n" * 50)
    capsys.readouterr()
    # The others are written: exit 3 (finished, some data skipped), not 1 (which means nothing was written).
    assert main(["--store", location, "ingest", str(logs[0].parent)]) == 3
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("tidykb: error:")]
    assert errors == [f"tidykb: error: {bad}: not an MCAP file (bad magic bytes) at offset 0"]
    assert re.search(r"ingested 5 of 6 logs, 1 refused", err)
    with open_store(location) as store:
        assert sum(g.value.startswith(graphs.EPISODIC_PREFIX) for g in store.graphs()) == 5


def test_cli_recover_writes_what_it_can_and_exits_3(tmp_path, logs, capsys) -> None:
    location = str(tmp_path / "cli-store")
    assert main(["--store", location, "-q", "load", "-g", "ontology", str(ROOT / "ontologies/tidy.ttl")]) == 0
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(logs[1].read_bytes()[: logs[1].stat().st_size * 2 // 3])
    capsys.readouterr()
    assert main(["--store", location, "ingest", "--recover", str(cut), str(logs[0])]) == 3
    err = capsys.readouterr().err
    assert re.search(rf"tidykb: {re.escape(str(cut))}: recovered \d+ messages, lost an unknown number of messages", err)
    assert re.search(r"ingested 2 of 2 logs, 1 recovered with data lost \(\d+ messages kept, \d+ lost\)", err)
    with open_store(location) as store:
        assert sum(g.value.startswith(graphs.EPISODIC_PREFIX) for g in store.graphs()) == 2
    # Without --recover the same file is refused and nothing of it is written.
    with open_store(location) as store:
        before = store_snapshot(store)
    assert main(["--store", location, "-q", "ingest", str(cut)]) == 1
    with open_store(location) as store:
        assert store_snapshot(store) == before


def test_input_errors_are_one_line(tmp_path) -> None:
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    store = _fresh(tmp_path, "s")
    [result] = ingest_many(store, [path])
    assert isinstance(result, InputError) and "\n" not in str(result)
    store.close()
