"""The commonsense defaults: generated reproducibly from Housekeep, valid, and saying what humans said."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import rdflib
from rdflib.namespace import PROV, RDF

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"
TTL = ROOT / "ontologies/commonsense.ttl"
PRIORS = ROOT / "reasoner/data/housekeep_priors.json"
TIDY = rdflib.Namespace("https://w3id.org/tidykb/ontology#")
SPDX = rdflib.Namespace("http://spdx.org/rdf/terms#")

SIM_CLASSES = (
    "Bottle Cup WineGlass Fork Knife Spoon Bowl Banana Apple Orange Donut Cake PottedPlant Laptop Mouse "
    "Remote Keyboard Book Clock Vase Scissors TeddyBear HairDrier Toothbrush Backpack Umbrella Handbag "
    "SportsBall BaseballGlove"
).split()
FURNITURE = set(
    "Refrigerator Cupboard TopCabinet BottomCabinet Drawer Shelf Bookshelf EntranceShelf Table DiningTable "
    "CoffeeTable ConsoleTable Desk Counter Sink Sofa SofaChair Chair OfficeChair Stool Bed Bin Basket TVStand "
    "Bathtub Toilet Carpet Chest Dishwasher Washer Dryer Microwave Oven Stove Cooktop CoffeeMachine Piano "
    "Loudspeaker SpeakerSystem Treadmill".split()
)


def _generator():
    spec = importlib.util.spec_from_file_location("generate_commonsense", ROOT / "scripts/generate_commonsense.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def graph() -> rdflib.Graph:
    return rdflib.Graph().parse(TTL, format="turtle")


def _aggregates(graph: rdflib.Graph, cls: str) -> dict[str, tuple[float, float | None, str]]:
    """receptacle class -> (strength, meanRank, bestRoom) for the aggregate rows (those without a room)."""
    out = {}
    for p in graph.subjects(TIDY.forClass, TIDY[cls]):
        if graph.value(p, TIDY.room) is not None:
            continue
        recep = str(graph.value(p, TIDY.receptacleClass)).rsplit("#", 1)[1]
        rank = graph.value(p, TIDY.meanRank)
        out[recep] = (float(graph.value(p, TIDY.strength)), float(rank) if rank is not None else None, str(graph.value(p, TIDY.bestRoom)))
    return out


@pytest.mark.skipif(not (SHARED / "data/housekeep").is_dir(), reason="../shared (Housekeep) is absent")
def test_generator_reruns_byte_identical(tmp_path: Path) -> None:
    ttl, priors = tmp_path / "commonsense.ttl", tmp_path / "priors.json"
    assert _generator().main(["--shared", str(SHARED), "--ttl", str(ttl), "--priors", str(priors)]) == 0
    assert ttl.read_bytes() == TTL.read_bytes(), "rerun scripts/generate_commonsense.py and commit"
    assert priors.read_bytes() == PRIORS.read_bytes(), "rerun scripts/generate_commonsense.py and commit"


def test_every_placement_is_well_formed(graph: rdflib.Graph) -> None:
    placements = list(graph.subjects(RDF.type, TIDY.CommonsensePlacement))
    assert len(placements) > 100
    for p in placements:
        assert len(list(graph.objects(p, TIDY.forClass))) == 1, p
        (recep,) = graph.objects(p, TIDY.receptacleClass)
        assert str(recep).rsplit("#", 1)[1] in FURNITURE, recep
        (strength,) = graph.objects(p, TIDY.strength)
        assert 0.0 <= float(strength) <= 1.0, p
        votes, total = int(graph.value(p, TIDY.votesCorrect)), int(graph.value(p, TIDY.votesTotal))
        assert 0 <= votes <= total
        assert graph.value(p, PROV.wasDerivedFrom) is not None, p


def test_all_sim_classes_and_every_coco_class_with_data_covered(graph: rdflib.Graph) -> None:
    covered = {str(c).rsplit("#", 1)[1] for c in graph.objects(None, TIDY.forClass)}
    assert set(SIM_CLASSES) <= covered
    assert len(covered) == 30  # the 29 sim classes and Toaster
    for cls in SIM_CLASSES:
        assert _aggregates(graph, cls), cls


def test_provenance_names_source_licence_inputs_and_generator(graph: rdflib.Graph) -> None:
    onto = rdflib.URIRef("https://w3id.org/tidykb/ontology/commonsense")
    source = graph.value(onto, PROV.wasDerivedFrom)
    assert "Housekeep" in str(graph.value(source, rdflib.URIRef("http://purl.org/dc/terms/bibliographicCitation")))
    assert graph.value(source, rdflib.URIRef("http://purl.org/dc/terms/license")) is not None
    digests = {str(o) for o in graph.objects(None, SPDX.checksumValue)}
    assert len(digests) == 3 and all(len(d) == 64 for d in digests)
    activity = graph.value(onto, PROV.wasGeneratedBy)
    agent = graph.value(activity, PROV.wasAssociatedWith)
    assert str(graph.value(agent, rdflib.RDFS.label)) == "scripts/generate_commonsense.py"
    assert "generatedAtTime" not in TTL.read_text() and "dateTime" not in TTL.read_text()


def test_known_judgements(graph: rdflib.Graph) -> None:
    book = _aggregates(graph, "Book")
    assert max(book, key=lambda r: book[r][0]) == "Shelf"
    # Bottle: the fridge is judged correct (pantry room, every correct vote ranks it first).
    bottle = _aggregates(graph, "Bottle")
    assert bottle["Refrigerator"][1] == 1.0 and bottle["Refrigerator"][0] >= 0.5
    teddy = _aggregates(graph, "TeddyBear")
    assert teddy["Chest"][0] >= 0.6 and teddy["Shelf"][0] >= 0.6
    # Housekeep's annotators split 5/5 on a teddy bear on the bedroom bed: below the 6-of-10 bar.
    assert "Bed" not in teddy


def test_room_weights_discount_catch_all_rooms() -> None:
    import json

    weights = json.loads(PRIORS.read_text())["provenance"]["room_weights"]
    assert weights["kitchen"] == 1.0
    assert weights["closet"] < 0.7 and weights["garage"] < 0.7
