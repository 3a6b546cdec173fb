"""The semantic map: furniture, regions, spots and doors of a home as triples in ``graphs.SEMANTIC_MAP``.

Two sources, one shape of data:

* the simulated home (``sim.world.load_home()``): :func:`semantic_map_triples` / :func:`export_semantic_map`;
* a map written by hand in Turtle for a real home (``ontologies/examples/apartment.ttl``,
  ``docs/semantic-map.md``): :func:`load_semantic_map`.

Both are checked against the SHACL shapes before anything is written, and written atomically (the graph is
replaced as a whole). What the exporter writes (all numbers ``xsd:double``, map frame, metres, radians)::

    tidyid:room/<home>            a tidy:Room ; rdfs:label ; tidy:x y z halfX halfY halfZ (the room's box)
    tidyid:furniture/<id>         a tidy:<class> ; rdfs:label ; tidy:isInsideOf the room ;
                                  tidy:x y z yaw (box centre) ; tidy:halfX halfY halfZ ; tidy:hasDoor <door>
    tidyid:region/<id>            a tidy:ShelfLevel | tidy:Compartment | tidy:SurfaceArea ; rdfs:label ;
                                  tidy:isInsideOf | tidy:isOnTopOf the furniture ; tidy:x y z yaw halfX halfY halfZ
    tidyid:spot/<region id>-<k>   a tidy:Spot ; rdfs:label "<region id>-<k>" ; tidy:isInsideOf the region ;
                                  tidy:x y z yaw halfX halfY halfZ (a cell of the region's box)
    tidyid:door/<id>              a tidy:Door ; rdfs:label ; tidy:hingeX Y Z ; tidy:hingeAxisX Y Z ;
                                  tidy:openingAngle ; tidy:maxOpeningAngle ; tidy:isOpen

Only direct links are written; the closure (a spot is inside the fridge because its shelf is) is left to
the ontology (``tidy:isInsideOf`` is transitive) and to SPARQL property paths in the queries.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING

from pyoxigraph import Literal, NamedNode, RdfFormat, Triple

from kb import bootstrap, graphs
from kb.errors import InputError, UsageError
from kb.queries import run_query, select
from kb.store import Store, parse_rdf
from kb.vocab import ID_BASE, RDF, RDFS, XSD, individual, tidy

if TYPE_CHECKING:  # sim.world needs PyYAML only, but the reasoner should not import the simulator eagerly
    from sim.world import Door, Furniture, Home, Region

#: A spot is a cell of a region about this wide and deep (m): room for one object, a few cm of margin.
SPOT_SIZE = 0.3
#: A door counts as open (tidy:isOpen) from this angle (rad): wide enough for the arm to reach inside.
OPEN_ANGLE = 1.0

# The sim's region kinds, as the ontology's region classes. A kind not listed falls back on its relation:
# "on_top" -> a surface area, "inside" -> a compartment.
REGION_CLASSES: dict[str, str] = {
    "FridgeShelf": "ShelfLevel", "CupboardInside": "ShelfLevel", "ShelfLevel": "ShelfLevel",
    "SinkBasin": "Compartment", "BinInside": "Compartment",
    "CounterTop": "SurfaceArea", "TableTop": "SurfaceArea", "DeskTop": "SurfaceArea", "ShelfTop": "SurfaceArea",
    "SofaSeat": "SurfaceArea",
}
_RELATION_CLASSES = {"on_top": "SurfaceArea", "inside": "Compartment"}
_RELATIONS = {"on_top": tidy.isOnTopOf, "inside": tidy.isInsideOf}

# Numeric properties of the map. A hand-written map may spell them as plain Turtle decimals (1.35, which
# is xsd:decimal) or integers; the shapes want xsd:double, so load_semantic_map converts them first.
NUMERIC_PROPERTIES = frozenset(getattr(tidy, n) for n in (
    "x", "y", "z", "yaw", "halfX", "halfY", "halfZ", "hingeX", "hingeY", "hingeZ", "hingeAxisX", "hingeAxisY",
    "hingeAxisZ", "openingAngle", "maxOpeningAngle"))
_CONVERTIBLE = frozenset(t.value for t in (XSD.decimal, XSD.integer, XSD.float))


# -- IRIs -------------------------------------------------------------------------------------------------
#: Prefixes for writing a map in Turtle: ``furniture:fridge`` rather than ``<https://w3id.org/tidykb/id/furniture/fridge>``
#: (a prefixed name may not hold a "/", so ``tidyid:furniture/fridge`` is not Turtle).
MAP_PREFIXES: dict[str, str] = {kind: f"{ID_BASE}{kind}/" for kind in ("room", "furniture", "region", "spot", "door")}


def room_iri(name: str) -> NamedNode:
    return individual(f"room/{name}")


def furniture_iri(furniture_id: str) -> NamedNode:
    return individual(f"furniture/{furniture_id}")


def region_iri(region_id: str) -> NamedNode:
    return individual(f"region/{region_id}")


def spot_iri(region_id: str, index: int) -> NamedNode:
    return individual(f"spot/{region_id}-{index}")


def door_iri(door_id: str) -> NamedNode:
    return individual(f"door/{door_id}")


# -- from the sim's world description ---------------------------------------------------------------------
def _double(value: float) -> Literal:
    # Rounded to the micrometre: the world file's numbers, without float noise from the spot arithmetic.
    return Literal(float(round(value, 6)))


def _box(node: NamedNode, center: Iterable[float], half: Iterable[float], yaw: float | None) -> list[Triple]:
    x, y, z = center
    hx, hy, hz = half
    out = [Triple(node, tidy.x, _double(x)), Triple(node, tidy.y, _double(y)), Triple(node, tidy.z, _double(z)),
           Triple(node, tidy.halfX, _double(hx)), Triple(node, tidy.halfY, _double(hy)),
           Triple(node, tidy.halfZ, _double(hz))]
    if yaw is not None:
        out.append(Triple(node, tidy.yaw, _double(yaw)))
    return out


def _class(name: str, what: str) -> NamedNode:
    try:
        return getattr(tidy, name)
    except AttributeError as err:
        raise InputError(f"{what}: {err}") from None


def spot_cells(region: "Region", size: float = SPOT_SIZE) -> list[tuple[tuple[float, float, float],
                                                                        tuple[float, float, float]]]:
    """The region's box cut into a grid of about ``size`` x ``size`` cells: (centre, half extents) each,
    row by row from the region's own -y (front) side, left to right along its x axis."""
    hx, hy, hz = region.half_extents
    nx, ny = max(1, round(2 * hx / size)), max(1, round(2 * hy / size))
    cells = []
    for j in range(ny):
        for i in range(nx):
            u = -hx + (2 * i + 1) * hx / nx
            v = -hy + (2 * j + 1) * hy / ny
            cells.append((region.to_world(u, v, region.center[2]), (hx / nx, hy / ny, hz)))
    return cells


