"""KB -> `TidyTask`: the planning problem of tidying the misplaced objects, built from memory and the map.

Where each piece comes from:

* the objects to tidy: the latest patrol's misplaced objects (``placement_facts.misplaced``: portable
  class, placement probability below 0.05), or one chosen by id;
* where they are: the region holding each one (``containment.locate``, SPARQL ``regions.rq`` /
  ``region_containers.rq`` underneath);
* where they may go: ``resolution.resolve`` per class; a region's cost is ``floor(k / p)`` of its most
  probable candidate (several clusters of one region are one spot to the robot);
* OPERABLE / ACCESSIBLE / OCCUPIED of each spot: ``containment.spot_facts`` (SPARQL ``spot_facts.rq`` plus
  the latest patrol's detections), the map's cells folded into their region (a region is occupied when
  any of its cells is: the robot looks at the whole region before placing);
* doors: the map's doors on the way to each spot (``spot_facts.rq``); a closed door must end closed;
* the robot: at the dock (``DOCK``), where every tidy run starts.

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

from kb.errors import InputError
from kb.store import Store
from reasoner.planning.problem import Candidate, Door, Item, Spot, TidyTask

#: The robot's start: not a piece of furniture, so the executor takes it as wherever the robot is.
DOCK = "dock"
#: A truth object within this distance (m) of a sighting is the object seen.
TRUTH_MATCH = 0.3
DEFAULT_K = 100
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


@dataclass
class BuiltTask:
    task: TidyTask
    sources: list[ItemSource] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # misplaced objects left out, and why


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
               misplaced_below: float | None = None) -> BuiltTask:
    """The tidy task for the latest patrol's misplaced objects (only those named in ``objects``, when
    given: sim ids or ``<class>_<n>`` names). Needs placement models in the KB (``learn_placements``)."""
    from kb.queries import select
    from reasoner.containment import locate, spot_facts
    from reasoner.placement.misplaced import MISPLACED_BELOW, misplaced
    from reasoner.resolution import resolve

    found = misplaced(store, below=MISPLACED_BELOW if misplaced_below is None else misplaced_below)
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

    # Regions, their furniture and their cells' planning facts.
    rows = select(store, "regions").python_rows()
    parent = {str(r["node"]): str(r["parent"]) for r in rows if r.get("parent")}
    facts = spot_facts(store)
    region_facts: dict[str, dict] = {}
    for f in facts:
        rid = _region_id(f.iri, parent)
        if rid is None:
            continue
        agg = region_facts.setdefault(rid, {"furniture": local(f.furniture), "operable": False,
                                            "accessible": True, "occupied": False, "doors": set(),
                                            "occupants": []})
        agg["operable"] |= f.operable
        agg["accessible"] &= f.accessible
        agg["occupied"] |= f.occupied
        agg["doors"] |= {local(d) for d in f.doors}
        agg["occupants"] += list(f.occupants)

    built = BuiltTask(task=None)  # type: ignore[arg-type]
    where = locate(store, [m.position for _, m in chosen]) if chosen else []
    items: list[Item] = []
    used: set[str] = set()
    for (item_name, m), loc in zip(chosen, where):
        region = _region_id(loc.node, parent) or next(
            (local(c.iri) for c in loc.chain if "/region/" in c.iri), None)
        if region is None:
            region = _nearest_region(rows, loc.node, m.position)
        if region is None or region not in region_facts:
            built.skipped.append(f"{item_name} ({local(m.cls)}) is on no region of the map")
            continue
        if region in used:
            built.skipped.append(f"{item_name} ({local(m.cls)}) shares {region} with another item")
            continue
        res = resolve(store, m.cls, k=k)
        best: dict[str, float] = {}
        for c in res.candidates:
            rid = _region_id(c.region, parent) or _region_id(c.spot, parent)
            if rid is None or rid == region or rid not in region_facts:
                continue
            best[rid] = max(best.get(rid, 0.0), c.probability)
        ranked = sorted(best.items(), key=lambda kv: -kv[1])[:max_candidates]
        cands = tuple(Candidate.from_probability(rid, p, k) for rid, p in ranked)
        used.add(region)
        items.append(Item(item_name, region, cands, local(m.cls)))
        built.sources.append(ItemSource(item_name, local(m.cls), m.position, region, m.probability,
                                        tuple((c.spot, c.probability or 0.0, c.cost) for c in cands)))

    wanted_regions = {i.spot for i in items} | {c.spot for i in items for c in i.candidates}
    # Item being tidied do not block a spot: drop their own sightings from OCCUPIED.
    spots = []
    for rid in sorted(wanted_regions):
        f = region_facts[rid]
        occupants = [s for s in f["occupants"] if not any(
            math.dist(s.position, src.position) < 0.15 for src in built.sources)]
        spots.append(Spot(rid, f["furniture"] or rid, accessible=f["accessible"],
                          occupied=bool(occupants) and rid not in {i.spot for i in items},
                          operable=f["operable"]))
    doors: dict[str, list[str]] = {}
    for rid in sorted(wanted_regions):
        for d in sorted(region_facts[rid]["doors"]):
            doors.setdefault(d, []).append(rid)
    door_list = []
    for d, rids in doors.items():
        rids = [r for r in rids if not any(r in dd.spots for dd in door_list)]
        if not rids:
            continue
        door_list.append(Door(d, region_facts[rids[0]]["furniture"], tuple(rids),
                              open=all(region_facts[r]["accessible"] for r in rids)))
    built.task = TidyTask(robot="robot", robot_location=DOCK, items=tuple(items), spots=tuple(spots),
                          doors=tuple(door_list), name=name)
    return built


__all__ = ["build_task", "BuiltTask", "ItemSource", "name_items", "DOCK"]
