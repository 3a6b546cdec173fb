"""``tidykb forget LOG...``: remove ingested logs from episodic memory (by file, log id or graph)."""
from __future__ import annotations

import argparse

from kb import graphs
from kb.ingest import forget
from tidykb.cli._common import note, store_from

HELP = "remove ingested logs from episodic memory"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("forget", help=HELP, description=HELP + ". A LOG is the .mcap file that "
                                   "was ingested, its log id (see `tidykb memory logs`) or episodic/ID.")
    parser.add_argument("logs", nargs="+", metavar="LOG")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        for log in args.logs:
            graph = forget(store, log)
            note(args, f"{log}: removed graph {graphs.short_name(graph)}")
    return 0
