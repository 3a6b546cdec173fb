"""Tidy tasks in the sim's own names, and a tidy run in MuJoCo physics from plan to checked result.

Names: spot = region id, location = furniture id (the robot starts at ``start``), door = sim door
id, item = object id. Move costs are base-approach distances (cm, at least 1).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from reasoner.execution import checks
from reasoner.execution.action_log import ActionLog
from reasoner.execution.mujoco_executor import MujocoExecutor
from reasoner.execution.statemachine import RunResult, compile_plan, run
from reasoner.planning.problem import Candidate, Door, Item, Spot, TidyTask
from reasoner.planning.solve import plan_task
from sim.env import HomeEnv

START = "start"


def _xy(env: HomeEnv, location: str) -> tuple[float, float]:
    if location == START:
        x, y, _ = env.base_pose()
        return x, y
    a = env.home.furniture_by_id(location).approach
    return a[0], a[1]


def task_from_sim(env: HomeEnv, misplaced: Mapping[str, Sequence[tuple[str, float]]], *,
                  occupied: Sequence[str] = (), name: str = "sim") -> TidyTask:
    """A TidyTask for ``misplaced`` (object id -> [(region id, probability), ...]) as the sim is now.

    Each object's current spot is the region its centre lies in; spots behind a door are
    operable and accessible only while it is open; ``occupied`` marks spots believed taken."""
    home = env.home
    regions = {r.id: r for f in home.furniture for r in f.regions}
    positions = dict(zip((o.id for o in home.objects), env.object_positions()))
    items, used = [], set()
    for obj, cands in misplaced.items():
        here = next(r for r in regions.values() if checks.in_region(r, positions[obj]))
        items.append(Item(obj, here.id, tuple(Candidate.from_probability(s, p) for s, p in cands),
                          home.object(obj).kind.name))
        used |= {here.id} | {s for s, _ in cands}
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
    task_doors = tuple(Door(d, f, tuple(ss), open=o) for d, (f, o, ss) in door_spots.items())
    locations = [START] + sorted({regions[r].furniture for r in used})
    costs = {(a, b): max(1, round(100 * math.dist(_xy(env, a), _xy(env, b))))
             for a in locations for b in locations if a != b}
    return TidyTask(robot="robot", robot_location=START, items=tuple(items), spots=tuple(spots),
                    doors=task_doors, move_costs=costs, name=name)


@dataclass
class SimTidyResult:
    run: RunResult
    plan: list[str]
    checks: dict[str, bool] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    log: list[dict] = field(default_factory=list)

    @property
    def succeeded(self) -> bool:
        return self.run.succeeded and all(self.checks.values())


def tidy_in_sim(env: HomeEnv, task: TidyTask, out_dir: Path, **executor_options) -> SimTidyResult:
    """Plan, compile, execute under physics, then check each item and door in the physics state."""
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
        result = run(machine, MujocoExecutor(env, log=log, **executor_options))
    files["mcap"] = out_dir / "actions.mcap"
    _render(env, out_dir / "after.png", files, "after")
    env.settle(0.5)
    done: dict[str, bool] = {}
    regions = {r.id: r for f in env.home.furniture for r in f.regions}
    for entry in result.trace:
        if entry.step.action == "place" and entry.outcome.value == "succeeded":
            item, spot = entry.step.args[1], entry.step.args[2]
            done[f"{item} at rest in {spot}"] = checks.resting_in(env, item, regions[spot])
    for door in task.doors:
        done[f"{door.name} shut"] = checks.door_shut(env, door.name)
    plan = [f"{a.name}({', '.join(planned.names.kb(x) for x in a.args)})" for a in planned.result.actions]
    return SimTidyResult(result, plan, done, files, list(log.records))


def _render(env: HomeEnv, path: Path, files: dict[str, Path], key: str) -> None:
    try:
        from PIL import Image

        Image.fromarray(env.render(hide_robot=False, segmentation=False).rgb).save(path)
        files[key] = path
    except Exception:  # no GL context on this machine: the run itself does not need pictures
        pass
