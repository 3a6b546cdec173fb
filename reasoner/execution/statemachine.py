"""Compile a plan into a state machine with outcomes and recovery branches planned up front.

In the spirit of JSK's task_compiler / SMACH: one state per plan step, transitions keyed by
an outcome taxonomy, recovery states for the failures we can foresee, and REPLAN for
everything else. The physics executor is not here: `run` drives any object that has one
method per action (`Executor`), so the same machine runs against the simulator or a test
double.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, Sequence

from reasoner.planning.actions import GroundAction
from reasoner.planning.pddl import NameMap
from reasoner.planning.problem import TidyTask

#: Retries after the first attempt for a missed grasp and for a door that did not open.
DEFAULT_RETRIES = 2
#: How many further candidate spots a place may fall back to when its spot is occupied.
DEFAULT_FALLBACKS = 2


class Outcome(enum.Enum):
    SUCCEEDED = "succeeded"
    PRECONDITION_FAILED = "precondition_failed"  # e.g. the target spot is found occupied
    EXECUTION_FAILED = "execution_failed"  # e.g. the grasp missed, the door did not move
    POSTCONDITION_FAILED = "postcondition_failed"  # ran, but the world is not as expected
    CANCELLED = "cancelled"


class Terminal(enum.Enum):
    DONE = "DONE"
    REPLAN = "REPLAN"
    ABORTED = "ABORTED"


class StateKind(enum.Enum):
    ACTION = "action"  # a step of the plan
    RECOVERY = "recovery"  # a step planned up front to recover from a foreseen failure


@dataclass(frozen=True)
class Step:
    """What the executor is asked to do: a domain action name and KB-named arguments."""

    action: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.action}({', '.join(self.args)})"


@dataclass(frozen=True)
class State:
    name: str
    step: Step
    kind: StateKind
    transitions: dict[Outcome, str]  # to a state name or a Terminal value
    max_visits: int | None = None  # bounds retry loops; exceeding it means REPLAN
    purpose: str = ""  # why a recovery state exists, for the picture and the log


@dataclass
class StateMachine:
    start: str
    states: dict[str, State] = field(default_factory=dict)

    def add(self, state: State) -> None:
        self.states[state.name] = state

    def action_states(self) -> list[State]:
        return [s for s in self.states.values() if s.kind is StateKind.ACTION]

    def to_dot(self, title: str = "tidy plan") -> str:
        return _to_dot(self, title)

    def render_png(self, path: Path, title: str = "tidy plan") -> Path:
        """PNG via Graphviz's `dot` binary (Debian package `graphviz`)."""
        import graphviz

        try:
            data = graphviz.Source(self.to_dot(title)).pipe(format="png")
        except graphviz.ExecutableNotFound as err:
            raise RuntimeError("rendering needs Graphviz's `dot`: apt-get install graphviz") from err
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        return path

    def write_dot(self, path: Path, title: str = "tidy plan") -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.to_dot(title))
        return path


# Compilation ---------------------------------------------------------------------------------

def _failure_default(transitions: dict[Outcome, str]) -> dict[Outcome, str]:
    """Anything not foreseen replans; cancelling aborts."""
    full = {o: Terminal.REPLAN.value for o in Outcome}
    full[Outcome.CANCELLED] = Terminal.ABORTED.value
    full.update(transitions)
    return full


@dataclass
class _World:
    """The plan's view of the world before each step, so fallbacks are planned in context."""

    robot_at: str
    open_doors: set[str]


def compile_plan(actions: Sequence[GroundAction], task: TidyTask, names: NameMap, *,
                 retries: int = DEFAULT_RETRIES,
                 fallbacks: int = DEFAULT_FALLBACKS) -> StateMachine:
    """One ACTION state per plan step, plus recovery branches for pick, open and place."""
    steps = [Step(a.name, tuple(names.kb(x) for x in a.args)) for a in actions]
    state_names = [f"{i + 1}_{s.action}" for i, s in enumerate(steps)]
    machine = StateMachine(start=state_names[0] if steps else Terminal.DONE.value)
    # Spots the plan itself fills are no fallback: a later place would find them taken.
    targets = {s.args[2] for s in steps if s.action == "place"}
    world = _World(task.robot_location, {d.name for d in task.doors if d.open})

    for i, (step, name) in enumerate(zip(steps, state_names)):
        after = state_names[i + 1] if i + 1 < len(steps) else Terminal.DONE.value
        robot = step.args[0]
        if step.action == "pick":
            _, item, spot, loc = step.args
            perceive = f"{name}_reperceive"
            machine.add(State(name, step, StateKind.ACTION, _failure_default({
                Outcome.SUCCEEDED: after, Outcome.EXECUTION_FAILED: perceive}),
                max_visits=1 + retries))
            machine.add(State(perceive, Step("perceive", (robot, item, spot, loc)),
                              StateKind.RECOVERY,
                              _failure_default({Outcome.SUCCEEDED: name}),
                              purpose=f"grasp missed: re-perceive {item}, retry (max {retries})"))
        elif step.action == "open":
            _, door, loc = step.args
            regrasp = f"{name}_regrasp"
            machine.add(State(name, step, StateKind.ACTION, _failure_default({
                Outcome.SUCCEEDED: after, Outcome.EXECUTION_FAILED: regrasp}),
                max_visits=1 + retries))
            machine.add(State(regrasp, Step("regrasp-handle", (robot, door, loc)),
                              StateKind.RECOVERY,
                              _failure_default({Outcome.SUCCEEDED: name}),
                              purpose=f"door did not open: re-grasp handle, retry (max {retries})"))
            world.open_doors.add(door)
        elif step.action == "place":
            chain = _fallback_spots(task, step, world, targets, fallbacks)
            first = _add_fallback_chain(machine, name, step, chain, after)
            machine.add(State(name, step, StateKind.ACTION, _failure_default({
                Outcome.SUCCEEDED: after,
                **({Outcome.PRECONDITION_FAILED: first} if first else {})})))
        else:
            machine.add(State(name, step, StateKind.ACTION,
                              _failure_default({Outcome.SUCCEEDED: after})))
            if step.action == "move-to":
                world.robot_at = step.args[2]
            elif step.action == "close":
                world.open_doors.discard(step.args[1])
    return machine


