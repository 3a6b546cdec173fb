"""Ontology editing (reasoner.ontology_edit, ``tidykb onto``): each edit path accepted and rejected.

A rejected edit must leave the store byte-for-byte as it was (dumps compared). HermiT starts a JVM
(~2 s) per checked edit, so the edits share one store per module and the rejections that a pre-check
catches run no reasoner; about ten reasoner runs in all.
"""
from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from pyoxigraph import Literal, NamedNode, RdfFormat, Triple, parse
from rdflib import Graph
from rdflib.compare import isomorphic

from kb import bootstrap, graphs
from kb.errors import UsageError, ValidationError
from kb.store import Store, open_store
from kb.vocab import RDF, XSD, individual, tidy
from reasoner import ontology_edit as edit

owlready2 = pytest.importorskip("owlready2")

MAP = """@prefix tidy: <https://w3id.org/tidykb/ontology#> .
@prefix room: <https://w3id.org/tidykb/id/room/> .
@prefix furniture: <https://w3id.org/tidykb/id/furniture/> .
@prefix door: <https://w3id.org/tidykb/id/door/> .
@prefix region: <https://w3id.org/tidykb/id/region/> .
@prefix spot: <https://w3id.org/tidykb/id/spot/> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
room:kitchen a tidy:Room ; rdfs:label "kitchen" .
furniture:fridge a tidy:Refrigerator ; rdfs:label "fridge" ; tidy:isInsideOf room:kitchen ;
    tidy:x 1.0e0 ; tidy:y 2.0e0 ; tidy:z 0.9e0 ; tidy:yaw 0.0e0 ; tidy:halfX 0.35e0 ; tidy:halfY 0.3e0 ;
    tidy:halfZ 0.9e0 ; tidy:hasDoor door:fridge_door .
door:fridge_door a tidy:Door ; rdfs:label "fridge_door" ; tidy:isOpen false ; tidy:openingAngle 0.0e0 ;
    tidy:maxOpeningAngle 1.6e0 .
region:fridge_shelf a tidy:ShelfLevel ; rdfs:label "fridge_shelf" ; tidy:isInsideOf furniture:fridge ;
    tidy:x 1.0e0 ; tidy:y 2.0e0 ; tidy:z 1.2e0 ; tidy:yaw 0.0e0 ; tidy:halfX 0.3e0 ; tidy:halfY 0.25e0 ;
    tidy:halfZ 0.05e0 .
furniture:counter a tidy:Counter ; rdfs:label "counter" ; tidy:isInsideOf room:kitchen ;
    tidy:x 3.0e0 ; tidy:y 1.0e0 ; tidy:z 0.45e0 ; tidy:yaw 1.57e0 ; tidy:halfX 1.0e0 ; tidy:halfY 0.3e0 ;
    tidy:halfZ 0.45e0 .
spot:keys a tidy:Spot ; rdfs:label "keys" ; tidy:isInsideOf room:kitchen ; tidy:x 0.2e0 ; tidy:y 0.1e0 .
"""
POSE, EXTENT = (3.0, 1.0, 0.95, 0.0), (0.2, 0.2, 0.05)
RDFS_LABEL = NamedNode("http://www.w3.org/2000/01/rdf-schema#label")


def _map_triples() -> list[Triple]:
    return [q.triple for q in parse(MAP.encode(), format=RdfFormat.TURTLE)]


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Store]:
    """One on-disk store for the module: the packaged ontology and shapes, and a small kitchen map."""
    s = open_store(tmp_path_factory.mktemp("onto") / "store")
    bootstrap.ensure_ontology(s)
    s.replace_graph(graphs.SEMANTIC_MAP, _map_triples())
    try:
        yield s
    finally:
        s.close()


@pytest.fixture(scope="module")
def mug(store: Store) -> edit.EditResult:
    """An accepted add-class, shared by the add-class and export tests (one reasoner run)."""
    return edit.add_class(store, "CoffeeMug", ["Cup"], portable=True, label="coffee mug")


def _dump(store: Store) -> bytes:
    return store.dump(RdfFormat.N_QUADS)


def rejected(store: Store, error: type[Exception], call: Callable[[], object]) -> str:
    """Run an edit that must fail; the store must be unchanged. Returns the one-line message."""
    before = _dump(store)
    with pytest.raises(error) as info:
        call()
    assert _dump(store) == before
    message = str(info.value)
    assert "\n" not in message
    return message


def _map(store: Store) -> set[Triple]:
    return {q.triple for q in store.quads(graphs.SEMANTIC_MAP)}


