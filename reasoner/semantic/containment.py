"""Containment on the semantic map: which region a point is in, what holds that region, and the planning
facts of each spot (OPERABLE, ACCESSIBLE, OCCUPIED).

The work is split by what each tool is good at:

* the candidate boxes, the containment chains (the transitive closure of ``tidy:isInsideOf`` /
  ``tidy:isOnTopOf``, sub-properties of ``tidy:isContainedIn``) and OPERABLE / ACCESSIBLE come from SPARQL
  property paths over the semantic-map graph (``queries/regions.rq``, ``region_containers.rq``,
  ``spot_facts.rq``), so they follow the ontology and a hand-written map as much as the exported one;
* whether points lie in oriented boxes is numpy, all points against all boxes at once (SPARQL has no
  trigonometry for a box's yaw);
* OCCUPIED joins the two: the latest patrol's detections (``latest_patrol_detections.rq``) tested
  against the spots' boxes.

A box test takes a tolerance (metres) added to each half size: detections are noisy and an object resting
on a shelf has its centre a few centimetres inside the box at best.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np
from pyoxigraph import NamedNode

from kb import graphs, memory
from kb.errors import UsageError
from kb.queries import expand_iri, select
from kb.store import Store, to_python
from kb.vocab import tidy

class _Seen(Protocol):
    cls: str
    obj: str | None
    position: tuple[float, float, float]


S = TypeVar("S", bound=_Seen)

#: Metres added to every half size in a box test.
DEFAULT_TOLERANCE = 0.02
#: Half size, along x and y, given to a spot written as a bare position (no extent).
POINT_SPOT_HALF = 0.1


# -- geometry ---------------------------------------------------------------------------------------------
def points_in_boxes(points: np.ndarray | Sequence[Sequence[float]], centers: np.ndarray, yaws: np.ndarray,
                    halves: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
    """``inside[i, j]``: point ``i`` lies in oriented box ``j`` (centre, yaw about z, half sizes), each half
    size grown by ``tolerance``. ``points`` (m, 3), ``centers`` (n, 3), ``yaws`` (n,), ``halves`` (n, 3);
    an infinite half size leaves that axis unbounded."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    h = np.asarray(halves, dtype=float).reshape(-1, 3) + tolerance
    cos, sin = np.cos(yaws), np.sin(yaws)
    d = p[:, None, :] - c[None, :, :]  # (m, n, 3)
    # Into each box's own axes: rotate the offset by -yaw.
    u = cos * d[..., 0] + sin * d[..., 1]
    v = -sin * d[..., 0] + cos * d[..., 1]
    w = d[..., 2]
    with np.errstate(invalid="ignore"):  # inf - inf for an unbounded axis of a box centred at nan z
        return (np.abs(u) <= h[:, 0]) & (np.abs(v) <= h[:, 1]) & ((np.abs(w) <= h[:, 2]) | np.isinf(h[:, 2]))


@dataclass(frozen=True)
class Boxes:
    """Oriented boxes of the map, as arrays (one row per node, in IRI order)."""

    iris: tuple[str, ...]
    labels: tuple[str | None, ...]
    classes: tuple[str | None, ...]
    centers: np.ndarray  # (n, 3); z is 0 where the map gives none (its z half size is then infinite)
    yaws: np.ndarray  # (n,)
    halves: np.ndarray  # (n, 3)

    def __len__(self) -> int:
        return len(self.iris)

    def contains(self, points: np.ndarray | Sequence[Sequence[float]],
                 tolerance: float = DEFAULT_TOLERANCE) -> np.ndarray:
        """(m, n) booleans: point i in box j."""
        return points_in_boxes(points, self.centers, self.yaws, self.halves, tolerance)

    def innermost(self, points: np.ndarray | Sequence[Sequence[float]], tolerance: float = DEFAULT_TOLERANCE,
                  depth: Sequence[int] | None = None) -> list[int | None]:
        """For each point, the index of the smallest box it lies in (a spot before its shelf before the
        fridge), or None. Ties: the deeper node (``depth``, its number of containers: a region's only spot
        has the region's very box), then the nearer centre (neighbouring spots, within the tolerance)."""
        inside = self.contains(points, tolerance)
        if not len(self):
            return [None] * inside.shape[0]
        volume = np.prod(self.halves, axis=1)  # an unbounded box is infinite: it comes last
        rank = np.unique(volume, return_inverse=True)[1].reshape(-1)  # equal volumes share a rank
        shallow = np.zeros(len(self)) if depth is None else np.max(depth) - np.asarray(depth, dtype=float)
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        distance = np.linalg.norm(p[:, None, :2] - self.centers[None, :, :2], axis=2)
        # Lexicographic (volume, depth, distance) as one number: each step outweighs all that follow.
        score = rank * 1e8 + shallow * 1e5 + np.minimum(distance, 1e4)
        score = np.where(inside, score[None, :] if score.ndim == 1 else score, np.inf)
        best = np.argmin(score, axis=1)
        return [int(j) if inside[i, j] else None for i, j in enumerate(best)]


