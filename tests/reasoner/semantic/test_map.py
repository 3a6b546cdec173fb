"""The semantic map: exported from the sim's world description, or written by hand; validated, atomic."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pyoxigraph import Literal, NamedNode, Quad, RdfFormat, Triple

from kb import graphs
from kb.errors import InputError, UsageError, ValidationError
from kb.queries import select
from kb.store import Store, open_store
from kb.validation import validate, validate_store
from kb.vocab import RDF, XSD, tidy
from reasoner.semantic import map as sm
from reasoner.semantic.containment import points_in_boxes
from sim.world import load_home

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "ontologies" / "examples" / "apartment.ttl"


@pytest.fixture
def disk_store(tmp_path: Path):
    with open_store(tmp_path / "store") as store:
        yield store


def objects(triples: list[Triple], subject: NamedNode, predicate: NamedNode) -> list:
    return [t.object for t in triples if t.subject == subject and t.predicate == predicate]


def snapshot(store: Store) -> set[Quad]:
    return set(store.quads())


# -- export from the sim ----------------------------------------------------------------------------------
def test_export_writes_a_valid_map_into_the_store(disk_store: Store) -> None:
    count = sm.export_semantic_map(disk_store)
    assert count == disk_store.count(graphs.SEMANTIC_MAP) > 0
    assert validate_store(disk_store, graphs.SEMANTIC_MAP)[graphs.SEMANTIC_MAP].conforms
    assert graphs.ONTOLOGY in disk_store.graphs()  # the queries read the class hierarchy from it
    # Deterministic: a second export writes the same triples.
    before = snapshot(disk_store)
    assert sm.export_semantic_map(disk_store) == count and snapshot(disk_store) == before


def test_furniture_regions_spots_and_doors() -> None:
    home = load_home()
    triples = sm.semantic_map_triples(home)
    room = sm.room_iri(home.name)
    for f in home.furniture:
        node = sm.furniture_iri(f.id)
        assert objects(triples, node, RDF.type) == [getattr(tidy, f.cls)]
        assert objects(triples, node, tidy.isInsideOf) == [room]
        x, y, yaw = f.pose
        assert [float(o.value) for p in (tidy.x, tidy.y, tidy.z, tidy.yaw) for o in objects(triples, node, p)] \
            == pytest.approx([x, y, f.size[2] / 2, yaw])
        assert [float(o.value) for p in (tidy.halfX, tidy.halfY, tidy.halfZ) for o in objects(triples, node, p)] \
            == pytest.approx([s / 2 for s in f.size])
        for region in f.regions:
            r = sm.region_iri(region.id)
            relation = tidy.isInsideOf if region.relation == "inside" else tidy.isOnTopOf
            assert objects(triples, r, relation) == [node]
            assert objects(triples, r, RDF.type)[0] in (tidy.ShelfLevel, tidy.Compartment, tidy.SurfaceArea)
            # The spots tile the region: their centres lie in its box, their volumes add up to its volume.
            spots = [t.subject for t in triples if t.predicate == tidy.isInsideOf and t.object == r]
            assert spots and all(objects(triples, s, RDF.type) == [tidy.Spot] for s in spots)
            centres = np.array([[float(objects(triples, s, p)[0].value) for p in (tidy.x, tidy.y, tidy.z)]
                                for s in spots])
            assert points_in_boxes(centres, np.array([region.center]), np.array([region.yaw]),
                                   np.array([region.half_extents]), 1e-6).all()
            volume = sum(np.prod([float(objects(triples, s, p)[0].value) for p in (tidy.halfX, tidy.halfY, tidy.halfZ)])
                         for s in spots)
            assert volume == pytest.approx(np.prod(region.half_extents), rel=1e-4)
        if f.door is not None:
            door = sm.door_iri(f.door.id)
            assert objects(triples, node, tidy.hasDoor) == [door]
            assert objects(triples, door, tidy.isOpen) == [Literal(False)]
            assert [float(objects(triples, door, p)[0].value) for p in (tidy.hingeX, tidy.hingeY, tidy.hingeZ)] \
                == pytest.approx(f.door.hinge_pos)
    # The seed's fridge: a door, shelves inside it.
    fridge = sm.furniture_iri("fridge")
    assert objects(triples, fridge, RDF.type) == [tidy.Refrigerator]
    assert objects(triples, sm.region_iri("fridge_shelf_1"), tidy.isInsideOf) == [fridge]
    assert objects(triples, sm.region_iri("dining_table_top"), tidy.isOnTopOf) == [sm.furniture_iri("dining_table")]


def test_door_angles_set_the_state() -> None:
    triples = sm.semantic_map_triples(door_angles={"fridge_door": 1.6})
    door = sm.door_iri("fridge_door")
    assert objects(triples, door, tidy.isOpen) == [Literal(True)]
    assert objects(triples, door, tidy.openingAngle) == [Literal(1.6)]
    assert objects(triples, sm.door_iri("cupboard_door"), tidy.isOpen) == [Literal(False)]
    with pytest.raises(UsageError, match="no door 'oven_door'"):
        sm.semantic_map_triples(door_angles={"oven_door": 1.0})


def test_set_door_state(disk_store: Store) -> None:
    sm.export_semantic_map(disk_store)
    assert sm.set_door_state(disk_store, "fridge_door", open=True) == (True, 2.0)
    row = select(disk_store, "doors", door=sm.door_iri("fridge_door")).python_rows()[0]
    assert (row["open"], row["angle"]) == (True, 2.0)
    assert sm.set_door_state(disk_store, "tidyid:door/fridge_door", angle=0.3) == (False, 0.3)
    assert validate_store(disk_store, graphs.SEMANTIC_MAP)[graphs.SEMANTIC_MAP].conforms  # one value each
    with pytest.raises(UsageError, match="not open"):
        sm.set_door_state(disk_store, "fridge_door", open=True, angle=0.2)
    with pytest.raises(UsageError, match="no door 'oven'"):
        sm.set_door_state(disk_store, "oven", open=True)


# -- a map written by hand --------------------------------------------------------------------------------
def test_example_map_loads_and_validates(disk_store: Store) -> None:
    count = sm.load_semantic_map(disk_store, EXAMPLE.read_bytes(), source=str(EXAMPLE))
    assert count == disk_store.count(graphs.SEMANTIC_MAP) > 50
    assert validate_store(disk_store, graphs.SEMANTIC_MAP)[graphs.SEMANTIC_MAP].conforms
    kinds = {r["class"] for r in select(disk_store, "regions").python_rows()}
    assert {tidy.Refrigerator.value, tidy.Counter.value, tidy.DiningTable.value, tidy.ShelfLevel.value,
            tidy.Spot.value, tidy.Room.value} <= kinds
    assert [r["label"] for r in sm.doors(disk_store)] == ["fridge door"]


def test_plain_decimals_become_doubles() -> None:
    x = Triple(sm.furniture_iri("f"), tidy.x, Literal("1.5", datatype=XSD.decimal))
    label = Triple(sm.furniture_iri("f"), tidy.z, Literal("2", datatype=XSD.integer))
    other = Triple(sm.furniture_iri("f"), tidy.confidence, Literal("0.5", datatype=XSD.decimal))
    assert sm.as_doubles([x, label, other]) == [Triple(x.subject, x.predicate, Literal(1.5)),
                                                Triple(label.subject, label.predicate, Literal(2.0)), other]


BROKEN_TURTLE = b"""@prefix tidy: <https://w3id.org/tidykb/ontology#> .
@prefix furniture: <https://w3id.org/tidykb/id/furniture/> .
furniture:fridge a tidy:Refrigerator ;
    tidy:x 1.0 tidy:y 2.0 .
