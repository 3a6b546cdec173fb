"""tidy.ttl's content: the COCO classes, the furniture, the portable marker, labels, containment.

All checks are SPARQL over the ontology alone (pyoxigraph, no reasoner), the way the code queries it.
"""
from __future__ import annotations

import csv
from pathlib import Path

import pytest
from pyoxigraph import Literal, NamedNode, RdfFormat, Store

from kb import bootstrap

TIDY = "https://w3id.org/tidykb/ontology#"
CROSSWALK = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "coco80_crosswalk.csv"
PREFIXES = """PREFIX tidy: <https://w3id.org/tidykb/ontology#>
PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
PREFIX owl: <http://www.w3.org/2002/07/owl#>
PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
"""
FURNITURE = ("Refrigerator Cupboard TopCabinet BottomCabinet Drawer Shelf Bookshelf EntranceShelf Table DiningTable "
             "CoffeeTable ConsoleTable Desk Counter Sink Sofa SofaChair Chair OfficeChair Stool Bed Bin Basket TVStand "
             "Bathtub Toilet Carpet Chest Dishwasher Washer Dryer Microwave Oven Stove Cooktop CoffeeMachine Piano "
             "Loudspeaker SpeakerSystem Treadmill").split()
HOUSEKEEP_RECEPTACLES = {  # Housekeep receptacle -> tidy class, as the commonsense generator maps them
    "basket": "Basket", "bathtub": "Bathtub", "bed": "Bed", "bottom_cabinet": "BottomCabinet", "carpet": "Carpet",
    "chair": "Chair", "chest": "Chest", "coffee_machine": "CoffeeMachine", "coffee_table": "CoffeeTable",
    "console_table": "ConsoleTable", "cooktop": "Cooktop", "counter": "Counter", "dishwasher": "Dishwasher",
    "dryer": "Dryer", "fridge": "Refrigerator", "loudspeaker": "Loudspeaker", "microwave": "Microwave",
    "office_chair": "OfficeChair", "oven": "Oven", "piano": "Piano", "shelf": "Shelf", "sink": "Sink",
    "sofa": "Sofa", "sofa_chair": "SofaChair", "speaker_system": "SpeakerSystem", "stool": "Stool",
    "stove": "Stove", "table": "Table", "toilet": "Toilet", "top_cabinet": "TopCabinet", "treadmill": "Treadmill",
    "washer": "Washer"}


@pytest.fixture(scope="module")
def onto() -> Store:
    store = Store()
    store.load(bootstrap.resource_bytes(bootstrap.ONTOLOGY_FILE), format=RdfFormat.TURTLE)
    return store


def select(store: Store, query: str) -> list[tuple[str, ...]]:
    return [tuple(t.value if t is not None else None for t in row) for row in store.query(PREFIXES + query)]


def ask(store: Store, query: str) -> bool:
    return bool(store.query(PREFIXES + query))


def coco_labels() -> list[str]:
    if not CROSSWALK.exists():
        pytest.skip(f"{CROSSWALK} not found (the shared data sits beside the checkout)")
    with CROSSWALK.open(newline="") as f:
        return [row["coco_class"] for row in csv.DictReader(f)]


def test_ontology_header(onto: Store) -> None:
    rows = select(onto, "SELECT ?v ?vi WHERE { <https://w3id.org/tidykb/ontology> a owl:Ontology ; "
                        "owl:versionInfo ?v ; owl:versionIRI ?vi }")
    assert rows and rows[0][0] and rows[0][1].startswith("https://w3id.org/tidykb/ontology/")


def test_every_coco_class_is_present_with_its_exact_label(onto: Store) -> None:
    labels = coco_labels()
    assert len(labels) == 80
    rows = select(onto, "SELECT ?cls ?label ?id ?index WHERE { ?cls a owl:Class ; tidy:cocoLabel ?label ; "
                        "tidy:cocoId ?id ; tidy:cocoIndex ?index }")
    by_label = {label: (cls, int(i), int(ix)) for cls, label, i, ix in rows}
    assert sorted(by_label) == sorted(labels) and len(rows) == 80
    assert [by_label[label][2] for label in labels] == list(range(80))  # index follows COCO order
    assert len({i for _, i, _ in by_label.values()}) == 80 and max(i for _, i, _ in by_label.values()) == 90
    named = {label: cls.removeprefix(TIDY) for label, (cls, _, _) in by_label.items()}
    assert named["wine glass"] == "WineGlass" and named["teddy bear"] == "TeddyBear"
    assert named["hair drier"] == "HairDrier" and named["cell phone"] == "CellPhone"
    # COCO's furniture classes are the furniture classes, not look-alikes
    for label, cls in {"dining table": "DiningTable", "couch": "Sofa", "bed": "Bed", "toilet": "Toilet",
                       "sink": "Sink", "refrigerator": "Refrigerator", "oven": "Oven", "microwave": "Microwave",
                       "chair": "Chair"}.items():
        assert named[label] == cls
        assert ask(onto, f"ASK {{ tidy:{cls} rdfs:subClassOf* tidy:Furniture }}"), cls


