"""KB -> `TidyTask`: the planning problem of tidying the misplaced objects, built from memory and the map.

Where each piece comes from:

* the objects to tidy: the latest patrol's misplaced objects (``placement.misplaced``: portable
  class, placement probability below 0.05), or those chosen by id; several may share a region;
* where they are: the region holding each one (``containment.locate``, SPARQL ``regions.rq`` /
  ``region_containers.rq`` underneath);
* where they may go: ``resolution.resolve`` per class; a region's cost is ``floor(k / p)`` of its most
  probable candidate (several clusters of one region are one spot to the robot);
* room: a goal pose per (item, candidate region), the cluster mean moved to the nearest free pose within
  the cluster's spread, clear of what the latest patrol saw and of the other items' reserved poses
  (``semantic.goal_poses``, asserted in the free-space graph and read back by SPARQL
  ``candidate_placements.rq``); a region without one is no candidate for that item (OCCUPIED for it);
* OPERABLE / ACCESSIBLE of each spot: ``containment.spot_facts`` (SPARQL ``spot_facts.rq``), the map's
  cells folded into their region;
* doors: the map's doors on the way to each spot (``spot_facts.rq``); a closed door must end closed;
* the robot: at the dock (``DOCK``), where every tidy run starts; what it cannot carry (``planning.capability``,
  carry verdicts in the KB) is reported in ``BuiltTask.skipped`` and not planned.

Names are the simulator's, which the physics executor uses: a spot is a region id (``fridge_shelf_2``), a
location a furniture id (``fridge``), a door a door id (``fridge_door``), an item the sim's object id when
the sim's truth links the sighting to an object (``bottle_1``), else class and index (``bottle_1`` too, but
numbered in order of sighting).
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime

from kb.errors import InputError
from kb.store import Store
from reasoner.planning.problem import Candidate, Door, Item, Spot, TidyTask
from reasoner.semantic.goal_poses import ItemRequest, PlaceRequest, cluster_spread, region_of

#: The robot's start: not a piece of furniture, so the executor takes it as wherever the robot is.
DOCK = "dock"
#: A truth object within this distance (m) of a sighting is the object seen.
TRUTH_MATCH = 0.3
DEFAULT_K = 100
#: The drive cost from the dock (which is not on the map) to anywhere: about a 4 m drive.
DOCK_MOVE_COST = 40
#: A sighting in no region's box goes to the nearest region within this distance (m), at its height.
NEAREST_REGION = 0.8


def local(iri: str | None) -> str:
    return re.split(r"[#/]", (iri or "").rstrip("/#"))[-1]


def _norm_class(name: str) -> str:
    return re.sub(r"[^a-z]", "", name.lower())


@dataclass(frozen=True)
class ItemSource:
    """Where an item of the task came from in the KB (for reports and the demo)."""

    name: str
    cls: str
    position: tuple[float, float, float]
    region: str
    probability: float
    candidates: tuple[tuple[str, float, int], ...]  # (region id, probability, cost), best first
    no_room: tuple[str, ...] = ()  # candidate regions without a free pose for it


@dataclass
class BuiltTask:
    task: TidyTask
    sources: list[ItemSource] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # misplaced objects left out, and why
    #: Each item's shape and full size from its class's typical geometry in the KB (for the grasp).
    geometry: dict[str, tuple[str, tuple[float, float, float]]] = field(default_factory=dict)


def name_items(found: Sequence, truth: Mapping | None = None) -> list[str]:
    """A name for each misplaced object: the sim's object id when the truth of the latest patrol has an
    object of that class there, else ``<class>_<n>``."""
    objects = {}
    if truth and truth.get("patrols"):
        objects = truth["patrols"][-1].get("objects", {})
    names: list[str] = []
    counters: dict[str, int] = {}
    for m in found:
        cls = local(m.cls)
        best, best_d = None, TRUTH_MATCH
        for oid, o in objects.items():
            if _norm_class(o.get("class", "")) != _norm_class(cls) or oid in names:
                continue
            d = math.dist(o["position"], m.position)
            if d < best_d:
                best, best_d = oid, d
        if best is None:
            base = re.sub(r"(?<!^)(?=[A-Z])", "_", cls).lower()
            counters[base] = counters.get(base, 0) + 1
            best = f"{base}_{counters[base]}"
            while best in names:
                counters[base] += 1
                best = f"{base}_{counters[base]}"
        names.append(best)
    return names


def _region_id(iri: str | None, parent: Mapping[str, str]) -> str | None:
    """The sim region id of a map node: a region's own id, a spot's region's, None for furniture."""
    if not iri:
        return None
    if "/spot/" in iri:
        iri = parent.get(iri)
        if not iri:
            return None
    if "/region/" in iri:
        return local(iri)
    return None