def load_boxes(store: Store, kind: str | NamedNode | None = tidy.Region, *,
               graph: NamedNode = graphs.SEMANTIC_MAP) -> Boxes:
    """The boxes of the nodes of class ``kind`` (or a subclass; None: every node with a position)."""
    rows = select(store, "regions", map=graph, kind=_iri(kind) if kind is not None else None).python_rows()
    n = len(rows)
    centers, yaws, halves = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))
    for i, r in enumerate(rows):
        z = r["z"]
        centers[i] = (r["x"], r["y"], 0.0 if z is None else z)
        yaws[i] = r["yaw"] or 0.0
        halves[i] = (POINT_SPOT_HALF if r["hx"] is None else r["hx"], POINT_SPOT_HALF if r["hy"] is None else r["hy"],
                     np.inf if z is None or r["hz"] is None else r["hz"])
    return Boxes(tuple(str(r["node"]) for r in rows), tuple(r["label"] for r in rows),  # type: ignore[misc]
                 tuple(r["class"] for r in rows), centers, yaws, halves)  # type: ignore[arg-type]


# -- containment chains -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Container:
    """A node that holds another, directly or through others: ``relation`` "inside", "on top of" or "in"."""

    iri: str
    label: str | None
    cls: str | None
    relation: str


def containers(store: Store, node: str | NamedNode | None = None, *,
               graph: NamedNode = graphs.SEMANTIC_MAP) -> dict[str, tuple[Container, ...]]:
    """Each node's containers, innermost first (of ``node`` only, when given): the closure from SPARQL."""
    rows = select(store, "region_containers", map=graph, node=_iri(node) if node is not None else None)
    chains: dict[str, list[Container]] = {}
    for r in rows.python_rows():  # already ordered by node, innermost container first
        chains.setdefault(str(r["node"]), []).append(
            Container(str(r["container"]), r["label"], r["class"], str(r["relation"])))  # type: ignore[arg-type]
    return {k: tuple(v) for k, v in chains.items()}


@dataclass(frozen=True)
class Location:
    """Where a point is: the innermost box it lies in (None: in none) and what holds that node."""

    point: tuple[float, float, float]
    node: str | None = None
    label: str | None = None
    cls: str | None = None
    chain: tuple[Container, ...] = ()

    def is_in(self, iri: str | NamedNode) -> bool:
        """True when the point is in this node or in anything that holds it."""
        target = _iri(iri)
        return self.node == target or any(c.iri == target for c in self.chain)


def locate(store: Store, points: Iterable[Sequence[float]], *, tolerance: float = DEFAULT_TOLERANCE,
           graph: NamedNode = graphs.SEMANTIC_MAP) -> list[Location]:
    """Locate many points at once: one box query, one vectorised test, one containment query."""
    pts = np.asarray(list(points), dtype=float).reshape(-1, 3)
    boxes = load_boxes(store, None, graph=graph)
    chains = containers(store, graph=graph)
    out = []
    depth = [len(chains.get(iri, ())) for iri in boxes.iris]
    for point, j in zip(pts, boxes.innermost(pts, tolerance, depth)):
        xyz = (float(point[0]), float(point[1]), float(point[2]))
        if j is None:
            out.append(Location(xyz))
        else:
            iri = boxes.iris[j]
            out.append(Location(xyz, iri, boxes.labels[j], boxes.classes[j], chains.get(iri, ())))
    return out


# -- planning facts ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sighting:
    """A detection of the latest patrol."""

    detection: str
    cls: str
    obj: str | None
    position: tuple[float, float, float]
    time: str
    episode: str | None = None  # the patrol it was made on


