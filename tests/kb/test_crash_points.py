"""Crash safety: every writing verb is killed at each of its write boundaries in turn (kb.crashpoints), then
the store is opened again and must hold exactly what it held before the command or after it, with no
staging graph, journal entry or orphan bulk-load file left; where it holds the before state, running the
command again gives the after state.

The command runs in a forked child that ends with ``os._exit`` at the Nth boundary, as ``kill -9`` would:
no ``finally`` block, no flush, no close.
"""
from __future__ import annotations

import glob
import shutil
from pathlib import Path

import pytest
from pyoxigraph import CanonicalizationAlgorithm, Dataset, NamedNode

from kb import crashpoints, graphs
from kb.bootstrap import ensure_ontology
from kb.ingest import ingest_many
from kb.store import open_store
from reasoner.semantic.map import export_semantic_map
from sim.record import record_days

EXTRA_TTL = """@prefix tidy: <https://w3id.org/tidykb/ontology#> .
@prefix tidyid: <https://w3id.org/tidykb/id/> .
tidyid:mug7 a tidy:Cup ; tidy:note "loaded by hand" .
"""


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A store with the ontology, the semantic map and two days of the simulated home, plus a third log
    and a Turtle file not yet in it."""
    root = tmp_path_factory.mktemp("crash")
    logs = record_days(root / "logs", days=3, seed=0, mode="fast").files
    store = open_store(root / "base")
    try:
        ensure_ontology(store)
        export_semantic_map(store)
        ingest_many(store, logs[:2])
    finally:
        store.close()
    (root / "extra.ttl").write_text(EXTRA_TTL, encoding="utf-8")
    return {"root": root, "store": root / "base", "old": logs[0], "new": logs[2], "ttl": root / "extra.ttl"}


def opened_state(location: Path, loose: tuple[NamedNode, ...] = ()):
    """Open the store as the next command would (which recovers), check nothing is left over, and return
    its content (canonicalised); of a ``loose`` graph (one that holds the time it was written), only its
    size."""
    store = open_store(location)
    try:
        raw = {g.value for g in store.native.named_graphs() if isinstance(g, NamedNode)}
        left = sorted(g for g in raw if g.startswith(graphs.STAGING_PREFIX))
        assert not left, f"staging or journal graphs left after recovery: {left}"
        assert not glob.glob(str(location / "bulk-*.sst")), "orphan bulk-load files left"
        dataset = Dataset(q for q in store.quads() if q.graph_name not in loose)
        dataset.canonicalize(CanonicalizationAlgorithm.UNSTABLE)
        return dataset, tuple(store.count(g) for g in loose)
    finally:
        store.close()


COMMANDS = {
    "ingest a new log": lambda b: ["ingest", str(b["new"])],
    "re-ingest a log": lambda b: ["ingest", str(b["old"])],
    "load a new graph": lambda b: ["load", str(b["ttl"]), "--graph", "file/extra"],
    "load replacing a graph": lambda b: ["load", "--replace", "--no-validate", str(b["ttl"]),
                                         "--graph", "semantic-map"],
    "forget a log": lambda b: ["forget", str(b["old"])],
    "learn": lambda b: ["learn"],
    "onto add-class": lambda b: ["onto", "add-class", "Mug", "--parent", "Drinkware"],
    "sim export-map": lambda b: ["sim", "export-map"],
}

IDEMPOTENT = {"re-ingest a log", "sim export-map"}  # the base store already holds what they write
# Each run of these reasons with HermiT or fits mixtures (seconds): they are not re-run after each crash
# here (benchmarks/reliability.py does).
SLOW = {"learn", "onto add-class"}


@pytest.mark.parametrize("name", list(COMMANDS))
def test_a_crash_at_any_write_boundary_leaves_the_before_or_after_state(base: dict[str, Path], name: str,
                                                                        tmp_path: Path) -> None:
    args = COMMANDS[name](base)
    loose = (graphs.PLACEMENT,) if name == "learn" else ()  # models are named by the time they were fitted
    before = opened_state(base["store"], loose)

    after_dir = tmp_path / "after"
    shutil.copytree(base["store"], after_dir)
    seen = crashpoints.boundaries(["--store", str(after_dir), *args], str(tmp_path / "trace"))
    after = opened_state(after_dir, loose)
    assert seen, f"{name}: no write boundary passed (did the command fail?)"
    if name not in IDEMPOTENT:
        assert after != before, f"{name}: the command changed nothing"

    for n in range(1, len(seen) + 1):
        crashed = tmp_path / f"crash{n}"
        shutil.copytree(base["store"], crashed)
        code = crashpoints.run_forked(["--store", str(crashed), *args], n)
        assert code == crashpoints.CRASH_EXIT, f"{name}: did not reach boundary {n} ({seen[n - 1]})"
        state = opened_state(crashed, loose)
        assert state in (before, after), f"{name}: killed at boundary {n} ({seen[n - 1]}): neither before nor after"
        if state != after and name not in SLOW:  # crashed before the change: running it again does it
            assert crashpoints.run_forked(["--store", str(crashed), *args], None) == 0
            assert opened_state(crashed, loose) == after, f"{name}: re-run after a crash at {n} ({seen[n - 1]})"
        shutil.rmtree(crashed)


def test_a_bulk_load_cut_short_is_undone_when_the_store_is_next_opened(base: dict[str, Path],
                                                                       tmp_path: Path) -> None:
    """A partial bulk load (what a kill in the middle of pyoxigraph's bulk_load leaves: some of the
    graph's triples, its journal entry and a bulk-*.sst file) is dropped whole on the next open."""
    location = tmp_path / "s"
    shutil.copytree(base["store"], location)
    before = opened_state(location)
    from pyoxigraph import Literal, Quad

    from kb.backends.oxigraph_store import _PENDING

    store = open_store(location)
    half = graphs.episodic("half-written")
    store.native.extend([Quad(half, _PENDING, Literal("1"), graphs.JOURNAL)])
    store.native.bulk_load(b'<https://w3id.org/tidykb/id/d1> <https://w3id.org/tidykb/ontology#x> "1" .\n',
                           format=__import__("pyoxigraph").RdfFormat.N_TRIPLES, to_graph=half)
    store.native.extend([Quad(graphs.episodic("stale"), _PENDING, Literal("1"),
                              NamedNode(graphs.STAGING_PREFIX + "0123abcd"))])
    store.native.flush()
    store._store = None  # noqa: SLF001 - as a killed process would: no close()
    store._unlock()  # noqa: SLF001
    (location / "bulk-1234.sst").write_bytes(b"partial")
    reopened = open_store(location)
    assert any("half-written" in line for line in reopened.recovered)
    assert any("orphan bulk-load" in line for line in reopened.recovered)
    reopened.close()
    assert opened_state(location) == before


def test_a_reader_alone_cleans_up_what_a_killed_writer_left(base: dict[str, Path], tmp_path: Path) -> None:
    """`tidykb info` (a read-only open) after a kill: with no other process on the store it recovers as a
    writer would, then reads."""
    location = tmp_path / "s"
    shutil.copytree(base["store"], location)
    crashed = crashpoints.run_forked(["--store", str(location), "ingest", str(base["old"])], 2)
    assert crashed == crashpoints.CRASH_EXIT  # killed with its staging graph written, not published
    reader = open_store(location, read_only=True)
    try:
        assert reader.read_only and any("staging graph" in line for line in reader.recovered)
        left = [g.value for g in reader.native.named_graphs() if g.value.startswith(graphs.STAGING_PREFIX)]
        assert left == []
    finally:
        reader.close()


def test_a_remote_endpoint_drops_the_staging_graphs_of_writers_killed_a_day_ago(oxigraph_server: str) -> None:
    """A server has other clients: a staging graph is a killed writer's only once it is old. Each write
    journals its staging graphs and unjournals them when it publishes; a session's first write drops the old ones."""
    from pyoxigraph import Literal, Triple

    from kb.store import _PENDING

    store = open_store(oxigraph_server)
    target = NamedNode("https://w3id.org/tidykb/graph/file/remote-crash")
    store.replace_graph(target, [Triple(NamedNode("http://e/a"), NamedNode("http://e/p"), Literal("1"))])
    journal = store.query(f"SELECT * WHERE {{ GRAPH {graphs.JOURNAL} {{ ?s ?p ?o }} }}")
    assert len(journal) == 0  # published: nothing pending
    old, live = (NamedNode(graphs.STAGING_PREFIX + name) for name in ("killed-yesterday", "being-written"))
    for staging, started in ((old, 0), (live, __import__("time").time_ns())):
        store._stage(staging, [Triple(NamedNode("http://e/x"), NamedNode("http://e/p"), Literal("2"))])  # noqa: SLF001
        store.update(f'INSERT DATA {{ GRAPH {graphs.JOURNAL} {{ {staging} {_PENDING} "{started}" }} }}')
    reopened = open_store(oxigraph_server)  # the next session's first write sweeps
    reopened.replace_graph(target, [Triple(NamedNode("http://e/a"), NamedNode("http://e/p"), Literal("3"))])
    names = {r["g"].value for r in reopened.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }")}
    assert old.value not in names and live.value in names
    assert reopened.discard_stale_staging(max_age_s=0) == [live]
    reopened.drop_graph(target)
