"""``tidykb map``: the semantic map: export the sim's, load a hand-written one, list, locate, plan facts."""
from __future__ import annotations

import argparse
import math
import sys

from pyoxigraph import RdfFormat, serialize

from kb import graphs
from kb.errors import EXIT_FAILURE, UsageError
from kb.store import PREFIXES, format_from_path
from tidykb.cli._common import note, open_output, read_input, store_from

HELP = "the semantic map: furniture, regions, spots and doors"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("map", help=HELP, description=HELP + f" (graph {graphs.SEMANTIC_MAP.value}).")
    verbs = parser.add_subparsers(dest="map_verb", metavar="VERB", required=True)

    export = verbs.add_parser("export", help="write the simulated home's map into the store, or to a file",
                              description="Build the semantic map from the sim's world description "
                                          "(sim/scenes/world.yaml), validate it and replace the store's "
                                          "semantic-map graph with it; with -o, write it to a file instead.")
    export.add_argument("-o", "--output", metavar="FILE|-",
                        help="write RDF here instead (- for stdout; format from the extension, default Turtle)")
    export.add_argument("-f", "--format", help="RDF format of --output when the extension does not tell")
    export.set_defaults(func=run_export)

    load = verbs.add_parser("load", help="replace the map with a hand-written one (validated, atomic)",
                            description="Parse a hand-written semantic map (see docs/semantic-map.md), check it "
                                        "against the SHACL shapes and replace the semantic-map graph with it. "
                                        "Nothing is written unless the whole file is valid.")
    load.add_argument("file", metavar="FILE", help="an RDF file (Turtle: .ttl), or - for stdin (needs --format)")
    load.add_argument("-f", "--format", help="RDF format when the extension does not tell")
    load.set_defaults(func=run_load)

    regions = verbs.add_parser("regions", help="list the regions with their boxes and parents")
    regions.add_argument("--spots", action="store_true", help="list the spots too")
    regions.add_argument("--kind", metavar="CLASS", help="only this class (e.g. tidy:Furniture, tidy:Spot)")
    regions.set_defaults(func=run_regions)

    locate = verbs.add_parser("locate", help="the region or furniture a point is in, with what holds it",
                              description="Print the innermost region, spot or piece of furniture whose box "
                                          "holds the point, then each container up the chain. Exit 1 when "
                                          "the point is in nothing on the map.")
    for axis in "XYZ":
        locate.add_argument(axis.lower(), metavar=axis, type=float, help=f"{axis.lower()} in the map frame (m)")
    locate.add_argument("--tolerance", type=float, default=None, metavar="M",
                        help="metres added to every half size (default 0.02)")
    locate.set_defaults(func=run_locate)

    facts = verbs.add_parser("facts", help="OPERABLE / ACCESSIBLE / OCCUPIED for each spot")
    facts.add_argument("--object", metavar="IRI", help="the object to put away: its own detections do not "
                                                       "make a spot occupied")
    facts.add_argument("--episode", metavar="IRI", help="take OCCUPIED from this episode, not the latest patrol")
    facts.add_argument("--kind", metavar="CLASS", default="tidy:Spot",
                       help="the class of places to report (default tidy:Spot; tidy:Region for every region)")
    facts.add_argument("--tolerance", type=float, default=None, metavar="M",
                       help="metres added to every half size (default 0.02)")
    facts.set_defaults(func=run_facts)

    doors = verbs.add_parser("doors", help="list the doors and their state")
    doors.set_defaults(func=run_doors)

    door = verbs.add_parser("set-door", help="set a door open or closed in the map")
    door.add_argument("door", metavar="DOOR", help="the door: its label (fridge_door) or IRI")
    door.add_argument("state", choices=("open", "closed"))
    door.add_argument("--angle", type=float, metavar="RAD", help="the hinge angle (default: fully open, or 0)")
    door.set_defaults(func=run_set_door)


# -- verbs ------------------------------------------------------------------------------------------------
def run_export(args: argparse.Namespace) -> int:
    from reasoner.semantic.map import MAP_PREFIXES, check, export_semantic_map, semantic_map_triples

    if args.output is None:
        if args.format:
            raise UsageError("--format goes with --output")
        with store_from(args) as store:
            count = export_semantic_map(store)
        note(args, f"semantic-map: replaced with {count} triples")
        return 0
    fmt = RdfFormat.TURTLE if args.output == "-" and not args.format else format_from_path(args.output, args.format)
    if fmt.supports_datasets:
        raise UsageError(f"{args.output}: write the map as a single-graph format (ttl, nt, rdf, jsonld)")
    triples = semantic_map_triples()
    check(triples, "semantic map of the simulated home")
    prefixes = {**PREFIXES, **MAP_PREFIXES} if fmt in (RdfFormat.TURTLE, RdfFormat.RDF_XML) else None
    data = serialize(triples, format=fmt, prefixes=prefixes) or b""
    with open_output(args.output) as out:
        out.write(data)
    note(args, f"{args.output}: {len(triples)} triples")
    return 0


