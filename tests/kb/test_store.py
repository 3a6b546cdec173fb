"""The store suite: every test runs on the memory, on-disk and remote (live Oxigraph server) backends."""
from __future__ import annotations

import io

import pytest
import rdflib
from pyoxigraph import BlankNode, Literal, NamedNode, Quad, RdfFormat, Triple
from rdflib.compare import isomorphic

from kb import graphs
from kb.errors import InputError, StoreError, UsageError
from kb.store import SelectResult, Store, format_from_path, open_store, parse_rdf, to_python

# rdflib, used as an independent reader and writer, warns about its own deprecated internals.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:rdflib.*")

EX = "http://example.org/"
G1, G2, G3 = NamedNode(EX + "g1"), NamedNode(EX + "g2"), NamedNode(EX + "g3")

# Two graphs sharing a blank node, literals with language tags, datatypes, unicode and a newline.
DATASET_TRIG = """
@prefix ex: <http://example.org/> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
ex:g1 {
  ex:cup ex:label "tasse"@fr, "cup"@en-GB, "湯呑み"@ja ;
         ex:weight "0.25"^^xsd:double ; ex:count 3 ; ex:seen "2024-05-01T10:00:00Z"^^xsd:dateTime ;
         ex:portable true ; ex:note "two\\nlines, \\"quoted\\" {braces} 🍵" ;
         ex:code "A-7"^^ex:customType ;
         ex:madeOf _:shared .
  _:shared ex:name "ceramic" ; ex:part [ ex:name "glaze" ] .
}
ex:g2 {
  _:shared ex:colour "white" .
  ex:shelf ex:holds ex:cup .
}
"""
GRAPH_TTL = """
@prefix ex: <http://example.org/> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
ex:table ex:label "table"@en, "mesa"@es, "Tisch" ; ex:height "0.75"^^xsd:decimal ;
         ex:has [ ex:name "drawer" ; ex:has [ ex:name "handle" ] ] ;
         ex:id "Ünïcødé ✓" ; ex:built "2020-01-01"^^xsd:date .
"""
SINGLE_FORMATS = {"ttl": "turtle", "nt": "nt", "rdf": "xml", "jsonld": "json-ld"}
DATASET_FORMATS = {"trig": "trig", "nq": "nquads"}


def normalized(graph: rdflib.Graph) -> rdflib.Graph:
    """The graph with language tags in lower case: RDF compares them case-insensitively, and Oxigraph
    stores them lower-cased, while rdflib keeps the case it read."""
    out = rdflib.Graph()
    for s, p, o in graph:
        if isinstance(o, rdflib.Literal) and o.language:
            o = rdflib.Literal(str(o), lang=o.language.lower())
        out.add((s, p, o))
    return out


def rdflib_dataset(data: bytes | str, fmt: str) -> dict[str, rdflib.Graph]:
    """Each named graph of a dataset as an rdflib graph (an independent parser, to check ours)."""
    ds = rdflib.Dataset()
    ds.parse(data=data, format=fmt)
    out = {}
    for ctx in ds.graphs():
        if isinstance(ctx.identifier, rdflib.URIRef) and str(ctx.identifier) != str(rdflib.graph.DATASET_DEFAULT_GRAPH_ID) \
                and len(ctx):
            out[str(ctx.identifier)] = normalized(ctx)
    return out


def store_graphs(store: Store) -> dict[str, rdflib.Graph]:
    return rdflib_dataset(store.dump(RdfFormat.N_QUADS), "nquads")


def store_graph(store: Store, graph: NamedNode) -> rdflib.Graph:
    g = rdflib.Graph()
    g.parse(data=store.dump(RdfFormat.N_TRIPLES, graph), format="nt")
    return normalized(g)


def assert_same_graphs(actual: dict[str, rdflib.Graph], expected: dict[str, rdflib.Graph]) -> None:
    assert sorted(actual) == sorted(expected)
    for name in expected:
        assert isomorphic(actual[name], expected[name]), f"graph {name} differs"


