"""Say in a few lines why a tidy task has no plan, from the task model alone.

The planner only answers "unsolvable"; the causes a person can act on are local to an item
(no candidate, no room in any, every candidate found full or unreachable) or to its current
spot, so they are checked per item. The checks are sound for this domain: each one alone makes a goal
unreachable.
"""
from __future__ import annotations

from reasoner.planning.problem import Item, TidyTask


def _unreachable_reason(task: TidyTask, spot_name: str) -> str | None:
    """Why the robot can never reach `spot_name`, or None if it can."""
    spot = task.spot(spot_name)
    door = task.door_of(spot_name)
    if door is not None:
        return None  # a door can always be opened in this domain
    if spot.accessible:
        return None
    if spot.operable:
        return "inside a closed container with no door to open"
    return "not ACCESSIBLE"


def _item_reasons(task: TidyTask, item: Item) -> list[str]:
    reasons: list[str] = []
    label = item.name + (f" ({item.cls})" if item.cls else "")
    why_source = _unreachable_reason(task, item.spot)
    if why_source:
        reasons.append(f"{label} cannot be picked: its spot {item.spot} is {why_source}")
    ranked = item.ranked_candidates()
    if not ranked:
        full = f": no room for it in {', '.join(item.no_room)}" if item.no_room else ""
        reasons.append(f"no candidate spot for {label}{full}")
        return reasons
    occupied, unreachable = [], []
    for c in ranked:
        spot = task.spot(c.spot)
        why = _unreachable_reason(task, c.spot)
        if why:
            unreachable.append(f"{c.spot} ({why})")
        elif spot.occupied:
            occupied.append(c.spot)
    if len(occupied) == len(ranked):
        reasons.append(f"every candidate spot for {label} is OCCUPIED ({', '.join(occupied)})")
    elif len(unreachable) == len(ranked):
        reasons.append(f"no candidate spot for {label} can be reached: {', '.join(unreachable)}")
    elif len(occupied) + len(unreachable) == len(ranked):
        reasons.append(f"every candidate spot for {label} is OCCUPIED or unreachable: "
                       + ", ".join(occupied + unreachable))
    return reasons


def explain(task: TidyTask) -> str:
    """One line per cause found; empty if no single cause explains it. Room is not a cause here: a
    spot holds many items, and the KB lists a candidate only where it reserved a pose for the item."""
    lines: list[str] = []
    for item in task.items:
        lines += _item_reasons(task, item)
    return "\n".join(lines)
