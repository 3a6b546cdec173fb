"""``tidykb info``: where the store is, which backend, and its graphs with triple counts."""
from __future__ import annotations

import argparse
import json
import sys

from kb import graphs
from kb.queries import select
from kb.store import to_python
from tidykb.cli._common import store_from

HELP = "show the store location, backend and graphs with triple counts"
BACKENDS = {"oxigraph": "embedded Oxigraph (on disk)", "memory": "in-memory Oxigraph",
            "sparql-endpoint": "remote SPARQL 1.1 endpoint"}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("info", help=HELP, description=HELP + ".")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of text")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    with store_from(args, read_only=True) as store:
        rows = [(graphs.short_name(row["g"]), row["g"].value, int(to_python(row["triples"])))  # type: ignore[arg-type, union-attr]
                for row in select(store, "graphs")]
        location, backend = store.location, store.backend
    total = sum(n for _, _, n in rows)
    if args.json:
        json.dump({"store": location, "backend": backend, "total": total,
                   "graphs": [{"name": s, "iri": iri, "triples": n} for s, iri, n in rows]}, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    out = [f"store    {location}", f"backend  {BACKENDS.get(backend, backend)}",
           f"graphs   {len(rows)}"]
    width = max([len(s) for s, _, _ in rows] + [5])
    digits = max([len(str(n)) for _, _, n in rows] + [len(str(total))])
    for short, iri, n in rows:
        out.append(f"  {short.ljust(width)}  {str(n).rjust(digits)}" + (f"  {iri}" if short != iri else ""))
    out.append(f"  {'total'.ljust(width)}  {str(total).rjust(digits)}")
    sys.stdout.write("\n".join(out) + "\n")
    return 0
