"""``tidykb explain CLASS``: where objects of a class belong in this home, and why (reasoner.resolution)."""
from __future__ import annotations

import argparse
import json
import re
import sys

from kb import bootstrap, derived, graphs
from kb.errors import UsageError
from kb.store import open_store
from reasoner import home_rules, resolution
from tidykb.cli._common import note, store_from
from tidykb.cli.learn import parse_time
from tidykb.cli.class_arg import class_arg
from tidykb.cli.query import shorten

# IRIs inside the explanation's sentences, shown as prefixed names like the other tables (JSON keeps them whole).
_IRI = re.compile(r"https?://[^\s,;()<>\"]+")
HELP = "where objects of a class belong here, with the facts and the rule behind it"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "explain", help=HELP,
        description="Resolve a class of object to its candidate places: the learned placement clusters of this "
                    "home (or of its ontology siblings when it has none) against the commonsense prior, "
                    "posterior = alpha * prior + local samples. Prints the winner, the rule that won, the "
                    "facts behind it and every candidate with its probability and planning cost floor(k / p).")
    parser.add_argument("cls", metavar="CLASS",
                        help="tidy:Bottle, Bottle, bottle, a COCO label ('wine glass') or a free-text name ('mug')")
    parser.add_argument("--format", choices=("table", "json"), default="table", help="output format (default table)")
    parser.add_argument("--alpha", type=float, default=resolution.DEFAULT_ALPHA,
                        help=f"the commonsense prior's worth in samples (default {resolution.DEFAULT_ALPHA:g})")
    parser.add_argument("-k", type=int, default=resolution.DEFAULT_K,
                        help=f"cost scale: cost = floor(k / p) (default {resolution.DEFAULT_K})")
    parser.add_argument("--max", type=int, default=None, dest="max_candidates", metavar="N",
                        help="list at most N candidates (default all)")
    parser.add_argument("--no-borrow", action="store_true", help="do not borrow evidence from related classes")
    parser.add_argument("--at", type=parse_time, metavar="T",
                        help="the class's placement at T (ISO date/time, UTC without a zone): says which time "
                             "context's model decided and why")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.max_candidates is not None and args.max_candidates < 1:
        raise UsageError("--max must be at least 1")
    with store_from(args) as store:
        # The priors ship with tidykb like the ontology: put them in where missing (a no-op when current),
        # but only for a class that exists: an unknown one fails first, with nothing written.
        if store.count(graphs.ONTOLOGY) == 0:
            packaged = open_store("memory:")
            bootstrap.ensure_ontology(packaged)
            class_arg(argparse.Namespace(**{**vars(args), "quiet": True}), args.cls, packaged)
        bootstrap.ensure_ontology(store)
        derived.require_current(store)  # placements learned from another map: refused
        cls = class_arg(args, args.cls, store)
        if bootstrap.ensure_commonsense(store):
            note(args, "tidykb: loaded the packaged commonsense priors into the store")
        if home_rules.ensure_rules(store):  # the rules that place classes this home never placed
            note(args, "tidykb: induced this home's placement rules from its placement models")
        result = resolution.resolve(store, cls, k=args.k, alpha=args.alpha,
                                    max_candidates=args.max_candidates, borrow=not args.no_borrow, at=args.at)
    if args.format == "json":
        json.dump(result.as_dict(), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(render_table(result))
    return 0


def render_table(result: resolution.Resolution) -> str:
    lines = [_IRI.sub(_short, line) for line in result.explanation]
    if result.candidates:
        header = ("#", "place", "p", "cost", "source", "samples", "borrowed", "prior", "spot")
        rows = [(str(i), c.label or _short_iri(c.place_iri), f"{c.probability:.3f}", str(c.cost), c.source,
                 f"{c.evidence:.1f}", f"{c.borrowed:.1f}", f"{c.prior_mass:.1f}",
                 resolution.local_name(c.spot) if c.spot else "-")
                for i, c in enumerate(result.candidates, start=1)]
        widths = [max(len(r[j]) for r in [header, *rows]) for j in range(len(header))]
        lines.append("")
        for r in [header, *rows]:
            lines.append("  ".join(v.rjust(w) if j in (0, 2, 3, 5, 6, 7) else v.ljust(w)
                                   for j, (v, w) in enumerate(zip(r, widths))).rstrip())
    return "\n".join(lines) + "\n"


def _short_iri(iri: str) -> str:
    """tidyid:placement/Bottle/... for a known namespace; the IRI itself otherwise."""
    name = shorten(iri)
    return iri if name.startswith("<") else name


def _short(match: re.Match[str]) -> str:
    return _short_iri(match.group(0))
