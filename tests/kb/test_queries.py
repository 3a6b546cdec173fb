"""Named queries: typed parameters bound by VALUES injection, never formatted into the query text."""
from __future__ import annotations

import re
from datetime import datetime, timedelta, timezone
from importlib import resources
from pathlib import Path

import pytest
from pyoxigraph import Literal, NamedNode, RdfFormat, Store as OxStore

from kb import queries
from kb.errors import UsageError
from kb.queries import TYPES, inject_values, load_query, parse_query_file, query_form, query_names, select
from kb.store import PREFIXES, SelectResult, Store, open_store, to_python

XSD = "http://www.w3.org/2001/XMLSchema#"
TIDY = PREFIXES["tidy"]
DATA = f"""
@prefix tidy: <{TIDY}> .
@prefix tidyid: <{PREFIXES['tidyid']}> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd: <{XSD}> .
tidyid:cup1 a tidy:Cup ; rdfs:label "cup" ; tidy:count 2 ; tidy:weight 0.5e0 ; tidy:portable true ;
  tidy:seen "2024-05-01T10:00:00Z"^^xsd:dateTime .
tidyid:cup2 a tidy:Cup ; rdfs:label "a \\"quoted\\" }} {{ label" ; tidy:count 5 ; tidy:portable false ;
  tidy:seen "2024-06-01T10:00:00Z"^^xsd:dateTime .
tidyid:plate a tidy:Plate ; rdfs:label "plate" .
"""
G = NamedNode("https://w3id.org/tidykb/graph/semantic-map")


@pytest.fixture
def memory_store() -> Store:
    s = open_store("memory:")
    s.load(DATA.encode(), RdfFormat.TURTLE, graph=G)
    return s


def q(text: str, name: str = "t") -> queries.NamedQuery:
    return parse_query_file(text, name)


def values(store: Store, query: queries.NamedQuery, column: str, **params) -> list:
    return [to_python(v) for v in query.select(store, **params).column(column)]


# -- header --------------------------------------------------------------------------------------------
def test_header_parsing() -> None:
    query = q("""# Where a class was last seen.
# Second line of the description.
# @param cls iri: the class, e.g. tidy:Cup
# @param since datetime = 1970-01-01T00:00:00Z: ignore older detections
# @param kind iri = tidy:Cup
# @param label string = "": optional
# @param n int=3
#! not part of the description
SELECT ?x WHERE { ?x a ?cls }
""")
    assert query.description == "Where a class was last seen. Second line of the description."
    p = query.parameters
    assert list(p) == ["cls", "since", "kind", "label", "n"]
    assert p["cls"].required and p["cls"].type == "iri" and p["cls"].doc == "the class, e.g. tidy:Cup"
    assert p["since"].default == "1970-01-01T00:00:00Z" and p["since"].doc == "ignore older detections"
    assert p["kind"].default == "tidy:Cup" and p["kind"].doc == ""
    assert p["label"].default == "" and not p["label"].required
    assert p["n"].default == "3"
    assert "cls (iri)" in query.describe_parameters() and "n (int, default 3)" in query.describe_parameters()


def test_header_errors() -> None:
    with pytest.raises(UsageError, match="unknown type"):
        q("# @param x number: nope\nSELECT * WHERE { ?x ?p ?o }")
    with pytest.raises(UsageError, match="malformed parameter"):
        q("# @param\nSELECT * WHERE { ?x ?p ?o }")


# -- binding ---------------------------------------------------------------------------------------------
def test_iri_parameters(memory_store: Store) -> None:
    query = q("# @param cls iri: class\nSELECT ?x WHERE { GRAPH ?g { ?x a ?cls } } ORDER BY ?x")
    expected = [PREFIXES["tidyid"] + "cup1", PREFIXES["tidyid"] + "cup2"]
    assert values(memory_store, query, "x", cls="tidy:Cup") == expected
    assert values(memory_store, query, "x", cls=TIDY + "Cup") == expected
    assert values(memory_store, query, "x", cls=f"<{TIDY}Cup>") == expected
    assert values(memory_store, query, "x", cls=NamedNode(TIDY + "Cup")) == expected
    for bad in ("nope:Cup", "not an iri", "<http://a b>"):
        with pytest.raises(UsageError, match="cls expects iri"):
            query.bind(cls=bad)


