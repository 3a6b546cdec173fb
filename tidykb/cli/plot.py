"""``tidykb plot``: pictures of what the KB knows (``plot placement``: the placement map on the floor plan)."""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from kb import bootstrap, derived
from kb.errors import EXIT_OK, TidyKBError, UsageError
from tidykb.cli._common import open_output, store_from
from tidykb.cli.learn import parse_time

HELP = "draw the KB's knowledge as pictures (placement maps)"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("plot", help=HELP, description=HELP + ".")
    verbs = parser.add_subparsers(dest="plot_verb", metavar="WHAT", required=True)
    placement = verbs.add_parser(
        "placement", help="a class's placement density on the floor plan, with furniture and cluster means",
        description="Draw the learned placement map of a class (the mixture density projected on the floor, "
                    "the semantic map's furniture outlines, the cluster means with their probabilities) as a "
                    "PNG. With --all: every class, one file each into -o DIR, or one grid if -o ends in .png.")
    placement.add_argument("cls", metavar="CLASS", nargs="?", help="tidy:Bottle, Bottle, bottle, 'wine glass' or a free-text name ('mug')")
    placement.add_argument("--all", action="store_true", help="every class with a model")
    placement.add_argument("-o", "--output", required=True, metavar="FILE.png|DIR|-",
                           help="where to write (- : one class's PNG on stdout)")
    placement.add_argument("--dpi", type=int, default=150)
    placement.add_argument("--at", type=parse_time, metavar="T",
                           help="the placement in force at T (ISO date/time, UTC without a zone): a class's "
                                "context model then, where its placement depends on the time")
    placement.set_defaults(func=run_placement)


def run_placement(args: argparse.Namespace) -> int:
    from reasoner.placement import plot
    from reasoner.placement.places import stored_places
    from reasoner.resolution import local_name
    from tidykb.cli.class_arg import class_arg

    if bool(args.cls) == bool(args.all):
        raise UsageError("give a CLASS or --all")
    if args.all and args.output == "-":
        raise UsageError("--all writes several pictures: -o DIR or -o FILE.png, not -")
    out = Path(args.output)
    with store_from(args) as store:
        bootstrap.ensure_ontology(store)
        derived.require_current(store)  # placements learned from another map: refused
        if not args.all:
            if args.output == "-":
                return _plot_to_stdout(store, class_arg(args, args.cls, store), args)
            if out.suffix.lower() != ".png":
                raise UsageError(f"{args.output}: the picture is a PNG; name it FILE.png")
            if not out.parent.exists():
                raise UsageError(f"{args.output}: directory {out.parent} does not exist")
            cls = class_arg(args, args.cls, store)
            try:
                plot.plot_class(store, cls, out, dpi=args.dpi, at=args.at)
            except LookupError:
                raise _no_model(local_name(cls)) from None
            print(out)
            return EXIT_OK
        models = stored_places(store)
        if not models:
            raise TidyKBError("no placement models in the store: run `tidykb learn` first")
        if out.suffix.lower() == ".png":
            if not out.parent.exists():
                raise UsageError(f"{args.output}: directory {out.parent} does not exist")
            plot.plot_grid(store, out)
            print(out)
            return EXIT_OK
        out.mkdir(parents=True, exist_ok=True)
        for cls in sorted(models, key=local_name):
            print(plot.plot_class(store, cls, out / f"placement_{local_name(cls)}.png", dpi=args.dpi, at=args.at))
    return EXIT_OK


def _no_model(name: str) -> TidyKBError:
    return TidyKBError(f"no placement model for {name}: run `tidykb learn` first")


def _plot_to_stdout(store, cls: str, args: argparse.Namespace) -> int:
    """``-o -``: render into a private temporary file (matplotlib picks the format by name), then stdout."""
    from reasoner.placement import plot
    from reasoner.resolution import local_name

    with tempfile.TemporaryDirectory(prefix="tidykb-plot-") as tmp:
        try:
            png = plot.plot_class(store, cls, Path(tmp) / "placement.png", dpi=args.dpi, at=args.at)
        except LookupError:
            raise _no_model(local_name(cls)) from None
        with open_output("-") as out:
            out.write(png.read_bytes())
    return EXIT_OK