def _furniture_triples(f: "Furniture", room: NamedNode) -> list[Triple]:
    node = furniture_iri(f.id)
    x, y, yaw = f.pose
    width, depth, height = f.size
    out = [Triple(node, RDF.type, _class(f.cls, f"furniture {f.id}")), Triple(node, RDFS.label, Literal(f.id)),
           Triple(node, tidy.isInsideOf, room)]
    out += _box(node, (x, y, height / 2), (width / 2, depth / 2, height / 2), yaw)
    return out


def _region_triples(region: "Region") -> list[Triple]:
    node = region_iri(region.id)
    if region.relation not in _RELATIONS:
        raise InputError(f"region {region.id}: unknown relation {region.relation!r} (inside or on_top)")
    cls = REGION_CLASSES.get(region.kind, _RELATION_CLASSES[region.relation])
    out = [Triple(node, RDF.type, getattr(tidy, cls)), Triple(node, RDFS.label, Literal(region.id)),
           Triple(node, _RELATIONS[region.relation], furniture_iri(region.furniture))]
    out += _box(node, region.center, region.half_extents, region.yaw)
    for k, (center, half) in enumerate(spot_cells(region), start=1):
        spot = spot_iri(region.id, k)
        out += [Triple(spot, RDF.type, tidy.Spot), Triple(spot, RDFS.label, Literal(f"{region.id}-{k}")),
                Triple(spot, tidy.isInsideOf, node)]
        out += _box(spot, center, half, region.yaw)
    return out


