"""Tidy tasks in the sim's own names, and a tidy run in MuJoCo physics from plan to checked result.

Names: spot = region id, location = furniture id (the robot starts at ``start``), door = sim door
id, item = object id. Move costs are base-approach distances (cm, at least 1).

``tidy_in_sim``: plan -> state machine -> execute (``run_with_replans``: anything the machine did not
foresee is replanned from the sim's state as it is then) -> ``physical_checks``. ``fill_region`` makes
a spot the KB believes free full in the home, for the occupied-spot fallback.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from reasoner.execution import checks
from reasoner.execution.action_log import ActionLog
from reasoner.execution.free_place import free_place_point, free_place_pose
from reasoner.execution.mujoco_executor import MujocoExecutor
from reasoner.execution.statemachine import (Outcome, RunResult, StateMachine, Terminal, TraceEntry,
                                             compile_plan, run)
from reasoner.planning.problem import Candidate, Door, Item, Spot, TidyTask
from reasoner.planning.solve import plan_task
from sim.env import HomeEnv

START = "start"
#: Replans after the first run before giving up.
MAX_REPLANS = 2
#: Failed picks of one item (over every run) after which it is left where it is.
PICK_ATTEMPTS = 3
#: The robot's tray as a spot, for a task replanned while the robot carries an item: picking an item
#: "from the tray" is done at once, wherever the robot is (the item is already there).
TRAY = "tray"  # = mujoco_executor.TRAY_SPOT


def _xy(env: HomeEnv, location: str) -> tuple[float, float]:
    if location == START:
        x, y, _ = env.base_pose()
        return x, y
    a = env.home.furniture_by_id(location).approach
    return a[0], a[1]


def region_of(env: HomeEnv, object_id: str) -> str | None:
    """The region the object's centre lies in now, or None (on the floor, say)."""
    position = env.object_positions()[env.object_index[object_id]]
    return next((r.id for f in env.home.furniture for r in f.regions if checks.in_region(r, position)), None)


def task_from_sim(env: HomeEnv, misplaced: Mapping[str, Sequence[tuple[str, float]]], *,
                  occupied: Sequence[str] = (), name: str = "sim", carrying: str | None = None,
                  close: Sequence[str] = ()) -> TidyTask:
    """A TidyTask for ``misplaced`` (object id -> [(region id, probability), ...]) as the sim is now.

    Each object's current spot is the region its centre lies in (``TRAY`` for the item the robot
    ``carrying``); spots behind a door are operable and accessible only while it is open;
    ``occupied`` marks spots believed taken; doors in ``close`` must end shut even if open now."""
    home = env.home
    regions = {r.id: r for f in home.furniture for r in f.regions}
    items, used = [], set()
    tray: list[Spot] = []
    for obj, cands in misplaced.items():
        if obj == carrying:
            here_id = TRAY
            tray = [Spot(TRAY, START, accessible=True, occupied=False)]
        else:
            found = region_of(env, obj)
            if found is None:
                raise RuntimeError(f"{obj} is in no region (at {env.object_pose(obj)[0].round(3)})")
            here_id = found
            used.add(here_id)
        items.append(Item(obj, here_id, tuple(Candidate.from_probability(s, p) for s, p in cands),
                          home.object(obj).kind.name))
        used |= {s for s, _ in cands}
    # A door to end shut that stands open is in the task even with nothing left to put behind it.
    used |= {r.id for d in home.doors if d.id in close and env.door_angle(d.id) > checks.DOOR_SHUT
             for r in home.furniture_by_id(d.furniture).regions}
    doors = {d.furniture: d for d in home.doors}
    spots, door_spots = [], {}
    for rid in sorted(used):
        f = regions[rid].furniture
        door = doors.get(f)
        is_open = door is not None and env.door_angle(door.id) > checks.DOOR_SHUT
        spots.append(Spot(rid, f, accessible=door is None or is_open, operable=door is not None,
                          occupied=rid in occupied))
        if door is not None:
            door_spots.setdefault(door.id, (f, is_open, []))[2].append(rid)
    spots += tray
    task_doors = tuple(Door(d, f, tuple(ss), open=o, close_after=d in close) for d, (f, o, ss) in door_spots.items())
    locations = [START] + sorted({regions[r].furniture for r in used})
    costs = {(a, b): max(1, round(100 * math.dist(_xy(env, a), _xy(env, b))))
             for a in locations for b in locations if a != b}
    return TidyTask(robot="robot", robot_location=START, items=tuple(items), spots=tuple(spots),
                    doors=task_doors, move_costs=costs, name=name)