def _rdflib(triples: list[Triple]) -> Graph:
    from kb.validation import to_graph

    return to_graph(triples)


# -- add-class ---------------------------------------------------------------------------------------------
def test_add_class_is_written_and_keeps_every_other_triple(store: Store, mug: edit.EditResult) -> None:
    assert mug.iri == "https://w3id.org/tidykb/ontology#CoffeeMug"
    after = [q.triple for q in store.quads(graphs.ONTOLOGY)]
    new = NamedNode(mug.iri)
    assert Triple(new, NamedNode("http://www.w3.org/2000/01/rdf-schema#subClassOf"), tidy.Cup) in after
    assert Triple(new, NamedNode("http://www.w3.org/2000/01/rdf-schema#subClassOf"), tidy.PortableObject) in after
    # owlready2 rewrote the whole graph: all else is the packaged ontology, blank nodes and all.
    rest = [t for t in after if t.subject != new and t.predicate != tidy.editedFrom]
    assert isomorphic(_rdflib(rest), _rdflib(list(bootstrap.ontology().triples)))
    # The graph is the user's now: marked as edited from the packaged file, no longer as a copy of it.
    assert Triple(graphs.ONTOLOGY, tidy.editedFrom, Literal(bootstrap.ontology().sha256)) in after
    shown = edit.show(store, "CoffeeMug")
    assert shown.kind == "class" and shown.get("parents") == ("tidy:Cup", "tidy:PortableObject")
    assert shown.get("portable") == ("yes",) and shown.get("label") == ('"coffee mug"@en',)