#: Sightings of one class within this distance (m) on one patrol are one object (seen from several stops).
SAME_OBJECT = 0.15


def merge_sightings(sightings: Sequence[S]) -> list[list[S]]:
    """Group one patrol's sightings into objects (greedy, by distance to the group's first): one class,
    the same instance when memory knows it, within ``SAME_OBJECT``."""
    groups: list[list[S]] = []
    for s in sightings:
        for g in groups:
            if g[0].cls == s.cls and s.obj == g[0].obj and math.dist(g[0].position, s.position) < SAME_OBJECT:
                g.append(s)
                break
        else:
            groups.append([s])
    return groups


@dataclass(frozen=True)
class SpotFacts:
    """The planning facts of one spot.

    operable: inside an openable container; accessible: reachable now (no door on the way, or it is open);
    occupied: the latest patrol saw another object in the spot's box (``occupants``).
    """

    iri: str
    label: str | None
    furniture: str | None
    operable: bool
    accessible: bool
    occupied: bool
    doors: tuple[str, ...] = ()
    occupants: tuple[Sighting, ...] = ()


def latest_patrol(store: Store, *, episode: str | NamedNode | None = None) -> list[Sighting]:
    """The detections of the latest patrol (or of ``episode``), oldest first."""
    rows = memory.ask(store, "latest_patrol_detections", episode=_iri(episode) if episode is not None else None)
    return [Sighting(str(r["detection"]), str(r["class"]), r["object"],  # type: ignore[arg-type]
                     (float(r["x"]), float(r["y"]), float(r["z"])), str(r["time"]),  # type: ignore[arg-type]
                     None if r.get("episode") is None else str(r["episode"]))
            for r in rows.python_rows()]


def occupants(boxes: Boxes, sightings: Sequence[Sighting], *, obj: str | NamedNode | None = None,
              tolerance: float = DEFAULT_TOLERANCE) -> dict[str, tuple[Sighting, ...]]:
    """For each box, the sightings inside it, less those of ``obj`` itself (it is not in its own way)."""
    others = [s for s in sightings if obj is None or s.obj != _iri(obj)]
    if not others or not len(boxes):
        return {iri: () for iri in boxes.iris}
    inside = boxes.contains(np.array([s.position for s in others]), tolerance)  # (sightings, boxes)
    return {iri: tuple(others[i] for i in np.flatnonzero(inside[:, j])) for j, iri in enumerate(boxes.iris)}


def spot_facts(store: Store, *, obj: str | NamedNode | None = None, kind: str | NamedNode = tidy.Spot,
               episode: str | NamedNode | None = None, tolerance: float = DEFAULT_TOLERANCE,
               graph: NamedNode = graphs.SEMANTIC_MAP) -> list[SpotFacts]:
    """OPERABLE, ACCESSIBLE and OCCUPIED for every spot (every node of class ``kind``), in IRI order.

    ``obj`` is the object to be put away: its own detections do not make a spot OCCUPIED.
    ``episode`` replaces the latest patrol as the source of OCCUPIED.
    """
    rows = select(store, "spot_facts", map=graph, kind=_iri(kind)).python_rows()
    boxes = load_boxes(store, kind, graph=graph)
    seen = occupants(boxes, latest_patrol(store, episode=episode), obj=obj, tolerance=tolerance)
    out = []
    for r in rows:
        iri = str(r["spot"])
        found = seen.get(iri, ())
        out.append(SpotFacts(iri, r["label"], r["furniture"], bool(r["operable"]),  # type: ignore[arg-type]
                             bool(r["accessible"]), bool(found),
                             tuple(str(r["doors"]).split()) if r["doors"] else (), found))
    return out


def _iri(term: str | NamedNode) -> str:
    if isinstance(term, NamedNode):
        return term.value
    try:
        return expand_iri(str(term))
    except ValueError as err:
        raise UsageError(f"{term!r}: {err}") from None


__all__ = ["points_in_boxes", "Boxes", "load_boxes", "Container", "containers", "Location", "locate",
           "Sighting", "SpotFacts", "latest_patrol", "merge_sightings", "SAME_OBJECT", "occupants", "spot_facts", "DEFAULT_TOLERANCE",
           "POINT_SPOT_HALF"]