def _fallback_spots(task: TidyTask, step: Step, world: _World, targets: set[str],
                    limit: int) -> list[tuple[str, str]]:
    """(spot, location) of the next candidates after the planned one that the robot can use
    without opening anything: free when planned, not a target of the plan, reachable now."""
    _, item_name, planned, _ = step.args
    item = next(i for i in task.items if i.name == item_name)
    ranked = [c.spot for c in item.ranked_candidates()]
    after = ranked[ranked.index(planned) + 1:] if planned in ranked else ranked
    chosen: list[tuple[str, str]] = []
    for spot_name in after:
        spot = task.spot(spot_name)
        door = task.door_of(spot_name)
        reachable = (door.name in world.open_doors) if door else spot.accessible
        if spot.occupied or spot_name in targets or not reachable:
            continue
        chosen.append((spot_name, spot.location))
        if len(chosen) == limit:
            break
    return chosen


def _add_fallback_chain(machine: StateMachine, name: str, step: Step,
                        chain: list[tuple[str, str]], after: str) -> str | None:
    """States that place at each fallback spot in turn; a fallback elsewhere drives there,
    places, and drives back so the rest of the plan still starts where it expects."""
    robot, item, planned, loc = step.args
    first: str | None = None
    entries: list[str] = []
    for k, (spot, spot_loc) in enumerate(chain, start=1):
        entries.append(f"{name}_fallback{k}" if spot_loc == loc else f"{name}_fallback{k}_go")
    for k, (spot, spot_loc) in enumerate(chain, start=1):
        next_fallback = entries[k] if k < len(entries) else Terminal.REPLAN.value
        place_name = f"{name}_fallback{k}"
        purpose = f"{planned} occupied: place {item} on next candidate {spot}"
        if spot_loc != loc:
            back = f"{name}_fallback{k}_back"
            machine.add(State(entries[k - 1], Step("move-to", (robot, loc, spot_loc)),
                              StateKind.RECOVERY, _failure_default({Outcome.SUCCEEDED: place_name}),
                              purpose=f"{planned} occupied: go to {spot_loc}"))
            machine.add(State(back, Step("move-to", (robot, spot_loc, loc)), StateKind.RECOVERY,
                              _failure_default({Outcome.SUCCEEDED: after}),
                              purpose=f"return to {loc} to resume the plan"))
            done = back
        else:
            done = after
        machine.add(State(place_name, Step("place", (robot, item, spot, spot_loc)),
                          StateKind.RECOVERY, _failure_default({
                              Outcome.SUCCEEDED: done,
                              Outcome.PRECONDITION_FAILED: next_fallback}),
                          purpose=purpose))
        first = first or entries[0]
    return first


# Running -----------------------------------------------------------------------------------

class Executor(Protocol):
    """One method per action (hyphens as underscores); each returns an Outcome."""

    def move_to(self, robot: str, origin: str, target: str) -> Outcome: ...
    def pick(self, robot: str, item: str, spot: str, location: str) -> Outcome: ...
    def place(self, robot: str, item: str, spot: str, location: str) -> Outcome: ...
    def open(self, robot: str, door: str, location: str) -> Outcome: ...
    def close(self, robot: str, door: str, location: str) -> Outcome: ...
    def perceive(self, robot: str, item: str, spot: str, location: str) -> Outcome: ...
    def regrasp_handle(self, robot: str, door: str, location: str) -> Outcome: ...


@dataclass(frozen=True)
class TraceEntry:
    state: str
    step: Step
    outcome: Outcome