def test_an_edited_ontology_survives_bootstrap_until_reset(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Every verb that needs the ontology calls bootstrap.ensure_ontology (map export, plan, explain): it
    must not "repair" a user's edit back to the packaged file. `tidykb onto reset` is the way back."""
    from tidykb.cli import main

    monkeypatch.delenv("TIDYKB_STORE", raising=False)
    location = str(tmp_path / "store")
    kettle = NamedNode(edit.TIDY + "Kettle")
    with open_store(location) as s:
        bootstrap.ensure_ontology(s)
        edit.add_class(s, "Kettle", ["Cup"])
        assert bootstrap.is_edited(s, graphs.ONTOLOGY)
        assert bootstrap.ensure_ontology(s) == {graphs.ONTOLOGY: False, graphs.SHAPES: False}
        assert any(q.subject == kettle for q in s.quads(graphs.ONTOLOGY))
        edit.remove(s, "Kettle")  # a second edit keeps the first marker, naming the packaged file
        markers = [q.object for q in s.quads(graphs.ONTOLOGY) if q.subject == graphs.ONTOLOGY
                   and q.predicate in (tidy.editedFrom, tidy.contentSha256)]
        assert markers == [Literal(bootstrap.ontology().sha256)]
        edit.add_class(s, "Kettle", ["Cup"])
    capsys.readouterr()
    assert main(["--store", location, "onto", "reset"]) == 0
    assert capsys.readouterr().out == "ontology reset to the packaged tidy.ttl (your edits are gone)\n"
    with open_store(location) as s:
        assert not bootstrap.is_edited(s, graphs.ONTOLOGY)
        assert bootstrap.is_current(s, bootstrap.ontology())
        assert not any(q.subject == kettle for q in s.quads(graphs.ONTOLOGY))


def test_add_class_rejected_under_two_disjoint_classes(store: Store) -> None:
    message = rejected(store, ValidationError, lambda: edit.add_class(store, "FridgeCup", ["Cup", "Refrigerator"]))
    assert "unsatisfiable" in message and "disjoint" in message
    assert "tidy:PortableObject" in message and "tidy:NonPortableObject" in message


def test_add_class_unknown_parent_or_existing_name(store: Store) -> None:
    message = rejected(store, UsageError, lambda: edit.add_class(store, "Tumbler", ["Drinkwear"]))
    assert "did you mean Drinkware" in message
    assert "already exists" in rejected(store, ValidationError, lambda: edit.add_class(store, "Cup", ["Tableware"]))


# -- add-furniture ----------------------------------------------------------------------------------------
def test_add_furniture_writes_the_semantic_map_shape(store: Store) -> None:
    before = _map(store)
    result = edit.add_furniture(store, "cupboard", "Cupboard", (0.5, 3.0, 1.0, 3.14), (0.4, 0.3, 1.0),
                                room="kitchen")
    after = _map(store)
    assert before <= after  # nothing of the map was lost or rewritten
    node, door = individual("furniture/cupboard"), individual("door/cupboard")
    assert after - before == {
        Triple(node, RDF.type, tidy.Cupboard), Triple(node, RDFS_LABEL, Literal("cupboard")),
        Triple(node, tidy.isInsideOf, individual("room/kitchen")),
        *(Triple(node, getattr(tidy, p), Literal(v)) for p, v in
          zip(("x", "y", "z", "yaw", "halfX", "halfY", "halfZ"), (0.5, 3.0, 1.0, 3.14, 0.4, 0.3, 1.0))),
        # a cupboard is an openable container: the shapes want a door, so it comes with a closed one
        Triple(node, tidy.hasDoor, door), Triple(door, RDF.type, tidy.Door), Triple(door, RDFS_LABEL,
                                                                                    Literal("cupboard")),
        Triple(door, tidy.isOpen, Literal(False)), Triple(door, tidy.openingAngle, Literal(0.0))}
    assert all(t.object.datatype == XSD.double for t in after - before if t.predicate in (tidy.x, tidy.halfZ))
    assert "door tidyid:door/cupboard" in result.message


@pytest.mark.parametrize("cls, extent, expected", [
    ("Bottle", (0.1, 0.1, 0.1), "inconsistent (HermiT): tidy:Bottle (a tidy:PortableObject) and tidy:Furniture "
                                "(a tidy:NonPortableObject) are disjoint"),
    ("DiningTable", (-0.5, 0.4, 0.4), "SHACL violation"),
])
def test_add_furniture_rejected(store: Store, cls: str, extent: tuple[float, ...], expected: str) -> None:
    message = rejected(store, ValidationError, lambda: edit.add_furniture(store, "thing", cls, POSE, extent))
    assert expected in message
    if cls == "DiningTable":
        assert "tidy:halfX" in message and "> 0" in message


def test_add_furniture_unknown_class_suggests(store: Store) -> None:
    message = rejected(store, UsageError, lambda: edit.add_furniture(store, "t", "DiningTabel", POSE, EXTENT))
    assert "did you mean DiningTable" in message
    assert "already exists" in rejected(store, ValidationError,
                                        lambda: edit.add_furniture(store, "fridge", "Refrigerator", POSE, EXTENT))


# -- add-region -------------------------------------------------------------------------------------------
def test_add_region_nested_spot_on_a_shelf(store: Store) -> None:
    before = _map(store)
    edit.add_region(store, "fridge_shelf_spot", "fridge_shelf", "inside", (1.0, 2.0, 1.2, 0.0), (0.1, 0.1, 0.05),
                    cls="Spot")
    added = _map(store) - before
    spot = individual("region/fridge_shelf_spot")
    assert Triple(spot, RDF.type, tidy.Spot) in added
    assert Triple(spot, tidy.isInsideOf, individual("region/fridge_shelf")) in added
    assert len(added) == 10  # type, label, parent, 4 pose, 3 extent


def test_add_region_rejected(store: Store) -> None:
    # the parent is a door: not furniture (nor a region or a room); found before the reasoner runs
    message = rejected(store, ValidationError, lambda: edit.add_region(
        store, "r", "fridge_door", "inside", POSE, EXTENT))
    assert "tidyid:door/fridge_door is a tidy:Door, not furniture" in message
    message = rejected(store, UsageError, lambda: edit.add_region(store, "r", "counter", "under", POSE, EXTENT))
    assert "'under' is not one of inside, on_top" in message
    message = rejected(store, ValidationError, lambda: edit.add_region(
        store, "r", "counter", "on_top", POSE, EXTENT, cls="Toaster"))
    assert "inconsistent" in message and "tidy:Region are disjoint" in message
    assert "did you mean" in rejected(store, UsageError, lambda: edit.add_region(
        store, "r", "countr", "on_top", POSE, EXTENT))


# -- set-door ---------------------------------------------------------------------------------------------
def test_set_door_opens_the_fridge(store: Store) -> None:
    result = edit.set_door(store, "fridge_door", "fridge", is_open=True)
    door = individual("door/fridge_door")
    triples = _map(store)
    assert Triple(door, tidy.isOpen, Literal(True)) in triples
    assert Triple(door, tidy.openingAngle, Literal(1.6)) in triples  # its maximum opening angle
    assert Triple(door, tidy.isOpen, Literal(False)) not in triples
    assert result.message == "set tidyid:door/fridge_door of tidyid:furniture/fridge: open, 1.6 rad"


def test_set_door_rejected(store: Store) -> None:
    message = rejected(store, ValidationError, lambda: edit.set_door(store, "shelf_door", "fridge_shelf"))
    assert "tidyid:region/fridge_shelf is a tidy:ShelfLevel, not furniture" in message
    # a piece of furniture cannot be a door: Door and Furniture are disjoint
    message = rejected(store, ValidationError, lambda: edit.set_door(store, "tidyid:furniture/counter", "fridge"))
    assert "inconsistent" in message and "disjoint" in message
    assert "not open" in rejected(store, UsageError, lambda: edit.set_door(
        store, "fridge_door", "fridge", is_open=True, angle=0.2))


# -- remove -----------------------------------------------------------------------------------------------
def test_remove_refused_or_rejected(store: Store) -> None:
    message = rejected(store, ValidationError, lambda: edit.remove(store, "Table"))
    assert "has 4 subclass(es)" in message and "--cascade" in message
    message = rejected(store, ValidationError, lambda: edit.remove(store, "Counter"))
    assert "1 individual(s) (tidyid:furniture/counter)" in message
    message = rejected(store, ValidationError, lambda: edit.remove(store, "fridge"))
    assert "depend on tidyid:furniture/fridge" in message and "tidyid:region/fridge_shelf" in message
    # removing a fridge's only door leaves an openable container without one: a SHACL violation
    message = rejected(store, ValidationError, lambda: edit.remove(store, "door/fridge_door"))
    assert "SHACL" in message and "needs at least one tidy:hasDoor" in message
    assert "did you mean" in rejected(store, UsageError, lambda: edit.remove(store, "Refridgerator"))


def test_remove_accepted(store: Store) -> None:
    # an individual that nothing depends on goes without --cascade
    result = edit.remove(store, "spot/keys")
    assert result.removed == (individual("spot/keys").value,) and result.graphs == (graphs.SEMANTIC_MAP.value,)
    assert not any(q.subject == individual("spot/keys") for q in store.quads(graphs.SEMANTIC_MAP))
    # a class with its individual: both graphs in one write
    result = edit.remove(store, "Counter", cascade=True)
    assert set(result.removed) == {tidy.Counter.value, individual("furniture/counter").value}
    assert set(result.graphs) == {graphs.ONTOLOGY.value, graphs.SEMANTIC_MAP.value}
    assert not any(q.subject == individual("furniture/counter") for q in store.quads(graphs.SEMANTIC_MAP))
    assert not any(tidy.Counter in (q.subject, q.object) for q in store.quads(graphs.ONTOLOGY))


# -- show -------------------------------------------------------------------------------------------------
def test_show_class_and_individual(store: Store) -> None:
    fridge_class = edit.show(store, "refrigerator")  # by label
    assert fridge_class.get("parents") == ("tidy:Appliance", "tidy:Furniture", "tidy:OpenableContainer")
    assert fridge_class.get("tidy:cocoLabel") == ('"refrigerator"',) and fridge_class.get("portable") == ("no",)
    assert "tidyid:furniture/fridge" in fridge_class.get("individuals")
    openable = edit.show(store, "OpenableContainer")
    assert openable.get("equivalent to") == ("tidy:Container and (tidy:hasDoor some tidy:Door)",)
    assert "tidy:Refrigerator" in openable.get("children")
    fridge = edit.show(store, "fridge")  # furniture/fridge before door/... of the same name
    assert fridge.kind == "individual" and fridge.get("types") == ("tidy:Refrigerator",)
    assert fridge.get("tidy:hasDoor") == ("tidyid:door/fridge_door",) and fridge.get("tidy:halfX") == ("0.35",)
    assert "tidyid:region/fridge_shelf" in fridge.get("^tidy:isInsideOf")


# -- export -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix, fmt", [(".ttl", RdfFormat.TURTLE), (".owl", RdfFormat.RDF_XML)])
def test_export_round_trips(store: Store, mug: edit.EditResult, tmp_path: Path, suffix: str,
                            fmt: RdfFormat) -> None:
    assert edit.export_format("tidy" + suffix) == fmt
    data = edit.export(store, fmt, include_map=True)
    path = tmp_path / ("tidy" + suffix)
    path.write_bytes(data)
    rdflib_graph = Graph().parse(data=data, format="turtle" if fmt == RdfFormat.TURTLE else "xml")
    oxi = [q.triple for q in parse(data, format=fmt)]
    assert len(rdflib_graph) == len(oxi) > 1300
    mug_iri = NamedNode(mug.iri)
    owl = "http://www.w3.org/2002/07/owl#"
    for triples in (oxi, [Triple(*(_ox(t) for t in triple)) for triple in rdflib_graph]):
        assert Triple(NamedNode(edit.ONTOLOGY_IRI), RDF.type, NamedNode(owl + "Ontology")) in triples
        assert Triple(mug_iri, RDF.type, NamedNode(owl + "Class")) in triples
        assert Triple(individual("furniture/fridge"), RDF.type, NamedNode(owl + "NamedIndividual")) in triples
        assert not any(t.predicate == tidy.contentSha256 for t in triples)
    text = data.decode()
    assert ("@prefix tidy:" in text) if fmt == RdfFormat.TURTLE else ('xmlns:tidy="' in text)
    # Protégé reads files with the OWL API; HermiT's command line parses with the same library (one JVM).
    java = owlready2.JAVA_EXE if Path(str(owlready2.JAVA_EXE)).exists() else shutil.which("java")
    if java:
        from owlready2.reasoning import _HERMIT_CLASSPATH

        done = subprocess.run([java, "-cp", _HERMIT_CLASSPATH, "org.semanticweb.HermiT.cli.CommandLine", "-c",
                               path.as_uri()], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, (done.stdout + done.stderr)[-2000:]
        assert "CoffeeMug" in done.stdout
    if fmt == RdfFormat.RDF_XML:  # what Protégé's parser (the OWL API) reads: owlready2 re-loads it
        world = owlready2.World()
        try:
            onto = world.get_ontology(path.as_uri()).load()
            assert world[mug.iri] is not None and world[tidy.Cup.value] in world[mug.iri].is_a
            assert onto.base_iri.startswith(edit.ONTOLOGY_IRI)
        finally:
            world.close()


def _ox(term):  # rdflib term -> pyoxigraph term, for comparing the two parsers' results
    from rdflib import BNode, Literal as RLiteral, URIRef

    if isinstance(term, URIRef):
        return NamedNode(str(term))
    if isinstance(term, RLiteral):
        if term.language:
            return Literal(str(term), language=term.language)
        return Literal(str(term), datatype=NamedNode(str(term.datatype))) if term.datatype else Literal(str(term))
    assert isinstance(term, BNode)
    from pyoxigraph import BlankNode

    return BlankNode(str(term))


def test_no_default_world_pollution(store: Store, mug: edit.EditResult) -> None:
    assert owlready2.default_world.search_one(iri=mug.iri) is None
    assert not any(o.base_iri.startswith("https://w3id.org/tidykb") for o in owlready2.default_world.ontologies.values())


# -- the command line ---------------------------------------------------------------------------------------
def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    from tidykb.cli import main

    monkeypatch.delenv("TIDYKB_STORE", raising=False)
    location = str(tmp_path / "store")
    with open_store(location) as s:  # an empty store: the ontology is bootstrapped by the first edit
        s.replace_graph(graphs.SEMANTIC_MAP, _map_triples())

    def cli(*argv: str) -> tuple[int, str, str]:
        capsys.readouterr()
        try:
            code = main(["--store", location, "onto", *argv])
        except SystemExit as exit_:
            code = int(exit_.code or 0)
        out, err = capsys.readouterr()
        return code, out, err

    code, out, err = cli("add-furniture", "desk", "--class", "Desk", "--pose", "1", "1", "0.4", "0",
                         "--extent", "0.6", "0.3", "0.4", "--room", "kitchen")
    assert (code, out, err) == (0, "added tidyid:furniture/desk (tidy:Desk)\n", "")
    code, out, err = cli("add-region", "r", "--parent", "fridge_door", "--relation", "on_top",
                         "--pose", "1", "1", "1", "0", "--extent", "0.1", "0.1", "0.1")
    assert code == 1 and out == "" and err.count("\n") == 1 and "not furniture" in err
    code, _, err = cli("add-region", "r", "--parent", "desk", "--relation", "under",
                       "--pose", "1", "1", "1", "0", "--extent", "0.1", "0.1", "0.1")
    assert code == 2 and "invalid choice: 'under'" in err
    code, _, err = cli("show", "Deks")
    assert code == 2 and "did you mean" in err
    code, out, _ = cli("show", "desk")
    assert code == 0 and out.splitlines()[0] == "individual tidyid:furniture/desk"
    code, _, err = cli("export", "-o", str(tmp_path / "tidy.ttl"))
    assert code == 0 and "Turtle" in err and (tmp_path / "tidy.ttl").stat().st_size > 10_000
    code, _, err = cli("export", "-o", str(tmp_path / "tidy.nq"))
    assert code == 2 and "Turtle (.ttl) or RDF/XML" in err

