"""SHACL validation of batches (kb.validation), ontology bootstrap (kb.bootstrap) and ``tidykb validate``."""
from __future__ import annotations

import time
from collections.abc import Callable

import pytest
from pyoxigraph import Literal, NamedNode, Quad, RdfFormat, Store as OxStore, Triple
from rdflib import Graph

from kb import bootstrap, graphs
from kb.errors import ValidationError
from kb.store import Store, open_store
from kb.validation import require_valid, validate
from kb.vocab import PROV, RDF, SOSA, XSD, individual, tidy
from tidykb.cli import main

EPISODE, ROBOT, LOG = individual("episode/run1"), individual("robot/r1"), individual("log/run1")


def dbl(value: float) -> Literal:
    return Literal(repr(float(value)), datatype=XSD.double)


def integer(value: int) -> Literal:
    return Literal(str(value), datatype=XSD.integer)


def stamp(text: str = "2024-05-01T10:00:00Z") -> Literal:
    return Literal(text, datatype=XSD.dateTime)


def header() -> list[Triple]:
    return [Triple(EPISODE, RDF.type, tidy.Patrol), Triple(EPISODE, tidy.robot, ROBOT),
            Triple(EPISODE, PROV.startedAtTime, stamp()), Triple(ROBOT, RDF.type, tidy.Robot),
            Triple(LOG, RDF.type, tidy.Log), Triple(LOG, tidy.logFile, Literal("run1.mcap"))]


def detection(i: int, **override: object) -> list[Triple]:
    """One detection and its log message; ``override`` replaces (value) or drops (None) a property."""
    det, msg = individual(f"det/run1-{i}"), individual(f"msg/run1-{i}")
    props: dict[str, object] = {
        "detectedClass": tidy.Bottle, "x": dbl(1.0 + i * 1e-3), "y": dbl(-0.5), "z": dbl(0.8),
        "confidence": dbl(0.9), "resultTime": stamp(), "robot": ROBOT, "robotX": dbl(0.2), "robotY": dbl(0.1),
        "robotYaw": dbl(1.57), "inEpisode": EPISODE, "wasDerivedFrom": msg}
    props.update(override)
    predicate = {"resultTime": SOSA.resultTime, "wasDerivedFrom": PROV.wasDerivedFrom}
    out = [Triple(det, RDF.type, tidy.Detection)]
    out += [Triple(det, predicate.get(k) or getattr(tidy, k), v) for k, v in props.items() if v is not None]
    out += [Triple(msg, RDF.type, tidy.LogMessage), Triple(msg, tidy.inLog, LOG),
            Triple(msg, tidy.topic, Literal("/detections")), Triple(msg, tidy.messageIndex, integer(i)),
            Triple(msg, tidy.logTime, stamp())]
    return out


def batch(n: int) -> list[Triple]:
    return header() + [t for i in range(n) for t in detection(i)]


# -- detections ------------------------------------------------------------------------------------------
def test_a_good_batch_conforms() -> None:
    report = validate(batch(5))
    assert report.conforms and report.violations == () and report.triples == len(batch(5))
    assert "conforms" in report.summary("batch")


def test_a_planted_bad_detection_is_caught_with_focus_node_and_path() -> None:
    data = batch(3) + detection(99, confidence=dbl(1.7), resultTime=None)
    report = validate(data)
    assert not report.conforms
    found = {(v.focus_node, v.path) for v in report.violations}
    assert found == {("tidyid:det/run1-99", "tidy:confidence"), ("tidyid:det/run1-99", "sosa:resultTime")}
    confidence = next(v for v in report.violations if v.path == "tidy:confidence")
    assert "[0, 1]" in confidence.message and confidence.value == '"1.7"^^xsd:double'


@pytest.mark.parametrize(("override", "path"), [
    ({"detectedClass": individual("thing")}, "tidy:detectedClass"),   # not a class of the ontology
    ({"detectedClass": tidy.Spot}, "tidy:detectedClass"),             # a class, but not of objects
    ({"detectedClass": None}, "tidy:detectedClass"),
    ({"x": Literal("1.0")}, "tidy:x"),                                # a string, not a double
    ({"y": None}, "tidy:y"),
    ({"confidence": dbl(-0.1)}, "tidy:confidence"),
    ({"resultTime": Literal("yesterday")}, "sosa:resultTime"),
    ({"inEpisode": None}, "tidy:inEpisode"),
    ({"wasDerivedFrom": None}, "prov:wasDerivedFrom"),
    ({"robotYaw": Literal("north")}, "tidy:robotYaw"),
])
def test_each_detection_rule(override: dict[str, object], path: str) -> None:
    report = validate(header() + detection(7, **override))
    assert [(v.focus_node, v.path) for v in report.violations] == [("tidyid:det/run1-7", path)]


