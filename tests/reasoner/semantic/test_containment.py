"""Containment on the sim's semantic map, exported into a real on-disk store: points to regions by
geometry, the containment chain by SPARQL property paths, and the planning facts of each spot."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.store import Store, open_store
from kb.validation import require_valid
from kb.vocab import PROV, RDF, SOSA, XSD, individual, tidy
from reasoner.semantic import containment as c
from reasoner.semantic import map as sm
from sim.world import load_home

HOME = load_home()
EXAMPLE = Path(__file__).resolve().parents[3] / "ontologies" / "examples" / "apartment.ttl"


@pytest.fixture(scope="module")
def map_store(tmp_path_factory: pytest.TempPathFactory):
    """The sim's map in an on-disk store, shared by the tests that only read it."""
    with open_store(tmp_path_factory.mktemp("map") / "store") as store:
        sm.export_semantic_map(store)
        yield store


@pytest.fixture
def fresh_store(tmp_path: Path):
    with open_store(tmp_path / "store") as store:
        sm.export_semantic_map(store)
        yield store


def facts_by_label(facts: list[c.SpotFacts]) -> dict[str, c.SpotFacts]:
    return {f.label: f for f in facts}  # type: ignore[misc]


# -- geometry ---------------------------------------------------------------------------------------------
def test_points_in_oriented_boxes() -> None:
    centers = np.array([[0.0, 0.0, 0.5], [5.0, 0.0, 0.5]])
    yaws = np.array([0.0, math.pi / 2])
    halves = np.array([[1.0, 0.1, 0.5], [1.0, 0.1, 0.5]])
    points = np.array([[0.9, 0.0, 0.5],   # in box 0 along its long axis
                       [5.0, 0.9, 0.5],   # in box 1: its long axis is the map's y
                       [5.9, 0.0, 0.5],   # not in box 1: there it is only 0.1 wide
                       [0.0, 0.0, 1.05],  # 5 cm above box 0
                       [0.0, 0.12, 0.5]])  # 2 cm beside box 0
    assert c.points_in_boxes(points, centers, yaws, halves).tolist() == [[True, False], [False, True], [False, False], [False, False], [False, False]]
    # A tolerance grows every half size.
    assert c.points_in_boxes(points, centers, yaws, halves, tolerance=0.03)[4].tolist() == [True, False]
    assert c.points_in_boxes(points, centers, yaws, halves, tolerance=0.06)[3].tolist() == [True, False]
    # An infinite z half size (a spot given by its position only) is unbounded in z.
    assert c.points_in_boxes([[0.0, 0.0, 40.0]], centers[:1], yaws[:1], np.array([[1, 1, np.inf]])).item()


def test_every_region_resolves_to_itself(map_store: Store) -> None:
    """Points spread over each region's box (centre and near the corners) are located in that region."""
    points, expected = [], []
    for region in HOME.regions:
        hx, hy, hz = region.half_extents
        for u, v, w in [(0, 0, 0), (0.85, 0.85, -0.85), (-0.85, 0.85, 0.5), (0.85, -0.85, 0.85), (-0.85, -0.85, 0)]:
            points.append(region.to_world(u * hx, v * hy, region.center[2] + w * hz))
            expected.append(region.id)
    located = c.locate(map_store, points)  # every point in one vectorised pass
    for where, region_id in zip(located, expected):
        region = sm.region_iri(region_id).value
        assert where.node is not None and where.cls == tidy.Spot.value, (where.point, region_id)
        assert where.chain[0].iri == region, (where.point, region_id, where.chain)
        assert where.is_in(sm.furniture_iri(HOME.region(region_id).furniture))


def test_nested_containment_spot_shelf_fridge(map_store: Store) -> None:
    """spot ⊂ shelf ⊂ fridge ⊂ room: the map states only the direct links; the chain is the closure."""
    shelf = HOME.region("fridge_shelf_1")
    (where,) = c.locate(map_store, [shelf.to_world(-0.1, -0.1, shelf.floor_z + 0.1)])
    assert where.label == "fridge_shelf_1-1"
    assert [(k.iri, k.cls, k.relation) for k in where.chain] == [
        (sm.region_iri("fridge_shelf_1").value, tidy.ShelfLevel.value, "inside"),
        (sm.furniture_iri("fridge").value, tidy.Refrigerator.value, "inside"),
        (sm.room_iri(HOME.name).value, tidy.Room.value, "inside")]
    spot = NamedNode(where.node)
    assert not map_store.query(f"ASK {{ GRAPH ?g {{ {spot} ?p {sm.furniture_iri('fridge')} }} }}")
    assert c.containers(map_store, spot)[spot.value] == where.chain


