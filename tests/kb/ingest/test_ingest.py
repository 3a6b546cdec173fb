"""Ingest end to end on logs written by the real MCAP writer: placement accuracy, counts, the RDF shape,
idempotent re-ingest, forget, and the CLI."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from pyoxigraph import NamedNode, RdfFormat, parse

from kb import graphs
from kb.errors import UsageError
from kb.ingest import IngestOptions, LogError, build_log_graph, forget, ingest
from kb.ingest.ingest import NO_TRANSFORM, UNKNOWN_LABEL
from kb.ingest.labels import LabelMap
from kb.ingest.testing import Patrol, store_snapshot, write_patrol_log
from kb.store import open_store
from tidykb.cli import main

TIDY = "https://w3id.org/tidykb/ontology#"
ROOT = Path(__file__).resolve().parents[3]


def _positions(store) -> dict[str, np.ndarray]:
    rows = store.query(f"SELECT ?d ?x ?y ?z WHERE {{ GRAPH ?g {{ ?d <{TIDY}x> ?x ; <{TIDY}y> ?y ; <{TIDY}z> ?z ; "
                       f"a <{TIDY}Detection> }} }}")
    return {r["d"].value: np.array([float(r[v].value) for v in "xyz"]) for r in rows}


def _truth_by_iri(truth, log_id: str) -> dict[str, tuple[str, np.ndarray]]:
    return {f"https://w3id.org/tidykb/id/detection/{log_id}/detections/{i}-{k}": (label, pos)
            for i, k, label, pos in truth.detections}


def test_fast_mode_positions_exact_and_counts(kb_store, fast_log) -> None:
    path, truth = fast_log
    report = ingest(kb_store, path)
    known = [d for d in truth.detections if d[2] != "zebra crossing"]
    assert report.detections == len(truth.detections)
    assert report.placed == len(known)
    assert report.dropped == {UNKNOWN_LABEL: len(truth.detections) - len(known)}
    assert report.unknown_labels == {"zebra crossing": len(truth.detections) - len(known)}
    placed = _positions(kb_store)
    expected = _truth_by_iri(truth, report.log_id)
    assert len(placed) == len(known)
    errors = [np.linalg.norm(placed[iri] - expected[iri][1]) for iri in placed]
    assert max(errors) < 2e-4  # exact up to the 0.1 mm the literals keep


def test_render_mode_back_projection(kb_store, render_log) -> None:
    path, truth = render_log
    report = ingest(kb_store, path)
    assert report.placed == len(truth.detections) > 10
    placed = _positions(kb_store)
    expected = _truth_by_iri(truth, report.log_id)
    errors = np.array([np.linalg.norm(placed[iri] - expected[iri][1]) for iri in placed])
    assert np.median(errors) < 0.02 and errors.max() < 0.05


def test_rdf_shape_of_a_detection(kb_store, fast_log) -> None:
    path, _ = fast_log
    built = build_log_graph(path, LabelMap.from_store(kb_store))
    triples = built.triples()
    det = next(t.subject for t in triples if t.object == NamedNode(TIDY + "Detection"))
    props = sorted(t.predicate.value.rsplit("#", 1)[-1].rsplit("/", 1)[-1] for t in triples if t.subject == det)
    assert props == sorted(["type", "detectedClass", "x", "y", "z", "confidence", "resultTime", "robotX",
                            "robotY", "robotYaw", "inEpisode", "wasDerivedFrom"])
    # The robot is the episode's; the message is named by log, topic and index.
    episode = next(t.object for t in triples if t.subject == det and t.predicate.value == TIDY + "inEpisode")
    assert any(t.subject == episode and t.predicate.value == TIDY + "robot" for t in triples)
    message = next(t.object for t in triples if t.subject == det and t.predicate.value.endswith("wasDerivedFrom"))
    assert sorted(t.predicate.value.rsplit("#", 1)[-1] for t in triples if t.subject == message) == sorted(
        ["http://www.w3.org/1999/02/22-rdf-syntax-ns#type".rsplit("#", 1)[-1], "inLog", "topic", "messageIndex"])
    # Every tidy: term used is declared in the ontology.
    ontology = {q.subject.value for q in parse((ROOT / "ontologies/tidy.ttl").read_bytes(), format=RdfFormat.TURTLE)}
    used = {t.predicate.value for t in triples} | {t.object.value for t in triples
                                                    if t.predicate.value.endswith("#type")}
    assert {u for u in used if u.startswith(TIDY)} <= ontology


def test_events_conform_to_the_shapes(kb_store, fast_log) -> None:
    from kb.validation import validate

    path, _ = fast_log
    built = build_log_graph(path, LabelMap.from_store(kb_store))
    report = validate(built.triples())
    assert report.conforms, [str(v) for v in report.violations[:3]]


def test_reingest_is_isomorphic_and_forget_removes_only_that_log(kb_store, fast_log, tmp_path, objects) -> None:
    path, _ = fast_log
    other = tmp_path / "day-02.mcap"
    write_patrol_log(other, objects, patrol=Patrol(start_ns=1_709_366_400 * 10**9))
    ingest(kb_store, other)
    before_first = store_snapshot(kb_store)
    first = ingest(kb_store, path)
    after_first = store_snapshot(kb_store)
    second = ingest(kb_store, path)
    assert store_snapshot(kb_store) == after_first
    assert first.log_id == second.log_id
    forget(kb_store, path)
    assert store_snapshot(kb_store) == before_first
    with pytest.raises(UsageError, match="no ingested log"):
        forget(kb_store, path)


def test_a_frame_tf_never_provides_is_named_and_nothing_is_written(kb_store, tmp_path, objects) -> None:
    path = tmp_path / "tf-gap.mcap"
    truth = write_patrol_log(path, objects[:1], patrol=Patrol(duration_s=10.0))
    full = ingest(kb_store, path)
    assert full.placed == len(truth.detections)
    forget(kb_store, path)
    before = store_snapshot(kb_store)
    with pytest.raises(LogError) as caught:
        ingest(kb_store, path, IngestOptions(base_frame="no_such_frame"))
    text = str(caught.value)
    assert f"none of its {len(truth.detections)} detections could be placed" in text
    assert "'no_such_frame' never in its TF" in text
    assert "(its frames: base_link, camera_link, camera_optical_frame, map, odom)" in text
    assert store_snapshot(kb_store) == before  # no empty graph


def test_episode_markers_become_episodes(kb_store, fast_log) -> None:
    path, _ = fast_log
    report = ingest(kb_store, path)
    rows = kb_store.query(f"SELECT DISTINCT ?e ?label WHERE {{ GRAPH ?g {{ ?d <{TIDY}inEpisode> ?e . "
                          f"?e a <{TIDY}Patrol> ; <http://www.w3.org/2000/01/rdf-schema#label> ?label }} }}")
    assert [r["label"].value for r in rows] == ["patrol-1"]
    assert report.episodes == 1


def test_cli_ingest_forget_and_errors(tmp_path, fast_log, capsys, objects) -> None:
    path, _ = fast_log
    location = str(tmp_path / "cli-store")
    assert main(["--store", location, "load", "-g", "ontology", str(ROOT / "ontologies/tidy.ttl")]) == 0
    assert main(["--store", location, "-q", "ingest", str(path.parent)]) == 0
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(path.read_bytes()[:5000])
    with open_store(location) as store:
        before = store_snapshot(store)
    capsys.readouterr()
    assert main(["--store", location, "-q", "ingest", str(bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.match(rf"tidykb: error: {re.escape(str(bad))}: truncated.* at offset \d+$", err[0])
    with open_store(location) as store:
        assert store_snapshot(store) == before
    # One zstd block: a cut inside it leaves no message readable, so --recover refuses it too (exit 1),
    # rather than writing an empty graph for the log.
    assert main(["--store", location, "-q", "ingest", "--recover", str(bad)]) == 1
    assert "nothing in the log could be read" in capsys.readouterr().err
    with open_store(location) as store:
        assert store_snapshot(store) == before
    chunked = tmp_path / "chunked" / "bad.mcap"
    chunked.parent.mkdir()
    write_patrol_log(chunked, objects, chunk_size=2048)
    chunked.write_bytes(chunked.read_bytes()[:chunked.stat().st_size * 2 // 3])
    assert main(["--store", location, "ingest", "--recover", str(chunked)]) == 3
    assert "lost" in capsys.readouterr().err
    assert main(["--store", location, "memory", "last-seen", "bottle", "-f", "csv"]) == 0
    out = capsys.readouterr().out
    assert "Bottle" in out and out.count("\n") == 2
    assert main(["--store", location, "-q", "forget", str(path)]) == 0
    with open_store(location) as store:
        assert graphs.episodic(build_log_graph(path, LabelMap.from_store(store)).report.log_id) not in store.graphs()
