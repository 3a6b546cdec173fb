"""queries/actions.rq, and the robot of a detection found through its episode (the shape ingest writes),
on a small hand-made episodic graph, on every store backend."""
from __future__ import annotations

from pathlib import Path

import pytest
from pyoxigraph import RdfFormat

from kb import graphs, queries

ROOT = Path(__file__).resolve().parents[2]

DATA = b"""
@prefix tidy: <https://w3id.org/tidykb/ontology#> . @prefix prov: <http://www.w3.org/ns/prov#> .
@prefix sosa: <http://www.w3.org/ns/sosa/> . @prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix id: <https://w3id.org/tidykb/id/> .
id:a0 a tidy:ActionEvent ; tidy:actionName "open_door" ; tidy:actionArguments "fridge_door" ; tidy:actionIndex 0 ;
    tidy:outcome "succeeded" ; prov:startedAtTime "2026-01-05T10:00:00Z"^^xsd:dateTime ;
    prov:endedAtTime "2026-01-05T10:00:04Z"^^xsd:dateTime ; tidy:robot <https://w3id.org/tidykb/id/robot/tiago> ;
    tidy:startRobotX 1.0e0 ; tidy:startRobotY 2.0e0 ; tidy:startRobotYaw 0.5e0 ; tidy:inEpisode id:task .
id:a1 a tidy:ActionEvent ; tidy:actionName "pick" ; tidy:actionArguments "cup_1 counter" ; tidy:actionIndex 1 ;
    tidy:outcome "execution_failed" ; tidy:outcomeNote "grasp missed" ;
    prov:startedAtTime "2026-01-05T10:00:04Z"^^xsd:dateTime ; prov:endedAtTime "2026-01-05T10:00:09Z"^^xsd:dateTime .
id:a2 a tidy:ActionEvent ; tidy:actionName "pick" ; tidy:actionIndex 2 ;
    prov:startedAtTime "2026-01-05T10:00:09Z"^^xsd:dateTime .
id:task a tidy:TidyTask ; tidy:robot <https://w3id.org/tidykb/id/robot/tiago> .
id:d1 a tidy:Detection ; tidy:detectedClass tidy:Cup ; sosa:resultTime "2026-01-05T10:00:02Z"^^xsd:dateTime ;
    tidy:x 1.0e0 ; tidy:y 1.0e0 ; tidy:z 0.9e0 ; tidy:confidence 0.8e0 ; tidy:robotX 1.0e0 ; tidy:robotY 2.0e0 ;
    tidy:robotYaw 0.5e0 ; tidy:inEpisode id:task .
"""


@pytest.fixture
def memory(store):
    store.load((ROOT / "ontologies/tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
    store.load(DATA, RdfFormat.TURTLE, graph=graphs.episodic("actions"))
    return store


def _ids(rows) -> list[str]:
    return [r["action"].rsplit("/", 1)[1] for r in rows]


def test_actions_in_time_order_with_filters(memory):
    rows = queries.select(memory, "actions").python_rows()
    assert _ids(rows) == ["a0", "a1", "a2"]
    assert rows[0]["startX"] == 1.0 and rows[0]["endX"] is None and rows[0]["robot"].endswith("/tiago")
    assert rows[2]["outcome"] is None and rows[2]["ended"] is None
    assert _ids(queries.select(memory, "actions", with_outcome="execution_failed").python_rows()) == ["a1"]
    assert _ids(queries.select(memory, "actions", action_name="pick").python_rows()) == ["a1", "a2"]
    assert _ids(queries.select(memory, "actions", start="2026-01-05T10:00:04Z",
                               end="2026-01-05T10:00:09Z").python_rows()) == ["a1"]


def test_robot_of_a_detection_through_its_episode(memory):
    [row] = queries.select(memory, "robot_pose_at_detections").python_rows()
    assert row["robot"] == "https://w3id.org/tidykb/id/robot/tiago" and row["robotX"] == 1.0