def raw_graph_names(store: Store) -> set[str]:
    """Every graph with triples, staging graphs included (what a user's own GRAPH ?g query would see)."""
    result = store.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }")
    assert isinstance(result, SelectResult)
    return {g.value for g in result.column("g")}  # type: ignore[union-attr]


def load_dataset(store: Store) -> dict[NamedNode, int]:
    return store.load(DATASET_TRIG.encode(), RdfFormat.TRIG)


# -- loading ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ext", SINGLE_FORMATS)
def test_load_each_single_graph_format(store: Store, ext: str) -> None:
    source = rdflib.Graph().parse(data=GRAPH_TTL, format="turtle")
    data = source.serialize(format=SINGLE_FORMATS[ext], encoding="utf-8")
    written = store.load(data, format_from_path(f"x.{ext}"), graph=G1, source=f"x.{ext}")
    assert written == {G1: len(source)}
    assert store.graphs() == [G1]
    assert store.count(G1) == len(source) == store.count()
    assert isomorphic(store_graph(store, G1), normalized(source))


@pytest.mark.parametrize("ext", DATASET_FORMATS)
def test_load_each_dataset_format_keeps_graphs(store: Store, ext: str) -> None:
    expected = rdflib_dataset(DATASET_TRIG, "trig")
    ds = rdflib.Dataset()
    ds.parse(data=DATASET_TRIG, format="trig")
    data = ds.serialize(format=DATASET_FORMATS[ext], encoding="utf-8")
    written = store.load(data, format_from_path(f"x.{ext}"))
    assert set(written) == {G1, G2}
    assert store.graphs() == [G1, G2]
    assert_same_graphs(store_graphs(store), expected)


def test_triples_need_a_graph(store: Store) -> None:
    with pytest.raises(UsageError, match="--graph"):
        store.load(GRAPH_TTL.encode(), RdfFormat.TURTLE)
    assert store.graphs() == []


def test_default_graph_only_retargets_default_graph_triples(store: Store) -> None:
    data = b'<http://a> <http://b> "in default" .\n<http://a> <http://b> "in g2" <http://example.org/g2> .\n'
    store.load(data, RdfFormat.N_QUADS, default_graph=G1)
    assert store.count(G1) == 1 and store.count(G2) == 1
    store.load(data, RdfFormat.N_QUADS, graph=G3)  # graph= puts everything in one graph
    assert store.count(G3) == 2


# -- graph operations ------------------------------------------------------------------------------------
def _t(s: str, o: str) -> Triple:
    return Triple(NamedNode(EX + s), NamedNode(EX + "p"), Literal(o))


def test_replace_add_drop_count_graphs(store: Store) -> None:
    assert store.graphs() == [] and store.count() == 0
    assert store.add_to_graph(G1, [_t("a", "1"), _t("b", "2")]) == 2
    assert store.add_to_graph(G1, [_t("c", "3"), _t("a", "1")]) == 2  # a duplicate is one triple in RDF
    assert store.count(G1) == 3
    store.replace_graph(G2, [Quad(NamedNode(EX + "x"), NamedNode(EX + "p"), Literal("y"), G3)])
    assert store.count(G2) == 1 and store.count(G3) == 0  # a quad's own graph is ignored: G2 is the target
    assert store.graphs() == [G1, G2]
    assert store.count() == 4
    store.replace_graph(G1, [_t("z", "26")])
    assert {q.subject.value for q in store.quads(G1)} == {EX + "z"}
    assert all(q.graph_name == G1 for q in store.quads(G1))
    store.replace_graph(G1, [])  # replacing with nothing empties the graph
    assert store.count(G1) == 0 and store.graphs() == [G2]
    store.drop_graph(G2)
    store.drop_graph(G3)  # absent: not an error
    assert store.graphs() == [] and store.count() == 0


def test_staging_graphs_are_reserved(store: Store) -> None:
    with pytest.raises(UsageError, match="staging"):
        store.add_to_graph(NamedNode(graphs.STAGING_PREFIX + "x"), [_t("a", "1")])


