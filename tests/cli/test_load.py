"""``tidykb load``: formats, graphs, stdin, --replace, and all-or-nothing loads of several files."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from kb import graphs
from kb.store import open_store
from pyoxigraph import RdfFormat


def dump(location: str) -> bytes:
    with open_store(location) as s:
        return s.dump(RdfFormat.N_QUADS)


def counts(cli, location: str) -> dict[str, int]:
    result = cli("--store", location, "info", "--json")
    assert result.code == 0, result.err
    return {g["name"]: g["triples"] for g in json.loads(result.out)["graphs"]}


def test_load_turtle_into_a_graph_named_after_the_file(cli, files: Path, store_location: str) -> None:
    result = cli("--store", store_location, "load", "--no-validate", str(files / "kitchen.ttl"))
    assert result.code == 0, result.err
    assert result.out == ""  # diagnostics only, on stderr
    assert "file/kitchen" in result.err and graphs.FILE_PREFIX + "kitchen" in result.err
    assert counts(cli, store_location) == {"file/kitchen": 8}


def test_trig_keeps_its_graphs_and_graph_option(cli, files: Path, store_location: str) -> None:
    result = cli("--store", store_location, "load", "--no-validate", str(files / "home.trig"), str(files / "kitchen.ttl"),
                 "--graph", "ontology")
    assert result.code == 0, result.err
    assert counts(cli, store_location) == {"episodic/log1": 1, "ontology": 8, "semantic-map": 2}


def test_replace(cli, files: Path, tmp_path: Path) -> None:
    store = str(tmp_path / "store")
    assert cli("--store", store, "load", "--no-validate", str(files / "kitchen.ttl"), "-g", "semantic-map").code == 0
    assert cli("--store", store, "load", "--no-validate", str(files / "home.trig")).code == 0
    assert counts(cli, store)["semantic-map"] == 10  # added to
    assert cli("--store", store, "load", "--no-validate", str(files / "home.trig"), "--replace").code == 0
    assert counts(cli, store) == {"episodic/log1": 1, "semantic-map": 2}


@pytest.mark.parametrize("fmt", ["nt", "nq", "rdf", "jsonld", "trig", "ttl"])
def test_every_format_by_extension_and_by_flag(cli, files: Path, tmp_path: Path, fmt: str) -> None:
    store = str(tmp_path / "store")
    with open_store("memory:") as mem:  # write the file with the real serializer
        mem.load((files / "kitchen.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.SEMANTIC_MAP)
        data = mem.dump(RdfFormat.from_extension(fmt), None if fmt in ("nq", "trig") else graphs.SEMANTIC_MAP)
    by_ext = tmp_path / f"kitchen.{fmt}"
    by_ext.write_bytes(data)
    odd = tmp_path / "kitchen.data"
    odd.write_bytes(data)
    assert cli("--store", store, "load", "--no-validate", str(by_ext), "-g", "semantic-map").code == 0
    assert cli("--store", store, "load", "--no-validate", str(odd), "--format", fmt, "-g", "commonsense").code == 0
    assert counts(cli, store) == {"semantic-map": 8, "commonsense": 8} or fmt in ("nq", "trig")
    unknown = cli("--store", store, "load", "--no-validate", str(odd))
    assert unknown.code == 2 and "--format" in unknown.err


def test_stdin(cli, files: Path, tmp_path: Path) -> None:
    store = str(tmp_path / "store")
    data = (files / "kitchen.ttl").read_bytes()
    no_format = cli("--store", store, "load", "--no-validate", "-", stdin=data)
    assert no_format.code == 2 and "--format" in no_format.err
    no_graph = cli("--store", store, "load", "--no-validate", "-", "-f", "ttl", stdin=data)
    assert no_graph.code == 2 and "--graph" in no_graph.err
    ok = cli("--store", store, "load", "--no-validate", "-", "-f", "ttl", "-g", "semantic-map", stdin=data)
    assert ok.code == 0, ok.err
    trig = cli("--store", store, "load", "--no-validate", "-", "-f", "trig", stdin=(files / "home.trig").read_bytes())
    assert trig.code == 0, trig.err
    assert counts(cli, store) == {"episodic/log1": 1, "semantic-map": 10}


def test_malformed_file_names_file_line_column_and_changes_nothing(cli, files: Path,
                                                                   store_location: str) -> None:
    assert cli("--store", store_location, "load", "--no-validate", str(files / "home.trig")).code == 0
    before = dump(store_location)
    bad = files / "bad.ttl"
    result = cli("--store", store_location, "load", "--no-validate", str(files / "kitchen.ttl"), str(bad), "--replace",
                 "-g", "semantic-map")
    assert result.code == 1
    line = result.err.strip().splitlines()[-1]
    assert line.startswith(f"tidykb: error: {bad}:5:"), line  # the unterminated string is on line 5
    file_, lineno, column, message = line.removeprefix("tidykb: error: ").split(":", 3)
    assert int(lineno) > 0 and int(column) > 0 and message.strip()
    assert dump(store_location) == before  # the good file given first did not land either


def test_failed_write_of_several_files_changes_nothing(cli, files: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    store = str(tmp_path / "store")
    assert cli("--store", store, "load", "--no-validate", str(files / "kitchen.ttl")).code == 0
    before = dump(store)
    from kb.backends.oxigraph_store import OxigraphStore
    from kb.errors import StoreError

    real = OxigraphStore.update

    def failing_publish(self, sparql: str) -> None:
        if "ADD SILENT" in sparql:
            raise StoreError("injected failure")
        real(self, sparql)

    monkeypatch.setattr(OxigraphStore, "update", failing_publish)
    result = cli("--store", store, "load", "--no-validate", str(files / "home.trig"), str(files / "kitchen.ttl"), "--replace")
    assert result.code == 1 and "injected failure" in result.err
    monkeypatch.undo()
    assert dump(store) == before


def test_missing_file_and_bad_graph(cli, files: Path, tmp_path: Path) -> None:
    store = str(tmp_path / "store")
    missing = cli("--store", store, "load", "--no-validate", str(files / "absent.ttl"))
    assert missing.code == 2 and "no such file" in missing.err
    bad_graph = cli("--store", store, "load", "--no-validate", str(files / "kitchen.ttl"), "-g", "nonsense")
    assert bad_graph.code == 2 and "unknown graph" in bad_graph.err
    no_files = cli("--store", store, "load")
    assert no_files.code == 2


def test_store_from_environment(cli, files: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    store = str(tmp_path / "env-store")
    monkeypatch.setenv("TIDYKB_STORE", store)
    assert cli("load", str(files / "kitchen.ttl"), "-q").code == 2  # -q is a global option, before the verb
    result = cli("-q", "load", "--no-validate", str(files / "kitchen.ttl"))
    assert result.code == 0 and result.err == ""
    assert counts(cli, store) == {"file/kitchen": 8}
