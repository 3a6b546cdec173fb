"""``tidykb memory ...``: questions to episodic memory, each a named query in ``queries/``.

Each reads only the logs that can hold the answer (``kb.memory``: by the days and episodes each log has),
with the same rows as ``tidykb query NAME`` on the whole store. CLASS is a detector label (``bottle``,
``"wine glass"``), an ontology class name (``WineGlass``, ``tidy:Drinkware``), a full IRI or any free-text
name (``mug``: reasoner.class_names, with a note on stderr of the class it was taken for); a superclass
matches its subclasses.
"""
from __future__ import annotations

import argparse
import sys

from kb import memory, queries
from kb.errors import UsageError
from tidykb.cli._common import store_from
from tidykb.cli.class_arg import class_arg
from tidykb.cli.query import FORMATS, format_select

HELP = "ask episodic memory: last-seen, between, by-hour, by-weekday, in-box, stats, poses, logs, actions"
WEEKDAYS = {name: i + 1 for i, name in enumerate(("monday", "tuesday", "wednesday", "thursday", "friday",
                                                  "saturday", "sunday"))}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("memory", help=HELP, description=HELP + ".")
    verbs = parser.add_subparsers(dest="memory_verb", metavar="QUESTION", required=True,
                                  parser_class=type(parser))

    def verb(name: str, query: str, help_text: str, params) -> argparse.ArgumentParser:
        p = verbs.add_parser(name, help=help_text, description=help_text + f" (query {query}).")
        p.add_argument("-f", "--format", choices=FORMATS, default="table")
        p.set_defaults(func=run, query=query, params=params)
        return p

    p = verb("last-seen", "last_seen", "where a class of object was last seen",
             lambda a: {"cls": class_arg(a, a.cls)})
    p.add_argument("cls", metavar="CLASS")
    p = verb("last-seen-object", "last_seen_object", "where one object (an IRI) was last seen",
             lambda a: {"object": a.object})
    p.add_argument("object", metavar="OBJECT")
    p = verb("between", "detections_between", "detections of a class between two times",
             lambda a: {"cls": class_arg(a, a.cls), "start": a.start, "end": a.end})
    p.add_argument("cls", metavar="CLASS")
    p.add_argument("start", metavar="T1", help="ISO time, e.g. 2024-03-01T08:00:00Z (inclusive)")
    p.add_argument("end", metavar="T2", help="ISO time (exclusive)")
    p = verb("by-hour", "detections_by_hour", "detections within hours of the day (UTC), e.g. 7 9",
             lambda a: {"cls": class_arg(a, a.cls) if a.cls else None, "from_hour": a.from_hour,
                        "to_hour": a.to_hour, **window(a)})
    p.add_argument("from_hour", type=int, metavar="FROM", help="first hour, 0..23")
    p.add_argument("to_hour", type=int, metavar="TO", help="last hour (inclusive), 0..23; TO < FROM wraps")
    p.add_argument("--class", dest="cls", metavar="CLASS")
    window_options(p)
    p = verb("by-weekday", "detections_by_weekday", "detections made on one day of the week",
             lambda a: {"weekday": weekday(a.weekday), "cls": class_arg(a, a.cls) if a.cls else None, **window(a)})
    p.add_argument("weekday", metavar="DAY", help="monday..sunday or 1..7")
    p.add_argument("--class", dest="cls", metavar="CLASS")
    window_options(p)
    p = verb("in-box", "detections_in_box", "detections inside an axis-aligned box of the map",
             lambda a: {"min_x": a.box[0], "min_y": a.box[1], "min_z": a.box[2], "max_x": a.box[3],
                        "max_y": a.box[4], "max_z": a.box[5], "cls": class_arg(a, a.cls) if a.cls else None,
                        **window(a)})
    p.add_argument("box", nargs=6, type=float, metavar=("MINX", "MINY", "MINZ", "MAXX", "MAXY", "MAXZ"))
    p.add_argument("--class", dest="cls", metavar="CLASS")
    window_options(p)
    p = verb("stats", "counts_per_class_per_day", "detections per class per day", window)
    window_options(p)
    p = verb("poses", "robot_pose_at_detections", "the robot's pose at each detection",
             lambda a: {"cls": class_arg(a, a.cls) if a.cls else None, "start": a.start, "end": a.end})
    p.add_argument("--class", dest="cls", metavar="CLASS")
    p.add_argument("--start", metavar="T1")
    p.add_argument("--end", metavar="T2")
    verb("logs", "ingested_logs", "the logs in episodic memory", lambda a: {})
    p = verb("actions", "actions", "the robot's own actions (from ingested action logs), with outcome, times "
             "and poses", lambda a: {"with_outcome": a.outcome, "action_name": a.action, "start": a.start,
                                     "end": a.end})
    p.add_argument("--outcome", help="only actions with this outcome (succeeded, execution_failed, ...)")
    p.add_argument("--action", metavar="NAME", help="only actions of this name (pick, place, open_door, ...)")
    p.add_argument("--start", metavar="T1", help="ISO time (inclusive)")
    p.add_argument("--end", metavar="T2", help="ISO time (exclusive)")


def window_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--start", metavar="T1", help="only detections from this ISO time on (inclusive)")
    p.add_argument("--end", metavar="T2", help="only detections before this ISO time (exclusive)")


def window(a: argparse.Namespace) -> dict:
    return {"start": a.start, "end": a.end}


def weekday(text: str) -> int:
    if text.isdigit() and 1 <= int(text) <= 7:
        return int(text)
    day = WEEKDAYS.get(text.lower()) or next((v for k, v in WEEKDAYS.items() if k.startswith(text.lower())
                                              and len(text) >= 2), None)
    if day is None:
        raise UsageError(f"unknown weekday {text!r}: use monday..sunday or 1..7 (1 = Monday)")
    return day


def run(args: argparse.Namespace) -> int:
    params = {k: v for k, v in args.params(args).items() if v is not None}
    query = queries.load_query(args.query)
    query.bind(**params)  # parameter errors before the store is opened
    with store_from(args, read_only=True) as store:
        result = memory.ask(store, args.query, **params)
    sys.stdout.write(format_select(result, args.format))
    return 0