def test_quads_of_every_graph(store: Store) -> None:
    load_dataset(store)
    quads = list(store.quads())
    assert {q.graph_name for q in quads} == {G1, G2}
    assert len(quads) == store.count() == store.count(G1) + store.count(G2)


# -- terms -----------------------------------------------------------------------------------------------
def test_literals_and_unicode_survive(store: Store) -> None:
    load_dataset(store)
    result = store.query("SELECT ?p ?o WHERE { GRAPH <http://example.org/g1> { <http://example.org/cup> ?p ?o } }")
    assert isinstance(result, SelectResult)
    objects = {row["p"].value.removeprefix(EX): row["o"] for row in result}  # type: ignore[union-attr]
    labels = {(t.value, t.language) for t in result.column("o") if isinstance(t, Literal) and t.language}
    assert {(v, lang.lower()) for v, lang in labels} == {("tasse", "fr"), ("cup", "en-gb"), ("湯呑み", "ja")}
    assert objects["weight"] == Literal("0.25", datatype=NamedNode("http://www.w3.org/2001/XMLSchema#double"))
    assert to_python(objects["count"]) == 3 and to_python(objects["weight"]) == 0.25
    assert to_python(objects["portable"]) is True
    assert objects["seen"].datatype.value.endswith("#dateTime")  # type: ignore[union-attr]
    assert objects["code"].datatype == NamedNode(EX + "customType")  # type: ignore[union-attr]
    assert objects["note"].value == 'two\nlines, "quoted" {braces} 🍵'  # type: ignore[union-attr]
    rows = result.python_rows()
    assert {"p": EX + "count", "o": 3} in rows


def test_blank_nodes_survive_and_stay_shared(store: Store) -> None:
    load_dataset(store)
    quads = list(store.quads())
    shared = {q.subject for q in quads if q.predicate == NamedNode(EX + "colour")}
    assert len(shared) == 1 and isinstance(next(iter(shared)), BlankNode)
    (node,) = shared
    assert any(q.object == node and q.graph_name == G1 for q in quads)  # same node in both graphs


def test_two_loads_never_merge_blank_nodes(store: Store) -> None:
    data = b'_:b0 <http://example.org/name> "x" .'
    store.load(data, RdfFormat.N_TRIPLES, graph=G1)
    store.load(data, RdfFormat.N_TRIPLES, graph=G1)
    assert store.count(G1) == 2


# -- export and re-import --------------------------------------------------------------------------------
@pytest.mark.parametrize("ext", DATASET_FORMATS)
def test_dataset_round_trip(store: Store, ext: str) -> None:
    load_dataset(store)
    before = store_graphs(store)
    fmt = format_from_path(f"x.{ext}")
    exported = store.dump(fmt)
    assert_same_graphs(rdflib_dataset(exported, DATASET_FORMATS[ext]), before)  # an independent reader
    for g in store.graphs():
        store.drop_graph(g)
    assert store.count() == 0
    store.load(exported, fmt)
    assert_same_graphs(store_graphs(store), before)


@pytest.mark.parametrize("ext", [*SINGLE_FORMATS, *DATASET_FORMATS])
def test_every_graph_round_trips_alone(store: Store, ext: str) -> None:
    load_dataset(store)
    store.load(GRAPH_TTL.encode(), RdfFormat.TURTLE, graph=G3)
    before = store_graphs(store)
    fmt = format_from_path(f"x.{ext}")
    exported = {g: store.dump(fmt, g) for g in store.graphs()}
    for g in exported:
        store.drop_graph(g)
    for g, data in exported.items():
        if fmt.supports_datasets and fmt != RdfFormat.JSON_LD:
            store.load(data, fmt)  # TriG / N-Quads name their graph themselves
        else:
            store.load(data, fmt, graph=g)
    assert_same_graphs(store_graphs(store), before)


