"""The demo end to end, small: 8 simulated days (the fewest for which the learned placements flag the
bottle on the coffee table), a fresh on-disk store, physics execution."""
from __future__ import annotations

import json

import pytest
from mcap_ros2.reader import read_ros2_messages

from reasoner.demo import run_demo


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return run_demo(tmp_path_factory.mktemp("demo"), days=8)


def test_demo_plans_open_and_close_for_the_fridge(report) -> None:
    actions = report.plan.output.result.actions
    assert [a.name for a in actions] == ["move-to", "pick", "move-to", "open", "place", "close"]
    assert ("fridge_door" in actions[3].args) and ("fridge_door" in actions[5].args)
    assert report.execution is not None
    assert report.plan.png is None or report.plan.png.exists()


def test_bottle_ends_in_the_fridge_with_the_door_shut(report) -> None:
    ex = report.execution
    assert ex.checks and all(ex.checks.values()), ex
    assert ex.succeeded, ex
    # Checked again here straight from the physics state the executor left, not from its verdict.
    assert any(k.startswith("bottle_1 at rest in fridge_shelf_") for k in ex.checks), ex.checks
    assert "fridge_door shut" in ex.checks


def test_demo_writes_the_action_log(report) -> None:
    ex = report.execution
    assert ex.action_log is not None and ex.action_log.exists()
    msgs = [json.loads(m.ros_msg.data) for m in read_ros2_messages(str(ex.action_log), topics=["/tidy/actions"])]
    ends = [m for m in msgs if m["event"] == "action_end"]
    assert [m["action"] for m in ends] == ["move-to", "pick", "move-to", "open", "place", "close"]
    assert all(m["outcome"] == "succeeded" for m in ends)


def test_cli_demo_uses_the_store_it_is_given(tmp_path, capsys, monkeypatch) -> None:
    """`tidykb --store S demo` ingests into S (as `make demo` asks), not into DIR/store."""
    from kb import graphs
    from kb.store import open_store
    from tidykb.cli import main

    monkeypatch.delenv("TIDYKB_STORE", raising=False)
    store, out = tmp_path / "kb", tmp_path / "out"
    assert main(["-q", "--store", str(store), "demo", "--days", "8", "--no-execute", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "plan (" in printed and "(:action" not in printed
    assert not (out / "store").exists() and (out / "plan" / "plan.txt").is_file()
    with open_store(str(store)) as s:
        assert s.count(graphs.PLACEMENT) > 0 and len([g for g in s.graphs() if "/episodic/" in g.value]) == 8
