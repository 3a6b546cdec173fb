"""``tidykb sim``: record the simulated home's days, render a snapshot of it, print the ground truth."""
from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

from kb.errors import InputError, UsageError
from sim.household import NoRoom
from tidykb.cli._common import note, open_output


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("sim", help="the simulated home: record patrol logs, snapshot, ground truth",
                                   description="The simulated home (MuJoCo) and its robot's ROS 2 MCAP logs.")
    verbs = parser.add_subparsers(dest="sim_verb", metavar="SIMVERB", parser_class=type(parser))
    parser.set_defaults(func=lambda args: parser.print_help(sys.stderr) or 2)

    rec = verbs.add_parser("record", help="simulate days of patrols; one MCAP per day plus truth.json")
    rec.add_argument("--days", type=int, default=41, help="days to simulate (default 41)")
    rec.add_argument("--seed", type=int, default=0, help="random seed; same seed, same bytes (default 0)")
    rec.add_argument("--mode", choices=("fast", "render"), default="fast",
                     help="fast: ray-cast visibility, 3D detections; render: RGB-D images, 2D detections")
    rec.add_argument("--start", default="2026-01-05", help="first day, YYYY-MM-DD (UTC; default 2026-01-05, a Monday)")
    rec.add_argument("--patrols-per-day", type=int, default=None, help="limit the daily patrols (default: all)")
    rec.add_argument("--misplace", action="append", default=[], metavar="OBJECT=REGION[@TIME]",
                     help="before the last patrol (or the first patrol at or after TIME, ISO, UTC) put OBJECT in "
                          "REGION (e.g. bottle_1=coffee_table_top, laptop_1=sofa_seat@2026-01-13T10:00); repeatable")
    rec.add_argument("--context-violations", type=float, default=0.0, metavar="RATE",
                     help="before each patrol, with this probability, leave an object where it belongs at "
                          "another time of day or week; truth.json marks context violations (default 0)")
    rec.add_argument("--localization", choices=("realistic", "ideal"), default="realistic",
                     help="realistic: the logged pose (map->odom TF) carries SLAM-like error and odometry drifts, "
                          "true poses in truth.json; ideal: the logged pose is the true pose (default realistic)")
    rec.add_argument("-o", "--output", required=True, metavar="DIR", help="directory for the logs")
    rec.set_defaults(func=run_record)

    snap = verbs.add_parser("snapshot", help="render a picture of the home to a PNG")
    snap.add_argument("-o", "--output", default="-", metavar="FILE", help="PNG file, or - for stdout (default)")
    snap.add_argument("--width", type=int, default=1280)
    snap.add_argument("--height", type=int, default=960)
    snap.set_defaults(func=run_snapshot)

    truth = verbs.add_parser("truth", help="print the habits and the unusual placements (JSON), for evaluation")
    truth.add_argument("directory", nargs="?", default=None,
                       help="a recording's directory (its truth.json); without it, only the habits file")
    truth.add_argument("--full", action="store_true", help="the whole truth file (positions per patrol, ...)")
    truth.set_defaults(func=run_truth)

    # The semantic map lives with the other map verbs; this is the same command under the sim's name.
    from tidykb.cli.map import run_export

    export = verbs.add_parser("export-map", help="export the home's semantic map into the store (or -o FILE)",
                              description="Same as 'tidykb map export': furniture, regions, spots and doors "
                                          "of the simulated home into the semantic-map graph.")
    export.add_argument("-o", "--output", metavar="FILE|-", help="write RDF here instead of the store")
    export.add_argument("-f", "--format", help="RDF format of --output when the extension does not tell")
    export.set_defaults(func=run_export)


def parse_misplacements(items: list[str]) -> list[tuple[str, str]]:
    """``--misplace OBJECT=REGION`` values (no ``@TIME``) as (object id, region id) pairs, each checked
    against the home."""
    timed = parse_timed_misplacements(items)
    if any(t is not None for _, _, t in timed):
        raise UsageError("--misplace OBJECT=REGION@TIME: a time is for `tidykb sim record`; here, OBJECT=REGION")
    return [(o, r) for o, r, _ in timed]


