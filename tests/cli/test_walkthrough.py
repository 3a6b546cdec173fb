"""Regressions found walking through the CLI as a new user: a fresh store, two recorded days, really ingested.

Each test names the command that went wrong: ``ingest`` on a fresh store, full IRIs in tables, ``learn
--engine sklearn`` crashing, ``explain`` printing full IRIs, ``plot placement`` errors vanishing with ``-q``
and no ``-o -``, ``map locate`` misses silent under ``-q``, ``forget`` removing logs before finding a bad
one, ``onto export -o -`` needing --format and its note ignoring ``-q``, ``learn`` on an empty window wiping
the placement models, ``validate`` printing file/ graphs as full IRIs.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from sim.record import record_days
from tidykb.cli import main


@pytest.fixture(scope="module")
def home(tmp_path_factory, ingested_store) -> tuple[str, list[Path]]:
    """A store with two days of patrols, the semantic map and placement models (fast engine)."""
    root = tmp_path_factory.mktemp("walkthrough")
    summary = record_days(root / "logs", days=2, seed=0, mode="fast")
    location = str(root / "store")
    ingested_store(location, summary.files, learn=True)
    return location, [Path(f) for f in summary.files]


def test_ingest_into_a_fresh_store(cli, home, tmp_path):
    # It used to stop with "the store has no ontology with detector labels" unless `sim export-map` ran first.
    _, logs = home
    fresh = str(tmp_path / "fresh")
    r = cli("--store", fresh, "-q", "ingest", str(logs[0]))
    assert r.code == 0, r.err
    assert r.err == ""
    rows = cli("--store", fresh, "memory", "logs", "-f", "csv").out.splitlines()
    assert len(rows) == 2 and rows[1].split(",")[2] == logs[0].name


def test_tables_show_individuals_as_prefixed_names(cli, home):
    location, _ = home
    r = cli("--store", location, "memory", "last-seen", "bottle")
    assert r.code == 0, r.err
    header, _, row = r.out.splitlines()
    assert row.startswith("tidyid:detection/") and " tidy:Bottle " in row and " tidyid:episode/" in row
    assert "<https://w3id.org/tidykb/id/" not in r.out
    from tidykb.cli.query import shorten

    assert shorten("https://w3id.org/tidykb/id/detection/log/detections/5-0") == "tidyid:detection/log/detections/5-0"
    assert shorten("https://w3id.org/tidykb/ontology#Bottle") == "tidy:Bottle"
    assert shorten("https://w3id.org/tidykb/id/a b") == "<https://w3id.org/tidykb/id/a b>"
    assert shorten("https://example.org/x/y") == "<https://example.org/x/y>"


def test_learn_with_the_sklearn_engine(cli, home, tmp_path):
    # Classes with as few distinct points as components made sklearn refuse the tied precision
    # ("should be symmetric, positive-definite") and the verb died with a traceback.
    location, _ = home
    copy = tmp_path / "store"
    shutil.copytree(location, copy)
    r = cli("--store", str(copy), "learn", "--engine", "sklearn", "--since", "2026-01-06T18:00:00Z",
            "--max-components", "4")  # the last patrol: small classes, a quick sweep
    assert r.code == 0, r.err
    assert "engine sklearn" in r.out.splitlines()[-1]


def test_explain_shows_prefixed_names(cli, home):
    location, _ = home
    r = cli("--store", location, "-q", "explain", "bottle")
    assert r.code == 0, r.err
    assert "  facts: tidyid:placement/Bottle/" in r.out and "clusters of tidyid:placement/Bottle/" in r.out
    assert "https://" not in r.out
    doc = json.loads(cli("--store", location, "-q", "explain", "bottle", "--format", "json").out)
    assert doc["model"].startswith("https://w3id.org/tidykb/id/placement/Bottle/")


def test_plot_placement_to_stdout_and_errors_survive_quiet(home, tmp_path, capsysbinary):
    location, _ = home
    assert main(["--store", location, "plot", "placement", "bottle", "-o", "-"]) == 0
    assert capsysbinary.readouterr().out.startswith(b"\x89PNG\r\n\x1a\n")
    assert main(["--store", location, "plot", "placement", "--all", "-o", "-"]) == 2
    assert b"not -" in capsysbinary.readouterr().err and not Path("-").exists()
    empty = str(tmp_path / "empty")
    for argv in (["cup", "-o", str(tmp_path / "cup.png")], ["cup", "-o", "-"],
                 ["--all", "-o", str(tmp_path / "a.png")]):
        assert main(["--store", empty, "-q", "plot", "placement", *argv]) == 1
        captured = capsysbinary.readouterr()
        assert b"run `tidykb learn` first" in captured.err and captured.out == b""


def test_forget_finds_every_log_before_removing_any(cli, home, tmp_path):
    _, logs = home
    fresh = str(tmp_path / "fresh")
    assert cli("--store", fresh, "-q", "ingest", str(logs[0])).code == 0
    before = cli("--store", fresh, "export").out
    r = cli("--store", fresh, "forget", str(logs[0]), "no-such-log")
    assert r.code == 2 and "no-such-log: no ingested log" in r.err
    assert cli("--store", fresh, "export").out == before
    graph = cli("--store", fresh, "memory", "logs", "-f", "csv").out.splitlines()[1].split(",")[0]
    short = "episodic/" + graph.rsplit("/", 1)[1]
    r = cli("--store", fresh, "forget", str(logs[0]), short)  # the same log by file and by graph
    assert r.code == 0, r.err
    assert cli("--store", fresh, "memory", "logs", "-f", "csv").out.splitlines()[1:] == []


def test_onto_export_on_stdout_is_turtle(cli, home):
    location, _ = home
    r = cli("--store", location, "onto", "export", "-o", "-")
    assert r.code == 0, r.err
    assert r.out.startswith("@prefix ") and "tidy:Bottle" in r.out
    assert cli("--store", location, "onto", "export", "-o", "-", "--format", "rdf").out.startswith("<?xml")


def test_onto_export_note_is_silenced_by_quiet(cli, home, tmp_path):
    location, _ = home
    owl = tmp_path / "tidy.owl"
    loud = cli("--store", location, "onto", "export", "-o", str(owl))
    assert loud.code == 0 and f"wrote {owl} (RDF/XML" in loud.err
    quiet = cli("--store", location, "-q", "onto", "export", "-o", str(owl))
    assert quiet.code == 0 and quiet.err == "" and quiet.out == ""


def test_learn_on_an_empty_window_keeps_the_models(cli, home, tmp_path):
    # It used to replace the placement graph with nothing and then exit 1 ("nothing was written").
    location, _ = home
    copy = tmp_path / "store"
    shutil.copytree(location, copy)
    before = cli("--store", str(copy), "export", "-g", "placement").out
    r = cli("--store", str(copy), "-q", "learn", "--since", "2027-01-01")
    assert r.code == 1 and r.out == ""
    assert "no detections in memory in that window; the placement models are unchanged" in r.err
    assert cli("--store", str(copy), "export", "-g", "placement").out == before
    assert cli("--store", str(copy), "-q", "where", "bottle").code == 0


def test_validate_names_file_graphs_as_load_does(cli, home, tmp_path):
    location, _ = home
    copy = tmp_path / "store"
    shutil.copytree(location, copy)
    data = tmp_path / "viol.ttl"
    data.write_text("@prefix tidy: <https://w3id.org/tidykb/ontology#> .\n"
                    "@prefix tidyid: <https://w3id.org/tidykb/id/> .\ntidyid:d1 a tidy:Detection .\n")
    assert cli("--store", str(copy), "-q", "load", "--no-validate", str(data)).code == 0
    r = cli("--store", str(copy), "-q", "validate", "--graph", "file/viol")
    assert r.code == 1 and r.out and all(line.startswith("file/viol\ttidyid:d1\t") for line in r.out.splitlines())


def test_map_locate_miss_is_reported_under_quiet(cli, home):
    location, _ = home
    r = cli("--store", location, "-q", "map", "locate", "100", "100", "0")
    assert r.code == 1 and r.out == "" and "is in no region or furniture of the map" in r.err
    hit = cli("--store", location, "-q", "map", "locate", "2.7", "3.3", "0.88")
    assert hit.code == 0 and "tidyid:region/dining_table_top" in hit.out