def test_furniture_classes_are_object_classes_too() -> None:
    assert validate(header() + detection(1, detectedClass=tidy.DiningTable)).conforms


def test_a_log_message_needs_its_log_and_index() -> None:
    msg = individual("msg/lonely")
    report = validate([Triple(msg, RDF.type, tidy.LogMessage), Triple(msg, tidy.topic, Literal("/d")),
                       Triple(msg, tidy.messageIndex, integer(-1))])
    assert {v.path for v in report.violations} == {"tidy:messageIndex", "(tidy:inLog|tidy:logFile)"}


def test_require_valid_raises_a_validation_error_listing_every_violation() -> None:
    require_valid(batch(2))
    with pytest.raises(ValidationError) as err:
        require_valid(batch(2) + detection(5, confidence=dbl(1.7), resultTime=None), what="log run1.mcap")
    assert "\n" not in str(err.value) and str(err.value).startswith("log run1.mcap: 2 SHACL violation(s)")
    assert len(err.value.violations) == 2 and all("tidyid:det/run1-5" in v for v in err.value.violations)
    assert err.value.exit_code == 1


def test_accepts_quads_rdflib_graphs_and_pyoxigraph_stores() -> None:
    bad = header() + detection(1, confidence=dbl(2.0))
    quads = [Quad(t.subject, t.predicate, t.object, graphs.episodic("run1")) for t in bad]
    assert len(validate(quads).violations) == 1
    ox = OxStore()
    ox.extend(quads)
    assert len(validate(ox).violations) == 1
    from pyoxigraph import serialize

    rdflib_graph = Graph().parse(data=serialize(bad, format=RdfFormat.N_TRIPLES), format="nt")
    assert len(validate(rdflib_graph).violations) == 1


def test_a_thousand_detections_validate_in_a_few_seconds() -> None:
    data = batch(1000)
    start = time.perf_counter()
    report = validate(data)
    elapsed = time.perf_counter() - start
    assert report.conforms and report.triples == len(data)
    assert elapsed < 10.0, f"{elapsed:.1f} s for 1000 detections"


# -- learned placement -----------------------------------------------------------------------------------
def placement(**cluster_override: object) -> list[Triple]:
    model, cluster = individual("placement/Bottle"), individual("placement/Bottle/0")
    props: dict[str, object] = {"meanX": dbl(1.0), "meanY": dbl(2.0), "meanZ": dbl(0.9),
                                "covariance": Literal("[[0.01,0,0],[0,0.01,0],[0,0,0.001]]"), "weight": dbl(0.7),
                                "probability": dbl(0.6), "densityAtMean": dbl(12.5), "cost": integer(3),
                                "containedInRegion": individual("region/fridge-shelf-1")}
    props.update(cluster_override)
    return [Triple(model, RDF.type, tidy.PlacementModel), Triple(model, tidy.forClass, tidy.Bottle),
            Triple(model, tidy.covarianceType, Literal("full")), Triple(model, tidy.nComponents, integer(1)),
            Triple(model, tidy.sampleCount, integer(40)), Triple(model, tidy.bic, dbl(-120.5)),
            Triple(model, tidy.fittedAt, stamp()), Triple(model, tidy.windowStart, stamp("2024-04-01T00:00:00Z")),
            Triple(model, tidy.windowEnd, stamp()), Triple(model, PROV.wasDerivedFrom, graphs.episodic("run1")),
            Triple(model, tidy.hasCluster, cluster), Triple(cluster, RDF.type, tidy.PlacementCluster)] + [
        Triple(cluster, getattr(tidy, k), v) for k, v in props.items() if v is not None]


def test_placement_model_and_cluster() -> None:
    assert validate(placement()).conforms
    report = validate(placement(weight=dbl(1.5), cost=integer(-1), covariance=Literal("0.01")))
    assert {v.path for v in report.violations} == {"tidy:weight", "tidy:cost", "tidy:covariance"}
    bad_type = [t for t in placement() if t.predicate != tidy.covarianceType]
    bad_type.append(Triple(individual("placement/Bottle"), tidy.covarianceType, Literal("banana")))
    assert [v.path for v in validate(bad_type).violations] == ["tidy:covarianceType"]
    orphan = [t for t in placement() if t.predicate != tidy.hasCluster]
    assert {v.path for v in validate(orphan).violations} == {"tidy:hasCluster", "^tidy:hasCluster"}


