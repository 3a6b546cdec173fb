"""Write a `TidyTask` as problem.pddl for the data-file domain `reasoner/domains/tidy`.

KB names (IRIs, labels) become PDDL names that every planner we use parses: lower-case
[a-z0-9_-], starting with a letter, never a keyword (ENHSP's grammar rejects an object
called `start`, for example). `NameMap` maps them back.
"""
from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from reasoner.planning.problem import TidyTask

DOMAIN_NAME = "tidy"

# Words that some PDDL grammar (FD, ENHSP, UP's reader) treats specially.
_RESERVED = frozenset({
    "and", "or", "not", "imply", "exists", "forall", "when", "either", "object", "number",
    "at", "over", "all", "start", "end", "define", "domain", "problem", "increase",
    "decrease", "assign", "scale-up", "scale-down", "total-cost", "total-time", "minimize",
    "maximize", "goal", "init", "objects", "metric", "duration", "always", "sometime",
    "within", "preference", "is-violated", "continuous", "process", "event", "time",
})


def _domain_names() -> frozenset[str]:
    """Types, predicates, functions and actions of the domain: UP's reader rejects an
    object that shares a name with any of them (an object called `robot`, say)."""
    text = re.sub(r";[^\n]*", "", domain_path().read_text().lower())
    return frozenset(re.findall(r"(?<![?\w-])([a-z][a-z0-9_-]*)", text))


def domain_path() -> Path:
    """The domain data file shipped in the package."""
    return Path(str(resources.files("reasoner").joinpath("domains", DOMAIN_NAME, "domain.pddl")))


def write_domain(directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / "domain.pddl"
    shutil.copyfile(domain_path(), target)
    return target


@dataclass
class NameMap:
    """Both directions between KB names and PDDL names, shared across all kinds of object."""

    to_pddl: dict[str, str] = field(default_factory=dict)
    to_kb: dict[str, str] = field(default_factory=dict)

    def add(self, kb_name: str, prefix: str) -> str:
        if kb_name in self.to_pddl:
            return self.to_pddl[kb_name]
        base = sanitize(kb_name, prefix)
        name, n = base, 1
        while name in self.to_kb:
            n += 1
            name = f"{base}_{n}"
        self.to_pddl[kb_name] = name
        self.to_kb[name] = kb_name
        return name

    def __getitem__(self, kb_name: str) -> str:
        return self.to_pddl[kb_name]

    def kb(self, pddl_name: str) -> str:
        """The KB name for a PDDL name; planners may echo names in any case."""
        return self.to_kb.get(pddl_name, self.to_kb.get(pddl_name.lower(), pddl_name))


def sanitize(kb_name: str, prefix: str) -> str:
    """A readable PDDL name: the IRI's local part, lower-cased, odd characters as '_'."""
    local = re.split(r"[#/:]", kb_name.rstrip("/#"))[-1] or kb_name
    name = re.sub(r"[^a-z0-9_-]+", "_", local.lower()).strip("_-")
    if not name or not name[0].isalpha():
        name = f"{prefix}_{name}" if name else prefix
    if name in _RESERVED or name in _DOMAIN_NAMES:
        name = f"{prefix}_{name}"
    return name


_DOMAIN_NAMES = _domain_names()


def problem_text(task: TidyTask) -> tuple[str, NameMap]:
    """problem.pddl as text, and the map from its names back to the task's."""
    names = NameMap()
    robot = names.add(task.robot, "r")
    locations = [names.add(loc, "l") for loc in task.locations]
    spots = [names.add(s.name, "s") for s in task.spots]
    items = [names.add(i.name, "o") for i in task.items]
    doors = [names.add(d.name, "d") for d in task.doors]

    out: list[str] = [f"; tidykb task {task.name}: {len(task.items)} item(s) to tidy",
                      "; PDDL name -> KB name:"]
    out += [f";   {p} = {k}" for p, k in names.to_kb.items() if p != k]
    out += [f"(define (problem {sanitize(task.name, 'p')})", f"  (:domain {DOMAIN_NAME})",
            "  (:objects"]

    def objects(group: list[str], kind: str) -> None:
        if group:
            out.append(f"    {' '.join(group)} - {kind}")

    objects([robot], "robot")
    objects(locations, "location")
    objects(spots, "spot")
    objects(items, "item")
    objects(doors, "door")
    out.append("  )")

    init = [f"(at {robot} {names[task.robot_location]})", f"(handempty {robot})"]
    for s in task.spots:
        p = names[s.name]
        door = task.door_of(s.name)
        init.append(f"(spot-at {p} {names[s.location]})")
        # Behind a door, reachability follows the door's state, not the KB's snapshot of it.
        if s.accessible and door is None:
            init.append(f"(accessible {p})")
        if s.operable or door is not None:
            init.append(f"(operable {p})")
        if s.occupied:
            init.append(f"(occupied {p})")
    for d in task.doors:
        p = names[d.name]
        init.append(f"(door-at {p} {names[d.location]})")
        init += [f"(door-of {p} {names[s]})" for s in d.spots]
        if d.open:
            init.append(f"(door-open {p})")
    for i in task.items:
        p = names[i.name]
        init.append(f"(on {p} {names[i.spot]})")
        for c in i.ranked_candidates():
            init.append(f"(candidate {p} {names[c.spot]})")
            init.append(f"(= (place-cost {p} {names[c.spot]}) {int(c.cost)})")
    # Every pair, self-moves included: FD grounds move-to(l, l) before pruning it and
    # needs a value for its cost.
    for a in task.locations:
        for b in task.locations:
            init.append(f"(= (move-cost {names[a]} {names[b]}) {task.move_cost(a, b)})")
    init.append("(= (total-cost) 0)")
    out.append("  (:init")
    out += [f"    {fact}" for fact in init]
    out.append("  )")

    goal: list[str] = []
    for i in task.items:
        spots_text = ", ".join(f"{names[c.spot]} ({c.cost})" for c in i.ranked_candidates())
        goal.append(f"    ; {names[i.name]} on any of: {spots_text or 'no candidate'}")
        goal.append(f"    (tidied {names[i.name]})")
    for d in task.doors:
        if not d.open:
            goal.append(f"    (not (door-open {names[d.name]}))  ; was closed, ends closed")
        elif d.close_after:
            goal.append(f"    (not (door-open {names[d.name]}))  ; opened by the robot, to be closed")
    out.append("  (:goal (and")
    out += goal
    out.append("  ))")
    out.append("  (:metric minimize (total-cost))")
    out.append(")")
    return "\n".join(out) + "\n", names


def write_problem(task: TidyTask, path: Path) -> NameMap:
    text, names = problem_text(task)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return names
