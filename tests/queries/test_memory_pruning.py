"""kb.memory answers each memory question from the logs that can hold the answer: the same rows as the
shipped query on the whole store, on every backend, for real ingested sim logs plus hand-loaded graphs
(no log index) that hold the latest detection and the latest patrol."""
from __future__ import annotations

from pathlib import Path

import pytest
from pyoxigraph import RdfFormat

from kb import graphs, memory, queries
from kb.ingest import ingest_many

ROOT = Path(__file__).resolve().parents[2]
record = pytest.importorskip("sim.record")

DAYS = 9  # every weekday, and more logs than one chunk of newest logs
START = "2026-01-05"  # a Monday

# A hand-loaded graph (no log index): a bottle after every log, and a patrol that started after them all.
LATE = f"""@prefix tidy: <https://w3id.org/tidykb/ontology#> . @prefix sosa: <http://www.w3.org/ns/sosa/> .
@prefix prov: <http://www.w3.org/ns/prov#> . @prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix id: <https://w3id.org/tidykb/id/> .
id:late a tidy:Detection ; tidy:detectedClass tidy:Bottle ; sosa:resultTime "2026-02-01T10:00:00Z"^^xsd:dateTime ;
  tidy:x 1.0e0 ; tidy:y 2.0e0 ; tidy:z 0.8e0 ; tidy:confidence 0.9e0 ; tidy:robotX 0.0e0 ; tidy:robotY 0.0e0 ;
  tidy:robotYaw 0.0e0 ; tidy:inEpisode id:late-patrol .
id:late-patrol a tidy:Patrol ; prov:startedAtTime "2026-02-01T09:59:00Z"^^xsd:dateTime .
"""


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> list[Path]:
    from datetime import datetime, timezone

    out = tmp_path_factory.mktemp("sim")
    start = datetime.fromisoformat(START).replace(tzinfo=timezone.utc)
    return record.record_days(out, days=DAYS, seed=0, start=start, patrols_per_day=2).files


@pytest.fixture
def memory_store(store, logs):
    store.load((ROOT / "ontologies/tidy.ttl").read_bytes(), RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
    ingest_many(store, logs)
    return store


def _cases(weekday_only: bool = False) -> list[tuple[str, dict]]:
    day = {"start": "2026-01-07T00:00:00Z", "end": "2026-01-08T00:00:00Z"}
    span = {"start": "2026-01-06T12:00:00Z", "end": "2026-01-09T06:00:00Z"}
    box = {"min_x": -10, "max_x": 10, "min_y": -10, "max_y": 10, "min_z": 0.5, "max_z": 1.2}
    return [
        ("detections_between", {"cls": "tidy:Cup", **day}),
        ("detections_between", {"cls": "tidy:Drinkware", **span}),
        ("detections_between", {"cls": "tidy:Bottle", "start": "2026-01-20T00:00:00Z", "end": "2026-03-01T00:00:00Z"}),
        ("detections_by_hour", {"cls": "tidy:Cup", "from_hour": 7, "to_hour": 9, **span}),
        ("detections_by_hour", {"from_hour": 22, "to_hour": 8, **day}),
        ("detections_by_weekday", {"cls": "tidy:Cup", "weekday": 6}),
        ("detections_by_weekday", {"weekday": 3, **span}),
        ("detections_in_box", {"cls": "tidy:Remote", **box, **span}),
        ("detections_in_box", {**box}),
        ("robot_pose_at_detections", {"cls": "tidy:Bottle", **day}),
        ("counts_per_class_per_day", span),
        ("last_seen", {"cls": "tidy:Bottle"}),
        ("last_seen", {"cls": "tidy:Drinkware"}),
        ("last_seen", {"cls": "tidy:Cup"}),
        ("last_seen", {"cls": "tidy:Banana"}),
        ("latest_patrol_detections", {}),
    ]


@pytest.mark.parametrize("first_logs", [1, memory.FIRST_LOGS])
def test_same_rows_as_the_whole_store(memory_store, monkeypatch, first_logs):
    monkeypatch.setattr(memory, "FIRST_LOGS", first_logs)  # 1: the newest logs are read in several rounds
    for name, params in _cases():
        assert memory.ask(memory_store, name, **params).rows == queries.select(memory_store, name, **params).rows, \
            (name, params)


def test_hand_loaded_graphs_are_always_read(memory_store):
    memory_store.load(LATE.encode(), RdfFormat.TURTLE, graph=graphs.for_file("late.ttl"))
    seen = memory.ask(memory_store, "last_seen", cls="tidy:Bottle")
    assert [r["detection"].value.rsplit("/", 1)[1] for r in seen] == ["late"]
    patrol = memory.ask(memory_store, "latest_patrol_detections")
    assert {r["episode"].value.rsplit("/", 1)[1] for r in patrol} == {"late-patrol"}
    for name, params in _cases():
        assert memory.ask(memory_store, name, **params).rows == queries.select(memory_store, name, **params).rows, \
            (name, params)


def test_a_one_day_window_reads_that_days_log_only(memory_store, monkeypatch):
    texts = []
    real = type(memory_store).query
    monkeypatch.setattr(type(memory_store), "query", lambda self, sparql: texts.append(sparql) or real(self, sparql))
    rows = memory.ask(memory_store, "detections_between", cls="tidy:Cup", start="2026-01-07T00:00:00Z",
                      end="2026-01-07T23:59:59Z")
    assert len(rows) and {r["time"].value[:10] for r in rows} == {"2026-01-07"}
    named = [line for line in texts[-1].splitlines() if line.startswith("FROM NAMED")]
    logs = [line for line in named if graphs.EPISODIC_PREFIX in line]
    assert len(logs) == 1 and "2026-01-07" in logs[0]
    assert any(graphs.ONTOLOGY.value in line for line in named)  # the class closure needs it


def test_bad_parameters_fail_as_for_the_query(memory_store):
    from kb.errors import UsageError

    with pytest.raises(UsageError, match="missing parameter 'cls'"):
        memory.ask(memory_store, "last_seen")
    with pytest.raises(UsageError, match="parameter start expects datetime"):
        memory.ask(memory_store, "detections_between", cls="tidy:Cup", start="yesterday", end="2026-01-08")


def test_with_named_graphs_places_the_dataset_before_the_where_group():
    from pyoxigraph import NamedNode

    g = [NamedNode("https://example.org/g")]
    assert queries.with_named_graphs("SELECT * { ?s ?p ?o }", g) == "SELECT * FROM NAMED <https://example.org/g>\n{ ?s ?p ?o }"
    text = queries.with_named_graphs("CONSTRUCT { ?s ?p ?o } # WHERE\nWHERE { GRAPH ?g { ?s ?p ?o } }", g)
    assert text.index("FROM NAMED") > text.index("}") and text.index("FROM NAMED") < text.rindex("WHERE")
