"""``tidykb onto ...``: edit the ontology and the semantic map (``reasoner.ontology_edit``), show, export.

Every edit is checked by HermiT (OWL consistency) and the SHACL shapes before it is written; a rejected
edit prints one line on stderr, exits 1 and leaves the store unchanged. An unknown name exits 2 and names
the nearest known ones. See ``docs/ontology-editing.md``.
"""
from __future__ import annotations

import argparse
import sys

from kb.errors import EXIT_OK
from tidykb.cli._common import note, open_output, store_from


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "onto", help="edit the ontology and the semantic map (checked by HermiT and SHACL)",
        description="Edit the ontology (classes) and the semantic map (furniture, regions, doors) through "
                    "owlready2. Each edit is checked for OWL consistency (HermiT) and against the SHACL shapes "
                    "before it is committed; a rejected edit says why and changes nothing.")
    verbs = parser.add_subparsers(dest="onto_verb", metavar="ACTION", required=True,
                                  parser_class=type(parser))

    p = verbs.add_parser("add-class", help="add a class under one or more parents",
                         description="Add tidy:NAME as a subclass of each --parent.")
    p.add_argument("name", metavar="NAME", help="the local name, CamelCase (e.g. CoffeeMug -> tidy:CoffeeMug)")
    p.add_argument("--parent", metavar="P", action="append", default=[], required=True,
                   help="a parent class (tidy:Cup, Cup, or its label); repeatable")
    p.add_argument("--label", metavar="L", help="rdfs:label (default: from the name, 'coffee mug')")
    p.add_argument("--comment", metavar="TEXT", help="rdfs:comment")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--portable", dest="portable", action="store_const", const=True, default=None,
                       help="also a subclass of tidy:PortableObject (put away by the robot)")
    group.add_argument("--not-portable", dest="portable", action="store_const", const=False,
                       help="also a subclass of tidy:NonPortableObject")
    p.set_defaults(func=run_add_class)

    p = verbs.add_parser("add-furniture", help="add a piece of furniture to the semantic map",
                         description="Add tidyid:furniture/ID. An openable container (fridge, cupboard) gets a "
                                     "closed door tidyid:door/ID unless --door names its doors.")
    p.add_argument("id", metavar="ID")
    p.add_argument("--class", dest="cls", metavar="C", required=True, help="a furniture class (tidy:Refrigerator)")
    _pose_args(p)
    p.add_argument("--label", metavar="L", help="rdfs:label (default: ID)")
    p.add_argument("--room", metavar="ROOM", help="the room it is tidy:isInsideOf (an existing tidy:Room)")
    p.add_argument("--door", metavar="DOOR_ID", action="append", default=None,
                   help="a closed door tidyid:door/DOOR_ID to add with it; repeatable")
    p.set_defaults(func=run_add_furniture)

    p = verbs.add_parser("add-region", help="add a region inside or on top of a piece of furniture",
                         description="Add tidyid:region/ID, tidy:isInsideOf (inside) or tidy:isOnTopOf (on_top) "
                                     "its parent: a piece of furniture (or a region, for a spot on a shelf).")
    p.add_argument("id", metavar="ID")
    p.add_argument("--parent", metavar="FURNITURE", required=True)
    p.add_argument("--relation", required=True, choices=("inside", "on_top"))
    p.add_argument("--class", dest="cls", metavar="C", default=None,
                   help="a region class (default: tidy:Compartment inside, tidy:SurfaceArea on top)")
    _pose_args(p)
    p.add_argument("--label", metavar="L", help="rdfs:label (default: ID)")
    p.set_defaults(func=run_add_region)

    p = verbs.add_parser("set-door", help="add a door to a container or change its state",
                         description="Create or update tidyid:door/ID as a door of --container. An angle alone "
                                     "decides the state; --open alone opens it fully; --closed sets angle 0.")
    p.add_argument("id", metavar="ID")
    p.add_argument("--container", metavar="C", required=True, help="the piece of furniture it belongs to")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--open", dest="is_open", action="store_const", const=True, default=None)
    group.add_argument("--closed", dest="is_open", action="store_const", const=False)
    p.add_argument("--angle", metavar="A", type=float, default=None, help="opening angle, radians (0 = closed)")
    p.set_defaults(func=run_set_door)

    p = verbs.add_parser("remove", help="remove a class or an individual",
                         description="Remove a class (refused while it has subclasses or individuals) or an "
                                     "individual (refused while regions or doors depend on it), unless --cascade.")
    p.add_argument("name", metavar="IRI|NAME")
    p.add_argument("--cascade", action="store_true", help="also remove the subclasses, individuals and dependants")
    p.set_defaults(func=run_remove)

    p = verbs.add_parser("show", help="show a class or an individual",
                         description="A class: parents, children, annotations, restrictions. An individual: "
                                     "types and properties.")
    p.add_argument("name", metavar="NAME")
    p.set_defaults(func=run_show)

    p = verbs.add_parser("reset", help="go back to the packaged ontology, dropping your class edits",
                         description="Replace the store's ontology with the packaged tidy.ttl (edits made with "
                                     "add-class or remove are kept otherwise: nothing else rewrites them).")
    p.set_defaults(func=run_reset)

    p = verbs.add_parser("export", help="export the ontology as Turtle or RDF/XML (opens in Protégé)",
                         description="Write the store's ontology as one OWL document: Turtle (.ttl) or RDF/XML "
                                     "(.owl, .rdf), with an owl:Ontology header, declarations and prefixes.")
    p.add_argument("-o", "--output", metavar="FILE", required=True, help="FILE.ttl, FILE.owl, or - for stdout")
    p.add_argument("--format", metavar="FMT", default=None, help="ttl or rdf (default: from FILE; Turtle for -)")
    p.add_argument("--include-map", action="store_true",
                   help="also the semantic map's individuals (as owl:NamedIndividual)")
    p.set_defaults(func=run_export)


