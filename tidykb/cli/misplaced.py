"""``tidykb misplaced``: the objects a patrol saw where their class is not usually kept."""
from __future__ import annotations

import argparse
import json
import sys

from kb import bootstrap, derived
from kb.errors import EXIT_OK, TidyKBError, UsageError
from tidykb.cli._common import note, store_from
from tidykb.cli.learn import parse_time

HELP = "list the objects of a patrol that are out of place (needs `tidykb learn`)"


def register(subparsers: argparse._SubParsersAction) -> None:
    from reasoner.placement.misplaced import MIN_CONFIDENCE, MISPLACED_BELOW

    parser = subparsers.add_parser(
        "misplaced", help=HELP,
        description="Objects of portable classes seen on a patrol whose placement probability under the "
                    "stored model of their class (the mixture mass at densities lower than theirs) is below "
                    "the threshold, least probable first, with class, position, probability and the region they "
                    "are in. Left out: objects whose best detection is below --min-confidence, spots seen more "
                    "confidently as another class, regions holding one of the class's places or where memory saw "
                    "it on 3+ days, and single sightings at a spot usual for a look-alike class (learned from "
                    "memory: two classes reported at one spot on one patrol).")
    parser.add_argument("--patrol", default="latest", metavar="latest|ID",
                        help="the patrol: latest (default), its id (e.g. 2026-02-14/4) or episode IRI")
    parser.add_argument("--threshold", type=float, default=MISPLACED_BELOW, metavar="P",
                        help=f"misplaced below this probability (default {MISPLACED_BELOW})")
    parser.add_argument("--min-confidence", type=float, default=MIN_CONFIDENCE, metavar="C",
                        help=f"an object needs one detection at least this confident (default {MIN_CONFIDENCE})")
    parser.add_argument("--geometric", action="store_true",
                        help="probability only: no region rules (regions where the class is kept or was often "
                             "seen) and no look-alike rule (a spot usual for a class this one is confused with)")
    parser.add_argument("--at", type=parse_time, metavar="T",
                        help="judge by the placement in force at T (ISO date/time; default the patrol's own time)")
    parser.add_argument("--context-free", action="store_true",
                        help="judge by each class's pooled model, whatever the time")
    parser.add_argument("--format", choices=("table", "json"), default="table")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from reasoner.placement.misplaced import MisplacedContext, misplaced
    from reasoner.resolution import local_name

    if not 0.0 <= args.threshold <= 1.0:
        raise UsageError(f"--threshold must be in [0, 1], not {args.threshold}")
    with store_from(args) as store:
        bootstrap.ensure_ontology(store)
        derived.require_current(store)  # placements learned from another map: refused
        context = MisplacedContext.load(store)
        if not context.models:
            raise TidyKBError("no placement models in the store: run `tidykb learn` first")
        found = misplaced(store, below=args.threshold, patrol=args.patrol, min_confidence=args.min_confidence,
                          by_region=not args.geometric, lookalikes=not args.geometric, context=context,
                          at=args.at, contexts=not args.context_free)
    if args.format == "json":
        json.dump([m.as_dict() for m in found], sys.stdout, indent=1)
        sys.stdout.write("\n")
        return EXIT_OK
    if not found:
        note(args, f"nothing out of place on patrol {args.patrol} (threshold {args.threshold})")
        return EXIT_OK
    print(f"{'class':<14} {'x':>6} {'y':>6} {'z':>6} {'p':>7}  region")
    for m in found:
        x, y, z = m.position
        print(f"{local_name(m.cls):<14} {x:6.2f} {y:6.2f} {z:6.2f} {m.probability:7.4f}  {m.region_label or '-'}")
    return EXIT_OK