def _door_triples(door: "Door", angle: float) -> list[Triple]:
    node = door_iri(door.id)
    lo, hi = door.range
    angle = min(max(float(angle), lo), hi)
    out = [Triple(furniture_iri(door.furniture), tidy.hasDoor, node), Triple(node, RDF.type, tidy.Door),
           Triple(node, RDFS.label, Literal(door.id)),
           Triple(node, tidy.isOpen, Literal(angle >= OPEN_ANGLE)),
           Triple(node, tidy.openingAngle, _double(angle)), Triple(node, tidy.maxOpeningAngle, _double(hi))]
    for name, value in zip(("hingeX", "hingeY", "hingeZ"), door.hinge_pos):
        out.append(Triple(node, getattr(tidy, name), _double(value)))
    for name, value in zip(("hingeAxisX", "hingeAxisY", "hingeAxisZ"), door.axis):
        out.append(Triple(node, getattr(tidy, name), _double(value)))
    return out


def semantic_map_triples(home: "Home | None" = None, *,
                         door_angles: Mapping[str, float] | None = None) -> list[Triple]:
    """The semantic map of the sim's home (default: ``sim.world.load_home()``).

    ``door_angles`` gives the current hinge angle of doors by id (e.g. from ``HomeEnv.door_angle``);
    a door not named is shut (angle 0), as the sim starts.
    """
    if home is None:
        from sim.world import load_home

        home = load_home()
    angles = dict(door_angles or {})
    unknown = sorted(set(angles) - {d.id for d in home.doors})
    if unknown:
        raise UsageError(f"no door {unknown[0]!r} in home {home.name!r}; doors: "
                         f"{', '.join(d.id for d in home.doors)}")
    room = room_iri(home.name)
    width, depth = home.room_size
    height = float(home.room.get("wall_height", 2.5))
    out = [Triple(room, RDF.type, tidy.Room), Triple(room, RDFS.label, Literal(home.name))]
    out += _box(room, (width / 2, depth / 2, height / 2), (width / 2, depth / 2, height / 2), 0.0)
    for f in home.furniture:
        out += _furniture_triples(f, room)
        for region in f.regions:
            out += _region_triples(region)
        if f.door is not None:
            out += _door_triples(f.door, angles.get(f.door.id, 0.0))
    return out


def export_semantic_map(store: Store, home: "Home | None" = None, *,
                        door_angles: Mapping[str, float] | None = None,
                        graph: NamedNode = graphs.SEMANTIC_MAP) -> int:
    """Replace the store's semantic-map graph with the sim home's map. Returns the number of triples.

    The map is validated (SHACL) first; the ontology and shapes are put into the store where missing,
    because the map queries read the class hierarchy from the ontology graph.
    """
    triples = semantic_map_triples(home, door_angles=door_angles)
    check(triples, "semantic map of the simulated home")
    bootstrap.ensure_ontology(store)
    return store.replace_graph(graph, triples)


# -- a map written by hand ----------------------------------------------------------------------------------
def as_doubles(triples: Iterable[Triple]) -> list[Triple]:
    """Numbers of the map's numeric properties as xsd:double (Turtle's ``1.35`` is an xsd:decimal)."""
    out = []
    for t in triples:
        o = t.object
        if t.predicate in NUMERIC_PROPERTIES and isinstance(o, Literal) and o.datatype.value in _CONVERTIBLE:
            try:
                t = Triple(t.subject, t.predicate, Literal(float(o.value)))
            except ValueError:
                pass  # left as it is; SHACL reports it
        out.append(t)
    return out


def parse_semantic_map(data: bytes, fmt: RdfFormat = RdfFormat.TURTLE, *, source: str = "<input>") -> list[Triple]:
    """Parse and validate a hand-written map; raises ``InputError`` / ``ValidationError`` (one line)."""
    quads = parse_rdf(data, fmt, source=source, graph=graphs.SEMANTIC_MAP)
    triples = as_doubles(q.triple for q in quads)
    if not any(t.predicate == RDF.type for t in triples):
        raise InputError("the map holds no typed individuals (furniture, regions, doors)", source=source)
    check(triples, source)
    return triples


