"""``tidykb export``: write the store (every named graph) or one graph as RDF, to a file or stdout."""
from __future__ import annotations

import argparse

from pyoxigraph import RdfFormat

from kb import graphs
from kb.errors import UsageError
from kb.store import format_from_path
from tidykb.cli._common import note, open_output, store_from

HELP = "export every named graph, or one, as RDF"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "export", help=HELP, description=HELP + ". The format comes from the output's extension; "
        "on stdout it is N-Quads unless --format says otherwise. A single-graph format (Turtle, N-Triples, "
        "RDF/XML) needs --graph.")
    parser.add_argument("-g", "--graph", help="the graph to export (alias, episodic/LOG, file/NAME or IRI)")
    parser.add_argument("-o", "--output", default="-", metavar="FILE|-", help="output file (default: stdout)")
    parser.add_argument("-f", "--format", help="ttl, trig, nt, nq, jsonld or rdf (default: from FILE, "
                        "N-Quads on stdout)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.output == "-":
        fmt = format_from_path("-", args.format) if args.format else RdfFormat.N_QUADS
    else:
        fmt = format_from_path(args.output, args.format)
    graph = graphs.resolve(args.graph) if args.graph else None
    with store_from(args, read_only=True) as store:
        if graph is not None and graph not in store.graphs():
            known = ", ".join(graphs.short_name(g) for g in store.graphs()) or "none"
            raise UsageError(f"graph {graphs.short_name(graph)} is empty or absent (graphs: {known})")
        data = store.dump(fmt, graph)
        count = store.count(graph)
    with open_output(args.output) as out:
        out.write(data)
    where = "stdout" if args.output == "-" else args.output
    note(args, f"exported {count} triples ({fmt.name}) to {where}")
    return 0
