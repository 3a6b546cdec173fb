from __future__ import annotations

import pytest

from kb.errors import InputError
from reasoner.planning import examples, explain, pddl
from reasoner.planning.problem import (Candidate, Door, Item, Spot, TidyTask, placement_cost)


def test_placement_cost_is_floor_k_over_p() -> None:
    assert placement_cost(0.7) == 142 and placement_cost(1.0) == 100
    assert placement_cost(0.3, k=10) == 33
    with pytest.raises(InputError):
        placement_cost(0.0)


def test_dangling_references_are_input_errors() -> None:
    with pytest.raises(InputError, match="unknown candidate spot"):
        TidyTask("r", "here", (Item("cup", "a", (Candidate("nowhere", 1),)),), (Spot("a", "here"),))


def test_names_are_sanitized_and_mapped_back() -> None:
    task = examples.bottle_task()
    text, names = pddl.problem_text(task)
    assert names["start"] == "l_start"  # ENHSP's grammar reserves `start`
    assert names["https://w3id.org/tidykb/id/robot"] == "r_robot"  # the type `robot`
    assert names.kb("bottle_1") == "https://w3id.org/tidykb/id/bottle_1"
    assert "(tidied bottle_1)" in text and "(not (door-open fridge_door))" in text
    assert "(accessible fridge_shelf_1)" not in text and "(operable fridge_shelf_1)" in text


def _spots(**flags):
    return (Spot("table", "room"), Spot("shelf", "room", **flags))


def test_explain_no_candidate() -> None:
    task = TidyTask("r", "room", (Item("cup", "table", (), "Cup"),), _spots())
    assert explain.explain(task) == "no candidate spot for cup (Cup)"


def test_explain_closed_container_without_door() -> None:
    task = TidyTask("r", "room", (Item("cup", "table", (Candidate("shelf", 3),)),),
                    _spots(accessible=False, operable=True))
    assert "shelf (inside a closed container with no door to open)" in explain.explain(task)


def test_explain_door_makes_it_reachable() -> None:
    task = TidyTask("r", "room", (Item("cup", "table", (Candidate("shelf", 3),)),),
                    _spots(accessible=False, operable=True), (Door("d", "room", ("shelf",)),))
    assert explain.explain(task) == ""


def test_two_items_may_share_a_spot_and_no_room_is_explained() -> None:
    spots = (Spot("a", "room"), Spot("b", "room"), Spot("shelf", "room"))
    items = (Item("cup", "a", (Candidate("shelf", 1),)), Item("mug", "a", (Candidate("shelf", 1),)))
    assert explain.explain(TidyTask("r", "room", items, spots)) == ""  # a region holds both
    full = (Item("cup", "a", (), "Cup", no_room=("shelf", "b")),)
    assert "no candidate spot for cup (Cup): no room for it in shelf, b" in \
        explain.explain(TidyTask("r", "room", full, spots))
