"""``tidykb validate [--graph G]``: check the store's data graphs against the SHACL shapes.

Each violation is one line on stdout, ``GRAPH<TAB>FOCUS<TAB>PATH<TAB>MESSAGE``; exit 1 if there is any.
Otherwise exit 0 with a one-line "conforms" on stderr. A thin layer over ``kb.validation.validate_store``.
"""
from __future__ import annotations

import argparse
import sys

from pyoxigraph import NamedNode

from kb import graphs
from kb.errors import EXIT_FAILURE, EXIT_OK, UsageError
from tidykb.cli._common import note, store_from


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "validate", help="check data graphs against the SHACL shapes",
        description="Validate the store's data graphs (every graph but the ontology and the shapes, or only "
                    "--graph) against the SHACL shapes. Prints one line per violation (graph, focus node, "
                    "path, message) and exits 1 if there is any.")
    parser.add_argument("--graph", metavar="G", default=None,
                        help="only this graph: an alias (semantic-map, placement, commonsense), "
                             "episodic/<log> or a full IRI")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here: rdflib and pyshacl take a while to load, and only this verb needs them.
    from kb.validation import data_graphs, validate_store

    graph = graphs.resolve(args.graph) if args.graph else None
    with store_from(args, read_only=True) as store:
        if graph is not None and graph not in store.graphs():
            known = ", ".join(render_graph(g) for g in data_graphs(store)) or "none"
            raise UsageError(f"graph {args.graph!r} is not in the store (data graphs: {known})")
        reports = validate_store(store, graph)
    violations = 0
    out = sys.stdout
    for name, report in reports.items():
        for v in report.violations:
            out.write(f"{render_graph(name)}\t{v.focus_node}\t{v.path or '-'}\t{v.message}"
                      + (f" (value: {v.value})" if v.value is not None and v.value != v.focus_node else "")
                      + "\n")
        violations += len(report.violations)
    out.flush()
    checked = sum(r.triples for r in reports.values())
    if violations:
        nodes = len({(g, v.focus_node) for g, r in reports.items() for v in r.violations})
        note(args, f"tidykb validate: {violations} violation(s) on {nodes} node(s) in "
                   f"{sum(1 for r in reports.values() if not r.conforms)} of {len(reports)} graph(s)")
        return EXIT_FAILURE
    note(args, f"conforms: {len(reports)} graph(s), {checked} triples")
    return EXIT_OK


def render_graph(graph: NamedNode) -> str:
    """The short name a user can pass back to --graph (file/NAME too, as `tidykb load` names them)."""
    return graphs.short_name(graph)