def test_on_top_of_a_table(map_store: Store) -> None:
    (where,) = c.locate(map_store, [(2.4, 3.3, 0.8)])
    assert where.label.startswith("dining_table_top-")
    assert [(k.iri, k.relation) for k in where.chain] == [
        (sm.region_iri("dining_table_top").value, "inside"),  # the spot is part of the region's volume
        (sm.furniture_iri("dining_table").value, "on top of"),  # which is on top of the table
        (sm.room_iri(HOME.name).value, "inside")]


def test_points_outside_regions(map_store: Store) -> None:
    fridge = HOME.furniture_by_id("fridge")
    below_shelves = (fridge.pose[0], fridge.pose[1], 0.2)  # in the fridge's box, under its lowest shelf
    floor = (4.0, 1.5, 0.1)
    outside = (20.0, 3.0, 1.0)
    a, b, d = c.locate(map_store, [below_shelves, floor, outside])
    assert (a.node, [k.iri for k in a.chain]) == (sm.furniture_iri("fridge").value, [sm.room_iri(HOME.name).value])
    assert (b.node, b.chain) == (sm.room_iri(HOME.name).value, ())
    assert (d.node, d.chain) == (None, ())


def test_tolerance(map_store: Store) -> None:
    top = HOME.region("coffee_table_top")
    just_outside = top.to_world(top.half_extents[0] + 0.01, 0.0, top.center[2])
    strict, loose = c.locate(map_store, [just_outside], tolerance=0.0)[0], c.locate(map_store, [just_outside])[0]
    assert not strict.is_in(sm.region_iri("coffee_table_top"))
    assert loose.is_in(sm.region_iri("coffee_table_top"))


# -- planning facts ---------------------------------------------------------------------------------------
def test_fridge_spot_is_operable_and_not_accessible_until_the_door_opens(fresh_store: Store) -> None:
    facts = facts_by_label(c.spot_facts(fresh_store))
    fridge = [f for label, f in facts.items() if label.startswith("fridge_shelf_")]
    assert fridge and all(f.operable and not f.accessible and not f.occupied for f in fridge)
    assert all(f.doors == (sm.door_iri("fridge_door").value,) for f in fridge)
    assert all(f.furniture == sm.furniture_iri("fridge").value for f in fridge)

    sm.set_door_state(fresh_store, "fridge_door", open=True)
    facts = facts_by_label(c.spot_facts(fresh_store))
    assert all(facts[f.label].operable and facts[f.label].accessible for f in fridge)
    cupboard = [f for label, f in facts.items() if label.startswith("cupboard_shelf_")]
    assert cupboard and all(f.operable and not f.accessible for f in cupboard)  # its own door is still shut


def test_open_surfaces_are_accessible_and_not_operable(map_store: Store) -> None:
    facts = c.spot_facts(map_store)
    assert len(facts) == sum(len(sm.spot_cells(r)) for r in HOME.regions)
    for f in facts:
        region = f.label.rsplit("-", 1)[0]  # type: ignore[union-attr]
        behind_a_door = HOME.furniture_by_id(HOME.region(region).furniture).door is not None
        assert (f.operable, f.accessible) == (behind_a_door, not behind_a_door), f.label
    table = facts_by_label(facts)["dining_table_top-1"]
    assert (table.operable, table.accessible, table.doors) == (False, True, ())
    # For regions as well as spots, by class.
    regions = {f.label: f for f in c.spot_facts(map_store, kind=tidy.Region)}
    assert regions["fridge_shelf_2"].operable and not regions["fridge_shelf_2"].accessible
    assert regions["sink_basin"].accessible and not regions["sink_basin"].operable


