"""Bad input everywhere: one line that says what and where, the documented exit code, and the store exactly
as it was before (the regressions of issue 14)."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from kb import graphs
from kb.ingest.testing import store_snapshot, write_patrol_log
from kb.store import open_store

OBJECTS = [("bottle", (3.0, 0.5, 0.8)), ("cup", (3.5, -0.5, 0.9))]


def state(location: Path):
    store = open_store(location)
    try:
        return store_snapshot(store), [g.value for g in store.graphs()]
    finally:
        store.close()


def one_line(result, code: int) -> str:
    assert result.code == code, result
    lines = [line for line in result.err.splitlines() if line.startswith("tidykb: error:")]
    assert len(lines) == 1 and "Traceback" not in result.err, result.err
    assert len(lines[0]) <= 1000, len(lines[0])  # the README: at most 1,000 characters
    return lines[0]


@pytest.fixture
def store(tmp_path: Path, cli) -> Path:
    """An on-disk store with the ontology and one log."""
    location = tmp_path / "store"
    good = tmp_path / "good.mcap"
    write_patrol_log(good, OBJECTS)
    assert cli("--store", str(location), "-q", "ingest", str(good)).code == 0
    return location


def test_ingest_bad_good_writes_good_and_exits_3_and_bad_alone_writes_nothing(tmp_path, cli):
    good, bad = tmp_path / "good.mcap", tmp_path / "bad.mcap"
    write_patrol_log(good, OBJECTS)
    bad.write_bytes(good.read_bytes()[:-8])  # no closing magic
    fresh = tmp_path / "fresh"
    alone = cli("--store", str(fresh), "ingest", str(bad))
    assert "closing magic" in one_line(alone, 1)
    assert state(fresh)[1] == []  # not even the ontology: exit 1 means nothing was written
    both = cli("--store", str(fresh), "ingest", str(bad), str(good))
    assert both.code == 3, both.err
    assert any(g.startswith(graphs.EPISODIC_PREFIX) for g in state(fresh)[1])


def test_explain_of_an_unknown_class_writes_nothing(store, cli, tmp_path):
    before = state(store)
    one_line(cli("--store", str(store), "explain", "nosuchclassxyz"), 2)
    assert state(store) == before
    fresh = tmp_path / "fresh"
    one_line(cli("--store", str(fresh), "explain", "nosuchclassxyz"), 2)
    assert state(fresh)[1] == []  # not even the ontology


def test_forget_an_iri_with_a_space(store, cli):
    before = state(store)
    line = one_line(cli("--store", str(store), "forget", graphs.EPISODIC_PREFIX + "a b"), 2)
    assert "not a valid IRI" in line
    assert state(store) == before


@pytest.mark.parametrize("name,data,expected", [
    ("deep.jsonld", b'{"@id":"http://a","http://p":' + b'{"http://p":' * 4000 + b'"x"' + b"}" * 4001,
     "levels deep"),
    ("deep.rdf", b'<?xml version="1.0"?><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
                 b'xmlns:e="http://e/"><rdf:Description rdf:about="http://a">'
     + b"<e:p><rdf:Description>" * 100_000 + b"</rdf:Description></e:p>" * 100_000
     + b"</rdf:Description></rdf:RDF>", "levels deep"),
    ("big.nt", b'<http://a> <http://p> "' + b"x" * (17 * 1024 * 1024) + b'" .\n', "16 MiB"),
    ("big.jsonld", b'{"@id": "http://a", "http://p": "' + b"x" * (17 * 1024 * 1024) + b'"}', "16 MiB"),
    ("star.nt", b"<http://a> <http://p> <<( <http://s> <http://p> <http://o> )>> .\n", "triple term"),
    ("long.ttl", b"@prefix e: <http://e/> .\ne:a e:p " + b"x" * 100_000 + b" .\n", ""),
])
def test_load_refuses_oversized_deep_and_unsupported_input_quickly(store, cli, tmp_path, name, data, expected):
    path = tmp_path / name
    path.write_bytes(data)
    before = state(store)
    started = time.perf_counter()
    line = one_line(cli("--store", str(store), "load", str(path), "-g", "file/x"), 1)
    assert time.perf_counter() - started < 20
    assert expected in line and str(path) in line
    assert state(store) == before


def test_load_validates_with_shacl_before_writing(store, cli, tmp_path):
    bad = tmp_path / "bad.ttl"
    bad.write_text("@prefix tidy: <https://w3id.org/tidykb/ontology#> .\n"
                   "<https://w3id.org/tidykb/id/d1> a tidy:Detection ; tidy:confidence 1.7 .\n")
    before = state(store)
    line = one_line(cli("--store", str(store), "load", str(bad), "-g", "file/bad"), 1)
    assert "file/bad" in line and "nothing was loaded" in line
    assert state(store) == before
    assert cli("--store", str(store), "load", "--no-validate", str(bad), "-g", "file/bad").code == 0
    assert graphs.FILE_PREFIX + "bad" in state(store)[1]


def test_a_service_error_while_reading_results_is_one_line(store, cli, tmp_path):
    rq = tmp_path / "remote.rq"
    rq.write_text("SELECT * WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }\n")
    one_line(cli("--store", str(store), "query", str(rq)), 1)


def test_onto_add_class_with_a_label_that_a_class_has_is_refused(store, cli):
    before = state(store)
    line = one_line(cli("--store", str(store), "onto", "add-class", "cup", "--parent", "Drinkware"), 1)
    assert "tidy:Cup" in line
    assert state(store) == before


def test_a_store_held_by_another_tidykb_process_names_it(store, cli):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; sys.argv = ['tidykb', 'ingest', 'logs/']\n"
         "from kb.store import open_store\ns = open_store(%r)\nprint('open', flush=True)\ntime.sleep(60)"
         % str(store)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "open"
        for argv in (["info"], ["load", "--no-validate", "-", "-f", "nt", "-g", "file/x"]):
            line = one_line(cli("--store", str(store), *argv, stdin=b""), 1)
            assert f"pid {holder.pid}: tidykb ingest logs/" in line, line
    finally:
        holder.kill()
        holder.wait()
    assert cli("--store", str(store), "info").code == 0  # the lock goes with the process


def test_read_only_verbs_share_the_store(store, cli):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import time\nfrom kb.store import open_store\n"
         "s = open_store(%r, read_only=True)\nprint(len(s.graphs()), flush=True)\ntime.sleep(60)" % str(store)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert int(holder.stdout.readline()) > 0
        assert cli("--store", str(store), "info").code == 0
        assert cli("--store", str(store), "memory", "logs").code == 0
    finally:
        holder.kill()
        holder.wait()


def test_set_door_refuses_nan(store, cli):
    assert cli("--store", str(store), "-q", "sim", "export-map").code == 0
    before = state(store)
    for angle in ("nan", "inf", "-1"):
        line = one_line(cli("--store", str(store), "map", "set-door", "fridge_door", "open", "--angle", angle), 2)
        assert "angle" in line
    assert state(store) == before


def test_a_triple_term_written_by_an_update_does_not_crash_validate_or_export(store, cli, tmp_path):
    rq = tmp_path / "insert.rq"
    rq.write_text("INSERT DATA { GRAPH <https://w3id.org/tidykb/graph/file/tt> "
                  "{ <http://e/a> <http://e/p> <<( <http://e/s> <http://e/p> <http://e/o> )>> } }\n")
    assert cli("--store", str(store), "query", "--update", str(rq)).code == 0
    checked = cli("--store", str(store), "validate", "--graph", "file/tt")
    assert checked.code == 1 and "triple terms" in checked.out and "Traceback" not in checked.err
    assert "JSON-LD" in one_line(cli("--store", str(store), "export", "-g", "file/tt", "-o",
                                     str(tmp_path / "tt.jsonld")), 2)
    assert not (tmp_path / "tt.jsonld").exists()
    assert cli("--store", str(store), "export", "-o", str(tmp_path / "all.nq")).code == 0


@pytest.mark.parametrize("verb", [("where", "nosuchclassxyz"), ("where", "bottle"), ("misplaced",),
                                  ("plot", "placement", "bottle", "-o", "{tmp}/p.png"),
                                  ("plan", "--all-misplaced", "-o", "{tmp}/plan"),
                                  ("onto", "add-class", "cup", "--parent", "Drinkware")])
def test_a_refusal_on_a_fresh_store_writes_nothing_not_even_the_ontology(cli, tmp_path, verb):
    """Verbs put the packaged ontology into a store before they look; a refusal takes it out again."""
    fresh = tmp_path / "fresh"
    assert cli("--store", str(fresh), "info").code == 0
    result = cli("--store", str(fresh), *(a.format(tmp=tmp_path) for a in verb))
    assert result.code in (1, 2), result
    one_line(result, result.code)
    assert state(fresh)[1] == []


def test_a_refusal_keeps_the_ontology_a_store_had(store, cli):
    before = state(store)
    one_line(cli("--store", str(store), "where", "bottle"), 1)  # no models learned
    assert state(store) == before


def test_a_file_name_the_file_system_refuses_is_one_line(store, cli, tmp_path):
    long = "x" * 300
    before = state(store)
    for args in (("ingest", str(tmp_path / f"{long}.mcap")), ("load", str(tmp_path / f"{long}.ttl")),
                 ("export", "-o", str(tmp_path / f"{long}.nq")), ("forget", long)):
        assert "File name too long" in one_line(cli("--store", str(store), *args), 1), args
    assert state(store) == before
    assert "File name too long" in one_line(cli("--store", str(tmp_path / long), "info"), 1)


def test_quiet_class_resolution_prints_only_the_error(store, cli):
    result = cli("--store", str(store), "-q", "where", "mug")  # resolved through the lexicon (MiniLM)
    assert result.err.splitlines() == [one_line(result, 1)], result.err


def test_a_salvage_does_not_replace_a_fuller_copy_of_the_log(store, cli, tmp_path):
    log = tmp_path / "copy" / "good.mcap"
    log.parent.mkdir()
    data = (tmp_path / "good.mcap").read_bytes()
    log.write_bytes(data[:len(data) * 2 // 3])  # the same log, cut
    before = state(store)
    assert "not written: the store holds this log with" in one_line(
        cli("--store", str(store), "ingest", "--recover", str(log)), 1)
    assert state(store) == before
    fresh = tmp_path / "fresh"  # where the store has no copy, the salvage is written
    assert cli("--store", str(fresh), "ingest", "--recover", str(log)).code == 3
