"""Shortening LAMA's wandering plans: merged drives, idle door openings dropped, checked by the validator."""
from __future__ import annotations

from pathlib import Path

from reasoner.planning import examples, solve
from reasoner.planning.actions import GroundAction
from reasoner.planning.shortcut import shortcut


def _plan(*lines: str) -> list[GroundAction]:
    return [GroundAction.parse(line) for line in lines]


def test_drives_merge_and_idle_doors_go() -> None:
    wandering = _plan("(move-to r dock a)", "(move-to r a b)", "(move-to r b fridge)", "(open r d fridge)",
                      "(move-to r fridge table)", "(pick r o s table)", "(move-to r table fridge)",
                      "(close r d fridge)", "(move-to r fridge c)", "(place r o t c)")
    assert shortcut(wandering) == _plan("(move-to r dock table)", "(pick r o s table)", "(move-to r table c)",
                                        "(place r o t c)")


def test_a_door_opened_for_a_place_stays() -> None:
    used = _plan("(move-to r dock fridge)", "(open r d fridge)", "(place r o s fridge)", "(close r d fridge)")
    assert shortcut(used) == used
    back_and_forth = _plan("(move-to r a b)", "(move-to r b a)", "(pick r o s a)")
    assert shortcut(back_and_forth) == _plan("(pick r o s a)")


def test_satisficing_plans_are_shortened_and_still_valid(tmp_path: Path) -> None:
    task = examples.bottle_task(second_shelf=True)
    out = solve.plan_task(task, tmp_path, engine=solve.SATISFICING)
    assert out.result.solved and out.result.cost is not None
    names = [a.name for a in out.result.actions]
    assert all(not (a == b == "move-to") for a, b in zip(names, names[1:]))