def run_load(args: argparse.Namespace) -> int:
    from reasoner.semantic.map import load_semantic_map

    if args.file == "-" and not args.format:
        raise UsageError("reading stdin (-) needs --format")
    fmt = format_from_path(args.file, args.format)
    data = read_input(args.file)  # read and checked before the store is opened
    with store_from(args) as store:
        count = load_semantic_map(store, data, fmt, source="<stdin>" if args.file == "-" else args.file)
    note(args, f"semantic-map: replaced with {count} triples")
    return 0


def run_regions(args: argparse.Namespace) -> int:
    from kb.queries import select

    with store_from(args) as store:
        rows = select(store, "regions", kind=args.kind or "tidy:Region").python_rows()
        if not args.spots and not args.kind:
            spots = {r["node"] for r in select(store, "regions", kind="tidy:Spot").python_rows()}
            rows = [r for r in rows if r["node"] not in spots]
    lines = [("node", "label", "class", "relation", "parent", "x", "y", "z", "yaw", "half_x", "half_y", "half_z")]
    for r in rows:
        lines.append((short(r["node"]), r["label"] or "", short(r["class"]), short(r["relation"]), short(r["parent"]),
                      *(_num(r[k]) for k in ("x", "y", "z", "yaw", "hx", "hy", "hz"))))
    _table(lines)
    note(args, f"{len(rows)} region{'' if len(rows) == 1 else 's'}")
    return 0


def run_locate(args: argparse.Namespace) -> int:
    from reasoner.semantic.containment import DEFAULT_TOLERANCE, locate

    point = (args.x, args.y, args.z)
    if not all(math.isfinite(v) for v in point):
        raise UsageError("the point's coordinates must be finite numbers")
    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    with store_from(args) as store:
        (where,) = locate(store, [point], tolerance=tolerance)
    if where.node is None:
        # The reason for exit 1: an error line, not a note that --quiet would swallow.
        print(f"tidykb: ({args.x}, {args.y}, {args.z}) is in no region or furniture of the map", file=sys.stderr)
        return EXIT_FAILURE
    lines = [("relation", "node", "label", "class"), ("at", short(where.node), where.label or "", short(where.cls))]
    lines += [(c.relation, short(c.iri), c.label or "", short(c.cls)) for c in where.chain]
    _table(lines)
    return 0


def run_facts(args: argparse.Namespace) -> int:
    from reasoner.semantic.containment import DEFAULT_TOLERANCE, spot_facts

    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    with store_from(args) as store:
        facts = spot_facts(store, obj=args.object, episode=args.episode, kind=args.kind, tolerance=tolerance)
    lines = [("spot", "label", "furniture", "operable", "accessible", "occupied", "doors", "seen there")]
    for f in facts:
        seen = ",".join(short(s.cls) for s in f.occupants)
        lines.append((short(f.iri), f.label or "", short(f.furniture), _flag(f.operable), _flag(f.accessible),
                      _flag(f.occupied), ",".join(short(d) for d in f.doors), seen))
    _table(lines)
    note(args, f"{len(facts)} spot{'' if len(facts) == 1 else 's'}: {sum(f.operable for f in facts)} operable, "
               f"{sum(f.accessible for f in facts)} accessible, {sum(f.occupied for f in facts)} occupied")
    return 0


def run_doors(args: argparse.Namespace) -> int:
    from reasoner.semantic.map import doors

    with store_from(args) as store:
        rows = doors(store)
    lines = [("door", "label", "container", "state", "angle", "max_angle")]
    lines += [(short(r["door"]), r["label"] or "", short(r["container"]),
               "" if r["open"] is None else "open" if r["open"] else "closed", _num(r["angle"]), _num(r["max_angle"]))
              for r in rows]
    _table(lines)
    return 0


def run_set_door(args: argparse.Namespace) -> int:
    from reasoner.semantic.map import set_door_state

    with store_from(args) as store:
        is_open, angle = set_door_state(store, args.door, open=args.state == "open", angle=args.angle)
    note(args, f"{args.door}: {'open' if is_open else 'closed'} ({angle:g} rad)")
    return 0


# -- output -----------------------------------------------------------------------------------------------
_SHORT = sorted(((p, base) for p, base in PREFIXES.items()), key=lambda item: -len(item[1]))


def short(value: object) -> str:
    """An IRI as a prefixed name where a known prefix fits; None as empty."""
    if value is None:
        return ""
    text = str(value)
    for prefix, base in _SHORT:
        if text.startswith(base) and len(text) > len(base):
            return f"{prefix}:{text[len(base):]}"
    return text


def _num(value: object) -> str:
    return "" if value is None else f"{float(value):g}"  # type: ignore[arg-type]


def _flag(value: bool) -> str:
    return "yes" if value else "no"


def _table(lines: list[tuple[str, ...]]) -> None:
    """Tab-separated rows under a header: easy to read with ``column -t`` and to cut."""
    out = sys.stdout
    for line in lines:
        out.write("\t".join(line) + "\n")
    out.flush()
