"""``tidykb plan``: the tidy task built from the KB, solved with Fast Downward, and its state machine."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from kb import bootstrap
from kb.errors import EXIT_FAILURE, EXIT_OK, UsageError
from tidykb.cli._common import note, store_from

HELP = "plan tidying the misplaced objects of the latest patrol (PDDL, plan, state machine)"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plan", help=HELP,
        description="Build the tidy task from the KB (misplaced objects of the latest patrol, their candidate "
                    "spots from resolution with costs floor(k / p), OPERABLE / ACCESSIBLE / OCCUPIED, doors), "
                    "solve it and write domain.pddl, problem.pddl, plan.txt (IPC) and statemachine.dot/.png. "
                    "Needs placement models in the KB. Exit 1 with the reason when there is no plan.")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--object", action="append", metavar="ID",
                       help="only this misplaced object (a sim id such as bottle_1, or <class>_<n>); repeatable")
    which.add_argument("--all-misplaced", action="store_true", help="every misplaced object (the default)")
    parser.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--truth", metavar="FILE", help="the simulator's truth.json, to name items by sim id")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from reasoner.demo import plan_tidy

    truth = None
    if args.truth:
        try:
            truth = json.loads(Path(args.truth).read_text())
        except (OSError, ValueError) as err:
            raise UsageError(f"--truth {args.truth}: {err}") from None
    with store_from(args) as store:
        bootstrap.ensure_ontology(store)
        result = plan_tidy(store, Path(args.out), objects=args.object, truth=truth)
    for line in result.built.skipped:
        note(args, f"skipped: {line}")
    plan = result.output.result
    if not plan.solved:
        print(f"no plan ({plan.status.value}): {plan.explanation or 'no single cause found'}", file=sys.stderr)
        return EXIT_FAILURE
    sys.stdout.write(plan.ipc_text())
    note(args, f"wrote {result.output.domain_file}, {result.output.problem_file}, {result.output.plan_file}, "
               f"{result.dot}" + (f", {result.png}" if result.png else f" (no PNG: {result.png_error})"))
    return EXIT_OK