@dataclass
class SimTidyResult:
    run: RunResult  # the last run (after any replans)
    plan: list[str]  # the first plan
    checks: dict[str, bool] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    log: list[dict] = field(default_factory=list)
    runs: list[RunResult] = field(default_factory=list)  # every run: the first, then one per replan
    plans: list[list[str]] = field(default_factory=list)
    injected: list[str] = field(default_factory=list)

    @property
    def succeeded(self) -> bool:
        return self.run.succeeded and bool(self.checks) and all(self.checks.values())

    @property
    def trace(self) -> list[TraceEntry]:
        return [e for r in self.runs for e in r.trace]


def _steps(planned) -> list[str]:
    return [f"{a.name}({', '.join(planned.names.kb(x) for x in a.args)})" for a in planned.result.actions]


def _candidates(task: TidyTask) -> dict[str, list[tuple[str, float]]]:
    return {i.name: [(c.spot, c.probability if c.probability is not None else 1.0 / max(c.cost, 1))
                     for c in i.candidates] for i in task.items}


def run_with_replans(env: HomeEnv, task: TidyTask, machine: StateMachine, executor: MujocoExecutor,
                     out_dir: Path, *, max_replans: int = MAX_REPLANS) -> tuple[list[RunResult], list[list[str]]]:
    """Run the machine; on REPLAN, build the task again from the sim as it is now (items not yet
    placed, spots found occupied, doors as they are, the item on the tray, the robot where it
    stands), plan and run that. One object that cannot be tidied does not stop the others:

    * the replans allowed are ``max_replans`` plus one per item of the task (each object of a
      multi-object task may need its own recovery) and one more per item given up on;
    * an item the robot failed to pick up ``PICK_ATTEMPTS`` times, or that was knocked where no region
      is, is left where it is; the first, when another object has been taken from its spot since its
      last miss, gets one more round of ``PICK_ATTEMPTS`` after everything else (from any stance again);
    * an item none of whose candidate spots is left (each found full, out of the arm's reach or behind
      a door that would not open) is left where it is, or, when it is on the tray, set back down where
      it was found (the physical checks report it as not tidied);
    * a door to end shut that still stands open when nothing more can be tidied is shut by a last plan
      (one that would not shut is not asked of the later plans; the physical checks report it).
    """
    runs, plans = [run(machine, executor)], []
    candidates = _candidates(task)
    found_on = {i.name: i.spot for i in task.items}
    occupied: set[str] = set()
    given_up: set[str] = set()
    retried: dict[str, int] = {}  # item -> from which step (over all runs) its second round of picks counts
    shut = [d.name for d in task.doors if not d.open or d.close_after]  # to be shut at the end
    # DONE too: the last plan may have tidied what crowded an item given up on (a second round below).
    while runs[-1].terminal in (Terminal.REPLAN, Terminal.DONE) and (
            len(runs) <= max_replans + len(candidates) + len(given_up) + len(retried)):
        for e in runs[-1].trace:
            # A spot found full, or that the arm could not set the item down in, is not planned again;
            # nor is one behind a door that would not open.
            if e.step.action == "place" and e.outcome in (Outcome.PRECONDITION_FAILED, Outcome.EXECUTION_FAILED):
                occupied.add(e.step.args[2])
            if e.step.action == "open" and e.outcome is not Outcome.SUCCEEDED:
                occupied.update(s for d in task.doors if d.name == e.step.args[1] for s in d.spots)
            if e.step.action == "close" and e.outcome is not Outcome.SUCCEEDED and e.step.args[1] in shut:
                shut.remove(e.step.args[1])  # it would not shut: not asked of every later plan again
        placed = {e.step.args[1] for r in runs for e in r.trace
                  if e.step.action == "place" and e.outcome is Outcome.SUCCEEDED}
        misses, last_miss, taken_from, steps = _picks(runs, since=retried)
        given_up |= {item for item, n in misses.items() if n >= PICK_ATTEMPTS and item != executor.carrying}
        given_up |= {item for item in candidates if item not in placed and item != executor.carrying
                     and region_of(env, item) is None}
        todo = {k: v for k, v in candidates.items() if k not in placed and k not in given_up}
        for item, cands in list(todo.items()):
            if all(spot in occupied for spot, _ in cands):  # no candidate spot left
                if item == executor.carrying and found_on.get(item) not in (None, TRAY, *occupied):
                    todo[item] = [(found_on[item], 1e-6)]  # back where it was found
                else:
                    given_up.add(item)
                    del todo[item]
        if not todo:
            # Last, a second round of picks for an item missed while other objects crowded it, once they
            # are gone: an orange behind a baseball glove, both left on the TV stand, is out of the hand's
            # way only after the glove is tidied.
            for item in sorted(given_up - retried.keys()):
                spot = found_on.get(item)
                if item in last_miss and region_of(env, item) == spot and any(
                        at > last_miss[item] for other, at in taken_from.get(spot, ()) if other != item):
                    retried[item] = steps
                    executor.forget_misses(item)
                    given_up.discard(item)
                    todo[item] = candidates[item]
        if not todo:
            break
        new = task_from_sim(env, todo, occupied=sorted(occupied), name=f"{task.name}_replan{len(runs)}",
                            carrying=executor.carrying, close=shut)
        planned = plan_task(new, out_dir / f"replan{len(runs)}")
        if not planned.result.solved:
            break
        plans.append(_steps(planned))
        runs.append(run(compile_plan(planned.result.actions, new, planned.names), executor))
    if runs[-1].terminal is not Terminal.DONE and any(env.door_angle(d) > checks.DOOR_SHUT for d in shut):
        last = task_from_sim(env, {}, name=f"{task.name}_shut_doors", close=shut)
        planned = plan_task(last, out_dir / "shut_doors")
        if planned.result.solved:
            plans.append(_steps(planned))
            closing = run(compile_plan(planned.result.actions, last, planned.names), executor)
            # The task still ended as the last tidy run did: the doors are shut, not the items tidied.
            runs.append(RunResult(runs[-1].terminal, closing.trace, runs[-1].reason))
    return runs, plans


