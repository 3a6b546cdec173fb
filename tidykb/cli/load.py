"""``tidykb load FILE...``: parse RDF files (or ``-`` for stdin) and write them to the store atomically."""
from __future__ import annotations

import argparse

from pyoxigraph import NamedNode, Quad

from kb import graphs
from kb.errors import UsageError
from kb.store import format_from_path, parse_rdf
from tidykb.cli._common import note, read_input, store_from

HELP = "load RDF files into named graphs (all files land together, or none)"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "load", help=HELP, description=HELP + ". TriG and N-Quads keep their graphs; triples of any other "
        "format go to --graph, or to a graph named after the file (file/NAME).")
    parser.add_argument("files", nargs="+", metavar="FILE", help="an RDF file, or - for stdin")
    parser.add_argument("-g", "--graph", help="target graph: an alias (ontology, semantic-map, ...), "
                        "episodic/LOG, file/NAME or a full IRI; for TriG/N-Quads, the default graph's target")
    parser.add_argument("-f", "--format", help="RDF format when the extension does not tell "
                        "(ttl, trig, nt, nq, jsonld, rdf); needed for stdin")
    parser.add_argument("--replace", action="store_true",
                        help="make each target graph hold exactly the loaded triples (default: add to it)")
    parser.add_argument("--no-validate", action="store_true",
                        help="skip the SHACL check of the data graphs as they would be after the load "
                             "(by default a load that adds a violation is refused, exit 1)")
    parser.set_defaults(func=run)


def parse_inputs(paths: list[str], *, graph: str | None = None, fmt: str | None = None,
                 announce=lambda message: None) -> list[Quad]:
    """Parse every input fully before anything is written, so one bad file leaves the store unchanged."""
    if paths.count("-") > 1:
        raise UsageError("stdin (-) can be read only once")
    target = graphs.resolve(graph) if graph else None
    quads: list[Quad] = []
    for path in paths:
        if path == "-" and not fmt:
            raise UsageError("reading stdin (-) needs --format")
        rdf_format = format_from_path(path, fmt)
        source = "<stdin>" if path == "-" else path
        default: NamedNode | None = target
        if default is None:
            if path == "-":
                default = None  # a dataset on stdin may still name all its graphs; checked below
            else:
                default = graphs.for_file(path)
        parsed = parse_rdf(read_input(path), rdf_format, source=source,
                           graph=target if not rdf_format.supports_datasets else None, default_graph=default)
        if default is not None and target is None and any(q.graph_name == default for q in parsed):
            announce(f"{source}: triples go to graph {graphs.short_name(default)} ({default.value})")
        if any(not isinstance(q.graph_name, NamedNode) for q in parsed):
            raise UsageError(f"{source}: triples outside a named graph need --graph")
        quads += parsed
    return quads


def run(args: argparse.Namespace) -> int:
    quads = parse_inputs(args.files, graph=args.graph, fmt=args.format, announce=lambda m: note(args, m))
    with store_from(args) as store:
        if not args.no_validate:
            from kb.validation import check_write  # rdflib and pyshacl: only when checking

            check_write(store, quads, replace=args.replace)
        written = store.load_quads(quads, replace=args.replace)
    for graph, count in written.items():
        verb = "replaced with" if args.replace else "added"
        note(args, f"{graphs.short_name(graph)}: {verb} {count} triple{'' if count == 1 else 's'}")
    if not written:
        note(args, "nothing to load: the input holds no triples")
    return 0