def _pose_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose", nargs=4, type=float, metavar=("X", "Y", "Z", "YAW"), required=True,
                   help="centre in the map frame (m) and yaw (rad)")
    p.add_argument("--extent", nargs=3, type=float, metavar=("HX", "HY", "HZ"), required=True,
                   help="half sizes along its own axes (m, > 0)")


def _api():
    from reasoner import ontology_edit  # owlready2 and pyshacl are slow to import: only this verb needs them

    return ontology_edit


def _done(message: str) -> int:
    print(message)
    return EXIT_OK


def run_add_class(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        result = _api().add_class(store, args.name, args.parent, label=args.label, comment=args.comment,
                                  portable=args.portable)
    return _done(result.message)


def run_add_furniture(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        result = _api().add_furniture(store, args.id, args.cls, args.pose, args.extent, label=args.label,
                                      room=args.room, doors=args.door)
    return _done(result.message)


def run_add_region(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        result = _api().add_region(store, args.id, args.parent, args.relation, args.pose, args.extent,
                                   cls=args.cls, label=args.label)
    return _done(result.message)


def run_set_door(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        result = _api().set_door(store, args.id, args.container, is_open=args.is_open, angle=args.angle)
    return _done(result.message)


def run_remove(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        result = _api().remove(store, args.name, cascade=args.cascade)
    return _done(result.message)


def run_reset(args: argparse.Namespace) -> int:
    from kb import bootstrap, graphs

    with store_from(args) as store:
        edited = bootstrap.is_edited(store, graphs.ONTOLOGY)
        bootstrap.ensure_ontology(store, force=True)
    return _done("ontology reset to the packaged tidy.ttl" + (" (your edits are gone)" if edited else ""))


def run_show(args: argparse.Namespace) -> int:
    with store_from(args) as store:
        description = _api().show(store, args.name)
    sys.stdout.write("\n".join(description.lines()) + "\n")
    return EXIT_OK


def run_export(args: argparse.Namespace) -> int:
    api = _api()
    # On stdout there is no extension to go by: Turtle, as `tidykb map export -o -` writes.
    fmt = api.export_format(args.output, args.format or ("ttl" if args.output == "-" else None))
    with store_from(args) as store:
        data = api.export(store, fmt, include_map=args.include_map)
    with open_output(args.output) as out:
        out.write(data)
    if args.output not in (None, "-"):
        note(args, f"wrote {args.output} ({api.EXPORT_FORMATS[fmt]}, {len(data)} bytes)")
    return EXIT_OK