def _patrol(store: Store, name: str, start: str, sightings: list[tuple[str, tuple[float, float, float], str | None]]):
    """An episodic graph with one patrol and its detections, valid by the shapes the ingester is held to."""
    episode = individual(f"episode/{name}/1")
    dt = lambda t: Literal(t, datatype=XSD.dateTime)  # noqa: E731
    triples = [Triple(episode, RDF.type, tidy.Patrol), Triple(episode, PROV.startedAtTime, dt(start)),
               Triple(episode, PROV.endedAtTime, dt(start.replace(":00:00", ":30:00")))]
    for i, (cls, (x, y, z), obj) in enumerate(sightings):
        det, msg = individual(f"detection/{name}/{i}"), individual(f"log/{name}/detections/{i}")
        triples += [Triple(det, RDF.type, tidy.Detection), Triple(det, tidy.detectedClass, getattr(tidy, cls)),
                    Triple(det, tidy.x, Literal(x)), Triple(det, tidy.y, Literal(y)), Triple(det, tidy.z, Literal(z)),
                    Triple(det, tidy.confidence, Literal(0.9)),
                    Triple(det, SOSA.resultTime, dt(start.replace(":00:00", f":0{i}:00"))),
                    Triple(det, tidy.inEpisode, episode), Triple(det, PROV.wasDerivedFrom, msg)]
        if obj:
            triples.append(Triple(det, tidy.observedObject, individual(obj)))
    require_valid(triples, what=f"fixture patrol {name}")
    store.replace_graph(graphs.episodic(name), triples)
    return episode


def test_occupied_from_the_latest_patrol(fresh_store: Store) -> None:
    boxes = c.load_boxes(fresh_store, tidy.Spot)
    centre = {label: tuple(boxes.centers[i]) for i, label in enumerate(boxes.labels)}
    # Yesterday a cup stood on the first spot of the table; this morning a cup is on the second, a bottle
    # (the object to put away) on the third, and a bowl inside the fridge.
    old = _patrol(fresh_store, "day-1", "2024-03-01T08:00:00Z", [("Cup", centre["dining_table_top-1"], None)])
    _patrol(fresh_store, "day-2", "2024-03-02T08:00:00Z", [
        ("Cup", centre["dining_table_top-2"], "cup_1"),
        ("Bottle", centre["dining_table_top-3"], "bottle_1"),
        ("Bowl", centre["fridge_shelf_2-1"], "bowl_1")])

    facts = facts_by_label(c.spot_facts(fresh_store, obj="tidyid:bottle_1"))
    assert {label for label, f in facts.items() if f.occupied} == {"dining_table_top-2", "fridge_shelf_2-1"}
    assert [s.cls for s in facts["dining_table_top-2"].occupants] == [tidy.Cup.value]
    assert facts["fridge_shelf_2-1"].operable and not facts["fridge_shelf_2-1"].accessible

    # Without an object to put away, the bottle occupies its spot too; an older patrol can be asked for.
    everyone = facts_by_label(c.spot_facts(fresh_store))
    assert everyone["dining_table_top-3"].occupied
    earlier = facts_by_label(c.spot_facts(fresh_store, episode=old))
    assert {label for label, f in earlier.items() if f.occupied} == {"dining_table_top-1"}


def test_no_episodic_memory_means_nothing_occupied(map_store: Store) -> None:
    assert c.latest_patrol(map_store) == []
    assert not any(f.occupied for f in c.spot_facts(map_store))


def test_facts_on_the_hand_written_example(tmp_path: Path) -> None:
    with open_store(tmp_path / "store") as store:
        sm.load_semantic_map(store, EXAMPLE.read_bytes(), source=str(EXAMPLE))
        facts = facts_by_label(c.spot_facts(store))
        milk, bread = facts["milk, left of the lower shelf"], facts["bread box corner"]
        assert (milk.operable, milk.accessible, bread.operable, bread.accessible) == (True, False, False, True)
        (where,) = c.locate(store, [(0.3, 2.6, 0.7)])
        assert [k.label for k in where.chain] == ["fridge, lower shelf", "fridge", "kitchen"]
        sm.set_door_state(store, "fridge door", open=True)
        assert facts_by_label(c.spot_facts(store))["milk, left of the lower shelf"].accessible