@dataclass
class RunResult:
    terminal: Terminal
    trace: list[TraceEntry]
    reason: str = ""  # for REPLAN / ABORTED: the state and outcome that led there

    @property
    def succeeded(self) -> bool:
        return self.terminal is Terminal.DONE


def run(machine: StateMachine, executor: Executor, *, max_steps: int = 1000) -> RunResult:
    """Execute from the start state until a terminal; retry loops are bounded per state."""
    trace: list[TraceEntry] = []
    visits: dict[str, int] = {}
    current = machine.start
    terminals = {t.value: t for t in Terminal}
    while current not in terminals:
        if len(trace) >= max_steps:
            return RunResult(Terminal.ABORTED, trace, f"more than {max_steps} steps")
        state = machine.states[current]
        visits[current] = visits.get(current, 0) + 1
        if state.max_visits is not None and visits[current] > state.max_visits:
            return RunResult(Terminal.REPLAN, trace,
                             f"{current}: gave up after {state.max_visits} attempts")
        method = getattr(executor, state.step.action.replace("-", "_"))
        outcome = method(*state.step.args)
        if not isinstance(outcome, Outcome):
            raise TypeError(f"executor.{state.step.action} returned {outcome!r}, not an Outcome")
        trace.append(TraceEntry(current, state.step, outcome))
        current = state.transitions[outcome]
    terminal = terminals[current]
    reason = "" if terminal is Terminal.DONE else f"{trace[-1].state}: {trace[-1].outcome.value}"
    return RunResult(terminal, trace, reason)


# Rendering ---------------------------------------------------------------------------------

_TERMINAL_STYLE = {
    Terminal.DONE: "fillcolor=\"#c8e6c9\"",
    Terminal.REPLAN: "fillcolor=\"#fff3c4\"",
    Terminal.ABORTED: "fillcolor=\"#ffcdd2\"",
}


def _q(text: str) -> str:
    # Labels carry Graphviz's own "\\n" line breaks, so backslashes pass through.
    return '"' + text.replace('"', '\\"') + '"'


def _to_dot(machine: StateMachine, title: str) -> str:
    """Action states as boxes, recovery states as dashed orange boxes, outcomes on edges.

    Edges to the same target are merged into one with all outcome labels, and CANCELLED ->
    ABORTED (present on every state) is drawn once as a note, so the plan's spine stays
    readable."""
    lines = ["digraph tidy_plan {", f"  label={_q(title)}; labelloc=t; fontname=Helvetica;",
             "  rankdir=TB; nodesep=0.4; ranksep=0.45;",
             "  node [fontname=Helvetica, fontsize=11];", "  edge [fontname=Helvetica, fontsize=9];"]
    for state in machine.states.values():
        label = f"{state.name}\\n{state.step}"
        if state.kind is StateKind.ACTION:
            attrs = "shape=box, style=\"rounded,filled\", fillcolor=\"#e3f2fd\""
            if state.max_visits:
                label += f"\\n(max {state.max_visits} attempts)"
        else:
            attrs = "shape=box, style=\"dashed,filled\", color=\"#e65100\", fillcolor=\"#fff3e0\""
            if state.purpose:
                label += f"\\n[{state.purpose}]"
        lines.append(f"  {_q(state.name)} [label={_q(label)}, {attrs}];")
    for t in Terminal:
        lines.append(f"  {_q(t.value)} [shape=doublecircle, style=filled, "
                     f"{_TERMINAL_STYLE[t]}, fontsize=10];")
    lines.append(f"  start [shape=point, width=0.15]; start -> {_q(machine.start)};")
    for state in machine.states.values():
        grouped: dict[str, list[str]] = {}
        for outcome, target in state.transitions.items():
            if outcome is Outcome.CANCELLED:
                continue
            grouped.setdefault(target, []).append(outcome.value)
        for target, outcomes in grouped.items():
            style = ""
            if target == Terminal.REPLAN.value:
                style = ", color=\"#9e9e9e\", fontcolor=\"#757575\", style=dashed"
            elif "succeeded" not in outcomes:
                style = ", color=\"#e65100\", fontcolor=\"#e65100\""
            elif machine.states.get(target, None) is not None and \
                    machine.states[target].kind is StateKind.ACTION and \
                    state.kind is StateKind.RECOVERY:
                style = ", color=\"#e65100\""
            else:
                style = ", penwidth=1.6"
            failures = {o.value for o in Outcome} - {"succeeded", "cancelled"}
            label = "any failure" if failures <= set(outcomes) and target == Terminal.REPLAN.value \
                else "\\n".join(outcomes)
            lines.append(f"  {_q(state.name)} -> {_q(target)} [label={_q(label)}{style}];")
    lines.append("  note [shape=note, fontsize=9, label=\"cancelled (any state) -> ABORTED\"];")
    lines.append("}")
    return "\n".join(lines) + "\n"