@pytest.mark.parametrize("text", ['a "quoted" } { label', '} } ?x ?p ?o } #', '" } ; DROP ALL ; #',
                                  "new\nline \\ back\tslash", "unicode ✓ 湯呑み", "'single' '''triple'''"])
def test_strings_stay_literal(memory_store: Store, text: str) -> None:
    query = q("# @param label string: a label\n"
              "SELECT ?x ?label WHERE { OPTIONAL { GRAPH ?g { ?x <http://www.w3.org/2000/01/rdf-schema#label> ?label } } }")
    result = query.select(memory_store, label=text)
    # The value is one literal: it never escapes into the query, so the store still holds everything.
    assert all(to_python(v) == text for v in result.column("label"))
    assert memory_store.count() == len(list(memory_store.quads()))
    assert memory_store.count(G) == 13
    sparql = query.bind(label=text)
    assert sparql.count("VALUES") == 1


def test_string_matching_finds_the_tricky_label(memory_store: Store) -> None:
    query = q("# @param label string: a label\n"
              "SELECT ?x WHERE { GRAPH ?g { ?x <http://www.w3.org/2000/01/rdf-schema#label> ?label } }")
    assert values(memory_store, query, "x", label='a "quoted" } { label') == [PREFIXES["tidyid"] + "cup2"]


def test_numbers_booleans_and_times(memory_store: Store) -> None:
    by_count = q("# @param n int: minimum\nSELECT ?x WHERE { GRAPH ?g { ?x <%scount> ?c } FILTER(?c >= ?n) }" % TIDY)
    assert values(memory_store, by_count, "x", n=3) == [PREFIXES["tidyid"] + "cup2"]
    assert values(memory_store, by_count, "x", n="3") == [PREFIXES["tidyid"] + "cup2"]
    assert len(by_count.select(memory_store, n=2.0)) == 2
    for bad in ("three", 2.5, "2.5"):
        with pytest.raises(UsageError, match="n expects int"):
            by_count.bind(n=bad)

    by_weight = q("# @param w float: weight\nSELECT ?x WHERE { GRAPH ?g { ?x <%sweight> ?v } FILTER(?v = ?w) }" % TIDY)
    assert values(memory_store, by_weight, "x", w=0.5) == [PREFIXES["tidyid"] + "cup1"]
    assert values(memory_store, by_weight, "x", w="5e-1") == [PREFIXES["tidyid"] + "cup1"]
    assert "NaN" in by_weight.bind(w=float("nan")) and "INF" in by_weight.bind(w="inf")

    by_flag = q("# @param flag bool: portable\nSELECT ?x WHERE { GRAPH ?g { ?x <%sportable> ?flag } }" % TIDY)
    assert values(memory_store, by_flag, "x", flag=True) == [PREFIXES["tidyid"] + "cup1"]
    assert values(memory_store, by_flag, "x", flag="false") == [PREFIXES["tidyid"] + "cup2"]
    with pytest.raises(UsageError, match="flag expects bool"):
        by_flag.bind(flag="maybe")

    since = q("# @param t datetime: time\nSELECT ?x WHERE { GRAPH ?g { ?x <%sseen> ?s } FILTER(?s > ?t) } ORDER BY ?x" % TIDY)
    assert values(memory_store, since, "x", t="2024-05-15T00:00:00Z") == [PREFIXES["tidyid"] + "cup2"]
    assert values(memory_store, since, "x", t=datetime(2024, 5, 15, tzinfo=timezone.utc)) == \
        [PREFIXES["tidyid"] + "cup2"]
    cest = timezone(timedelta(hours=2))
    assert values(memory_store, since, "x", t=datetime(2024, 5, 1, 12, 30, tzinfo=cest)) == \
        [PREFIXES["tidyid"] + "cup2"]  # 10:30Z, after cup1 was seen
    assert values(memory_store, since, "x", t="2024-01-01T00:00:00") == [PREFIXES["tidyid"] + "cup1",
                                                                       PREFIXES["tidyid"] + "cup2"]  # naive: UTC
    with pytest.raises(UsageError, match="t expects datetime"):
        since.bind(t="yesterday")
    stamp = since.bind(t="2024-05-01T12:00:00+02:00")
    assert '"2024-05-01T10:00:00Z"^^<http://www.w3.org/2001/XMLSchema#dateTime>' in stamp


