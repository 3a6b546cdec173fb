from __future__ import annotations

from pathlib import Path

import pytest
from unified_planning.shortcuts import OneshotPlanner

from reasoner.planning import examples, solve
from reasoner.planning.actions import GroundAction
from reasoner.planning.validate import validate


def _names(result: solve.PlanResult) -> list[str]:
    return [a.name for a in result.actions]


def test_bottle_goes_into_fridge_with_open_and_close(tmp_path: Path) -> None:
    out = solve.plan_task(examples.bottle_task(), tmp_path)
    assert out.result.status is solve.PlanStatus.SOLVED_OPTIMALLY
    assert out.result.engine == solve.OPTIMAL
    assert _names(out.result) == ["move-to", "pick", "move-to", "open", "place", "close"]
    place = out.result.actions[4]
    assert out.names.kb(place.args[2]) == "fridge_shelf_1"
    assert out.names.kb(place.args[1]) == "https://w3id.org/tidykb/id/bottle_1"
    # Files on disk: the domain is the data file, the plan is IPC format with its cost.
    assert (tmp_path / "domain.pddl").read_text() == solve.pddl.domain_path().read_text()
    lines = out.plan_file.read_text().splitlines()
    assert lines[0].startswith("(move-to ") and lines[-1] == f"; cost = {out.result.cost} (general cost)"
    assert out.result.cost == 6 - 1 + 142  # 4 unit actions + 2 moves of 1 + floor(100/0.7)


def test_occupied_preferred_spot_falls_back_to_next(tmp_path: Path) -> None:
    out = solve.plan_task(examples.bottle_task(shelf_occupied=True, second_shelf=True), tmp_path)
    assert out.result.solved
    place = next(a for a in out.result.actions if a.name == "place")
    assert out.names.kb(place.args[2]) == "fridge_shelf_2"  # p=0.2 beats the table's 0.1
    out = solve.plan_task(examples.bottle_task(shelf_occupied=True), tmp_path / "no_shelf")
    place = next(a for a in out.result.actions if a.name == "place")
    assert out.names.kb(place.args[2]) == "dining_table_top"
    assert "open" not in _names(out.result)  # no reason to open the fridge


def test_all_candidates_occupied_is_unsolvable_and_explained(tmp_path: Path) -> None:
    task = examples.bottle_task(shelf_occupied=True)
    task = type(task)(**{**task.__dict__, "spots": tuple(
        type(s)(**{**s.__dict__, "occupied": s.name != "coffee_table_top"}) for s in task.spots)})
    out = solve.plan_task(task, tmp_path)
    assert out.result.status is solve.PlanStatus.UNSOLVABLE
    assert "every candidate spot for https://w3id.org/tidykb/id/bottle_1 (Bottle) is OCCUPIED" \
        in out.result.explanation
    assert "fridge_shelf_1" in out.result.explanation
    assert "unsolvable" in out.plan_file.read_text()


def test_multi_object_solves_with_satisficing(tmp_path: Path) -> None:
    task = examples.multi_task(8)
    assert solve.select_engine(task) == solve.SATISFICING
    out = solve.plan_task(task, tmp_path)
    assert out.result.status is solve.PlanStatus.SOLVED_SATISFICING
    placed = {out.names.kb(a.args[1]): out.names.kb(a.args[2])
              for a in out.result.actions if a.name == "place"}
    assert set(placed) == {i.name for i in task.items}
    for item in task.items:
        assert placed[item.name] in {c.spot for c in item.candidates}
    # Every door opened during the plan is closed again by its end.
    opens = sum(a.name == "open" for a in out.result.actions)
    assert opens == sum(a.name == "close" for a in out.result.actions) and opens >= 1


def test_selection_by_size() -> None:
    assert solve.select_engine(examples.bottle_task()) == solve.OPTIMAL
    assert solve.select_engine(examples.multi_task(3)) == solve.OPTIMAL
    assert solve.select_engine(examples.multi_task(5)) == solve.OPTIMAL
    assert solve.select_engine(examples.multi_task(8)) == solve.SATISFICING
    assert solve.select_engine(examples.multi_task(3), optimal_max_size=3) == solve.SATISFICING


def test_optimal_timeout_falls_back_to_satisficing(tmp_path: Path) -> None:
    out = solve.plan_task(examples.multi_task(10), tmp_path, optimal_max_size=10_000,
                          optimal_budget_s=1.0)
    assert out.result.status is solve.PlanStatus.SOLVED_SATISFICING
    assert "timed out" in out.result.engine


def test_integer_costs_let_unified_planning_select_fast_downward(tmp_path: Path) -> None:
    out = solve.plan_task(examples.bottle_task(), tmp_path)
    problem = solve.load_problem(out.domain_file, out.problem_file)
    assert "REAL_NUMBERS_IN_ACTIONS_COST" not in problem.kind.features
    with OneshotPlanner(problem_kind=problem.kind) as planner:  # selection by kind, no name
        assert planner.name  # an engine was found for the kind


def test_second_planner_accepts_the_pddl(tmp_path: Path) -> None:
    out = solve.plan_task(examples.bottle_task(second_shelf=True), tmp_path)
    second = solve.second_opinion(out.domain_file, out.problem_file)
    assert second.engine == solve.SECOND and second.solved
    assert _names(second) == ["move-to", "pick", "move-to", "open", "place", "close"]
    assert second.cost == out.result.cost


def test_validator_accepts_the_plan_and_rejects_a_corrupted_one(tmp_path: Path) -> None:
    out = solve.plan_task(examples.bottle_task(), tmp_path)
    problem = solve.load_problem(out.domain_file, out.problem_file)
    good = validate(problem, out.result.actions)
    assert good.valid and good.cost == out.result.cost
    without_open = [a for a in out.result.actions if a.name != "open"]
    bad = validate(problem, without_open)
    assert not bad.valid and "place" in bad.reason
    unclosed = out.result.actions[:-1]  # the door stays open: the goal is not met
    assert not validate(problem, unclosed).valid
    assert not validate(problem, [GroundAction("teleport", ("x",))]).valid




def test_the_planner_writes_nothing_into_the_working_directory(tmp_path: Path, monkeypatch) -> None:
    """Fast Downward's driver writes its translation (output.sas) into the working directory and reads
    it back for the search: two planners started from one directory (two tidykb processes) would read
    each other's task. Watched while an optimal search runs: nothing appears there."""
    import threading

    monkeypatch.chdir(tmp_path)
    seen: set[str] = set()
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            seen.update(p.name for p in tmp_path.iterdir())
            done.wait(0.005)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        out = solve.plan_task(examples.multi_task(6), tmp_path / "plan", engine=solve.OPTIMAL)
    finally:
        done.set()
        watcher.join()
    assert out.result.solved
    assert seen <= {"plan"}, seen