def _picks(runs: Sequence[RunResult], since: dict[str, int]
           ) -> tuple[dict[str, int], dict[str, int], dict[str, list[tuple[str, int]]], int]:
    """Over the steps of all runs, numbered in order: per item, its failed picks (those from step
    ``since[item]`` on, when it is in its second round) and the step of the last one; per spot, the
    items picked up from it and when; and the number of steps (where the next run's start)."""
    misses: dict[str, int] = {}
    last_miss: dict[str, int] = {}
    taken_from: dict[str, list[tuple[str, int]]] = {}
    at = 0
    for r in runs:
        for e in r.trace:
            if e.step.action == "pick":
                item, spot = e.step.args[1], e.step.args[2]
                if e.outcome is Outcome.SUCCEEDED:
                    taken_from.setdefault(spot, []).append((item, at))
                elif at >= since.get(item, 0):
                    misses[item] = misses.get(item, 0) + 1
                    last_miss[item] = at
            at += 1
    return misses, last_miss, taken_from, at


def physical_checks(env: HomeEnv, task: TidyTask, runs: Sequence[RunResult]) -> dict[str, bool]:
    """What the physics state says, with the world settled: each item at rest in the region it was
    last placed in (or not placed at all, or put back where it was found: a failed check), each door
    that was shut, or was to end shut, shut."""
    env.settle(0.5)
    placed: dict[str, str] = {}
    for r in runs:
        for e in r.trace:
            if e.step.action == "place" and e.outcome is Outcome.SUCCEEDED:
                placed[e.step.args[1]] = e.step.args[2]
    out: dict[str, bool] = {}
    for item in task.items:
        region = placed.get(item.name)
        if region is not None and region == item.spot:  # set back where it was found: no place left for it
            out[f"{item.name} put back on {region}: no candidate place had room or was in reach"] = False
            continue
        out[f"{item.name} at rest in {region or 'its goal'}"] = bool(
            region and checks.resting_in(env, item.name, env.home.region(region)))
    for door in task.doors:
        if not door.open or door.close_after:
            out[f"{door.name} shut"] = checks.door_shut(env, door.name)
    return out