def test_date_parameter() -> None:
    query = q("# @param d date: day\nSELECT ?d WHERE { }")
    assert '"2024-05-01"^^<http://www.w3.org/2001/XMLSchema#date>' in query.bind(d="2024-05-01")


def test_defaults_and_optional(memory_store: Store) -> None:
    query = q("# @param cls iri = tidy:Plate: class\n# @param g iri = : graph\n"
              "SELECT ?x ?g WHERE { GRAPH ?g { ?x a ?cls } }")
    assert values(memory_store, query, "x") == [PREFIXES["tidyid"] + "plate"]
    assert values(memory_store, query, "x", cls=None) == [PREFIXES["tidyid"] + "plate"]  # None: the default
    assert "VALUES" not in query.bind() and "GRAPH ?g" in query.bind()  # an empty default stays unbound
    assert len(query.select(memory_store, cls="tidy:Cup", g=G.value)) == 2
    assert len(query.select(memory_store, cls="tidy:Cup", g="tidy:other")) == 0


def test_missing_and_unknown_parameters_list_the_parameters() -> None:
    query = q("# @param cls iri: class\n# @param n int = 1: count\nSELECT ?x WHERE { ?x a ?cls }", "where_is")
    with pytest.raises(UsageError, match=r"where_is: missing parameter 'cls' \(parameters: cls \(iri\), "
                                         r"n \(int, default 1\)\)"):
        query.bind()
    with pytest.raises(UsageError, match=r"unknown parameter 'colour' \(parameters: cls \(iri\), n "):
        query.bind(cls="tidy:Cup", colour="red")
    with pytest.raises(UsageError, match=r"parameters: none"):
        q("SELECT * WHERE { ?s ?p ?o }").bind(x=1)


# -- VALUES placement ------------------------------------------------------------------------------------
# A literal: an IRI would also be written in place of ?x in the patterns (test_iri_written_in_patterns).
T = {"x": Literal("x")}
BLOCK = 'VALUES (?x) { ("x") }'


def _check(sparql: str) -> None:
    """The text is valid SPARQL (query or update)."""
    store = OxStore()
    if query_form(sparql) in ("SELECT", "ASK", "CONSTRUCT", "DESCRIBE"):
        store.query(sparql)
    else:
        store.update(sparql)


@pytest.mark.parametrize("text, expected", [
    ("SELECT ?s WHERE { ?s ?p ?x }", "SELECT ?s WHERE { %s  ?s ?p ?x }"),
    ("select ?s where{?s ?p ?x}", "select ?s where{ %s ?s ?p ?x}"),
    ("SELECT * { ?s ?p ?x }", "SELECT * { %s  ?s ?p ?x }"),
    ("ASK { ?s ?p ?x }", "ASK { %s  ?s ?p ?x }"),
    ("PREFIX where: <http://example.org/where>\nSELECT ?where WHERE { ?where where:where ?x }",
     "PREFIX where: <http://example.org/where>\nSELECT ?where WHERE { %s  ?where where:where ?x }"),
    ("# WHERE { in a comment\nSELECT ?s WHERE { ?s ?x \"WHERE {\" }",
     "# WHERE { in a comment\nSELECT ?s WHERE { %s  ?s ?x \"WHERE {\" }"),
    ("CONSTRUCT { ?s ?p ?x } WHERE { ?s ?p ?x }", "CONSTRUCT { ?s ?p ?x } WHERE { %s  ?s ?p ?x }"),
    ("CONSTRUCT WHERE { ?s ?p ?x }", "CONSTRUCT { ?s ?p ?x } WHERE { %s  ?s ?p ?x }"),
    ("SELECT ?s WHERE { ?s ?x ?o } VALUES ?o { 1 }", "SELECT ?s WHERE { %s  ?s ?x ?o } VALUES ?o { 1 }"),
    ("SELECT (EXISTS { ?a ?b ?c } AS ?e) WHERE { ?s ?p ?x }",
     "SELECT (EXISTS { ?a ?b ?c } AS ?e) WHERE { %s  ?s ?p ?x }"),
])
def test_values_placement(text: str, expected: str) -> None:
    bound = inject_values(text, T)
    assert " ".join(bound.split()) == " ".join(expected.replace("%s", BLOCK).split()), bound
    _check(bound)


