from __future__ import annotations

from pathlib import Path

import pytest

from reasoner.execution.statemachine import (Outcome, StateKind, Terminal, compile_plan, run)
from reasoner.planning import examples, solve


@pytest.fixture(scope="module")
def bottle(tmp_path_factory):
    """The bottle case with a second fridge shelf, planned once for the module."""
    task = examples.bottle_task(second_shelf=True)
    out = solve.plan_task(task, tmp_path_factory.mktemp("bottle"))
    return task, out, compile_plan(out.result.actions, task, out.names)


def test_one_action_state_per_step_with_recovery_branches(bottle) -> None:
    task, out, machine = bottle
    actions = machine.action_states()
    assert [s.step.action for s in actions] == [a.name for a in out.result.actions]
    recovery = {s.name: s for s in machine.states.values() if s.kind is StateKind.RECOVERY}
    assert {s.step.action for s in recovery.values()} >= {"perceive", "regrasp-handle", "place"}
    pick = next(s for s in actions if s.step.action == "pick")
    assert machine.states[pick.transitions[Outcome.EXECUTION_FAILED]].step.action == "perceive"
    place = next(s for s in actions if s.step.action == "place")
    fallback = machine.states[place.transitions[Outcome.PRECONDITION_FAILED]]
    assert fallback.step.args[2] == "fridge_shelf_2"  # the next candidate, same fridge
    for state in machine.states.values():
        assert set(state.transitions) == set(Outcome)
        assert state.transitions[Outcome.CANCELLED] == Terminal.ABORTED.value


def test_run_without_failures_tidies(bottle, executor_for) -> None:
    task, _, machine = bottle
    ex = executor_for(task)
    result = run(machine, ex)
    assert result.terminal is Terminal.DONE
    assert ex.item_at["https://w3id.org/tidykb/id/bottle_1"] == "fridge_shelf_1"
    assert ex.open_doors == set()  # the door that was closed ends closed


def test_grasp_miss_and_stuck_door_are_recovered(bottle, executor_for) -> None:
    task, _, machine = bottle
    ex = executor_for(task, {"pick": [Outcome.EXECUTION_FAILED],
                             "open": [Outcome.EXECUTION_FAILED, Outcome.EXECUTION_FAILED]})
    result = run(machine, ex)
    assert result.terminal is Terminal.DONE
    assert ex.calls.count("perceive https://w3id.org/tidykb/id/bottle_1") == 1
    assert ex.calls.count("regrasp fridge_door") == 2
    assert ex.item_at["https://w3id.org/tidykb/id/bottle_1"] == "fridge_shelf_1"


def test_retries_are_bounded_then_replan(bottle, executor_for) -> None:
    task, _, machine = bottle
    ex = executor_for(task, {"pick": [Outcome.EXECUTION_FAILED] * 5})
    result = run(machine, ex)
    assert result.terminal is Terminal.REPLAN and "gave up after 3 attempts" in result.reason
    assert ex.calls.count("pick https://w3id.org/tidykb/id/bottle_1") == 3


def test_occupied_spot_places_at_fallback(bottle, executor_for) -> None:
    task, _, machine = bottle
    ex = executor_for(task, occupied_on_arrival={"fridge_shelf_1"})
    result = run(machine, ex)
    assert result.terminal is Terminal.DONE
    assert ex.item_at["https://w3id.org/tidykb/id/bottle_1"] == "fridge_shelf_2"
    assert ex.open_doors == set()


def test_fallback_elsewhere_drives_there_and_back(bottle, executor_for) -> None:
    task, _, machine = bottle
    ex = executor_for(task, occupied_on_arrival={"fridge_shelf_1", "fridge_shelf_2"})
    result = run(machine, ex)
    assert result.terminal is Terminal.DONE
    assert ex.item_at["https://w3id.org/tidykb/id/bottle_1"] == "dining_table_top"
    assert ex.open_doors == set() and ex.robot_at == "kitchen"


def test_unforeseen_failure_replans_and_cancel_aborts(bottle, executor_for) -> None:
    task, _, machine = bottle
    result = run(machine, executor_for(task, {"close": [Outcome.POSTCONDITION_FAILED]}))
    assert result.terminal is Terminal.REPLAN and "close" in result.reason
    result = run(machine, executor_for(task, {"move-to": [Outcome.CANCELLED]}))
    assert result.terminal is Terminal.ABORTED and len(result.trace) == 1


def test_dot_and_png(bottle, tmp_path: Path) -> None:
    _, _, machine = bottle
    dot = machine.write_dot(tmp_path / "plan.dot").read_text()
    assert "shape=box" in dot and "dashed" in dot and "execution_failed" in dot
    assert '"DONE"' in dot and '"REPLAN"' in dot and '"ABORTED"' in dot
    png = machine.render_png(tmp_path / "plan.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
