"""Goal poses from the KB: where each object being tidied can stand in each of its candidate regions now.

Reads the semantic map's region boxes (``queries/regions.rq``), the classes' typical geometry
(``queries/class_geometry.rq``) and the latest patrol's detections (``containment.latest_patrol``, merged
per object by ``containment.merge_sightings``), computes free space with ``reasoner.semantic.free_space`` and asserts the result in
``graphs.FREE_SPACE`` (replaced as a whole, one atomic write):

* a ``tidy:FreeSpace`` per region involved: its support area, the area its objects cover, how many;
* a ``tidy:CandidatePlacement`` per (object, candidate place): the cluster (``tidy:fromCluster``), the region,
  and the goal pose reserved for that object (the cluster mean moved to the nearest free pose within the
  cluster's spread) or ``tidy:hasRoom false``;

each ``prov:wasDerivedFrom`` the patrol and the semantic map. ``queries/candidate_placements.rq`` reads them
back for the task builder.

Reservations are made in rank order over all objects (every object's likeliest place first, then every
second place, ...), and each reserved pose is an obstacle for the next: any set of placements a plan picks
from the reserved poses fits together, so the planning domain needs no capacity arithmetic. The objects
being tidied stay obstacles where they stand (the plan may place another object there before picking them).
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np
from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.queries import select
from kb.store import Store
from kb.vocab import PROV, RDF, XSD, individual, tidy
from reasoner.semantic.containment import SAME_OBJECT, latest_patrol, merge_sightings
from reasoner.semantic.free_space import (DEFAULT_GEOMETRY, Geometry, Obstacle, Pose, Surface, covered_area,
                                          free_pose)

#: Earlier patrols whose objects still count as standing where they were (see ``patrol_objects``).
HISTORY = 2
#: An object counts as standing on a surface when its centre is within this height (m) above it.
ON_SURFACE = 0.45
#: The spread of a cluster (the radius a goal pose may move from its mean): this many standard deviations
#: of its widest horizontal axis, and at least MIN_SPREAD.
SPREAD_SIGMAS = 2.0
MIN_SPREAD = 0.15


@dataclass(frozen=True)
class SeenObject:
    """An object of the patrol: a class, where it stands, the detections of it."""

    cls: str
    position: tuple[float, float, float]
    detections: tuple[str, ...]


@dataclass(frozen=True)
class PlaceRequest:
    """A place an object may go: a placement cluster (or a region, for a commonsense place), its
    probability, and the point to aim for with the radius a goal pose may move from it."""

    place: str
    region: str
    probability: float
    near: tuple[float, float]
    spread: float
    cluster: str | None = None


@dataclass(frozen=True)
class ItemRequest:
    name: str
    cls: str
    position: tuple[float, float, float]
    detections: tuple[str, ...]
    places: tuple[PlaceRequest, ...]  # most probable first


@dataclass(frozen=True)
class GoalCandidate:
    item: str
    cls: str
    request: PlaceRequest
    pose: Pose | None

    @property
    def has_room(self) -> bool:
        return self.pose is not None


@dataclass
class GoalPlan:
    candidates: list[GoalCandidate] = field(default_factory=list)
    surfaces: dict[str, Surface] = field(default_factory=dict)
    obstacles: dict[str, list[Obstacle]] = field(default_factory=dict)
    episode: str | None = None


# -- reading the KB ---------------------------------------------------------------------------------------
def class_geometry(store: Store) -> dict[str, Geometry]:
    """Class IRI -> its typical geometry (the ontology's tidy:typicalShape / typicalSizeX..Z)."""
    return {str(r["class"]): Geometry(str(r["shape"] or "box"), (float(r["sx"]), float(r["sy"]), float(r["sz"])))  # type: ignore[arg-type]
            for r in select(store, "class_geometry").python_rows()}


def geometry_of(geometries: Mapping[str, Geometry], cls: str) -> Geometry:
    return geometries.get(cls, DEFAULT_GEOMETRY)


def region_surfaces(store: Store) -> tuple[dict[str, Surface], dict[str, str | None]]:
    """The support surface of every region that is not a cell of another (a spot of a shelf), and each
    map node's direct container (to walk from a spot up to its region)."""
    rows = select(store, "regions", kind=tidy.Region).python_rows()
    parent = {str(r["node"]): (str(r["parent"]) if r.get("parent") else None) for r in rows}
    regions = {str(r["node"]) for r in rows}
    out: dict[str, Surface] = {}
    for r in rows:
        node = str(r["node"])
        if parent[node] in regions or r["hx"] is None or r["hy"] is None:
            continue
        hz = float(r["hz"] or 0.0)  # type: ignore[arg-type]
        z = float(r["z"] or 0.0) - hz  # type: ignore[arg-type]
        out[node] = Surface((float(r["x"]), float(r["y"])), float(r["yaw"] or 0.0),  # type: ignore[arg-type]
                            (float(r["hx"]), float(r["hy"])), z, 2 * hz if hz > 0 else math.inf)  # type: ignore[arg-type]
    return out, parent


def region_of(node: str | None, surfaces: Mapping[str, Surface], parent: Mapping[str, str | None]) -> str | None:
    """The region (a key of ``surfaces``) that is ``node`` or holds it."""
    seen = set()
    while node is not None and node not in seen:
        if node in surfaces:
            return node
        seen.add(node)
        node = parent.get(node)
    return None


def _patrol_detections(store: Store, episode: str | None) -> tuple[list[SeenObject], str | None]:
    """One patrol's detections (the latest when ``episode`` is None) merged into objects, and its IRI."""
    sightings = latest_patrol(store, episode=episode)
    seen = [SeenObject(g[0].cls, tuple(np.mean([s.position for s in g], axis=0).tolist()),  # type: ignore[arg-type]
                       tuple(s.detection for s in g)) for g in merge_sightings(sightings)]
    patrol = sightings[0].episode if sightings and sightings[0].episode else episode
    return seen, patrol


def patrol_objects(store: Store, episode: str | None = None, history: int = HISTORY
                   ) -> tuple[list[SeenObject], str | None]:
    """What stands where: the latest patrol's (or ``episode``'s) objects, and those of the ``history``
    patrols before it that still count as standing (`still_standing`). The patrol's IRI comes second."""
    from reasoner.placement.patrols import patrols

    seen, patrol = _patrol_detections(store, episode)
    if history <= 0 or patrol is None:
        return seen, patrol
    episodes = [p.episode for p in patrols(store)]
    if patrol not in episodes:
        return seen, patrol
    i = episodes.index(patrol)
    latest = list(seen)
    for earlier in reversed(episodes[max(0, i - history):i]):
        seen.extend(still_standing(latest, seen, _patrol_detections(store, earlier)[0]))
    return seen, patrol


def still_standing(latest: Sequence[SeenObject], seen: Sequence[SeenObject],
                   earlier: Sequence[SeenObject]) -> list[SeenObject]:
    """The objects of an ``earlier`` patrol that still count as standing where they were: nothing of their
    class in ``seen`` (the latest patrol's objects and those kept so far) near them, and not accounted
    for by the ``latest`` patrol. An object hidden behind another on one patrol is still there. But where
    the latest patrol saw at least as many objects of the class at new spots (none of the earlier
    patrol's near them) as there are such unmatched earlier ones, those were moved: the object being
    tidied was seen in its usual place before it was left out, and its ghost there would fill the very
    spot it goes back to (both potted plants are kept in one tight spot). Where fewer arrived, which ones
    moved is unknown, and all are kept: a ghost only costs free space."""
    out = []
    for cls in sorted({o.cls for o in earlier}):
        before = [o for o in earlier if o.cls == cls]
        ghosts = [o for o in before
                  if not any(s.cls == cls and math.dist(s.position, o.position) < SAME_OBJECT for s in seen)]
        arrived = [s for s in latest if s.cls == cls
                   and not any(math.dist(s.position, o.position) < SAME_OBJECT for o in before)]
        if len(arrived) < len(ghosts):
            out.extend(ghosts)
    return out


def cluster_spread(covariance: np.ndarray) -> float:
    """SPREAD_SIGMAS standard deviations of the cluster's widest horizontal axis, at least MIN_SPREAD."""
    cov = np.asarray(covariance, dtype=float)
    if cov.ndim == 0:
        var = float(cov)
    elif cov.ndim == 1:
        var = float(np.max(cov[:2]))
    else:
        var = float(np.max(np.linalg.eigvalsh(cov[:2, :2])))
    return max(MIN_SPREAD, SPREAD_SIGMAS * math.sqrt(max(var, 0.0)))


# -- reserving goal poses ---------------------------------------------------------------------------------
def on_surface(surface: Surface, position: Sequence[float], radius: float) -> bool:
    """An object centred at ``position`` stands on (or overhangs) the surface: not above the room over it
    (a shelf level's: what stands on the shelf's top is on the top, not on the level under it)."""
    u, v = surface.to_local(np.array(position[:2]))[0]
    return (abs(u) <= surface.half[0] + radius and abs(v) <= surface.half[1] + radius
            and -0.05 <= position[2] - surface.z <= min(ON_SURFACE, surface.height))


def reserve(items: Sequence[ItemRequest], seen: Sequence[SeenObject], surfaces: Mapping[str, Surface],
            geometries: Mapping[str, Geometry]) -> GoalPlan:
    """A goal pose for each (item, place), reserved in rank order (see the module's doc)."""
    plan = GoalPlan(surfaces=dict(surfaces))
    wanted = {p.region for i in items for p in i.places if p.region in surfaces}
    for rid in sorted(wanted):
        s = surfaces[rid]
        plan.obstacles[rid] = [Obstacle.seen(o.position[0], o.position[1], geometry_of(geometries, o.cls),
                                             name=o.cls.rsplit("#", 1)[-1])
                               for o in seen if on_surface(s, o.position, geometry_of(geometries, o.cls).radius)]
    found: dict[tuple[str, str], GoalCandidate] = {}
    for rank in range(max((len(i.places) for i in items), default=0)):
        for item in items:
            if rank >= len(item.places):
                continue
            req = item.places[rank]
            surface = surfaces.get(req.region)
            geometry = geometry_of(geometries, item.cls)
            pose = None
            if surface is not None:
                pose = free_pose(surface, geometry, plan.obstacles[req.region], req.near, req.spread)
            if pose is not None:
                plan.obstacles[req.region].append(Obstacle.placed(pose.x, pose.y, pose.yaw, geometry, name=item.name))
            found[(item.name, req.place)] = GoalCandidate(item.name, item.cls, req, pose)
    plan.candidates = [found[(i.name, p.place)] for i in items for p in i.places]
    return plan


# -- facts ------------------------------------------------------------------------------------------------
def _double(v: float) -> Literal:
    return Literal(repr(float(v)), datatype=XSD.double)


def plan_triples(plan: GoalPlan, *, generated: datetime | None = None) -> list[Triple]:
    """The free-space and candidate-placement facts of ``plan``."""
    when = (generated or datetime.now(timezone.utc)).strftime("%Y-%m-%dT%H:%M:%SZ")
    stamp = Literal(when, datatype=XSD.dateTime)
    sources = [NamedNode(plan.episode)] if plan.episode else []
    sources.append(graphs.SEMANTIC_MAP)
    out: list[Triple] = []

    def provenance(node: NamedNode) -> None:
        out.append(Triple(node, PROV.generatedAtTime, stamp))
        out.extend(Triple(node, PROV.wasDerivedFrom, s) for s in sources)

    for rid, obstacles in sorted(plan.obstacles.items()):
        s = plan.surfaces[rid]
        node = individual("free-space/" + _safe(rid.rsplit("/", 1)[-1]))
        patrol_obstacles = [o for o in obstacles if o not in _reserved(plan, rid)]
        out += [Triple(node, RDF.type, tidy.FreeSpace), Triple(node, tidy.ofRegion, NamedNode(rid)),
                Triple(node, tidy.supportArea, _double(s.area)),
                Triple(node, tidy.coveredArea, _double(covered_area(s, patrol_obstacles))),
                Triple(node, tidy.obstacleCount, Literal(str(len(patrol_obstacles)), datatype=XSD.integer))]
        provenance(node)
    for c in plan.candidates:
        node = individual(f"candidate-placement/{_safe(c.item)}-{_safe(c.request.place.rsplit('/', 1)[-1])}")
        out += [Triple(node, RDF.type, tidy.CandidatePlacement), Triple(node, tidy.forItem, Literal(c.item)),
                Triple(node, tidy.forClass, NamedNode(c.cls)), Triple(node, tidy.inRegion, NamedNode(c.request.region)),
                Triple(node, tidy.hasRoom, Literal("true" if c.has_room else "false", datatype=XSD.boolean)),
                Triple(node, tidy.placementProbability, _double(c.request.probability))]
        if c.request.cluster:
            out.append(Triple(node, tidy.fromCluster, NamedNode(c.request.cluster)))
        if c.pose is not None:
            out += [Triple(node, tidy.x, _double(c.pose.x)), Triple(node, tidy.y, _double(c.pose.y)),
                    Triple(node, tidy.z, _double(c.pose.z)), Triple(node, tidy.yaw, _double(c.pose.yaw)),
                    Triple(node, tidy.offsetFromMean, _double(c.pose.offset))]
        provenance(node)
    return out


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def _reserved(plan: GoalPlan, rid: str) -> list[Obstacle]:
    names = {c.item for c in plan.candidates}
    return [o for o in plan.obstacles.get(rid, []) if o.name in names]


def assert_plan(store: Store, plan: GoalPlan) -> int:
    """Replace ``graphs.FREE_SPACE`` with the plan's facts (one atomic write); the number of triples."""
    return store.replace_graph(graphs.FREE_SPACE, plan_triples(plan))


__all__ = ["SeenObject", "PlaceRequest", "ItemRequest", "GoalCandidate", "GoalPlan", "class_geometry",
           "geometry_of", "region_surfaces", "region_of", "patrol_objects", "still_standing", "cluster_spread", "reserve",
           "plan_triples", "assert_plan", "SPREAD_SIGMAS", "MIN_SPREAD"]