def parse_timed_misplacements(items: list[str]) -> list[tuple[str, str, datetime | None]]:
    """``--misplace OBJECT=REGION[@TIME]`` values as (object id, region id, time or None)."""
    from sim.world import load_home

    home = load_home()
    out = []
    for item in items:
        item, at, when = item.partition("@")
        obj, sep, region = item.partition("=")
        if not sep or not obj or not region or (at and not when):
            raise UsageError(f"--misplace {item!r}: expected OBJECT=REGION or OBJECT=REGION@TIME")
        t = None
        if when:
            try:
                t = datetime.fromisoformat(when.replace("Z", "+00:00"))
            except ValueError:
                raise UsageError(f"--misplace {item}@{when}: {when!r} is not an ISO date/time") from None
            t = t.replace(tzinfo=timezone.utc) if t.tzinfo is None else t
        try:
            home.object(obj), home.region(region)
        except KeyError as err:
            raise UsageError(f"--misplace: {err.args[0]}") from None
        out.append((obj, region, t))
    return out


def no_room(err: NoRoom) -> UsageError:
    """The one-line error for a ``--misplace`` whose region is full when the object is put there."""
    return UsageError(f"--misplace {err.object_id}={err.region_id}: {err.region_id} has no free spot for "
                      f"{err.object_id} then (what stands there leaves no gap it fits in); choose another region")


def run_record(args: argparse.Namespace) -> int:
    from sim.record import record_days

    try:
        start = datetime.strptime(args.start, "%Y-%m-%d").replace(tzinfo=timezone.utc)
    except ValueError:
        raise UsageError(f"--start {args.start!r}: expected YYYY-MM-DD") from None
    if args.days < 1:
        raise UsageError("--days must be at least 1")
    timed = parse_timed_misplacements(args.misplace)
    misplace = [(o, r) for o, r, t in timed if t is None]
    if not 0.0 <= args.context_violations <= 1.0:
        raise UsageError(f"--context-violations must be in [0, 1], not {args.context_violations}")
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=args.days, unit="day", desc=f"sim {args.mode}", file=sys.stderr)
    try:
        summary = record_days(args.output, days=args.days, seed=args.seed, mode=args.mode, start=start,
                              final_misplacements=misplace, patrols_per_day=args.patrols_per_day,
                              localization=args.localization,
                              misplacements=[(o, r, t) for o, r, t in timed if t is not None],
                              context_violations=args.context_violations,
                              progress=(lambda done, total: bar.update(1)) if bar else None)
    except NoRoom as err:
        raise no_room(err) from None
    finally:
        if bar:
            bar.close()
    note(args, f"wrote {len(summary.files)} MCAP files and truth.json to {args.output}: "
               f"{summary.detections} detections of {len(summary.classes)} classes in {summary.patrols} patrols")
    json.dump(summary.as_dict(), sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


def run_snapshot(args: argparse.Namespace) -> int:
    from sim.snapshot import encode_png, render_snapshot

    if args.width < 16 or args.height < 16 or args.width > 1600 or args.height > 1200:
        raise UsageError("--width/--height: between 16 and 1600 x 1200")
    png = encode_png(render_snapshot(size=(args.height, args.width)))
    with open_output(args.output) as fh:
        fh.write(png)
    if args.output != "-":
        note(args, f"wrote {args.output}")
    return 0


def run_truth(args: argparse.Namespace) -> int:
    from sim.household import Habits
    from sim.record import load_truth

    if args.directory is None:
        out = {"habits": Habits.load().raw, "unusual_placements": None}
    else:
        path = Path(args.directory)
        path = path if path.suffix == ".json" else path / "truth.json"
        if not path.is_file():
            raise UsageError(f"{path}: no such file")
        try:
            data = load_truth(path)
        except (ValueError, json.JSONDecodeError) as err:
            raise InputError(str(err), source=str(path)) from None
        out = data if args.full else {k: data[k] for k in ("format", "seed", "mode", "localization", "start", "days",
                                                         "habits", "unusual_placements", "final_misplacements")}
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0
