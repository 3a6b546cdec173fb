"""``tidykb demo``: simulate, ingest, learn, find the misplaced bottle, plan, execute in physics."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kb.errors import EXIT_FAILURE, EXIT_OK, UsageError

HELP = "the end-to-end tidy demo in the simulated home"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo", help=HELP,
        description="Simulate DAYS days (fast mode) with bottle_1 left on the coffee table (or the objects "
                    "--misplace names where it says) before the last patrol, ingest the logs into a store (DIR/store, or the one --store names before the verb), "
                    "export the semantic map, learn the "
                    "placements, find the misplaced objects, plan the tidy-up of those objects and execute it in "
                    "the MuJoCo home; prints the plan, the physically checked outcome, the pictures and the "
                    "time of each stage.")
    parser.add_argument("-o", "--out", default="tidykb-demo", metavar="DIR", help="output directory")
    parser.add_argument("--days", type=int, default=41, help="days to simulate (default 41)")
    parser.add_argument("--seed", type=int, default=0, help="simulation seed (default 0)")
    parser.add_argument("--no-execute", action="store_true", help="stop after planning")
    parser.add_argument("--grasp-failure-rate", type=float, default=0.0, metavar="R",
                        help="chance that a grasp is aimed at a mis-perceived position and misses (default 0)")
    parser.add_argument("--door-stuck-rate", type=float, default=0.0, metavar="R",
                        help="chance that a door is stuck (hinge friction) at an opening attempt (default 0)")
    parser.add_argument("--misplace", action="append", default=[], metavar="OBJECT=REGION",
                        help="leave OBJECT (a sim object id, e.g. cup_1) on REGION (e.g. sofa_seat) before the last "
                             "patrol and tidy it (repeatable: every object named is tidied in one plan; default "
                             "bottle_1=coffee_table_top)")
    parser.add_argument("--occupy", action="append", default=[], metavar="REGION",
                        help="fill REGION (e.g. fridge_shelf_1) before execution: the KB believes it free, the "
                             "robot finds it full and uses the next candidate (repeatable)")
    parser.set_defaults(func=run)


def _progress(quiet: bool):
    def show(stage: str, done: int, total: int) -> None:
        if quiet:
            return
        bar = "#" * (30 * done // total)
        print(f"\r{stage:9s} [{bar:30s}] {done}/{total}", end="" if done < total else "\n",
              file=sys.stderr, flush=True)
    return show


def run(args: argparse.Namespace) -> int:
    from kb.store import open_store
    from reasoner.demo import DEMO_MISPLACEMENT, run_demo
    from sim.household import NoRoom
    from tidykb.cli.sim import no_room, parse_misplacements

    out = Path(args.out)
    for name in ("grasp_failure_rate", "door_stuck_rate"):
        if not 0.0 <= getattr(args, name) <= 1.0:
            raise UsageError(f"--{name.replace('_', '-')} must be between 0 and 1")
    # An explicit --store is honoured (re-running into it is safe: each log's graph is replaced, the
    # placement graph relearned); without one the demo keeps its own store in DIR/store.
    misplace = parse_misplacements(args.misplace) or [DEMO_MISPLACEMENT]
    store = open_store(args.store) if args.store else None
    try:
        report = run_demo(out, days=args.days, seed=args.seed, execute_in_sim=not args.no_execute, store=store,
                          misplacements=misplace, objects=[obj for obj, _ in misplace],
                          progress=_progress(args.quiet), occupy=args.occupy,
                          grasp_failure_rate=args.grasp_failure_rate, door_stuck_rate=args.door_stuck_rate)
    except NoRoom as err:
        raise no_room(err) from None
    finally:
        if store is not None:
            store.close()
    for line in report.lines:
        print(line)
    print("misplaced on the latest patrol: " + (", ".join(report.misplaced) or "none"))
    run_ = report.plan
    plan = run_.output.result
    if not plan.solved:
        print(f"no plan ({plan.status.value}): {plan.explanation}")
        return EXIT_FAILURE
    print(f"plan ({plan.status.value}, {plan.engine}):")
    for a in plan.actions:
        print(f"  {a.ipc()}")
    code = EXIT_OK
    ex = report.execution
    if ex is not None:
        print(f"outcome: {'SUCCEEDED' if ex.succeeded else 'FAILED'} ({ex.terminal}{': ' + ex.reason if ex.reason else ''})")
        for what, ok in ex.checks.items():
            print(f"  physics check: {what}: {'yes' if ok else 'NO'}")
        print("state machine trace: " + ", ".join(ex.trace))
        if ex.injected:
            print(f"injected failures: {', '.join(ex.injected)}")
        for i, steps in enumerate(ex.replans, start=1):
            print(f"replan {i}: {', '.join(steps)}")
        if ex.action_log is not None:
            print(f"action log (MCAP): {ex.action_log}")
        code = EXIT_OK if ex.succeeded else EXIT_FAILURE
    print("pictures:")
    if report.placement_map is not None:
        print(f"  placement map: {report.placement_map}")
    print(f"  state machine: {run_.png or run_.dot}")
    if ex is not None:
        for k, p in ex.pictures.items():
            print(f"  render {k}: {p}")
    print(f"  plan files: {run_.output.domain_file.parent}")
    print("time per stage:")
    for name, s in report.stages:
        print(f"  {name:18s} {s:6.2f} s")
    print(f"  {'total':18s} {sum(s for _, s in report.stages):6.2f} s")
    return code
