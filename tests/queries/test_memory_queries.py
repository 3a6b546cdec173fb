"""Each memory query on a small hand-made episodic graph (on every store backend)."""
from __future__ import annotations

from pathlib import Path

import pytest
from pyoxigraph import RdfFormat

from kb import graphs, queries

ROOT = Path(__file__).resolve().parents[2]
T = "https://w3id.org/tidykb/ontology#"

# 2024-03-01 is a Friday, 2024-03-02 a Saturday.
DETECTIONS = [  # id, class, time, x, y, z, robot x
    ("d1", "Bottle", "2024-03-01T08:15:00Z", 1.0, 2.0, 0.8, 0.0),
    ("d2", "Bottle", "2024-03-01T19:30:00Z", 3.0, 1.0, 0.9, 1.0),
    ("d3", "Cup", "2024-03-02T08:45:00Z", 1.1, 2.1, 0.8, 2.0),
    ("d4", "WineGlass", "2024-03-02T23:10:00Z", 5.0, 5.0, 1.5, 3.0),
]


def _fixture() -> bytes:
    lines = ["@prefix tidy: <%s> . @prefix sosa: <http://www.w3.org/ns/sosa/> ." % T,
             "@prefix xsd: <http://www.w3.org/2001/XMLSchema#> . @prefix id: <https://w3id.org/tidykb/id/> ."]
    for d, cls, t, x, y, z, rx in DETECTIONS:
        lines.append(f'id:{d} a tidy:Detection ; tidy:detectedClass tidy:{cls} ; sosa:resultTime "{t}"^^xsd:dateTime ;'
                     f' tidy:x {x:.1f}e0 ; tidy:y {y:.1f}e0 ; tidy:z {z:.1f}e0 ; tidy:confidence 0.9e0 ;'
                     f' tidy:robot id:robot ; tidy:robotX {rx:.1f}e0 ; tidy:robotY 0.0e0 ; tidy:robotYaw 0.5e0 ;'
                     f' tidy:inEpisode id:ep1 .')
    return "\n".join(lines).encode()


@pytest.fixture
def memory(store):
    store.load((ROOT / "ontologies/tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
    store.load(_fixture(), RdfFormat.TURTLE, graph=graphs.episodic("fixture"))
    return store


def _ids(result) -> list[str]:
    return [row["detection"].value.rsplit("/", 1)[1] for row in result]


def test_last_seen_class_and_superclass(memory):
    assert _ids(queries.select(memory, "last_seen", cls="tidy:Bottle")) == ["d2"]
    assert _ids(queries.select(memory, "last_seen", cls="tidy:Drinkware")) == ["d4"]
    assert _ids(queries.select(memory, "last_seen", cls="tidy:Banana")) == []


def test_last_seen_object(memory):
    memory.update(f"INSERT DATA {{ GRAPH <{graphs.episodic('fixture').value}> {{ "
                  f"<https://w3id.org/tidykb/id/d1> <{T}observedObject> <https://w3id.org/tidykb/id/object/bottle_1> }} }}")
    assert _ids(queries.select(memory, "last_seen_object", object="tidyid:object/bottle_1")) == ["d1"]


def test_detections_between(memory):
    result = queries.select(memory, "detections_between", cls="tidy:Drinkware", start="2024-03-01T12:00:00Z",
                            end="2024-03-02T23:10:00Z")
    assert _ids(result) == ["d2", "d3"]  # end is exclusive


def test_detections_by_hour(memory):
    assert _ids(queries.select(memory, "detections_by_hour", from_hour=8, to_hour=8)) == ["d1", "d3"]
    assert _ids(queries.select(memory, "detections_by_hour", from_hour=19, to_hour=7)) == ["d2", "d4"]  # wraps
    assert _ids(queries.select(memory, "detections_by_hour", cls="tidy:Cup", from_hour=0, to_hour=23)) == ["d3"]


def test_detections_by_weekday(memory):
    assert _ids(queries.select(memory, "detections_by_weekday", weekday=5)) == ["d1", "d2"]  # Friday
    assert _ids(queries.select(memory, "detections_by_weekday", weekday=6, cls="tidy:Cup")) == ["d3"]
    assert _ids(queries.select(memory, "detections_by_weekday", weekday=1)) == []


def test_detections_in_box(memory):
    result = queries.select(memory, "detections_in_box", min_x=0.5, max_x=1.5, min_y=1.5, max_y=2.5)
    assert _ids(result) == ["d1", "d3"]
    assert _ids(queries.select(memory, "detections_in_box", min_x=0, max_x=10, min_y=0, max_y=10, min_z=1.0)) == ["d4"]


def test_counts_per_class_per_day(memory):
    rows = queries.select(memory, "counts_per_class_per_day").python_rows()
    assert [(r["class"].rsplit("#", 1)[1], r["day"], r["count"]) for r in rows] == [
        ("Bottle", "2024-03-01", 2), ("Cup", "2024-03-02", 1), ("WineGlass", "2024-03-02", 1)]


def test_robot_pose_at_detections(memory):
    rows = queries.select(memory, "robot_pose_at_detections", cls="tidy:Bottle").python_rows()
    assert [(r["robotX"], r["robotYaw"]) for r in rows] == [(0.0, 0.5), (1.0, 0.5)]
    assert len(queries.select(memory, "robot_pose_at_detections", start="2024-03-02T00:00:00Z")) == 2


def test_detector_labels(memory):
    rows = {r["label"]: r["cls"] for r in queries.select(memory, "detector_labels").python_rows()}
    assert rows["wine glass"] == T + "WineGlass"