def test_single_graph_format_needs_a_graph(store: Store) -> None:
    with pytest.raises(UsageError, match="single graph"):
        store.dump(RdfFormat.TURTLE)


def test_dump_of_empty_store_is_empty(store: Store) -> None:
    assert store.dump(RdfFormat.N_QUADS).strip() == b""


# -- atomicity -------------------------------------------------------------------------------------------
def _broken(data: str, line_offset: int = 0) -> bytes:
    lines = data.strip().splitlines()
    middle = len(lines) // 2
    return "\n".join(lines[:middle] + ['ex:oops ex:p "never closed ;'] + lines[middle:]).encode()


def test_syntax_error_in_the_middle_changes_nothing(store: Store) -> None:
    load_dataset(store)
    before = store.dump(RdfFormat.N_QUADS)
    with pytest.raises(InputError) as err:
        store.load(_broken(GRAPH_TTL), RdfFormat.TURTLE, graph=G1, source="table.ttl", replace=True)
    assert err.value.source == "table.ttl" and err.value.line is not None and err.value.column is not None
    assert str(err.value).startswith(f"table.ttl:{err.value.line}:{err.value.column}: ")
    assert store.dump(RdfFormat.N_QUADS) == before
    assert raw_graph_names(store) == {G1.value, G2.value}


def test_failure_while_staging_changes_nothing(store: Store, monkeypatch: pytest.MonkeyPatch) -> None:
    load_dataset(store)
    before = store.dump(RdfFormat.N_QUADS)
    real_stage_many = store._stage_many
    calls = []

    def stage_some_then_fail(staged: dict[NamedNode, list[Triple]]) -> None:
        calls.append(list(staged))
        first, *_ = staged
        real_stage_many({first: staged[first]})  # one graph is staged for real, then the write fails
        assert any(name.startswith(graphs.STAGING_PREFIX) for name in raw_graph_names(store))
        raise StoreError("disk full (injected)")

    monkeypatch.setattr(store, "_stage_many", stage_some_then_fail)
    quads = parse_rdf(DATASET_TRIG.encode(), RdfFormat.TRIG) + \
        parse_rdf(GRAPH_TTL.encode(), RdfFormat.TURTLE, graph=G3)
    with pytest.raises(StoreError, match="injected"):
        store.load_quads(quads, replace=True)
    assert len(calls) == 1 and len(calls[0]) == 3
    assert store.dump(RdfFormat.N_QUADS) == before
    assert raw_graph_names(store) == {G1.value, G2.value}  # no staging graph left behind
    assert store.graphs() == [G1, G2] and store.count() == len(before.strip().splitlines())


def test_failure_in_a_backend_stage_changes_nothing(store: Store, monkeypatch: pytest.MonkeyPatch) -> None:
    load_dataset(store)
    before = store.dump(RdfFormat.N_QUADS)
    monkeypatch.setattr(store, "_stage", lambda staging, triples: (_ for _ in ()).throw(StoreError("injected")))
    monkeypatch.setattr(store, "_stage_many", lambda staged: Store._stage_many(store, staged))
    with pytest.raises(StoreError, match="injected"):
        store.replace_graph(G1, [_t("a", "1")])
    assert store.dump(RdfFormat.N_QUADS) == before


def test_failure_while_publishing_changes_nothing(store: Store, monkeypatch: pytest.MonkeyPatch) -> None:
    load_dataset(store)
    before = store.dump(RdfFormat.N_QUADS)
    real_update = store.update

    def update(sparql: str) -> None:
        if "ADD SILENT" in sparql:
            raise StoreError("connection reset (injected)")
        real_update(sparql)

    monkeypatch.setattr(store, "update", update)
    for write in (lambda: store.replace_graph(G1, [_t("a", "1")]), lambda: store.add_to_graph(G3, [_t("a", "1")]),
                  lambda: load_dataset(store)):
        with pytest.raises(StoreError, match="injected"):
            write()
        assert store.dump(RdfFormat.N_QUADS) == before
        assert raw_graph_names(store) == {G1.value, G2.value}


