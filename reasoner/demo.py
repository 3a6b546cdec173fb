"""The end-to-end tidy demo, and the plan stage `tidykb plan` shares with it.

simulate (sim.record, fast mode, bottle_1 on the coffee table before the last patrol) -> ingest every
log -> export the semantic map -> learn placements -> find the latest patrol's misplaced objects ->
build the task from the KB (task_builder) and plan (Fast Downward) -> state machine -> execute in the
MuJoCo home -> check the outcome in the physics state. Each stage is timed.
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from kb.errors import InputError
from kb.store import Store

DEMO_MISPLACEMENT = ("bottle_1", "coffee_table_top")


@dataclass
class PlanRun:
    built: object  # task_builder.BuiltTask
    output: object  # solve.PlanOutput
    machine: object | None = None  # statemachine.StateMachine
    dot: Path | None = None
    png: Path | None = None
    png_error: str = ""

    @property
    def solved(self) -> bool:
        return self.output.result.solved  # type: ignore[attr-defined]


def plan_tidy(store: Store, out_dir: Path, *, objects: Sequence[str] | None = None, truth: dict | None = None,
              name: str = "tidy") -> PlanRun:
    """Build the task from the KB, write domain.pddl, problem.pddl, plan.txt and (when solved) the state
    machine as statemachine.dot and .png in ``out_dir``."""
    from reasoner.execution.statemachine import compile_plan
    from reasoner.planning.solve import plan_task
    from reasoner.planning.task_builder import build_task

    built = build_task(store, objects=objects, truth=truth, name=name)
    if not built.task.items:
        raise InputError("nothing to tidy: no misplaced object on the latest patrol"
                         + (f" ({'; '.join(built.skipped)})" if built.skipped else ""))
    out_dir.mkdir(parents=True, exist_ok=True)
    output = plan_task(built.task, out_dir)
    run = PlanRun(built, output)
    if output.result.solved:
        machine = compile_plan(output.result.actions, built.task, output.names)
        run.machine = machine
        run.dot = machine.write_dot(out_dir / "statemachine.dot", title=f"tidy plan: {name}")
        try:
            run.png = machine.render_png(out_dir / "statemachine.png", title=f"tidy plan: {name}")
        except Exception as err:  # Graphviz missing: the DOT is still there
            run.png_error = str(err)
    return run


@dataclass
class Execution:
    succeeded: bool
    terminal: str
    reason: str
    trace: list[str]
    checks: dict[str, bool]
    pictures: dict[str, Path] = field(default_factory=dict)
    note: str = ""
    action_log: Path | None = None  # the robot's own actions and outcomes, ROS 2 MCAP
    injected: list[str] = field(default_factory=list)  # failures injected (and recovered from or not)
    replans: list[list[str]] = field(default_factory=list)  # the plan steps of each replan


def _scene_from_truth(env, truth: dict, task) -> None:
    """The items to tidy where the sim's truth has them at the last patrol, with whatever else stands in
    the regions of the task, where they pick from and where they go (the rest of the home stays parked:
    it plays no part in the checks)."""
    objects = truth["patrols"][-1]["objects"]
    regions = {s.name for s in task.spots}
    items = {i.name for i in task.items}
    env.place({oid: (o["position"], o.get("yaw", 0.0)) for oid, o in objects.items()
               if oid in items or o.get("region") in regions})
    env.settle(0.5)


def execute(run: PlanRun, truth: dict, out_dir: Path, *, occupy: Sequence[str] = (),
            **executor_options) -> Execution:
    """Run the state machine in the MuJoCo home set up as at the last patrol, then check physically:
    each item at rest in the region it was placed in, every door that was closed shut. The robot's
    actions go to ``out_dir/actions.mcap`` (``Execution.action_log``). ``occupy``: regions filled
    before execution (the KB believes them free; the robot finds them full and falls back).
    ``executor_options`` go to ``MujocoExecutor`` (failure injection: ``grasp_failure_rate``,
    ``door_stuck_rate``, ``seed``, ``forced``)."""
    from reasoner.execution import mujoco_executor as mx
    from reasoner.execution.action_log import ActionLog
    from reasoner.execution.sim_task import fill_region, physical_checks, run_with_replans
    from sim.env import HomeEnv

    task = run.built.task  # type: ignore[attr-defined]
    env = HomeEnv()
    pictures: dict[str, Path] = {}
    try:
        _scene_from_truth(env, truth, task)
        items = [i.name for i in task.items]
        for region in occupy:
            fill_region(env, region, items[0], keep=items)
        _render(env, out_dir / "before.png", pictures, "before")
        log_path = out_dir / "actions.mcap"
        with ActionLog(log_path) as log:
            # The grasp follows the item's class geometry in the KB, not the simulator's own.
            executor_options.setdefault("geometry", run.built.geometry)  # type: ignore[attr-defined]
            executor = mx.MujocoExecutor(env, log=log, **executor_options)
            runs, replans = run_with_replans(env, task, run.machine, executor, out_dir)  # type: ignore[arg-type]
        verdict = physical_checks(env, task, runs)  # settles the world first
        _render(env, out_dir / "after.png", pictures, "after")
        result = runs[-1]
        trace = [f"{t.state}: {t.outcome.value}" for r in runs for t in r.trace]
        ok = result.succeeded and all(verdict.values())
        note = f"{len(replans)} replan(s)" if replans else ""
        return Execution(ok, result.terminal.value, result.reason, trace, verdict, pictures, note=note,
                         action_log=log_path, injected=list(executor.injected), replans=replans)
    finally:
        env.close()


def _render(env, path: Path, pictures: dict[str, Path], key: str) -> None:
    """A picture of the home from the scene's overview camera, if rendering works here (needs GL)."""
    try:
        import imageio.v3 as iio  # noqa: F401
    except ImportError:
        iio = None
    try:
        from sim.mjcf import GROUP_NEAR_WALLS

        # The whole home from the overview camera, the two walls nearest it left out (as in the snapshot).
        image = env.render("overview", hide_robot=False, size=(720, 960), segmentation=False,
                           hidden_groups=(GROUP_NEAR_WALLS,))
        rgb = getattr(image, "rgb", image)
        path.parent.mkdir(parents=True, exist_ok=True)
        if iio is not None:
            iio.imwrite(path, rgb)
        else:
            from PIL import Image
            Image.fromarray(rgb).save(path)
        pictures[key] = path
    except Exception:  # no GL context on this machine: no pictures, the outcome is still checked
        pass


