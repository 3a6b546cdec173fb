"""The remote backend against a live Virtuoso 7 on loopback, as Debian packages it (its virtuoso.ini with only
ports and files moved: benchmarks/server.py; a fresh database in tmp): the store operations and the memory
queries give what the embedded store gives, numbers exact, and a result the server cuts at its row limit
(ResultSetMaxRows = 10000) is refused or paged, never taken as complete. Virtuoso is installed by
scripts/setup.sh; the test skips only where its binary is missing."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from pyoxigraph import BlankNode, Literal, NamedNode, RdfFormat, Triple

from kb import graphs, memory, queries
from kb.bootstrap import ensure_ontology
from kb.store import open_store, to_python

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(not (shutil.which("virtuoso-t") and shutil.which("isql-vt")),
                                reason="Virtuoso is not installed (scripts/setup.sh installs virtuoso-opensource)")

T = "https://w3id.org/tidykb/ontology#"
# 2024-03-01 is a Friday, 2024-03-02 a Saturday.
DETECTIONS = [("d1", "Bottle", "2024-03-01T08:15:00Z", 1.0, 0.3667726535179225, 0.8),  # Virtuoso prints 0.366773
              ("d2", "Bottle", "2024-03-01T19:30:00Z", 3.0, 1.0, 0.9),
              ("d3", "Cup", "2024-03-02T08:45:00Z", 1.1, 2.1, 0.8),
              ("d4", "WineGlass", "2024-03-02T23:10:00Z", 5.0, 5.0, 1.5)]
MEMORY = "\n".join(
    ["@prefix tidy: <%s> . @prefix sosa: <http://www.w3.org/ns/sosa/> ." % T,
     "@prefix xsd: <http://www.w3.org/2001/XMLSchema#> . @prefix id: <https://w3id.org/tidykb/id/> .",
     "@prefix prov: <http://www.w3.org/ns/prov#> .",
     'id:ep1 a tidy:Patrol ; prov:startedAtTime "2024-03-01T08:00:00Z"^^xsd:dateTime .']
    + [f'id:{d} a tidy:Detection ; tidy:detectedClass tidy:{c} ; sosa:resultTime "{t}"^^xsd:dateTime ; tidy:x {x}e0 ;'
       f' tidy:y {y}e0 ; tidy:z {z}e0 ; tidy:confidence 0.9e0 ; tidy:robot id:robot ; tidy:robotX 0.0e0 ;'
       f' tidy:robotY 0.0e0 ; tidy:robotYaw 0.5e0 ; tidy:inEpisode id:ep1 .'
       for d, c, t, x, y, z in DETECTIONS]
    # The per-log summary ingest writes (kb/ingest/events.py): Virtuoso cannot enumerate graphs with
    # GRAPH ?g {}, so there the memory queries read only graphs that have one.
    + ['id:log a tidy:Log ; tidy:logFile "fixture.mcap" ; tidy:detectionCount 4 ;'
       ' tidy:firstDetectionTime "2024-03-01T08:15:00Z"^^xsd:dateTime ;'
       ' tidy:lastDetectionTime "2024-03-02T23:10:00Z"^^xsd:dateTime .']
    + [f'id:summary-{c} a tidy:ClassSummary ; tidy:summarisedClass tidy:{c} ; tidy:detectionCount {len(ts)} ;'
       f' tidy:firstDetectionTime "{min(ts)}"^^xsd:dateTime ; tidy:lastDetectionTime "{max(ts)}"^^xsd:dateTime ;'
       f' tidy:latestDetection id:{max((t, d) for d, cc, t, *_ in DETECTIONS if cc == c)[1]} .'
       for c, ts in {c: [t for _, cc, t, *_ in DETECTIONS if cc == c] for _, c, *_ in DETECTIONS}.items()]
).encode()

CASES = [("last_seen", {"cls": "tidy:Bottle"}), ("last_seen", {"cls": "tidy:Drinkware"}),
         ("detections_between", {"cls": "tidy:Bottle", "start": "2024-03-01T12:00:00Z", "end": "2024-03-02T23:10:00Z"}),
         ("detections_between", {"cls": "tidy:Drinkware", "start": "2024-03-01T12:00:00Z", "end": "2024-03-02T23:10:00Z"}),
         ("detections_by_hour", {"from_hour": 8, "to_hour": 8}), ("detections_by_hour", {"cls": "tidy:Cup"}),
         ("detections_by_hour", {"from_hour": 19, "to_hour": 7}), ("detections_by_weekday", {"weekday": 5}),
         ("detections_by_weekday", {"weekday": 6, "cls": "tidy:Cup"}),
         ("detections_in_box", {"min_x": 0.5, "max_x": 1.5, "min_y": 1.5, "max_y": 2.5}),
         ("robot_pose_at_detections", {}), ("counts_per_class_per_day", {}), ("latest_patrol_detections", {}),
         ("patrols", {}), ("patrol_sightings", {}), ("unindexed_graphs", {})]


@pytest.fixture(scope="module")
def virtuoso(tmp_path_factory: pytest.TempPathFactory):
    from benchmarks.server import start_virtuoso, stop

    proc, url = start_virtuoso(tmp_path_factory.mktemp("virtuoso"))
    yield url
    stop(proc)


@pytest.fixture(scope="module")
def stores(virtuoso):
    remote, local = open_store(virtuoso), open_store("memory:")
    for store in (remote, local):
        ensure_ontology(store)  # OWL restrictions: blank nodes, which INSERT DATA on Virtuoso refuses
        store.load(MEMORY, RdfFormat.TURTLE, graph=graphs.episodic("fixture"))
    return remote, local


def _values(result, ordered: bool = True) -> list[dict]:
    rows = [{k: to_python(v) for k, v in row.items()} for row in result]
    return rows if ordered else sorted(rows, key=lambda r: sorted((k, str(v)) for k, v in r.items()))


def test_ontology_and_memory_arrive_whole(stores):
    remote, local = stores
    for graph in (graphs.ONTOLOGY, graphs.SHAPES, graphs.episodic("fixture")):
        assert remote.count(graph) == local.count(graph), graph
    assert not any("staging" in g.value for g in remote.graphs())


@pytest.mark.parametrize(("name", "params"), CASES)
def test_memory_queries_agree(stores, name, params):
    remote, local = stores
    ordered = "ORDER BY" in queries.load_query(name).text
    assert _values(queries.select(remote, name, **params), ordered) == \
        _values(queries.select(local, name, **params), ordered)


@pytest.mark.parametrize(("name", "params"), CASES)
def test_memory_ask_agrees(stores, name, params):
    remote, local = stores
    ordered = "ORDER BY" in queries.load_query(name).text
    assert _values(memory.ask(remote, name, **params), ordered) == _values(memory.ask(local, name, **params), ordered)


def test_numbers_are_exact_and_days_whole(stores):
    remote, local = stores
    day = {"cls": "tidy:Bottle", "start": "2024-03-01T00:00:00Z", "end": "2024-03-02T00:00:00Z"}
    rows = queries.select(remote, "detections_between", **day).python_rows()
    assert [r["y"] for r in rows] == [0.3667726535179225, 1.0]  # not Virtuoso's printed 0.366773
    assert rows == queries.select(local, "detections_between", **day).python_rows()


def test_a_cut_result_is_refused_or_paged(stores):
    from kb.backends.sparql_endpoint import ResultTruncated

    remote, local = stores
    ontology = f"GRAPH {graphs.ONTOLOGY} {{ ?a ?b ?c }}"
    with pytest.raises(ResultTruncated, match="10,000 rows"):  # the packaged ResultSetMaxRows
        remote.query(f"SELECT ?a ?d WHERE {{ {ontology} GRAPH {graphs.ONTOLOGY} {{ ?d ?e ?f }} }} LIMIT 10001")
    # Store.quads pages a graph past the limit by subject; a "#! page-by:" query pages by its variable.
    g = NamedNode("https://w3id.org/tidykb/graph/file/virtuoso-many")
    p = NamedNode(T + "n")
    triples = [Triple(NamedNode(f"https://w3id.org/tidykb/id/s{i // 2}"), p, Literal(str(i))) for i in range(10_500)]
    remote.replace_graph(g, triples)
    try:
        assert sorted(str(q.triple) for q in remote.quads(g)) == sorted(map(str, triples))
        assert len(list(remote.quads())) == sum(1 for _ in local.quads()) + len(triples)
        paged = remote.query(f"#! page-by: ?s\nSELECT ?s ?o WHERE {{ GRAPH {g} {{ ?s ?p ?o }} }}")
        assert sorted((str(r["s"]), str(r["o"])) for r in paged) == \
            sorted((str(t.subject), str(t.object)) for t in triples)
    finally:
        remote.drop_graph(g)


def test_a_query_stopped_at_the_time_limit_is_refused(stores):
    """Virtuoso stops a query at its time limit (MaxQueryExecutionTime, or the request's timeout) and answers
    HTTP 200 with the rows it had, often none, saying so only in a header: refused, never taken whole."""
    from kb.backends.sparql_endpoint import ResultIncomplete, SparqlEndpointStore

    remote, _ = stores
    hurried = SparqlEndpointStore(remote.location, server_timeout_ms=1)
    heavy = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f FILTER(STR(?c) != STR(?f)) }"
    with pytest.raises(ResultIncomplete, match="time limit"):
        hurried.query(heavy)
    assert remote.query("SELECT ?s WHERE { ?s ?p ?o } LIMIT 1").rows  # without a timeout: the whole answer


def test_virtuoso_graphs_are_left_out(stores):
    remote, local = stores
    assert remote.graphs() == local.graphs()
    assert _values(queries.select(remote, "graphs")) == _values(queries.select(local, "graphs"))


def test_blank_nodes_round_trip(stores):
    remote, _ = stores
    g = NamedNode("https://w3id.org/tidykb/graph/file/virtuoso-check")
    b = BlankNode()
    s, p = NamedNode("https://w3id.org/tidykb/id/x"), NamedNode(T + "p")
    remote.replace_graph(g, [Triple(s, p, b), Triple(b, p, Literal("2"))])
    quads = list(remote.quads(g))
    assert len(quads) == 2
    inner = next(q.object for q in quads if q.subject == s)
    assert isinstance(inner, BlankNode) and any(q.subject == inner for q in quads)
    remote.drop_graph(g)
    assert g not in remote.graphs()
