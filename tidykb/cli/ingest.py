"""``tidykb ingest FILE.mcap... | DIR``: robot logs into episodic memory, one graph per log, each atomic."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kb.errors import EXIT_DATA_LOST, EXIT_FAILURE, EXIT_OK, TidyKBError, UsageError
from kb.ingest import IngestOptions, LabelMap, ingest
from tidykb.cli._common import store_from

HELP = "ingest ROS 2 MCAP robot logs into episodic memory (one graph per log)"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ingest", help=HELP, description=HELP + ". Each log is written whole or not at all; ingesting a log "
        "again replaces its graph. A damaged log is refused (exit 1) unless --recover, which writes what "
        "could be read and exits 3.")
    parser.add_argument("paths", nargs="+", metavar="FILE.mcap|DIR", help="log files, or folders of *.mcap")
    parser.add_argument("--recover", action="store_true",
                        help="salvage the readable part of damaged logs (exit 3 with counts kept and lost)")
    parser.add_argument("--map-frame", default="map", help="the fixed frame detections are placed in (map)")
    parser.add_argument("--base-frame", default="base_link", help="the robot's base frame (base_link)")
    parser.add_argument("--robot", help="robot name (default: from the log's episode markers, else 'robot')")
    parser.set_defaults(func=run)


def log_files(paths: list[str]) -> list[Path]:
    files: list[Path] = []
    for text in paths:
        path = Path(text)
        if path.is_dir():
            found = sorted(path.glob("*.mcap"))
            if not found:
                raise UsageError(f"{text}: no .mcap files in this folder")
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise UsageError(f"{text}: no such file or folder")
    return files


def run(args: argparse.Namespace) -> int:
    files = log_files(args.paths)
    options = IngestOptions(map_frame=args.map_frame, base_frame=args.base_frame, robot=args.robot,
                            recover=args.recover)
    failed = lost = False
    with store_from(args) as store:
        labels = LabelMap.from_store(store)
        bar = _progress(files, args)
        for path in bar:
            try:
                report = ingest(store, path, options, labels)
            except TidyKBError as err:
                failed = True
                bar.write(f"tidykb: error: {err}", file=sys.stderr)
                continue
            if report.data_lost:
                lost = True
                read = report.read
                lost_text = "an unknown number of" if read.lost_unknown and not read.lost_messages else (
                    f"{read.lost_messages}{'+' if read.lost_unknown else ''}")
                bar.write(f"tidykb: {path}: recovered {read.messages} messages, lost {lost_text} messages "
                          f"({read.lost_bytes} bytes): {'; '.join(read.problems)}", file=sys.stderr)
            if not args.quiet:
                bar.write(report.summary(), file=sys.stderr)
    if failed:
        return EXIT_FAILURE
    return EXIT_DATA_LOST if lost else EXIT_OK


def _progress(files: list[Path], args: argparse.Namespace):
    from tqdm import tqdm

    return tqdm(files, desc="ingest", unit="log", file=sys.stderr, disable=args.quiet or len(files) < 2,
                leave=False)
