"""``tidykb forget LOG...``: remove ingested logs from episodic memory (by file, log id or graph)."""
from __future__ import annotations

import argparse

from kb import graphs
from kb.ingest import log_graph
from tidykb.cli._common import note, store_from

HELP = "remove ingested logs from episodic memory"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("forget", help=HELP, description=HELP + ". A LOG is the .mcap file that "
                                   "was ingested, its log id (see `tidykb memory logs`) or episodic/ID.")
    parser.add_argument("logs", nargs="+", metavar="LOG")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        # Every LOG is found before any is removed: a typo in the third one must not leave the first two gone.
        found = {log: log_graph(store, log) for log in args.logs}
        for log, graph in found.items():
            if graph in store.graphs():  # the same log named twice (file and id) is removed once
                store.drop_graph(graph)
            note(args, f"{log}: removed graph {graphs.short_name(graph)}")
    return 0
