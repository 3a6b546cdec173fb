"""Shorten a satisficing plan without changing what it achieves, then let the validator judge.

LAMA's first plan wanders: it drives through places where it does nothing (move a -> b, move b -> c) and
opens a door it closes again without using it. Two rewrites, repeated until neither applies:

* consecutive drives become one (move a -> c; with drive costs that are distances, never dearer);
* an ``open`` of a door and its ``close`` with no pick or place at that location in between are dropped.

Nothing here is trusted: ``solve`` validates the shortened plan against the problem and keeps it only
when it is valid and no dearer than the planner's.
"""
from __future__ import annotations

from collections.abc import Sequence

from reasoner.planning.actions import GroundAction


def _merge_drives(actions: list[GroundAction]) -> list[GroundAction]:
    out: list[GroundAction] = []
    for a in actions:
        if a.name == "move-to" and out and out[-1].name == "move-to":
            robot, start, _ = out[-1].args
            out.pop()
            if start != a.args[2]:
                out.append(GroundAction("move-to", (robot, start, a.args[2])))
            continue
        out.append(a)
    return out


def _drop_idle_doors(actions: list[GroundAction]) -> list[GroundAction]:
    for i, a in enumerate(actions):
        if a.name != "open":
            continue
        _, door, location = a.args
        for j in range(i + 1, len(actions)):
            b = actions[j]
            if b.name in ("pick", "place") and b.args[3] == location:
                break  # the door was opened for this
            if b.name == "close" and b.args[1] == door:
                return actions[:i] + actions[i + 1:j] + actions[j + 1:]
    return actions


def shortcut(actions: Sequence[GroundAction]) -> list[GroundAction]:
    """The plan with idle drives merged and idle door openings dropped (see the module doc)."""
    current = list(actions)
    while True:
        shorter = _merge_drives(_drop_idle_doors(current))
        if shorter == current:
            return current
        current = shorter


__all__ = ["shortcut"]
