"""Helpers for CLI tests: run ``tidykb.cli.main`` in-process and capture what it prints."""
from __future__ import annotations

import io
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from tidykb.cli import main

TURTLE = """@prefix tidy: <https://w3id.org/tidykb/ontology#> .
@prefix tidyid: <https://w3id.org/tidykb/id/> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
tidyid:cup1 a tidy:Cup ; rdfs:label "cup one"@en, "tasse"@fr .
tidyid:cup2 a tidy:Cup ; rdfs:label "湯呑み" .
tidyid:shelf a tidy:Shelf ; tidy:holds [ rdfs:label "a box" ] .
"""
TRIG = """@prefix tidy: <https://w3id.org/tidykb/ontology#> .
@prefix tidyid: <https://w3id.org/tidykb/id/> .
<https://w3id.org/tidykb/graph/semantic-map> { tidyid:kitchen a tidy:Room . tidyid:fridge a tidy:Refrigerator . }
<https://w3id.org/tidykb/graph/episodic/log1> { tidyid:det1 a tidy:Detection . }
"""


@dataclass
class Result:
    code: int
    out: str
    err: str


def _ingested_store(location: str, logs, *, learn: bool = False) -> None:
    """An on-disk store at ``location`` with the ontology, ``logs`` ingested and the semantic map (and the
    placement models when ``learn``): what a user has after ``tidykb ingest``, ``sim export-map``, ``learn``."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest_many
    from kb.store import open_store
    from reasoner.placement.facts import learn_placements
    from reasoner.semantic.map import export_semantic_map

    store = open_store(location)
    try:
        ensure_ontology(store)
        ingest_many(store, logs)
        export_semantic_map(store)
        if learn:
            learn_placements(store)
    finally:
        store.close()


@pytest.fixture(scope="session")
def ingested_store() -> Callable[..., None]:
    """``ingested_store(location, logs, learn=False)``: fill a store as a user would (see ``_ingested_store``)."""
    return _ingested_store


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., Result]:
    """``cli("--store", loc, "load", "f.ttl", stdin=b"...")`` -> exit code, stdout, stderr."""
    monkeypatch.delenv("TIDYKB_STORE", raising=False)

    def run(*argv: str, stdin: bytes | None = None) -> Result:
        capsys.readouterr()
        if stdin is not None:
            monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin), encoding="utf-8"))
        try:
            code = main(list(argv))
        except SystemExit as exit_:  # argparse usage errors
            code = int(exit_.code or 0)
        captured = capsys.readouterr()
        return Result(code, captured.out, captured.err)

    return run


@pytest.fixture
def files(tmp_path: Path) -> Path:
    """A directory with a Turtle and a TriG file and a malformed Turtle file."""
    d = tmp_path / "data"
    d.mkdir()
    (d / "kitchen.ttl").write_text(TURTLE, encoding="utf-8")
    (d / "home.trig").write_text(TRIG, encoding="utf-8")
    lines = TURTLE.splitlines()
    lines.insert(4, 'tidyid:oops rdfs:label "never closed ;')
    (d / "bad.ttl").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return d