def test_values_in_subqueries(memory_store: Store) -> None:
    text = ("SELECT ?x ?n WHERE { ?x a ?cls . { SELECT ?x (COUNT(*) AS ?n) WHERE { ?x ?p ?o } GROUP BY ?x } }")
    bound = inject_values(text, {"cls": Literal("Plate")})  # a literal: an IRI would also be written in place
    assert bound.count("VALUES") == 1  # the outer group; the subquery never names ?cls
    _check(bound)
    named = "SELECT ?x ?n WHERE { { SELECT ?x (COUNT(*) AS ?n) WHERE { ?x a ?cls } GROUP BY ?x } }"
    assert inject_values(named, {"cls": Literal("Plate")}).count("VALUES") == 2  # the outer text holds it
    only_sub = "SELECT ?x WHERE { { SELECT ?x WHERE { GRAPH ?g { ?x a ?cls } } } }"
    query = q("# @param cls iri: class\n" + only_sub)
    assert values(memory_store, query, "x", cls="tidy:Plate") == [PREFIXES["tidyid"] + "plate"]
    direct = "SELECT ?x WHERE { { SELECT ?x { GRAPH ?g { ?x a ?cls } } } }"  # a group holding only a subquery
    assert values(memory_store, q("# @param cls iri: c\n" + direct), "x", cls="tidy:Plate") == \
        [PREFIXES["tidyid"] + "plate"]
    bound = inject_values("SELECT ?x WHERE { SELECT ?x WHERE { ?x a ?cls } }", {"cls": Literal("Cup")})
    assert bound.count("VALUES") == 1 and "{ SELECT" in bound  # VALUES may not precede SELECT
    _check(bound)


@pytest.mark.parametrize("text", [
    "DELETE { GRAPH ?g { ?s ?p ?x } } INSERT { GRAPH ?g { ?s ?p ?s } } WHERE { GRAPH ?g { ?s ?p ?x } }",
    "WITH <http://example.org/g> DELETE { ?s ?p ?x } WHERE { ?s ?p ?x }",
    "DELETE WHERE { GRAPH ?g { ?s ?p ?x } }",
    "PREFIX ex: <http://example.org/>\nINSERT { GRAPH ex:g { ex:a ex:b ?x } } WHERE { } ;\n"
    "DELETE { GRAPH ex:g { ?s ?p ?x } } WHERE { GRAPH ex:g { ?s ?p ?x } }",
])
def test_values_in_updates(text: str) -> None:
    bound = inject_values(text, T)
    assert bound.count("VALUES") == text.count("WHERE")
    _check(bound)


def test_update_query_binds_in_every_operation(memory_store: Store) -> None:
    query = q("""# Rename a label everywhere.
# @param old string: the old label
# @param new string: the new label
PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
DELETE { GRAPH ?g { ?x rdfs:label ?old } } INSERT { GRAPH ?g { ?x rdfs:label ?new } }
WHERE { GRAPH ?g { ?x rdfs:label ?old } }""")
    assert query.is_update and query.form == "DELETE"
    assert query.run(memory_store, old="plate", new='dish "}"') is True
    labels = q("SELECT ?l WHERE { GRAPH ?g { ?x <http://www.w3.org/2000/01/rdf-schema#label> ?l } }")
    assert 'dish "}"' in values(memory_store, labels, "l") and "plate" not in values(memory_store, labels, "l")


def test_a_bound_graph_variable_is_also_written_in(memory_store: Store) -> None:
    """Oxigraph would not use a VALUES-bound graph in ``GRAPH ?g``: the IRI goes in its place as well."""
    query = q("# @param g iri: graph\nPREFIX tidy: <%s>\n"
              "SELECT ?g ?x WHERE { GRAPH ?g { ?x a tidy:Cup } } ORDER BY ?x" % TIDY)
    bound = query.bind(g=G.value)
    assert f"GRAPH <{G.value}> {{" in bound and "VALUES (?g)" in bound
    rows = query.select(memory_store, g=G.value).python_rows()
    assert [(r["g"], r["x"]) for r in rows] == [(G.value, PREFIXES["tidyid"] + "cup1"),
                                              (G.value, PREFIXES["tidyid"] + "cup2")]
    other = NamedNode("https://w3id.org/tidykb/graph/elsewhere")
    assert query.select(memory_store, g=other).python_rows() == []
    literal = inject_values("SELECT ?x WHERE { GRAPH ?g { ?x ?p ?o } }", {"g": Literal("not an IRI")})
    assert "GRAPH ?g" in literal  # only IRIs are written in; a literal leaves the (empty) match to SPARQL


