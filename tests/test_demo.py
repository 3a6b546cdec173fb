"""The demo end to end, small: 8 simulated days (the fewest for which the learned placements flag the
bottle on the coffee table), a fresh on-disk store, physics execution; the bottle goes to its most
probable place with room, and a cake, whose is in the fridge, has the door opened and shut."""
from __future__ import annotations

import json

import pytest
from mcap_ros2.reader import read_ros2_messages

from kb.queries import select
from reasoner.demo import run_demo


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from kb.store import open_store

    out = tmp_path_factory.mktemp("demo")
    store = open_store(str(out / "store"))
    yield run_demo(out, days=8, store=store), store
    store.close()


@pytest.fixture(scope="module")
def fridge_report(tmp_path_factory):
    """A cake left on the sofa: its most probable place with room is inside the fridge."""
    return run_demo(tmp_path_factory.mktemp("cake"), days=8, misplacements=[("cake_1", "sofa_seat")],
                    objects=["cake_1"])


def test_bottle_goes_to_its_most_probable_place_with_room(demo) -> None:
    report, store = demo
    rows = select(store, "candidate_placements", item="bottle_1").python_rows()
    assert rows and [r["probability"] for r in rows] == sorted((r["probability"] for r in rows), reverse=True)
    best = next(r for r in rows if r["hasRoom"])
    goal = str(best["region"]).rsplit("/", 1)[-1]
    places = [a.args[2] for a in report.plan.output.result.actions if a.name == "place"]
    assert places == [goal]
    ex = report.execution
    assert ex is not None and ex.succeeded, ex
    assert ex.checks.get(f"bottle_1 at rest in {goal}") is True, ex.checks  # read from the physics state


def test_the_most_probable_free_place_in_the_fridge_opens_and_closes_it(fridge_report) -> None:
    actions = fridge_report.plan.output.result.actions
    assert [a.name for a in actions] == ["move-to", "pick", "move-to", "open", "place", "close"]
    assert ("fridge_door" in actions[3].args) and ("fridge_door" in actions[5].args)
    assert actions[4].args[2].startswith("fridge_shelf_")
    ex = fridge_report.execution
    assert ex is not None and ex.succeeded, ex
    assert ex.checks and all(ex.checks.values()), ex.checks
    assert any(k.startswith("cake_1 at rest in fridge_shelf_") for k in ex.checks), ex.checks
    assert "fridge_door shut" in ex.checks
    assert fridge_report.plan.png is None or fridge_report.plan.png.exists()


def test_demo_writes_the_action_log(fridge_report) -> None:
    ex = fridge_report.execution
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
