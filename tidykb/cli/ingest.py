"""``tidykb ingest LOG... | DIR``: robot logs (ROS 2 MCAP files, rosbag2 bag folders, ROS 1 bags; patrol
logs with detections, the executor's action logs) into episodic memory, one graph per log, each
all-or-nothing; several logs are written in batches (``kb.ingest.ingest_many``) under one progress bar, a
refused log reported on one line without stopping the others. A log with detections of which none could
be placed is refused, naming why (a frame TF never provides, labels no class has). Exit 0: every log
written whole; 3: written, but some logs were refused or (--recover) salvaged with data lost; 1: nothing
was written (every log refused)."""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from kb import bootstrap
from kb.errors import EXIT_DATA_LOST, EXIT_FAILURE, EXIT_OK, InputError, UsageError
from kb.ingest import IngestOptions, IngestReport, LabelMap, ingest_many
from kb.ingest.bags import METADATA, find_logs
from kb.ingest.profile import load_profile
from tidykb.cli._common import store_from

HELP = ("ingest robot logs (ROS 2 MCAP, rosbag2 and ROS 1 bags; patrols, the executor's action logs) into "
        "episodic memory (one graph per log)")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ingest", help=HELP, description=HELP + ". Each log is written whole or not at all; ingesting a log "
        "again replaces its graph. A damaged log is refused unless --recover, which writes what could be "
        "read. A log with detections of which none could be placed is refused, naming why (a frame its TF "
        "never provides, with the frames it has; labels no class has). Exit 0: all written; 3: the others "
        "written, but a log was refused or salvaged with data lost; 1: nothing written.")
    parser.add_argument("paths", nargs="+", metavar="LOG|DIR",
                        help="logs: ROS 2 MCAP files, rosbag2 bag folders (metadata.yaml: MCAP or SQLite, split, "
                             "compressed), ROS 1 .bag files; or folders holding them")
    parser.add_argument("--recover", action="store_true",
                        help="salvage the readable part of damaged logs: write it, report messages kept and "
                             "lost, exit 3")
    parser.add_argument("--profile", metavar="FILE",
                        help="a robot profile (YAML, see robots/README.md): frames, detection and depth topics, "
                             "the detector's label map (numeric ids, COCO-80/91), the robot's name")
    parser.add_argument("--map-frame", help="the fixed frame detections are placed in (default: the profile's, else map)")
    parser.add_argument("--base-frame", help="the robot's base frame (default: the profile's, else base_link)")
    parser.add_argument("--robot", help="robot name (default: the profile's, else the log's episode markers, "
                                        "else 'robot')")
    parser.set_defaults(func=run)


def log_files(paths: list[str]) -> list[Path]:
    """The logs named: files as they are, a rosbag2 folder (``metadata.yaml``) as one log, any other folder
    walked for the logs inside (rosbag2 folders, ``.mcap``, ``.bag``, ``.db3``)."""
    files: list[Path] = []
    for text in paths:
        path = Path(text)
        if path.is_dir():
            found = find_logs(path)
            if not found:
                raise UsageError(f"{text}: no logs in this folder (rosbag2 folders with metadata.yaml, "
                                 ".mcap, .bag or .db3 files)")
            files += found
        elif path.is_file():
            files.append(path.parent if path.name == METADATA else path)  # a bag named by its metadata
        else:
            raise UsageError(f"{text}: no such file or folder")
    return files


def run(args: argparse.Namespace) -> int:
    files = log_files(args.paths)
    profile = load_profile(args.profile) if args.profile else None
    options = IngestOptions(recover=args.recover)
    if profile is not None:
        options = profile.options(options)
    explicit = {k: v for k, v in (("map_frame", args.map_frame), ("base_frame", args.base_frame),
                                  ("robot", args.robot)) if v is not None}
    options = replace(options, **explicit)
    failed, lost = 0, 0
    kept_messages = lost_messages = 0
    with store_from(args) as store:
        # The detector labels live in the packaged ontology. A fresh store gets it, as for learn and where,
        # but only once a log has been written: when every log is refused (exit 1) nothing is.
        try:
            labels = LabelMap.from_store(store)
        except UsageError:
            labels = _packaged_labels()
        if profile is not None:
            labels = profile.labels(labels)
        bar = _progress(files, args)

        def done(i: int, result: IngestReport | InputError) -> None:
            nonlocal failed, lost, kept_messages, lost_messages
            bar.update(1)
            if isinstance(result, InputError):
                failed += 1
                bar.write(f"tidykb: error: {result}", file=sys.stderr)
                return
            if result.data_lost:
                lost += 1
                read = result.read
                kept_messages += read.messages
                lost_messages += read.lost_messages
                lost_text = "an unknown number of" if read.lost_unknown and not read.lost_messages else (
                    f"{read.lost_messages}{'+' if read.lost_unknown else ''}")
                bar.write(f"tidykb: {files[i]}: recovered {read.messages} messages, lost {lost_text} messages "
                          f"({read.lost_bytes} bytes): {'; '.join(read.problems)}", file=sys.stderr)
            if not args.quiet:
                bar.write(result.summary(), file=sys.stderr)

        try:
            results = ingest_many(store, files, options, labels, progress=done)
        finally:
            bar.close()
        if any(isinstance(r, IngestReport) for r in results):
            bootstrap.ensure_ontology(store)
    if len(files) > 1 and not args.quiet:
        ok = sum(isinstance(r, IngestReport) for r in results)
        print(f"tidykb: ingested {ok} of {len(files)} logs"
              + (f", {failed} refused" if failed else "")
              + (f", {lost} recovered with data lost ({kept_messages} messages kept, {lost_messages} lost)"
                 if lost else ""), file=sys.stderr)
    if failed == len(files):
        return EXIT_FAILURE
    return EXIT_DATA_LOST if (lost or failed) else EXIT_OK


def _packaged_labels() -> LabelMap:
    """The detector labels of the packaged ontology, for a store that has none yet."""
    from kb.store import open_store

    scratch = open_store("memory:")
    bootstrap.ensure_ontology(scratch)
    return LabelMap.from_store(scratch)


def _progress(files: list[Path], args: argparse.Namespace):
    from tqdm import tqdm

    return tqdm(total=len(files), desc="ingest", unit="log", file=sys.stderr, disable=args.quiet or len(files) < 2,
                leave=False)
