"""``tidykb where``: where objects of a class are usually kept, from the learned placement map."""
from __future__ import annotations

import argparse
import json
import sys

from kb import bootstrap, derived
from kb.errors import EXIT_OK, TidyKBError
from tidykb.cli._common import store_from
from tidykb.cli.learn import parse_time

HELP = "candidate places of an object class, with probabilities and planner costs (needs `tidykb learn`)"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "where", help=HELP,
        description="The places (clusters of the latest placement model) of an object class, most probable "
                    "first: probability (share of its placements), cost floor(k / p), the region and furniture "
                    "holding the place, its mean and spread.")
    parser.add_argument("cls", metavar="CLASS", help="tidy:Bottle, Bottle, bottle, a COCO label ('wine glass') or a free-text name ('mug')")
    parser.add_argument("--at", type=parse_time, metavar="T",
                        help="the places in force at T (ISO date/time, UTC without a zone): the class's context "
                             "model then, where its placement depends on the time")
    parser.add_argument("--format", choices=("table", "json"), default="table")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from reasoner.placement.places import stored_places
    from reasoner.resolution import local_name
    from tidykb.cli.class_arg import class_arg

    with store_from(args) as store:
        bootstrap.ensure_ontology(store)
        derived.require_current(store)  # placements learned from another map: refused
        cls = class_arg(args, args.cls, store)
        model = stored_places(store, cls, at=args.at).get(cls)
        if model is None:
            raise TidyKBError(f"no placement model for {local_name(cls)}: run `tidykb learn` (or it was never seen)")
    if args.format == "json":
        json.dump({"class": cls, "model": model.model, "fitted_at": model.fitted_at, "samples": model.sample_count,
                   "covariance_type": model.covariance_type, "components": model.n_components,
                   "window": list(model.window), "context": model.context, "day_part": model.day_part,
                   "day_kind": model.day_kind, "places": [p.as_dict() for p in model.places]}, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return EXIT_OK

    print(f"{local_name(cls)}: {len(model.places)} places from {model.sample_count} detections "
          f"({model.window[0]} .. {model.window[1]}; {model.n_components} {model.covariance_type} components)"
          + (f"; at {args.at.isoformat()}: {_context_words(model)}" if args.at is not None else ""))
    print(f"{'p':>6} {'cost':>5}  {'region':<24} {'furniture':<16} {'mean x, y, z (m)':<20} spread (cm)")
    for p in model.places:
        x, y, z = p.mean
        sd = " ".join(f"{100 * v ** 0.5:.0f}" for v in p.covariance.diagonal())
        mean = f"{x:.2f}, {y:.2f}" + (f", {z:.2f}" if z is not None else "")
        print(f"{p.probability:6.3f} {p.cost if p.cost is not None else '-':>5}  {p.region_label or '-':<24} "
              f"{p.furniture_label or '-':<16} {mean:<20} {sd}")
    return EXIT_OK


def _context_words(model) -> str:
    from reasoner.placement.context import Context

    if model.context is None:
        return "the pooled model (no time context for this class then)"
    ctx = Context(model.day_part and model.day_part.rsplit("#", 1)[-1], model.day_kind and model.day_kind.rsplit("#", 1)[-1])
    return f"the {ctx.label()} model"