def tidy_in_sim(env: HomeEnv, task: TidyTask, out_dir: Path, *, max_replans: int = MAX_REPLANS,
                **executor_options) -> SimTidyResult:
    """Plan, compile, execute under physics (replanning from the sim's state when the machine says
    so), then check each item and door in the physics state."""
    out_dir.mkdir(parents=True, exist_ok=True)
    planned = plan_task(task, out_dir)
    if not planned.result.solved:
        raise RuntimeError(f"no plan: {planned.result.explanation or planned.result.status}")
    machine = compile_plan(planned.result.actions, task, planned.names)
    files = {"dot": machine.write_dot(out_dir / "statemachine.dot")}
    try:
        files["png"] = machine.render_png(out_dir / "statemachine.png")
    except RuntimeError:
        pass  # no Graphviz binary: the .dot is still there
    _render(env, out_dir / "before.png", files, "before")
    with ActionLog(out_dir / "actions.mcap") as log:
        executor = MujocoExecutor(env, log=log, **executor_options)
        runs, plans = run_with_replans(env, task, machine, executor, out_dir, max_replans=max_replans)
    files["mcap"] = out_dir / "actions.mcap"
    done = physical_checks(env, task, runs)
    _render(env, out_dir / "after.png", files, "after")
    return SimTidyResult(runs[-1], _steps(planned), done, files, list(log.records), runs, [_steps(planned)] + plans,
                         list(executor.injected))


#: What ``fill_region`` stands in a region to leave no room (bulky things first).
FILLERS = ("cake_1", "bowl_1", "bowl_2", "bowl_3", "laptop_1", "book_1", "book_2", "clock_1", "teddy_bear_1")


def fill_region(env: HomeEnv, region_id: str, item: str, *, keep: Sequence[str] = ()) -> list[str]:
    """Stand objects still parked outside the home (``FILLERS`` first, then the bulkiest; none of
    ``keep``) in a region until ``item`` no longer fits there:
    a spot that the KB believes free but that the robot finds occupied. Returns the objects placed."""
    region = env.home.region(region_id)
    placed: list[str] = []
    W = env.home.room_size[0]
    parked = {o.id for o, p in zip(env.home.objects, env.object_positions()) if p[0] > W}
    by_size = sorted(parked - set(FILLERS), key=lambda o: -env.home.object(o).kind.footprint_radius)
    for obj in (o for o in (*FILLERS, *by_size) if o in parked and o not in keep and o != item):
        if free_place_point(env, region_id, item) is None:
            break
        # Where the robot itself would set it down (its footprint clear of the others), and no taller
        # than the region.
        pose = free_place_pose(env, region_id, obj)
        if pose is not None and env.home.object(obj).kind.size[2] < 2 * region.half_extents[2] - 0.01:
            env.place({obj: ((pose.x, pose.y, pose.z + 0.002), pose.yaw)})
            env.forward()
            placed.append(obj)
    env.forward()
    env.settle(0.5)
    return placed


def _render(env: HomeEnv, path: Path, files: dict[str, Path], key: str) -> None:
    try:
        from PIL import Image

        from sim.mjcf import GROUP_NEAR_WALLS

        Image.fromarray(env.render("overview", hide_robot=False, size=(720, 960), segmentation=False,
                                   hidden_groups=(GROUP_NEAR_WALLS,)).rgb).save(path)
        files[key] = path
    except Exception:  # no GL context on this machine: the run itself does not need pictures
        pass