def test_every_coco_class_is_portable_or_not_and_never_both(onto: Store) -> None:
    rows = select(onto, """SELECT ?cls ?label (BOUND(?p) AS ?portable) (BOUND(?n) AS ?fixed) WHERE {
        ?cls tidy:cocoLabel ?label .
        OPTIONAL { ?cls rdfs:subClassOf* ?p FILTER(?p = tidy:PortableObject) }
        OPTIONAL { ?cls rdfs:subClassOf* ?n FILTER(?n = tidy:NonPortableObject) } }""")
    marks = {label: (portable == "true", fixed == "true") for _, label, portable, fixed in rows}
    assert all(p != f for p, f in marks.values()), {k: v for k, v in marks.items() if v[0] == v[1]}
    portable = {label for label, (p, _) in marks.items() if p}
    assert {"bottle", "wine glass", "cup", "fork", "book", "remote", "teddy bear", "toaster", "potted plant",
            "cell phone", "backpack"} <= portable
    assert not {"person", "dog", "car", "tv", "chair", "couch", "dining table", "refrigerator", "sink"} & portable
    assert len(portable) == 46


def test_categories_sit_under_household_object(onto: Store) -> None:
    for category in ("Drinkware", "Cutlery", "Tableware", "Food", "Fruit", "Electronics", "Toy", "Stationery",
                     "ClothingAccessory", "SportsEquipment", "Furniture", "Appliance", "Decoration", "PersonalCare"):
        assert ask(onto, f"ASK {{ tidy:{category} rdfs:subClassOf+ tidy:HouseholdObject }}"), category
    for category in ("Vehicle", "Animal", "Person"):
        assert ask(onto, f"ASK {{ tidy:{category} rdfs:subClassOf+ tidy:PhysicalObject }}"), category


def test_all_furniture_classes_and_housekeep_receptacles(onto: Store) -> None:
    for name in [*FURNITURE, *HOUSEKEEP_RECEPTACLES.values()]:
        assert ask(onto, f"ASK {{ tidy:{name} a owl:Class ; rdfs:subClassOf* tidy:Furniture }}"), name
    for name in ("Refrigerator", "Cupboard", "TopCabinet", "BottomCabinet", "Dishwasher"):
        assert ask(onto, f"ASK {{ tidy:{name} rdfs:subClassOf* tidy:OpenableContainer }}"), name
    assert ask(onto, "ASK { tidy:OpenableContainer rdfs:subClassOf* tidy:Container }") is False  # defined class:
    assert ask(onto, "ASK { tidy:OpenableContainer owl:equivalentClass/owl:intersectionOf/rdf:rest*/rdf:first "
                     "tidy:Container }")  # Container and some hasDoor Door


def test_containment_properties(onto: Store) -> None:
    assert ask(onto, "ASK { tidy:isInsideOf a owl:TransitiveProperty ; rdfs:subPropertyOf tidy:isContainedIn }")
    assert ask(onto, "ASK { tidy:isOnTopOf a owl:ObjectProperty ; rdfs:subPropertyOf tidy:isContainedIn }")
    assert not ask(onto, "ASK { tidy:isOnTopOf a owl:TransitiveProperty }")
    assert ask(onto, "ASK { tidy:hasDoor rdfs:subPropertyOf tidy:hasPhysicalComponent ; rdfs:range tidy:Door }")
    assert ask(onto, "ASK { tidy:Spot rdfs:subClassOf tidy:Region }")
    assert ask(onto, "ASK { tidy:Detection rdfs:subClassOf <http://www.w3.org/ns/sosa/Observation> }")
    assert ask(onto, "ASK { tidy:Robot rdfs:subClassOf <http://www.w3.org/ns/sosa/Platform> }")
    assert ask(onto, "ASK { tidy:Refrigerator owl:equivalentClass <http://www.ease-crc.org/ont/SOMA.owl#Refrigerator> }")


def test_every_tidy_term_has_a_label_and_a_comment(onto: Store) -> None:
    missing = select(onto, f"""SELECT ?t WHERE {{
        ?t a ?kind . VALUES ?kind {{ owl:Class owl:ObjectProperty owl:DatatypeProperty owl:AnnotationProperty }}
        FILTER(STRSTARTS(STR(?t), "{TIDY}"))
        FILTER NOT EXISTS {{ ?t rdfs:label ?l . ?t rdfs:comment ?c }} }}""")
    assert missing == []


def test_datatype_properties_have_xsd_ranges(onto: Store) -> None:
    rows = select(onto, f"""SELECT ?p ?r WHERE {{ ?p a owl:DatatypeProperty FILTER(STRSTARTS(STR(?p), "{TIDY}"))
                            OPTIONAL {{ ?p rdfs:range ?r }} }}""")
    assert rows and all(r is not None and r.startswith("http://www.w3.org/2001/XMLSchema#") for _, r in rows), rows
    ranges = dict(rows)
    assert ranges[TIDY + "cost"].endswith("#integer") and ranges[TIDY + "confidence"].endswith("#double")
    assert ranges[TIDY + "isOpen"].endswith("#boolean")


def test_coco_annotations_are_typed_literals(onto: Store) -> None:
    bottle = NamedNode(TIDY + "Bottle")
    assert list(onto.quads_for_pattern(bottle, NamedNode(TIDY + "cocoLabel"), None))[0].object == Literal("bottle")
    cid = list(onto.quads_for_pattern(bottle, NamedNode(TIDY + "cocoId"), None))[0].object
    assert cid.datatype.value.endswith("#integer") and cid.value == "44"
