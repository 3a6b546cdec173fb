"""The tidy task built from a real KB: 4 simulated days, ingested into an on-disk store."""
from __future__ import annotations

import json
from dataclasses import replace

import pytest

from kb.errors import InputError
from reasoner.demo import plan_tidy, run_demo
from reasoner.planning.solve import plan_task
from reasoner.planning.task_builder import DOCK, build_task


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    from kb.store import open_store
    store = open_store(str(out / "store"))
    report = run_demo(out, days=4, store=store, execute_in_sim=False)
    truth = json.loads((out / "logs" / "truth.json").read_text())
    return store, truth, report, out


def test_bottle_task_from_the_kb(demo) -> None:
    store, truth, _, _ = demo
    built = build_task(store, objects=["bottle_1"], truth=truth)
    task = built.task
    (item,) = task.items
    assert item.name == "bottle_1" and item.spot == "coffee_table_top" and item.cls == "Bottle"
    assert item.ranked_candidates()[0].spot.startswith("fridge_shelf")
    costs = [c.cost for c in item.ranked_candidates()]
    assert costs == sorted(costs)
    fridge = task.spot(item.ranked_candidates()[0].spot)
    assert fridge.location == "fridge" and fridge.operable and not fridge.accessible
    (door,) = task.doors
    assert door.name == "fridge_door" and not door.open and door.location == "fridge"
    assert task.robot_location == DOCK


def test_plan_opens_and_closes_the_fridge(demo, tmp_path) -> None:
    store, truth, _, _ = demo
    run = plan_tidy(store, tmp_path, objects=["bottle_1"], truth=truth)
    names = [a.name for a in run.output.result.actions]
    assert names == ["move-to", "pick", "move-to", "open", "place", "close"]
    for f in ("domain.pddl", "problem.pddl", "plan.txt", "statemachine.dot"):
        assert (tmp_path / f).exists()


def test_occupied_spot_falls_back_and_all_occupied_explains(demo, tmp_path) -> None:
    store, truth, _, _ = demo
    task = build_task(store, objects=["bottle_1"], truth=truth).task
    first = task.items[0].ranked_candidates()[0].spot
    # Only the most probable spot is taken (the others made free): the planner takes the next one.
    blocked = replace(task, spots=tuple(replace(s, occupied=s.name == first) for s in task.spots))
    out = plan_task(blocked, tmp_path / "fallback")
    places = [a.args[2] for a in out.result.actions if a.name == "place"]
    assert out.result.solved and places and places[0] != first
    cands = {c.spot for c in task.items[0].candidates}
    none = replace(task, spots=tuple(replace(s, occupied=True) if s.name in cands else s for s in task.spots))
    out = plan_task(none, tmp_path / "none")
    assert not out.result.solved and "OCCUPIED" in out.result.explanation


def test_unknown_object_is_an_input_error(demo) -> None:
    store, truth, _, _ = demo
    with pytest.raises(InputError, match="not a misplaced object"):
        build_task(store, objects=["no_such_thing"], truth=truth)


def test_all_misplaced_have_distinct_names(demo) -> None:
    store, truth, report, _ = demo
    built = build_task(store, truth=truth)
    assert len({i.name for i in built.task.items}) == len(built.task.items) >= 1
    assert any(m.startswith("bottle_1 ") for m in report.misplaced)