def test_a_multi_operation_update_is_one_transaction(store: Store) -> None:
    load_dataset(store)
    before = store.dump(RdfFormat.N_QUADS)
    with pytest.raises((StoreError, UsageError)):
        # The second operation fails (MOVE from a graph that does not exist, without SILENT).
        store.update(f"DROP GRAPH {G1} ; MOVE GRAPH <http://example.org/absent> TO GRAPH {G2}")
    assert store.dump(RdfFormat.N_QUADS) == before


# -- queries and locations -------------------------------------------------------------------------------
def test_query_forms(store: Store) -> None:
    load_dataset(store)
    assert store.query("ASK { GRAPH ?g { ?s ?p ?o } }") is True
    triples = store.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH {G2} {{ ?s ?p ?o }} }}")
    assert isinstance(triples, list) and len(triples) == store.count(G2)
    result = store.query("SELECT ?x ?unbound WHERE { VALUES ?x { 1 } }")
    assert isinstance(result, SelectResult) and result.variables == ["x", "unbound"]
    assert result.rows == [{"x": Literal("1", datatype=NamedNode("http://www.w3.org/2001/XMLSchema#integer")),
                            "unbound": None}]


def test_query_syntax_error_is_a_usage_error(store: Store) -> None:
    with pytest.raises(UsageError):
        store.query("SELECT WHERE {")
    with pytest.raises(UsageError):
        store.update("INSERT DATA {")


def test_backend_and_location(store: Store) -> None:
    assert store.backend in ("memory", "oxigraph", "sparql-endpoint")
    assert repr(store).startswith(type(store).__name__)
    assert (store.location == "memory:") == (store.backend == "memory")


def test_open_store_locations(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert open_store("memory:").backend == "memory"
    with open_store(tmp_path / "s") as s:
        assert s.backend == "oxigraph" and s.location == str(tmp_path / "s")
    assert open_store("http://127.0.0.1:1").backend == "sparql-endpoint"
    for bad in ("memory:x", "ftp://host/store"):
        with pytest.raises(UsageError):
            open_store(bad)
    monkeypatch.setenv("TIDYKB_STORE", "memory:")
    assert open_store().backend == "memory"
    (tmp_path / "file").write_text("x")
    with pytest.raises(StoreError):
        open_store(tmp_path / "file")


def test_disk_store_persists_and_is_locked(tmp_path) -> None:
    location = tmp_path / "s"
    with open_store(location) as s:
        s.add_to_graph(G1, [_t("a", "1")])
        with pytest.raises(StoreError, match="cannot open"):
            open_store(location)  # RocksDB allows one writer process
    with open_store(location) as s:
        assert s.count(G1) == 1


def test_unreachable_endpoint_is_a_store_error() -> None:
    with pytest.raises(StoreError, match="cannot reach"):
        open_store("http://127.0.0.1:9").graphs()


@pytest.mark.parametrize("name, expected", [("a.ttl", RdfFormat.TURTLE), ("a.trig", RdfFormat.TRIG),
                                            ("a.nt", RdfFormat.N_TRIPLES), ("a.nq", RdfFormat.N_QUADS),
                                            ("a.jsonld", RdfFormat.JSON_LD), ("a.rdf", RdfFormat.RDF_XML),
                                            ("a.owl", RdfFormat.RDF_XML)])
def test_format_from_path(name: str, expected: RdfFormat) -> None:
    assert format_from_path(name) == expected


def test_format_from_explicit_names() -> None:
    assert format_from_path("-", "turtle") == RdfFormat.TURTLE
    assert format_from_path("x.txt", "nq") == RdfFormat.N_QUADS
    assert format_from_path("-", "text/turtle") == RdfFormat.TURTLE
    with pytest.raises(UsageError, match="--format"):
        format_from_path("x.txt")
    with pytest.raises(UsageError, match="compressed"):
        format_from_path("x.ttl.gz")
