"""The executor's action logs (reasoner.execution.action_log, the real writer driven by a real MuJoCo
home) into episodic memory: one tidy:ActionEvent per action in the log's own graph, deterministic,
SHACL-valid, queryable with queries/actions.rq and `tidykb memory actions`; a damaged or malformed action
log is refused with the store unchanged."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from pyoxigraph import NamedNode

from kb import graphs, queries
from kb.ingest import IngestOptions, LogError, forget, ingest_action_log
from kb.ingest.testing import LogWriter, store_snapshot
from tidykb.cli import main

pytest.importorskip("sim.env")  # imports sim first: it picks MuJoCo's headless GL before mujoco loads
from reasoner.execution.action_log import TOPIC_ACTIONS, ActionLog  # noqa: E402
from reasoner.execution.statemachine import Outcome  # noqa: E402
from sim.env import HomeEnv  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
TIDY = "https://w3id.org/tidykb/ontology#"


@pytest.fixture(scope="module")
def env():
    home = HomeEnv()
    yield home
    home.close()


def _write_actions(path: Path, env: HomeEnv, *, cut_last: bool = True) -> None:
    """Three actions: one that succeeds, one that fails (with a note), one the log ends during."""
    env.reset()
    env.data.time = 0.0
    with ActionLog(path) as log:
        env.set_base_pose(1.0, 2.0, 0.5)
        log.start("open_door", ("fridge_door",), env)
        env.data.time += 3.0
        env.set_base_pose(1.25, 2.0, 0.75)
        log.end("open_door", ("fridge_door",), Outcome.SUCCEEDED, env)
        log.start("pick", ("bottle_1", "kitchen_counter"), env)
        env.data.time += 2.0
        log.end("pick", ("bottle_1", "kitchen_counter"), Outcome.EXECUTION_FAILED, env, note="grasp missed")
        env.data.time += 0.5
        env.set_base_pose(-0.5, 1.5, -1.0)
        log.start("pick", ("bottle_1", "kitchen_counter"), env)
        if not cut_last:
            env.data.time += 1.5
            log.end("pick", ("bottle_1", "kitchen_counter"), Outcome.SUCCEEDED, env)


def test_action_log_becomes_action_events(kb_store, env, tmp_path) -> None:
    path = tmp_path / "actions.mcap"
    _write_actions(path, env)
    report = ingest_action_log(kb_store, path, robot="tiago")
    assert report.actions == 3 and report.detections == 0 and not report.data_lost
    assert report.graph == graphs.episodic(report.log_id).value
    rows = queries.select(kb_store, "actions").python_rows()
    assert [(r["index"], r["name"], r["arguments"], r["outcome"]) for r in rows] == [
        (0, "open_door", "fridge_door", "succeeded"), (1, "pick", "bottle_1 kitchen_counter", "execution_failed"),
        (2, "pick", "bottle_1 kitchen_counter", None)]
    first, failed, cut = rows
    assert (first["started"], first["ended"]) == ("2026-01-05T00:00:00Z", "2026-01-05T00:00:03Z")
    assert (first["startX"], first["startY"], first["startYaw"]) == pytest.approx((1.0, 2.0, 0.5), abs=1e-4)
    assert (first["endX"], first["endY"], first["endYaw"]) == pytest.approx((1.25, 2.0, 0.75), abs=1e-4)
    assert failed["note"] == "grasp missed" and first["note"] is None
    assert cut["ended"] is None and cut["endX"] is None and cut["startX"] == pytest.approx(-0.5, abs=1e-4)
    assert all(r["robot"] == "https://w3id.org/tidykb/id/robot/tiago" for r in rows)
    assert all(r["graph"] == report.graph for r in rows)
    # The episode is a tidy task spanning the actions, in the same graph.
    task = kb_store.query(f"SELECT ?s ?e WHERE {{ GRAPH <{report.graph}> {{ <{first['episode']}> a "
                          f"<{TIDY}TidyTask> ; <http://www.w3.org/ns/prov#startedAtTime> ?s ; "
                          f"<http://www.w3.org/ns/prov#endedAtTime> ?e }} }}")
    assert [(r["s"].value, r["e"].value) for r in task] == [("2026-01-05T00:00:00Z", "2026-01-05T00:00:05.5Z")]
    # Provenance: each action points to its records on /tidy/actions.
    sources = kb_store.query(f"SELECT ?i WHERE {{ GRAPH <{report.graph}> {{ <{failed['action']}> "
                             f"<http://www.w3.org/ns/prov#wasDerivedFrom> ?m . ?m <{TIDY}topic> \"{TOPIC_ACTIONS}\" ; "
                             f"<{TIDY}messageIndex> ?i }} }} ORDER BY ?i")
    assert [int(r["i"].value) for r in sources] == [2, 3]
    assert len(queries.select(kb_store, "actions", with_outcome="execution_failed")) == 1
    assert len(queries.select(kb_store, "actions", action_name="pick")) == 2


def test_action_graph_conforms_and_reingest_is_isomorphic(kb_store, env, tmp_path) -> None:
    from kb.validation import validate

    path = tmp_path / "actions.mcap"
    _write_actions(path, env, cut_last=False)
    before = store_snapshot(kb_store)
    report = ingest_action_log(kb_store, path)
    graph = NamedNode(report.graph)
    result = validate([q.triple for q in kb_store.quads(graph)])
    assert result.conforms, [str(v) for v in result.violations[:3]]
    after = store_snapshot(kb_store)
    again = ingest_action_log(kb_store, path)
    assert again.log_id == report.log_id and store_snapshot(kb_store) == after
    forget(kb_store, path)
    assert store_snapshot(kb_store) == before


def test_truncated_action_log_is_refused_and_recovered(kb_store, env, tmp_path) -> None:
    path = tmp_path / "actions.mcap"
    _write_actions(path, env, cut_last=False)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size - 200])
    before = store_snapshot(kb_store)
    with pytest.raises(LogError, match="truncated"):
        ingest_action_log(kb_store, cut)
    assert store_snapshot(kb_store) == before
    report = ingest_action_log(kb_store, cut, options=IngestOptions(recover=True))
    assert report.data_lost and report.actions >= 1


def test_malformed_action_record_is_refused(kb_store, tmp_path) -> None:
    path = tmp_path / "bad-actions.mcap"
    with LogWriter(path) as log:
        log.write(TOPIC_ACTIONS, "std_msgs/msg/String",
                  {"data": json.dumps({"event": "action_start", "index": 0, "action": "pick", "args": ["cup_1"]})}, 10)
        log.write(TOPIC_ACTIONS, "std_msgs/msg/String", {"data": "{not json"}, 20)
    before = store_snapshot(kb_store)
    with pytest.raises(LogError, match=r"message 1 on /tidy/actions is not an action record \(not JSON"):
        ingest_action_log(kb_store, path)
    assert store_snapshot(kb_store) == before
    report = ingest_action_log(kb_store, path, options=IngestOptions(recover=True))
    assert report.actions == 1 and report.read.lost_messages == 1


def test_cli_ingest_and_memory_actions(tmp_path, env, capsys) -> None:
    path = tmp_path / "actions.mcap"
    _write_actions(path, env)
    location = str(tmp_path / "cli-store")
    # No ontology in this store: an action log needs no detector labels.
    assert main(["--store", location, "-q", "ingest", str(path)]) == 0
    capsys.readouterr()
    assert main(["--store", location, "memory", "actions", "--outcome", "execution_failed", "-f", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [(r["name"], r["arguments"], r["note"]) for r in rows] == [
        ("pick", "bottle_1 kitchen_counter", "grasp missed")]
    assert main(["--store", location, "memory", "actions", "--action", "open_door", "-f", "csv"]) == 0
    assert capsys.readouterr().out.count("\n") == 2
    assert main(["--store", location, "memory", "logs", "-f", "csv"]) == 0
    [log] = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert (log["file"], log["detections"], log["actions"]) == ("actions.mcap", "0", "3")


def test_a_second_end_of_one_action_is_refused(kb_store, tmp_path) -> None:
    path = tmp_path / "twice.mcap"
    with LogWriter(path) as log:
        for t, event in ((10, "action_start"), (20, "action_end"), (30, "action_end")):
            log.write(TOPIC_ACTIONS, "std_msgs/msg/String",
                      {"data": json.dumps({"event": event, "index": 0, "action": "place", "args": ["cup_1", "shelf"],
                                           "outcome": "succeeded"})}, t)
    with pytest.raises(LogError, match="record 2 on /tidy/actions is a second action_end of action 0"):
        ingest_action_log(kb_store, path)
    report = ingest_action_log(kb_store, path, options=IngestOptions(recover=True))
    assert report.actions == 1 and report.read.lost_messages == 1 and report.read.messages == 2