def test_values_only_where_the_query_names_the_variable(memory_store: Store) -> None:
    """A (sub)query that does not name a parameter gets no VALUES for it (Virtuoso 7.2 answers wrongly with
    such a row joined to a subquery), unless SELECT * would show the binding."""
    g = {"g": G, "x": Literal("x")}
    only_graph = inject_values("SELECT ?s WHERE { GRAPH ?g { ?s ?p ?o } }", g)
    assert "VALUES" not in only_graph and f"GRAPH {G} {{" in only_graph
    assert "VALUES (?g ?x)" in inject_values("SELECT * WHERE { GRAPH ?g { ?s ?p ?o } }", g)
    assert "VALUES (?g)" in inject_values("SELECT ?g ?s WHERE { GRAPH ?g { ?s ?p ?o } }", g)
    assert inject_values("ASK { ?s ?p ?o }", g) == "ASK { ?s ?p ?o }"
    nested = inject_values("SELECT ?s WHERE { { SELECT ?s WHERE { ?s ?p ?x } } GRAPH ?g { ?s ?p ?o } }", g)
    assert nested.count("VALUES (?x)") == 2 and "?g" not in nested  # the outer query names ?x in its subquery
    query = q("# @param g iri: graph\nPREFIX tidy: <%s>\nSELECT ?x WHERE { GRAPH ?g { ?x a tidy:Cup } } ORDER BY ?x"
              % TIDY)
    assert values(memory_store, query, "x", g=G.value) == [PREFIXES["tidyid"] + "cup1", PREFIXES["tidyid"] + "cup2"]


def test_iri_written_in_patterns(memory_store: Store) -> None:
    """A bound IRI also stands in place of its variable in graph patterns (triples, path ends, EXISTS) and in
    the expressions of the WHERE group itself, never in a projection, a modifier, BOUND() or a VALUES
    block; the rows are those of the VALUES join."""
    x = {"x": NamedNode(TIDY + "Cup")}
    text = ("SELECT ?x ?s WHERE { ?s a ?x . ?s <urn:p>* ?x FILTER(?x != ?s) FILTER NOT EXISTS { ?x <urn:q> ?s }"
            " FILTER(BOUND(?x)) BIND(?x AS ?y) { SELECT ?x (COUNT(*) AS ?n) WHERE { ?o a ?x } GROUP BY ?x } }"
            " ORDER BY ?x")
    bound = inject_values(text, x)
    cup = f"<{TIDY}Cup>"
    assert bound.count(f"a {cup}") == 2 and f"<urn:p>* {cup}" in bound and f"{{ {cup} <urn:q> ?s }}" in bound
    assert f"FILTER({cup} != ?s)" in bound and f"BIND({cup} AS ?y)" in bound and "FILTER(BOUND(?x))" in bound
    assert "GROUP BY ?x" in bound and "ORDER BY ?x" in bound and "SELECT ?x ?s" in bound
    assert bound.count("VALUES (?x)") == 2
    _check(bound)
    # In a nested group whose FILTER reads ?x, only the pattern binds it there: it stays a variable.
    nested = inject_values("SELECT ?s WHERE { { ?s a ?x FILTER(?s != ?x) } UNION { ?s <urn:p> ?x } }", x)
    assert "{ ?s a ?x FILTER(?s != ?x) }" in nested and f"{{ ?s <urn:p> {cup} }}" in nested
    query = q("# @param cls iri: c\nSELECT ?x ?cls WHERE { GRAPH ?g { ?x a ?cls } } ORDER BY ?x")
    rows = query.select(memory_store, cls="tidy:Cup").python_rows()
    assert [(r["x"], r["cls"]) for r in rows] == [(PREFIXES["tidyid"] + "cup1", TIDY + "Cup"),
                                                (PREFIXES["tidyid"] + "cup2", TIDY + "Cup")]