def load_semantic_map(store: Store, data: bytes, fmt: RdfFormat = RdfFormat.TURTLE, *, source: str = "<input>",
                      graph: NamedNode = graphs.SEMANTIC_MAP) -> int:
    """Replace the semantic-map graph with a hand-written map, after SHACL validation; atomic.

    A syntax error or a violation raises before anything is written, so the store is unchanged.
    Returns the number of triples written.
    """
    triples = parse_semantic_map(data, fmt, source=source)
    bootstrap.ensure_ontology(store)
    return store.replace_graph(graph, triples)


def check(triples: list[Triple], what: str) -> None:
    """SHACL-validate a map; raises ``ValidationError`` (one line, every violation attached)."""
    from kb.validation import require_valid  # pyshacl is slow to import; only writes need it

    require_valid(triples, what=what)


# -- doors --------------------------------------------------------------------------------------------------
def doors(store: Store, *, graph: NamedNode = graphs.SEMANTIC_MAP) -> list[dict[str, object]]:
    """The doors of the map: ``door``, ``label``, ``container``, ``open``, ``angle``, ``max_angle``, hinge."""
    return select(store, "doors", map=graph).python_rows()


def resolve_door(store: Store, door: str, *, graph: NamedNode = graphs.SEMANTIC_MAP) -> str:
    """A door's IRI from its IRI, ``tidyid:door/NAME``, ``door/NAME``, ``NAME`` or its label."""
    rows = doors(store, graph=graph)
    local = door.removeprefix("tidyid:")
    wanted = {door, ID_BASE + local, f"{ID_BASE}door/{local}"}  # strings: a label need not be an IRI
    for row in rows:
        if row["door"] in wanted or row["label"] == door:
            return str(row["door"])
    known = ", ".join(str(r["label"] or r["door"]) for r in rows) or "none"
    raise UsageError(f"no door {door!r} in the semantic map; doors: {known}")


def set_door_state(store: Store, door: str, *, open: bool | None = None, angle: float | None = None,
                   graph: NamedNode = graphs.SEMANTIC_MAP) -> tuple[bool, float]:
    """Open or shut a door in the map (one atomic update of tidy:isOpen and tidy:openingAngle).

    Give ``open`` or ``angle`` or both: an angle alone decides the state (open from ``OPEN_ANGLE``); ``open``
    alone moves the door to its maximum opening angle (or ``OPEN_ANGLE``) or to 0. Returns (open, angle).
    """
    if open is None and angle is None:
        raise UsageError("set_door_state: give open=True/False or an angle")
    iri = resolve_door(store, door, graph=graph)
    row = next(r for r in doors(store, graph=graph) if r["door"] == iri)
    if angle is None:
        angle = float(row["max_angle"] if row["max_angle"] is not None else OPEN_ANGLE) if open else 0.0
    angle = float(angle)
    if not math.isfinite(angle) or angle < 0:
        raise UsageError(f"door {row['label'] or iri}: the angle must be a number >= 0 (radians), not {angle}")
    if open is None:
        open = angle >= OPEN_ANGLE
    elif open != (angle >= OPEN_ANGLE):
        raise UsageError(f"door {row['label'] or iri}: {angle} rad is not {'open' if open else 'shut'} "
                         f"(a door is open from {OPEN_ANGLE} rad)")
    run_query(store, "set_door_state", map=graph, door=iri, open=open, angle=angle)
    return open, angle


__all__ = ["semantic_map_triples", "export_semantic_map", "parse_semantic_map", "load_semantic_map",
           "as_doubles", "check", "spot_cells", "doors", "resolve_door", "set_door_state", "room_iri", "furniture_iri",
           "region_iri", "spot_iri", "door_iri", "REGION_CLASSES", "SPOT_SIZE", "OPEN_ANGLE", "MAP_PREFIXES"]