def _nearest_region(rows: Sequence[Mapping], node: str | None, position: Sequence[float]) -> str | None:
    """A region for a sighting in no region's box (just above a table top, or beside it: positions are
    noisy): the nearest region of the furniture it is in, else the nearest region at about its height
    within NEAREST_REGION."""
    regions = [r for r in rows if "/region/" in str(r["node"]) and r.get("x") is not None]
    near = [r for r in regions if node is not None and str(r.get("parent")) == node]
    if not near:
        near = [r for r in regions if r.get("z") is not None and abs(float(r["z"]) - position[2]) < 0.3
                and math.dist((r["x"], r["y"]), position[:2]) < NEAREST_REGION]
    if not near:
        return None
    return local(str(min(near, key=lambda r: math.dist((r["x"], r["y"]), position[:2]))["node"]))


def build_task(store: Store, *, objects: Sequence[str] | None = None, truth: Mapping | None = None,
               k: int = DEFAULT_K, max_candidates: int = 4, name: str = "tidy",
               misplaced_below: float | None = None, at: datetime | None = None) -> BuiltTask:
    """The tidy task for the latest patrol's misplaced objects (only those named in ``objects``, when
    given: sim ids or ``<class>_<n>`` names). Needs placement models in the KB (``learn_placements``).
    ``at``: the time the tidy-up is done (default the patrol's own time): the objects are judged and their
    goals chosen by the placement context in force then (`placement.context`)."""
    from kb.queries import select
    from reasoner.semantic.containment import locate, spot_facts
    from reasoner.placement.misplaced import MISPLACED_BELOW, misplaced
    from reasoner.placement.places import stored_places
    from reasoner.home_rules import ensure_rules
    from reasoner.planning.capability import assert_capabilities, cannot_carry
    from reasoner.resolution import resolve
    from reasoner.semantic.goal_poses import assert_plan, class_geometry, patrol_objects, region_surfaces, reserve

    if at is None:  # the latest patrol's time: what it saw is judged, and tidied, by the habit of that time
        from reasoner.placement.patrols import patrols as _patrols

        starts = [p.start for p in _patrols(store) if p.start]
        at = datetime.fromisoformat(starts[-1].replace("Z", "+00:00")) if starts else None
    found = misplaced(store, below=MISPLACED_BELOW if misplaced_below is None else misplaced_below, at=at)
    if not found and not list(select(store, "placement_mixtures")):
        raise InputError("no placement models in the KB: learn placements first")
    names = name_items(found, truth)
    if objects is not None:
        wanted = list(objects)
        unknown = [o for o in wanted if o not in names]
        if unknown:
            seen = ", ".join(names) or "none"
            raise InputError(f"not a misplaced object of the latest patrol: {', '.join(unknown)} "
                             f"(misplaced: {seen})")
        chosen = [(n, m) for n, m in zip(names, found) if n in wanted]
    else:
        chosen = list(zip(names, found))

    # Regions, their furniture and their cells' planning facts (OPERABLE, ACCESSIBLE, doors).
    rows = select(store, "regions").python_rows()
    parent = {str(r["node"]): str(r["parent"]) for r in rows if r.get("parent")}
    region_facts = _region_facts(spot_facts(store), parent)

    built = BuiltTask(task=None)  # type: ignore[arg-type]
    where = locate(store, [m.position for _, m in chosen]) if chosen else []
    surfaces, up = region_surfaces(store)
    clusters = {p.cluster: p for model in stored_places(store, at=at).values() for p in model.places}
    requests: list[ItemRequest] = []
    here: dict[str, str] = {}
    assert_capabilities(store)  # the robot's verdicts for the ontology's classes as they are now
    ensure_rules(store)  # the home's placement rules, for classes memory never placed
    limits = cannot_carry(store)
    for (item_name, m), loc in zip(chosen, where):
        if m.cls in limits:
            built.skipped.append(f"{item_name} ({local(m.cls)}) is not portable for this robot: {limits[m.cls]}")
            continue
        region = _region_id(loc.node, parent) or next(
            (local(c.iri) for c in loc.chain if "/region/" in c.iri), None)
        if region is None:
            region = _nearest_region(rows, loc.node, m.position)
        if region is None or region not in region_facts:
            built.skipped.append(f"{item_name} ({local(m.cls)}) is on no region of the map")
            continue
        places = _place_requests(resolve(store, m.cls, k=k, at=at), region, surfaces, up, clusters, region_facts,
                                 max_candidates)
        here[item_name] = region
        requests.append(ItemRequest(item_name, m.cls, m.position, m.detections, places))

    # Goal poses: free space from the latest patrol, reserved per (item, place), asserted in the KB and
    # read back by SPARQL (queries/candidate_placements.rq) to make the candidates.
    seen, patrol = patrol_objects(store)
    geometries = class_geometry(store)
    plan = reserve(requests, seen, surfaces, geometries)
    plan.episode = patrol
    assert_plan(store, plan)
    candidates: dict[str, list[Candidate]] = {}
    no_room: dict[str, list[str]] = {}
    for r in select(store, "candidate_placements").python_rows():
        rid = local(str(r["region"]))
        if r["hasRoom"]:
            pose = (float(r["x"]), float(r["y"]), float(r["z"]), float(r["yaw"]))  # type: ignore[arg-type]
            candidates.setdefault(str(r["item"]), []).append(
                Candidate.from_probability(rid, float(r["probability"]), k, pose))  # type: ignore[arg-type]
        else:
            no_room.setdefault(str(r["item"]), []).append(rid)
    items: list[Item] = []
    for req in requests:
        cands = tuple(sorted(candidates.get(req.name, ()), key=lambda c: (c.cost, c.spot)))
        if not cands and req.places:  # every candidate region full for it: plan the others, say why
            built.skipped.append(f"{req.name} ({local(req.cls)}): no room for it in "
                                 + ", ".join(no_room.get(req.name, ())) + " (every candidate region OCCUPIED)")
            continue
        items.append(Item(req.name, here[req.name], cands, local(req.cls), tuple(no_room.get(req.name, ()))))
        if req.cls in geometries:
            built.geometry[req.name] = (geometries[req.cls].shape, geometries[req.cls].size)
        built.sources.append(ItemSource(req.name, local(req.cls), req.position, here[req.name],
                                        next(m.probability for n, m in chosen if n == req.name),
                                        tuple((c.spot, c.probability or 0.0, c.cost) for c in cands),
                                        tuple(no_room.get(req.name, ()))))

    wanted_regions = {i.spot for i in items} | {c.spot for i in items for c in i.candidates}
    spots = [Spot(rid, region_facts[rid]["furniture"] or rid, accessible=region_facts[rid]["accessible"],
                  operable=region_facts[rid]["operable"]) for rid in sorted(wanted_regions)]
    furniture = {local(str(r["node"])): (float(r["x"]), float(r["y"])) for r in rows  # type: ignore[arg-type]
                 if "/furniture/" in str(r["node"])}
    built.task = TidyTask(robot="robot", robot_location=DOCK, items=tuple(items), spots=tuple(spots),
                          doors=tuple(_doors(region_facts, wanted_regions)), name=name,
                          move_costs=_move_costs({s.location for s in spots}, furniture),
                          default_move_cost=DOCK_MOVE_COST)
    return built


