"""The typed input of a tidy-up planning task.

This is the seam between the KB and the planner: the SPARQL problem builder fills a
`TidyTask`, `pddl.py` writes it as problem.pddl, `explain.py` reads it to say why a task
has no plan. Names are the KB's own (IRIs or labels); sanitizing them is the writer's job.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from kb.errors import InputError

#: Placement cost scale: cost = floor(k / p), so a spot with probability p costs about k/p.
#: k keeps costs integral (Fast Downward needs integer action costs) and distinguishes
#: probabilities down to ~1/k.
DEFAULT_COST_SCALE = 100


def placement_cost(probability: float, k: int = DEFAULT_COST_SCALE) -> int:
    """floor(k / p): the cost of placing an object on a spot it belongs to with probability p."""
    if not 0.0 < probability <= 1.0:
        raise InputError(f"placement probability must be in (0, 1], got {probability}")
    return math.floor(k / probability)


#: A goal pose: the object's centre (x, y, z, map frame, metres) and its yaw (radians).
GoalPose = tuple[float, float, float, float]


@dataclass(frozen=True)
class Candidate:
    """A spot where an item may go, with the cost of putting it there (lower is likelier) and the goal
    pose the KB reserved for the item there (None: the executor finds room itself)."""

    spot: str
    cost: int
    probability: float | None = None
    pose: GoalPose | None = None

    @classmethod
    def from_probability(cls, spot: str, probability: float, k: int = DEFAULT_COST_SCALE,
                         pose: GoalPose | None = None) -> Candidate:
        return cls(spot, placement_cost(probability, k), probability, pose)


@dataclass(frozen=True)
class Item:
    """A misplaced object to tidy: where it is now and where it may go."""

    name: str
    spot: str
    candidates: tuple[Candidate, ...]
    cls: str = ""  # its class (e.g. "Bottle"), for messages and labels only
    #: Spots considered and left out because they have no room for this item (for explanations).
    no_room: tuple[str, ...] = ()

    def ranked_candidates(self) -> tuple[Candidate, ...]:
        """Cheapest (most probable) first; ties by spot name so the order is deterministic."""
        return tuple(sorted(self.candidates, key=lambda c: (c.cost, c.spot)))


@dataclass(frozen=True)
class Spot:
    """A surface or shelf (a region) that holds any number of objects.

    accessible: reachable now without opening anything; operable: inside an openable
    container (reachable while the container's door is open).
    occupied: no room at all (found full by the robot). Room for one item among others is the
    KB's business: it lists a spot as an item's candidate only where it reserved a pose for it.
    """

    name: str
    location: str
    accessible: bool = True
    occupied: bool = False
    operable: bool = False


@dataclass(frozen=True)
class Door:
    """A container door: where the robot stands to work it, the spots behind it, its state.

    A door that is shut ends shut; ``close_after`` asks the same of a door open now (a replanned
    task, after the robot itself opened it)."""

    name: str
    location: str
    spots: tuple[str, ...]
    open: bool = False
    close_after: bool = False


@dataclass(frozen=True)
class TidyTask:
    """Everything the planner needs to tidy `items`.

    move_costs maps (from, to) location pairs to an integer cost; missing pairs cost
    `default_move_cost`.
    """

    robot: str
    robot_location: str
    items: tuple[Item, ...]
    spots: tuple[Spot, ...]
    doors: tuple[Door, ...] = ()
    move_costs: Mapping[tuple[str, str], int] = field(default_factory=dict)
    default_move_cost: int = 1
    name: str = "tidy"

    def __post_init__(self) -> None:
        self.check()

    # Lookups -------------------------------------------------------------------------------
    def spot(self, name: str) -> Spot:
        for s in self.spots:
            if s.name == name:
                return s
        raise KeyError(name)

    def door_of(self, spot: str) -> Door | None:
        for d in self.doors:
            if spot in d.spots:
                return d
        return None

    @property
    def locations(self) -> tuple[str, ...]:
        """Every location named anywhere, in first-seen order."""
        seen: dict[str, None] = {self.robot_location: None}
        for s in self.spots:
            seen.setdefault(s.location, None)
        for d in self.doors:
            seen.setdefault(d.location, None)
        for a, b in self.move_costs:
            seen.setdefault(a, None)
            seen.setdefault(b, None)
        return tuple(seen)

    def move_cost(self, a: str, b: str) -> int:
        if a == b:
            return 0
        return int(self.move_costs.get((a, b), self.default_move_cost))

    @property
    def size(self) -> int:
        """A rough size for engine selection: items times the spots they could go to."""
        return sum(max(1, len(i.candidates)) for i in self.items)

    # Consistency ---------------------------------------------------------------------------
    def check(self) -> None:
        """Raise InputError on dangling references; a KB bug should not become 'no plan'."""
        names = [s.name for s in self.spots]
        if len(set(names)) != len(names):
            raise InputError(f"duplicate spot names in task {self.name!r}")
        known = set(names)
        item_names = [i.name for i in self.items]
        if len(set(item_names)) != len(item_names):
            raise InputError(f"duplicate item names in task {self.name!r}")
        for item in self.items:
            if item.spot not in known:
                raise InputError(f"item {item.name} is on unknown spot {item.spot}")
            for c in item.candidates:
                if c.spot not in known:
                    raise InputError(f"item {item.name} has unknown candidate spot {c.spot}")
                if c.cost < 0 or int(c.cost) != c.cost:
                    raise InputError(f"candidate cost for {item.name} on {c.spot} must be a "
                                     f"non-negative integer, got {c.cost}")
        behind: dict[str, str] = {}
        for d in self.doors:
            for s in d.spots:
                if s not in known:
                    raise InputError(f"door {d.name} names unknown spot {s}")
                if s in behind:
                    raise InputError(f"spot {s} is behind two doors ({behind[s]}, {d.name})")
                behind[s] = d.name
        for (a, b), cost in self.move_costs.items():
            if cost < 0 or int(cost) != cost:
                raise InputError(f"move cost {a} -> {b} must be a non-negative integer")