@dataclass
class DemoReport:
    stages: list[tuple[str, float]] = field(default_factory=list)
    lines: list[str] = field(default_factory=list)
    plan: PlanRun | None = None
    execution: Execution | None = None
    misplaced: list[str] = field(default_factory=list)
    placement_map: Path | None = None  # the first misplaced object's class, on the floor plan

    def time(self, name: str, start: float) -> None:
        self.stages.append((name, time.perf_counter() - start))


def run_demo(out_dir: Path, *, days: int = 41, seed: int = 0, store: Store | None = None,
             patrols_per_day: int | None = None, objects: Sequence[str] | None = ("bottle_1",),
             execute_in_sim: bool = True, progress: Callable[[str, int, int], None] | None = None,
             misplacements: Sequence[tuple[str, str]] = (DEMO_MISPLACEMENT,), occupy: Sequence[str] = (),
             **executor_options) -> DemoReport:
    """The whole demo into ``out_dir`` (logs/, store/ unless ``store`` is given, plan/). ``occupy`` and
    ``executor_options`` (failure injection) go to ``execute``."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest
    from kb.store import open_store
    from reasoner.placement.facts import learn_placements
    from reasoner.placement.misplaced import misplaced
    from reasoner.semantic.map import export_semantic_map
    from reasoner.planning.task_builder import name_items
    from sim.record import record_days

    report = DemoReport()
    out_dir.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    summary = record_days(out_dir / "logs", days=days, seed=seed, mode="fast",
                          final_misplacements=list(misplacements), patrols_per_day=patrols_per_day,
                          progress=(lambda d, n: progress("simulate", d, n)) if progress else None)
    report.time("simulate", t)
    truth = json.loads(Path(summary.truth).read_text())

    t = time.perf_counter()
    if store is None:
        store = open_store(str(out_dir / "store"))
    ensure_ontology(store)
    for i, path in enumerate(summary.files):
        ingest(store, path)
        if progress:
            progress("ingest", i + 1, len(summary.files))
    report.time("ingest", t)

    t = time.perf_counter()
    export_semantic_map(store)
    report.time("semantic map", t)

    t = time.perf_counter()
    fit = learn_placements(store, seed=seed)
    report.time("learn placements", t)
    report.lines.append(f"placement models: {fit.classes} classes, {fit.clusters} clusters")

    t = time.perf_counter()
    found = misplaced(store)
    names = name_items(found, truth)
    report.misplaced = [f"{n} ({m.cls.rsplit('#', 1)[-1]}, p = {m.probability:.3f})" for n, m in zip(names, found)]
    report.time("find misplaced", t)
    if found:
        report.placement_map = _placement_map(store, found[0].cls, out_dir / "plan" / "placement_map.png", report)

    wanted = None if objects is None else [o for o in objects if o in names]
    if objects is not None and len(wanted) < len(objects):  # type: ignore[arg-type]
        report.lines.append("not flagged as misplaced, so not tidied: "
                            + ", ".join(o for o in objects if o not in names))
        wanted = wanted or list(objects)  # none flagged: plan_tidy says so
    t = time.perf_counter()
    report.plan = plan_tidy(store, out_dir / "plan", objects=wanted, truth=truth, name="demo")
    report.time("resolve + plan", t)
    report.lines += [f"not tidied: {why}" for why in report.plan.built.skipped]  # type: ignore[attr-defined]
    if not report.plan.solved:
        return report

    if execute_in_sim:
        executor_options.setdefault("seed", seed)
        t = time.perf_counter()
        try:
            report.execution = execute(report.plan, truth, out_dir / "plan", occupy=occupy, **executor_options)
        except (ImportError, AttributeError) as err:
            report.lines.append(f"execution skipped: the physics executor is not available ({err})")
        report.time("execute (physics)", t)
        _ingest_action_log(store, report)
    return report


def _placement_map(store: Store, cls: str, path: Path, report: DemoReport) -> Path | None:
    """The learned placement map of a class (reasoner.placement.plot, issue #5), if it can be drawn here."""
    try:
        from reasoner.placement.plot import plot_class

        path.parent.mkdir(parents=True, exist_ok=True)
        return plot_class(store, cls, path)
    except Exception as err:  # plotting is a picture for people, never a reason to stop the demo
        report.lines.append(f"placement map not drawn: {type(err).__name__}: {err}")
        return None


def _ingest_action_log(store: Store, report: DemoReport) -> None:
    """Write the robot's own actions back into episodic memory, when kb.ingest can read action logs
    (issue #4 owns that reader; until it exists the log stays beside the plan, and is reported)."""
    ex = report.execution
    if ex is None or ex.action_log is None:
        return
    import kb.ingest as kb_ingest

    reader = getattr(kb_ingest, "ingest_action_log", None)
    if reader is None:
        report.lines.append(f"action log: {ex.action_log} (not ingested: kb.ingest has no ingest_action_log yet)")
        return
    ingested = reader(store, ex.action_log)
    graph = getattr(ingested, "graph", None)
    report.lines.append(f"action log: {ex.action_log} (ingested into episodic memory{f', graph {graph}' if graph else ''})")


__all__ = ["plan_tidy", "PlanRun", "execute", "Execution", "run_demo", "DemoReport", "DEMO_MISPLACEMENT"]