def _move_costs(locations: set[str], centres: Mapping[str, tuple[float, float]]) -> dict[tuple[str, str], int]:
    """Drive costs between the task's furniture: the distance between their centres in decimetres (at
    least 1), small beside placement costs (floor(k / p) >= k), so the likeliest places still win and the
    route between them is short."""
    known = sorted(loc for loc in locations if loc in centres)
    return {(a, b): max(1, round(10 * math.dist(centres[a], centres[b])))
            for a in known for b in known if a != b}


def _region_facts(facts: Sequence, parent: Mapping[str, str]) -> dict[str, dict]:
    """The map's cells folded into their regions: a region is OPERABLE when a cell is, ACCESSIBLE when
    every cell is, behind the doors of any of its cells."""
    out: dict[str, dict] = {}
    for f in facts:
        rid = _region_id(f.iri, parent)
        if rid is None:
            continue
        agg = out.setdefault(rid, {"furniture": local(f.furniture), "operable": False, "accessible": True,
                                   "doors": set()})
        agg["operable"] |= f.operable
        agg["accessible"] &= f.accessible
        agg["doors"] |= {local(d) for d in f.doors}
    return out


def _place_requests(res, region: str, surfaces: Mapping, up: Mapping, clusters: Mapping,
                    region_facts: Mapping, max_candidates: int) -> tuple[ItemRequest, ...]:
    """The item's candidate regions, most probable first (at most ``max_candidates``, never the region it
    is on): per region its most probable place, aimed at that cluster's mean, with a spread that covers
    every cluster of the class in the region (a commonsense place without a cluster: the whole region)."""
    by_region: dict[str, list] = {}
    for c in res.candidates:
        riri = region_of(c.region, surfaces, up) or region_of(c.spot, surfaces, up)
        if riri is None or local(riri) == region or local(riri) not in region_facts:
            continue
        by_region.setdefault(riri, []).append(c)
    ranked = sorted(by_region.items(), key=lambda kv: (-max(c.probability for c in kv[1]), kv[0]))
    out = []
    for riri, cands in ranked[:max_candidates]:
        best = max(cands, key=lambda c: c.probability)
        surface = surfaces[riri]
        own = [clusters[c.place_iri] for c in cands if c.place_iri in clusters]
        lead = clusters.get(best.place_iri) or (own[0] if own else None)
        if lead is None:
            near, spread = surface.centre, math.hypot(*surface.half)
        else:
            near = (lead.mean[0], lead.mean[1])
            spread = max(math.dist(near, p.mean[:2]) + cluster_spread(p.covariance) for p in own or [lead])
        out.append(PlaceRequest(best.place_iri, riri, best.probability, near, spread,
                                lead.cluster if lead is not None else None))
    return tuple(out)


def _doors(region_facts: Mapping[str, dict], regions: set[str]) -> list[Door]:
    """The doors in front of the task's regions; a door shut now must end shut."""
    doors: dict[str, list[str]] = {}
    for rid in sorted(regions):
        for d in sorted(region_facts[rid]["doors"]):
            doors.setdefault(d, []).append(rid)
    out: list[Door] = []
    for d, rids in doors.items():
        rids = [r for r in rids if not any(r in dd.spots for dd in out)]
        if rids:
            out.append(Door(d, region_facts[rids[0]]["furniture"], tuple(rids),
                            open=all(region_facts[r]["accessible"] for r in rids)))
    return out


__all__ = ["build_task", "BuiltTask", "ItemSource", "name_items", "DOCK"]
