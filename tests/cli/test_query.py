"""``tidykb query``: named queries and files, parameters, output formats, and the --update guard."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest


@pytest.fixture
def loaded(cli, files: Path, tmp_path: Path) -> str:
    store = str(tmp_path / "store")
    assert cli("--store", store, "load", "--no-validate", str(files / "kitchen.ttl"), "-g", "semantic-map").code == 0
    return store


def test_table_shortens_iris_and_aligns(cli, loaded: str) -> None:
    result = cli("--store", loaded, "query", "instances", "--param", "cls=tidy:Cup")
    assert result.code == 0, result.err
    header, rule, *rows = result.out.splitlines()
    assert header.split() == ["instance", "label", "graph"]
    assert set(rule.replace(" ", "")) == {"-"}
    assert rows[0].startswith("tidyid:cup1") and "cup one@en" in result.out and "湯呑み" in result.out
    from tidykb.cli.query import _width

    # Aligned on a terminal, where 湯呑み takes six columns.
    assert len({_width(row[:row.index("<https://w3id.org/tidykb/graph/semantic-map>")]) for row in rows}) == 1
    assert "3 rows" in result.err  # cup1 has two labels


def test_json_is_sparql_results(cli, loaded: str) -> None:
    result = cli("--store", loaded, "query", "instances", "-p", "cls=tidy:Cup", "--format", "json")
    doc = json.loads(result.out)
    assert doc["head"]["vars"] == ["instance", "label", "graph"]
    bindings = doc["results"]["bindings"]
    assert {"type": "uri", "value": "https://w3id.org/tidykb/id/cup1"} in [b["instance"] for b in bindings]
    assert {"type": "literal", "value": "tasse", "xml:lang": "fr"} in [b.get("label") for b in bindings]
    counts = json.loads(cli("--store", loaded, "query", "graphs", "-f", "json").out)["results"]["bindings"]
    assert counts[0]["triples"] == {"type": "literal", "value": "8",
                                    "datatype": "http://www.w3.org/2001/XMLSchema#integer"}


def test_csv_and_tsv(cli, loaded: str) -> None:
    out = cli("--store", loaded, "query", "instances", "-p", "cls=tidy:Cup", "-f", "csv").out
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == ["instance", "label", "graph"]
    assert ["https://w3id.org/tidykb/id/cup1", "cup one", "https://w3id.org/tidykb/graph/semantic-map"] in rows
    tsv = cli("--store", loaded, "query", "instances", "-p", "cls=tidy:Cup", "-f", "tsv").out.splitlines()
    assert tsv[0] == "?instance\t?label\t?graph"
    assert '<https://w3id.org/tidykb/id/cup1>\t"cup one"@en\t<https://w3id.org/tidykb/graph/semantic-map>' in tsv


def test_query_file_ask_and_construct(cli, loaded: str, tmp_path: Path) -> None:
    ask = tmp_path / "has_cups.rq"
    ask.write_text("# Are there cups?\n# @param cls iri = tidy:Cup: class\nASK { GRAPH ?g { ?x a ?cls } }\n")
    assert cli("--store", loaded, "query", str(ask)).out == "true\n"
    assert cli("--store", loaded, "query", str(ask), "-p", "cls=tidy:Sofa").out == "false\n"
    assert json.loads(cli("--store", loaded, "query", str(ask), "-f", "json").out) == {"head": {}, "boolean": True}
    construct = tmp_path / "cups.rq"
    construct.write_text("CONSTRUCT { ?x a ?c } WHERE { GRAPH ?g { ?x a ?c } }\n")
    result = cli("--store", loaded, "query", str(construct), "-f", "tsv")
    assert result.code == 0 and len(result.out.splitlines()) == 3 and "3 triples" in result.err


def test_syntax_error_names_the_file(cli, loaded: str, tmp_path: Path) -> None:
    bad = tmp_path / "broken.rq"
    bad.write_text("SELECT ?x WHERE { GRAPH ?g { ?x a } }\n")
    result = cli("--store", loaded, "query", str(bad))
    assert result.code == 2 and result.out == ""
    assert result.err.count("\n") == 1 and f"{bad}: SPARQL syntax error" in result.err, result.err


def test_unknown_query_lists_the_queries(cli, loaded: str) -> None:
    result = cli("--store", loaded, "query", "where_is_it")
    assert result.code == 2
    assert "unknown query 'where_is_it'; available:" in result.err and "graphs" in result.err


def test_unknown_missing_and_bad_parameters(cli, loaded: str) -> None:
    unknown = cli("--store", loaded, "query", "instances", "-p", "cls=tidy:Cup", "-p", "colour=red")
    assert unknown.code == 2 and "unknown parameter 'colour'" in unknown.err and "cls (iri)" in unknown.err
    missing = cli("--store", loaded, "query", "instances")
    assert missing.code == 2 and "missing parameter 'cls'" in missing.err
    malformed = cli("--store", loaded, "query", "instances", "-p", "cls")
    assert malformed.code == 2 and "NAME=VALUE" in malformed.err
    wrong_type = cli("--store", loaded, "query", "instances", "-p", "cls=tdy:Cup")
    assert wrong_type.code == 2 and "cls expects iri" in wrong_type.err


def test_injection_attempt_stays_a_literal(cli, loaded: str, tmp_path: Path) -> None:
    query = tmp_path / "by_label.rq"
    query.write_text("# By label.\n# @param label string: the label\n"
                     "SELECT ?x WHERE { GRAPH ?g { ?x <http://www.w3.org/2000/01/rdf-schema#label> ?label } }\n")
    attack = '"} } ; DROP ALL ; SELECT * WHERE { {"'
    result = cli("--store", loaded, "query", str(query), "-p", f"label={attack}")
    assert result.code == 0, result.err
    assert cli("--store", loaded, "query", "graphs", "-f", "csv").out.splitlines()[1].endswith(",8")


def test_updates_need_the_flag(cli, loaded: str, tmp_path: Path) -> None:
    update = tmp_path / "relabel.rq"
    update.write_text("# Relabel.\n# @param old string: old\n# @param new string: new\n"
                      "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n"
                      "DELETE { GRAPH ?g { ?x rdfs:label ?old } } INSERT { GRAPH ?g { ?x rdfs:label ?new } }\n"
                      "WHERE { GRAPH ?g { ?x rdfs:label ?old } }\n")
    before = cli("--store", loaded, "export").out
    refused = cli("--store", loaded, "query", str(update), "-p", "old=a box", "-p", "new=a crate")
    assert refused.code == 2 and "--update" in refused.err
    assert cli("--store", loaded, "export").out == before
    done = cli("--store", loaded, "query", str(update), "-p", "old=a box", "-p", "new=a crate", "--update")
    assert done.code == 0, done.err
    assert '"a crate"' in cli("--store", loaded, "export").out and '"a box"' not in cli("--store", loaded, "export").out


def test_query_on_the_server(cli, files: Path, oxigraph_server: str) -> None:
    from kb.store import open_store

    with open_store(oxigraph_server) as s:
        s.update("DROP ALL")
    assert cli("--store", oxigraph_server, "load", "--no-validate", str(files / "home.trig")).code == 0
    result = cli("--store", oxigraph_server, "query", "instances", "-p", "cls=tidy:Room", "-f", "csv")
    assert result.out.splitlines()[1].startswith("https://w3id.org/tidykb/id/kitchen,")