def test_no_group_to_bind_into() -> None:
    with pytest.raises(UsageError, match="no WHERE group"):
        inject_values("DESCRIBE <http://example.org/x>", T)
    with pytest.raises(UsageError, match="unbalanced"):
        inject_values("SELECT * WHERE { ?s ?p ?o ", T)
    assert inject_values("DESCRIBE <http://example.org/x>", {}) == "DESCRIBE <http://example.org/x>"


@pytest.mark.parametrize("text, form", [
    ("SELECT * {}", "SELECT"), ("PREFIX insert: <http://x/>\nBASE <http://y/>\nask { ?insert ?p ?o }", "ASK"),
    ("# DELETE\nCONSTRUCT WHERE { ?s ?p ?o }", "CONSTRUCT"), ("DESCRIBE ?x {}", "DESCRIBE"),
    ("INSERT DATA { }", "INSERT"), ("DROP SILENT GRAPH <http://g>", "DROP"), ("CLEAR ALL", "CLEAR"),
])
def test_query_form(text: str, form: str) -> None:
    assert query_form(text) == form
    assert q(text).is_update == (form not in ("SELECT", "ASK", "CONSTRUCT", "DESCRIBE"))


# -- loading queries -------------------------------------------------------------------------------------
def test_load_by_name_and_by_path(tmp_path: Path) -> None:
    assert "graphs" in query_names()
    assert load_query("graphs").name == "graphs"
    path = tmp_path / "mine.rq"
    path.write_text("# @param s iri: subject\nSELECT ?p WHERE { ?s ?p ?o }")
    query = load_query(str(path))
    assert query.name == "mine" and query.source == str(path) and "s" in query.parameters
    with pytest.raises(UsageError, match=r"unknown query 'nope'; available: .*graphs"):
        load_query("nope")
    with pytest.raises(UsageError, match="not found"):
        load_query(str(tmp_path / "absent.rq"))


def test_select_helper_refuses_non_select(memory_store: Store) -> None:
    with pytest.raises(UsageError, match="not a SELECT"):
        q("ASK { ?s ?p ?o }").select(memory_store)


def test_shipped_queries_run_on_a_fixture_graph(memory_store: Store) -> None:
    counts = {row["g"].value: to_python(row["triples"]) for row in select(memory_store, "graphs")}  # type: ignore
    assert counts == {G.value: 13}
    about = select(memory_store, "describe", subject="tidyid:plate")
    assert {(r["p"].value, to_python(r["o"])) for r in about} == {  # type: ignore[union-attr]
        ("http://www.w3.org/1999/02/22-rdf-syntax-ns#type", TIDY + "Plate"),
        ("http://www.w3.org/2000/01/rdf-schema#label", "plate")}
    cups = select(memory_store, "instances", cls="tidy:Cup")
    assert [to_python(v) for v in cups.column("instance")] == [PREFIXES["tidyid"] + "cup1",
                                                               PREFIXES["tidyid"] + "cup2"]
    assert len(select(memory_store, "instances", cls="tidy:Cup", graph="tidy:elsewhere")) == 0


# -- every shipped query -----------------------------------------------------------------------------------
SHIPPED = sorted(p.name for p in resources.files("queries").iterdir() if p.name.endswith(".rq"))


@pytest.mark.parametrize("filename", SHIPPED)
def test_every_shipped_query_parses(filename: str) -> None:
    """Header parameters have known types and appear in the query; bound with sample values, it is valid
    SPARQL. Each query also needs its own test on a small fixture graph (see its module's tests)."""
    query = load_query(filename.removesuffix(".rq"))
    samples = {"iri": "tidy:Thing", "string": "x", "int": 1, "float": 1.5, "bool": True,
               "datetime": "2024-01-01T00:00:00Z", "date": "2024-01-01"}
    body = re.sub(r"#[^\n]*", "", query.text)
    for p in query.parameters.values():
        assert p.type in TYPES
        assert re.search(rf"[?$]{p.name}\b", body), f"{filename}: parameter {p.name} is not used in the query"
        if p.default:
            p.to_term(p.default, query.name)  # a default must convert to its type
    sparql = query.bind(**{p.name: samples[p.type] for p in query.parameters.values()})
    _check(sparql)
    assert query.description, f"{filename}: the first comment lines should say what the query does"