"""

# Valid Turtle, but the shelf has no parent and the door no state.
INVALID_MAP = b"""@prefix tidy: <https://w3id.org/tidykb/ontology#> .
@prefix furniture: <https://w3id.org/tidykb/id/furniture/> .
@prefix region: <https://w3id.org/tidykb/id/region/> .
@prefix door: <https://w3id.org/tidykb/id/door/> .
furniture:fridge a tidy:Refrigerator ; tidy:hasDoor door:fridge ;
    tidy:x 1.0 ; tidy:y 2.0 ; tidy:z 0.9 ; tidy:yaw 0 ; tidy:halfX 0.35 ; tidy:halfY 0.35 ; tidy:halfZ 0.9 .
door:fridge a tidy:Door .
region:shelf a tidy:ShelfLevel ; tidy:x 1.0 ; tidy:y 2.0 ; tidy:z 1.0 .
"""


@pytest.mark.parametrize(("data", "error", "message"), [
    (BROKEN_TURTLE, InputError, r"^kitchen\.ttl:4:\d+: "),
    (INVALID_MAP, ValidationError, r"^kitchen\.ttl: 2 SHACL violation\(s\) on 2 node\(s\); first: "),
    (b"# nothing but a comment\n", InputError, "no typed individuals"),
])
def test_a_bad_map_is_rejected_and_the_store_is_unchanged(disk_store: Store, data: bytes, error: type,
                                                          message: str) -> None:
    sm.export_semantic_map(disk_store)
    before = snapshot(disk_store)
    with pytest.raises(error, match=message) as caught:
        sm.load_semantic_map(disk_store, data, RdfFormat.TURTLE, source="kitchen.ttl")
    assert "\n" not in str(caught.value)
    assert snapshot(disk_store) == before


def test_invalid_map_names_each_violation() -> None:
    with pytest.raises(ValidationError) as caught:
        sm.parse_semantic_map(INVALID_MAP, source="kitchen.ttl")
    violations = "\n".join(caught.value.violations)
    assert "tidyid:region/shelf" in violations and "needs a parent" in violations
    assert "tidyid:door/fridge" in violations and "tidy:isOpen" in violations


def test_export_refuses_an_invalid_world(monkeypatch: pytest.MonkeyPatch, disk_store: Store) -> None:
    """A world whose furniture class is unknown to the ontology fails before anything is written."""
    import dataclasses

    home = load_home()
    bad = dataclasses.replace(home, furniture=(dataclasses.replace(home.furniture[0], cls="Wardrobe"),
                                               *home.furniture[1:]))
    with pytest.raises(InputError, match="furniture cupboard: 'Wardrobe' is not a term"):
        sm.export_semantic_map(disk_store, bad)
    assert disk_store.count(graphs.SEMANTIC_MAP) == 0
    assert validate(sm.semantic_map_triples(home)).conforms
