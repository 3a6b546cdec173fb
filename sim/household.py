"""The household: the residents' habits (``scenes/habits.yaml``) and how they move objects day by day.

Residents act between the robot's patrols. Each object is picked up now and then and put back where the
habit for the coming time of day says; once in a while it is left somewhere unusual, which the ground
truth records. Placement is geometric: an object gets a free spot inside its region's box, resting on the
region's support surface, not overlapping other objects there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np
import yaml

from sim.world import SCENES, Home, ObjectInstance, Region

DAY_NAMES = ("mon", "tue", "wed", "thu", "fri", "sat", "sun")
GAP = 0.012  # free space kept between neighbouring objects (m)
LIFT = 0.0005  # objects are put down this far above the surface, so they start just out of contact
SCAN_STEP = 0.005  # grid step (m) of the careful, deterministic search for a free spot
SETTLE_ATTEMPTS = 50  # fresh initial arrangements tried before anything is left off its habit regions


class NoRoom(RuntimeError):
    """A region that has no free spot for an object (what stands there leaves no gap it fits in)."""

    def __init__(self, object_id: str, region_id: str) -> None:
        super().__init__(f"household: no free spot for {object_id} in {region_id}")
        self.object_id, self.region_id = object_id, region_id


@dataclass(frozen=True)
class Placement:
    """Where an object is: its region, centre position in the map, yaw about z, and whether it is unusual."""

    object_id: str
    region_id: str
    position: tuple[float, float, float]
    yaw: float
    unusual: bool = False


@dataclass(frozen=True)
class Move:
    time: datetime
    object_id: str
    from_region: str | None
    to_region: str
    unusual: bool
    forced: bool = False


class Habits:
    """The distributions of ``habits.yaml``: ``regions_for(coco, when)`` -> {region id: probability}."""

    def __init__(self, raw: dict) -> None:
        self.raw = raw
        self.residents = dict(raw.get("residents", {}))
        self.rules: dict[str, list[dict]] = raw["classes"]

    @classmethod
    def load(cls, path: Path | None = None) -> "Habits":
        return cls(yaml.safe_load((path or SCENES / "habits.yaml").read_text()))

    @staticmethod
    def _matches(when: dict | None, t: datetime) -> bool:
        if not when:
            return True
        days = when.get("days")
        if days:
            day = DAY_NAMES[t.weekday()]
            allowed = set()
            for d in days:
                allowed |= ({"mon", "tue", "wed", "thu", "fri"} if d == "weekday" else
                            {"sat", "sun"} if d == "weekend" else {d})
            if day not in allowed:
                return False
        hours = when.get("hours")
        if hours:
            h = t.hour + t.minute / 60
            if not (hours[0] <= h < hours[1]):
                return False
        return True

    def regions_for(self, coco: str, t: datetime) -> dict[str, float]:
        """The habit distribution for a class at time ``t`` (the first matching rule), normalised."""
        for rule in self.rules[coco]:
            if self._matches(rule.get("when"), t):
                total = sum(rule["regions"].values())
                return {r: p / total for r, p in rule["regions"].items()}
        raise ValueError(f"habits: no rule matches {coco!r} at {t.isoformat()}")

    def with_classes(self, classes: dict[str, list[dict]]) -> "Habits":
        """These habits with the rules of some classes replaced (a household whose habits change)."""
        import copy

        raw = copy.deepcopy(self.raw)
        raw["classes"] = {**raw["classes"], **copy.deepcopy(classes)}
        return Habits(raw)

    def other_times(self, coco: str, t: datetime) -> set[str]:
        """The regions the class is kept in at some other time but not at ``t``: a thing put there now is
        where it belongs at another time of day or week (a context violation)."""
        return self.support(coco) - set(self.regions_for(coco, t))

    def support(self, coco: str) -> set[str]:
        """Every region any rule of the class uses: a placement outside it is unusual at any time."""
        return {r for rule in self.rules[coco] for r in rule["regions"]}


def _fits(region: Region, obj: ObjectInstance) -> bool:
    if region.relation == "inside" and obj.kind.size[2] > 2 * region.half_extents[2] - 0.01:
        return False
    return min(obj.kind.size[:2]) < 2 * min(region.half_extents[:2]) and max(obj.kind.size[:2]) < 2 * max(region.half_extents[:2])


class Household:
    """The residents and the state of the home: which object is where.

    ``placements`` maps object id -> ``Placement``. ``settle_initial(t)`` puts everything where the habits
    want it at time ``t``; ``advance(t)`` lets the residents act before a patrol at ``t``; ``force`` puts
    an object in a chosen region (an unusual placement the demo relies on).
    """

    def __init__(self, home: Home, habits: Habits, rng: np.random.Generator) -> None:
        self.home, self.habits, self.rng = home, habits, rng
        self.placements: dict[str, Placement] = {}
        self._occupied: dict[str, list[tuple[str, float, float, float, float]]] = {r.id: [] for r in home.regions}
        self.moves: list[Move] = []
        res = habits.residents
        self.p_move = float(res.get("move_probability", 0.2))
        self.p_off = float(res.get("off_habit_move_probability", 0.7))
        self.p_unusual = float(res.get("unusual_probability", 0.03))

    # -- geometry -------------------------------------------------------------------------------------------
    def _try_place(self, obj: ObjectInstance, region: Region, unusual: bool, tries: int = 60) -> Placement | None:
        if not _fits(region, obj):
            return None
        sx, sy = obj.kind.size[0], obj.kind.size[1]
        hx, hy = region.half_extents[0], region.half_extents[1]
        for _ in range(tries):
            # Mostly aligned with the region (as people put things on shelves), sometimes turned a little.
            local_yaw = float(self.rng.choice([0.0, math.pi])) + float(self.rng.normal(0.0, 0.15))
            if sx > 2 * hy and sy < 2 * hy:
                pass  # long objects must lie along the region's long axis
            elif self.rng.random() < 0.3:
                local_yaw += math.pi / 2
            if obj.kind.shape in ("sphere", "cylinder"):
                local_yaw = float(self.rng.uniform(-math.pi, math.pi))
            c, s = abs(math.cos(local_yaw)), abs(math.sin(local_yaw))
            ax, ay = (c * sx + s * sy) / 2, (s * sx + c * sy) / 2
            if obj.kind.shape in ("sphere", "cylinder"):
                ax = ay = sx / 2
            if ax > hx or ay > hy:
                continue
            u = float(self.rng.uniform(-hx + ax, hx - ax))
            v = float(self.rng.uniform(-hy + ay, hy - ay))
            if any(abs(u - ou) < ax + oax + GAP and abs(v - ov) < ay + oay + GAP
                   for _, ou, ov, oax, oay in self._occupied[region.id]):
                continue
            z = region.floor_z + obj.kind.half_height + LIFT
            x, y, _ = region.to_world(u, v, z)
            self._occupied[region.id].append((obj.id, u, v, ax, ay))
            yaw = math.remainder(region.yaw + local_yaw, 2 * math.pi)
            return Placement(obj.id, region.id, (round(x, 5), round(y, 5), round(z, 5)), round(yaw, 5), unusual)
        return None

    def _scan_place(self, obj: ObjectInstance, region: Region, unusual: bool) -> Placement | None:
        """Look carefully for a gap: every spot on a fine grid, aligned or turned a quarter, nearest the
        middle of the region first. Deterministic (draws nothing from the rng); used only once the quick
        random tries found nothing, so recordings that never need it are unchanged."""
        if not _fits(region, obj):
            return None
        sx, sy = obj.kind.size[0], obj.kind.size[1]
        hx, hy = region.half_extents[0], region.half_extents[1]
        round_ = obj.kind.shape in ("sphere", "cylinder")
        yaws = (0.0,) if round_ else (0.0, math.pi / 2)
        occupied = self._occupied[region.id]
        best: tuple[float, float, float, float, float, float] | None = None  # (dist², u, v, yaw, ax, ay)
        for local_yaw in yaws:
            ax, ay = (sx / 2, sx / 2) if round_ else ((sx / 2, sy / 2) if local_yaw == 0.0 else (sy / 2, sx / 2))
            if ax > hx or ay > hy:
                continue
            us = np.linspace(-hx + ax, hx - ax, max(1, int((2 * (hx - ax)) / SCAN_STEP) + 1))
            vs = np.linspace(-hy + ay, hy - ay, max(1, int((2 * (hy - ay)) / SCAN_STEP) + 1))
            free = np.ones((len(us), len(vs)), dtype=bool)
            for _, ou, ov, oax, oay in occupied:
                free &= ~((np.abs(us - ou) < ax + oax + GAP)[:, None] & (np.abs(vs - ov) < ay + oay + GAP)[None, :])
            if not free.any():
                continue
            iu, iv = np.nonzero(free)
            d2 = us[iu] ** 2 + vs[iv] ** 2
            k = int(np.argmin(d2))
            if best is None or d2[k] < best[0]:
                best = (float(d2[k]), float(us[iu[k]]), float(vs[iv[k]]), local_yaw, ax, ay)
        if best is None:
            return None
        _, u, v, local_yaw, ax, ay = best
        z = region.floor_z + obj.kind.half_height + LIFT
        x, y, _ = region.to_world(u, v, z)
        self._occupied[region.id].append((obj.id, u, v, ax, ay))
        yaw = math.remainder(region.yaw + local_yaw, 2 * math.pi)
        return Placement(obj.id, region.id, (round(x, 5), round(y, 5), round(z, 5)), round(yaw, 5), unusual)

    def _remove(self, object_id: str) -> None:
        old = self.placements.pop(object_id, None)
        if old is not None:
            self._occupied[old.region_id] = [e for e in self._occupied[old.region_id] if e[0] != object_id]

    def _place_by_habit(self, obj: ObjectInstance, t: datetime) -> Placement | None:
        dist = self.habits.regions_for(obj.coco, t)
        names = sorted(dist)
        order = self.rng.choice(len(names), size=len(names), replace=False, p=[dist[n] for n in names])
        for i in order:
            p = self._try_place(obj, self.home.region(names[int(i)]), unusual=False)
            if p is not None:
                return p
        return None

    def _place_unusual(self, obj: ObjectInstance) -> Placement | None:
        support = self.habits.support(obj.coco)
        candidates = [r for r in self.home.regions if r.id not in support and _fits(r, obj)]
        for i in self.rng.permutation(len(candidates)):
            p = self._try_place(obj, candidates[int(i)], unusual=True)
            if p is not None:
                return p
        return None

    # -- the residents --------------------------------------------------------------------------------------
    def settle_initial(self, t: datetime) -> None:
        """Put every object where the habits want it at ``t`` (nothing unusual at the start).

        Objects go down one by one at random free spots, so the regions can end up cut into gaps too small
        for a later object even though a tidier arrangement would hold everything. When an object finds no
        spot (not even on a careful look), the residents arrange the home afresh (up to
        ``SETTLE_ATTEMPTS`` times). Only if no arrangement works, or none of its habit regions can hold the
        object at all, does it start somewhere else, marked unusual (the ground truth records it).
        """
        # Big things first, as anyone filling a shelf would: small ones fit in the gaps.
        order = sorted(self.home.objects, key=lambda o: -o.kind.size[0] * o.kind.size[1])
        for attempt in range(SETTLE_ATTEMPTS):
            if self._settle_once(order, t, last=attempt == SETTLE_ATTEMPTS - 1):
                return

    def _settle_once(self, order: list[ObjectInstance], t: datetime, last: bool) -> bool:
        self.placements.clear()
        self._occupied = {r.id: [] for r in self.home.regions}
        for obj in order:
            p = self._place_by_habit(obj, t)
            if p is None:
                names = sorted(self.habits.regions_for(obj.coco, t).items(), key=lambda kv: (-kv[1], kv[0]))
                regions = [self.home.region(n) for n, _ in names]
                for region in regions:
                    p = self._scan_place(obj, region, unusual=False)
                    if p is not None:
                        break
                if p is None and not last and any(_fits(r, obj) for r in regions):
                    return False  # this arrangement left no gap big enough: try another one
            if p is None:  # its usual places cannot take it: it starts somewhere else
                p = self._place_unusual(obj)
                if p is None:
                    support = self.habits.support(obj.coco)
                    p = next((q for r in self.home.regions if r.id not in support
                              for q in [self._scan_place(obj, r, unusual=True)] if q is not None), None)
                if p is None:
                    raise RuntimeError(f"household: no room for {obj.id} anywhere in the home")
            self.placements[obj.id] = p
        return True

    def advance(self, t: datetime) -> list[Move]:
        """The residents' activity before time ``t``; returns the moves made."""
        moves = []
        for obj in self.home.objects:
            current = self.placements[obj.id]
            wanted = self.habits.regions_for(obj.coco, t)
            off = current.region_id not in wanted or current.unusual
            if self.rng.random() >= (self.p_off if off else self.p_move):
                continue
            unusual = self.rng.random() < self.p_unusual
            self._remove(obj.id)
            new = self._place_unusual(obj) if unusual else None
            new = new or self._place_by_habit(obj, t)
            if new is None:  # nowhere to put it: it stays (restore the old spot)
                self._occupied[current.region_id].append(self._footprint(current))
                self.placements[obj.id] = current
                continue
            self.placements[obj.id] = new
            moves.append(Move(t, obj.id, current.region_id, new.region_id, new.unusual))
        self.moves.extend(moves)
        return moves

    def force(self, object_id: str, region_id: str, t: datetime) -> Placement:
        """Put ``object_id`` into ``region_id`` now, marked unusual unless its habit at ``t`` wants it there."""
        obj = self.home.object(object_id)
        region = self.home.region(region_id)
        current = self.placements.get(object_id)
        self._remove(object_id)
        unusual = region_id not in self.habits.regions_for(obj.coco, t)
        new = self._try_place(obj, region, unusual=unusual, tries=200) or self._scan_place(obj, region, unusual)
        if new is None:
            raise NoRoom(object_id, region_id)
        self.placements[object_id] = new
        self.moves.append(Move(t, object_id, current.region_id if current else None, region_id, unusual, forced=True))
        return new

    def try_force(self, object_id: str, region_id: str, t: datetime) -> Placement | None:
        """`force`, or None with the object left where it was when the region has no room for it."""
        current = self.placements.get(object_id)
        try:
            return self.force(object_id, region_id, t)
        except NoRoom:
            if current is not None:
                self.placements[object_id] = current
                self._occupied[current.region_id].append(self._footprint(current))
            return None

    def _footprint(self, p: Placement) -> tuple[str, float, float, float, float]:
        obj = self.home.object(p.object_id)
        region = self.home.region(p.region_id)
        c, s = math.cos(region.yaw), math.sin(region.yaw)
        dx, dy = p.position[0] - region.center[0], p.position[1] - region.center[1]
        u, v = c * dx + s * dy, -s * dx + c * dy
        rel = p.yaw - region.yaw
        cc, ss = abs(math.cos(rel)), abs(math.sin(rel))
        sx, sy = obj.kind.size[0], obj.kind.size[1]
        if obj.kind.shape in ("sphere", "cylinder"):
            return (p.object_id, u, v, sx / 2, sx / 2)
        return (p.object_id, u, v, (cc * sx + ss * sy) / 2, (ss * sx + cc * sy) / 2)