# -- semantic map ----------------------------------------------------------------------------------------
def semantic_map(**door_override: object) -> list[Triple]:
    kitchen, fridge, door = individual("room/kitchen"), individual("furniture/fridge"), individual("door/fridge")
    shelf = individual("region/fridge-shelf-1")
    pose = {"x": 1.0, "y": 2.0, "z": 0.9, "yaw": 0.0, "halfX": 0.35, "halfY": 0.3, "halfZ": 0.9}
    door_props: dict[str, object] = {"isOpen": Literal("false", datatype=XSD.boolean), "openingAngle": dbl(0.0),
                                     "hingeX": dbl(0.65), "hingeY": dbl(2.3), "hingeZ": dbl(0.9),
                                     "hingeAxisX": dbl(0), "hingeAxisY": dbl(0), "hingeAxisZ": dbl(1)}
    door_props.update(door_override)
    return [Triple(kitchen, RDF.type, tidy.Room), Triple(fridge, RDF.type, tidy.Refrigerator),
            Triple(fridge, tidy.isInsideOf, kitchen), Triple(fridge, tidy.hasDoor, door),
            Triple(door, RDF.type, tidy.Door), Triple(shelf, RDF.type, tidy.ShelfLevel),
            Triple(shelf, tidy.isInsideOf, fridge), Triple(shelf, tidy.z, dbl(1.2))] + [
        Triple(fridge, getattr(tidy, k), dbl(v)) for k, v in pose.items()] + [
        Triple(door, getattr(tidy, k), v) for k, v in door_props.items() if v is not None]


def test_semantic_map_entities() -> None:
    assert validate(semantic_map()).conforms
    assert [v.path for v in validate(semantic_map(isOpen=None)).violations] == ["tidy:isOpen"]
    no_pose = [t for t in semantic_map() if t.predicate not in (tidy.yaw, tidy.halfX)]
    assert {(v.focus_node, v.path) for v in validate(no_pose).violations} == {
        ("tidyid:furniture/fridge", "tidy:yaw"), ("tidyid:furniture/fridge", "tidy:halfX")}
    orphan_region = [t for t in semantic_map() if t.predicate != tidy.isInsideOf or t.object == individual(
        "room/kitchen")]
    assert [(v.focus_node, v.path) for v in validate(orphan_region).violations] == [
        ("tidyid:region/fridge-shelf-1", "(tidy:isInsideOf|tidy:isOnTopOf)")]
    doorless = [t for t in semantic_map() if t.predicate != tidy.hasDoor]
    assert {v.path for v in validate(doorless).violations} == {"tidy:hasDoor", "^tidy:hasDoor"}


# -- bootstrap -------------------------------------------------------------------------------------------
def test_ensure_ontology_is_idempotent_and_repairs(store: Store) -> None:
    assert bootstrap.ensure_ontology(store) == {graphs.ONTOLOGY: True, graphs.SHAPES: True}
    size = store.count(graphs.ONTOLOGY)
    assert size == len(bootstrap.ontology().triples) + 1
    assert bootstrap.ensure_ontology(store) == {graphs.ONTOLOGY: False, graphs.SHAPES: False}
    store.add_to_graph(graphs.ONTOLOGY, [Triple(tidy.Bottle, tidy.cocoLabel, Literal("flask"))])
    assert bootstrap.ensure_ontology(store) == {graphs.ONTOLOGY: True, graphs.SHAPES: False}
    assert store.count(graphs.ONTOLOGY) == size
    result = store.query("ASK { GRAPH ?g { ?g <https://w3id.org/tidykb/ontology#contentSha256> ?h } }")
    assert result is True


# -- tidykb validate -------------------------------------------------------------------------------------
@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., tuple[int, str, str]]:
    monkeypatch.delenv("TIDYKB_STORE", raising=False)

    def run(*argv: str) -> tuple[int, str, str]:
        capsys.readouterr()
        try:
            code = main(list(argv))
        except SystemExit as exit_:
            code = int(exit_.code or 0)
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


def test_cli_validate(cli, tmp_path) -> None:
    location = str(tmp_path / "store")
    with open_store(location) as s:
        bootstrap.ensure_ontology(s)
        s.replace_graph(graphs.episodic("good"), batch(3))
        s.replace_graph(graphs.SEMANTIC_MAP, semantic_map())
    code, out, err = cli("--store", location, "validate")
    assert (code, out) == (0, "") and err.startswith("conforms")

    with open_store(location) as s:
        s.replace_graph(graphs.episodic("bad"), batch(2) + detection(9, confidence=dbl(1.7), resultTime=None))
    code, out, err = cli("--store", location, "validate")
    assert code == 1
    lines = out.splitlines()
    assert len(lines) == 2 and all(line.startswith("episodic/bad\ttidyid:det/run1-9\t") for line in lines)
    assert any("\ttidy:confidence\t" in line and "[0, 1]" in line for line in lines)
    assert "2 violation(s)" in err

    code, out, _ = cli("--store", location, "validate", "--graph", "episodic/good")
    assert (code, out) == (0, "")
    code, _, err = cli("--store", location, "validate", "--graph", "placement")
    assert code == 2 and "not in the store" in err
