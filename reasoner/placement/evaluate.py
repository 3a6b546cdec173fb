"""Scoring learned placement maps against the simulator's ground truth (``truth.json`` of ``sim.record``).

Used by the acceptance tests and ``benchmarks/learning.py``; the learner itself never reads the truth.

* habit regions: for each class, the share of its (object, patrol) placements each region held over a
  range of patrols; a region holding at least ``min_share`` must be found as a cluster whose mean lies
  within ``tolerance`` of the region's oriented box (distance 0 inside it);
* misplaced objects: on held-out patrols, the objects flagged by ``misplaced.misplaced`` against the
  objects the truth marks unusual (and the patrol saw): precision and recall.
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from kb.vocab import coco_class


def class_iri(coco: str) -> str:
    """The tidy: class IRI of a COCO label."""
    return coco_class(coco).value


def distance_to_box(point: Sequence[float], center: Sequence[float], yaw: float, half: Sequence[float]) -> float:
    """Euclidean distance from ``point`` to an oriented box (0 inside)."""
    d = np.asarray(point, dtype=float) - np.asarray(center, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
    return float(np.linalg.norm(np.maximum(np.abs(local) - np.asarray(half, dtype=float), 0.0)))


def habit_shares(truth: dict, patrols: Iterable[dict] | None = None, *, seen_only: bool = True
                 ) -> dict[str, dict[str, float]]:
    """COCO class -> {region id: share of the class's placements there} over ``patrols`` (default all).
    Unusual placements count in the total but are not habit regions. ``seen_only``: count an object's
    placement on a patrol only when the patrol detected it (memory cannot learn what it never saw)."""
    counts: dict[str, Counter] = {}
    totals: Counter = Counter()
    for p in truth["patrols"] if patrols is None else patrols:
        seen = seen_objects(truth, p["id"]) if seen_only else None
        for oid, o in p["objects"].items():
            if seen is not None and oid not in seen:
                continue
            totals[o["class"]] += 1
            if not o["unusual"]:
                counts.setdefault(o["class"], Counter())[o["region"]] += 1
    return {c: {r: n / totals[c] for r, n in cnt.items()} for c, cnt in counts.items()}


@dataclass
class RegionCheck:
    cls: str
    region: str
    share: float
    distance: float  # from the nearest asserted cluster mean to the region's box (m)

    def found(self, tolerance: float) -> bool:
        return self.distance <= tolerance


def check_habit_regions(means_by_class: dict[str, np.ndarray], truth: dict, home, *,
                        patrols: Iterable[dict] | None = None, min_share: float = 0.05,
                        seen_only: bool = True) -> list[RegionCheck]:
    """For every (class, habit region holding >= min_share of its placements): the distance from the
    nearest cluster mean of the class (``means_by_class``: class IRI -> (k, 3)) to the region's box."""
    out = []
    for coco, shares in sorted(habit_shares(truth, patrols, seen_only=seen_only).items()):
        means = means_by_class.get(class_iri(coco))
        for region_id, share in sorted(shares.items()):
            if share < min_share:
                continue
            r = home.region(region_id)
            d = (min(distance_to_box(m, r.center, r.yaw, r.half_extents) for m in means)
                 if means is not None and len(means) else math.inf)
            out.append(RegionCheck(coco, region_id, share, d))
    return out


@dataclass
class Scores:
    tp: int = 0
    fp: int = 0
    fn: int = 0
    wrong_class: int = 0  # found misplaced objects reported under a look-alike class
    false_positives: list[tuple[str, str, str, float]] = field(default_factory=list)  # patrol, object, region, p
    misses: list[tuple[str, str, str]] = field(default_factory=list)  # patrol, object, region

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 1.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 1.0


def match_objects(found: Sequence, truth_patrol: dict, max_distance: float = 0.25,
                  other_class_distance: float = 0.08) -> dict[int, tuple[str | None, bool]]:
    """Each flagged object (``Misplaced``) -> (the true object it is, whether its class was right): the
    nearest true object of its class within ``max_distance``, else the nearest of any class within
    ``other_class_distance`` (the detector reported a look-alike class), else (None, False)."""
    objs = [(oid, class_iri(o["class"]), np.asarray(o["position"])) for oid, o in truth_patrol["objects"].items()]
    out: dict[int, tuple[str | None, bool]] = {}
    for i, m in enumerate(found):
        pos = np.asarray(m.position)
        same = [(float(np.linalg.norm(p - pos)), oid) for oid, c, p in objs if c == m.cls]
        d, oid = min(same) if same else (math.inf, None)
        if d <= max_distance:
            out[i] = (oid, True)
            continue
        anyc = [(float(np.linalg.norm(p - pos)), oid) for oid, _, p in objs]
        d, oid = min(anyc) if anyc else (math.inf, None)
        out[i] = (oid, False) if d <= other_class_distance else (None, False)
    return out


def context_violations(truth: dict, truth_patrol: dict) -> set[str]:
    """The objects of a patrol in a region their class is kept in at another time but not by the habit in
    force at the patrol's start (``sim.household.Habits.other_times``, from the truth's habits)."""
    from datetime import datetime

    from sim.household import Habits

    habits = Habits(truth["habits"])
    start = datetime.fromisoformat(truth_patrol["start"].replace("Z", "+00:00"))
    return {oid for oid, o in truth_patrol["objects"].items() if o["region"] in habits.other_times(o["class"], start)}


def score_patrol(found: Sequence, truth_patrol: dict, seen: set[str], portable: set[str],
                 scores: Scores, also_right: set[str] = frozenset()) -> None:  # type: ignore[assignment]
    """Add one patrol's flags to ``scores``. Positives: unusual objects of portable classes the patrol
    saw (``seen``: object ids with at least one detection). A flag on an unusual object under a
    look-alike class counts as found (``scores.wrong_class`` counts those). A flag on an object of
    ``also_right`` (e.g. `context_violations`) is no false positive, though not required for recall."""
    matched = match_objects(found, truth_patrol)
    flagged = set()
    for i, m in enumerate(found):
        oid, right_class = matched[i]
        o = truth_patrol["objects"].get(oid) if oid else None
        if o is not None and o["unusual"]:
            if oid not in flagged:
                scores.tp += 1
                scores.wrong_class += 0 if right_class else 1
                flagged.add(oid)
        elif oid in also_right:
            pass
        else:
            scores.fp += 1
            scores.false_positives.append((truth_patrol["id"], oid or "?", o["region"] if o else "?", m.probability))
    for oid, o in truth_patrol["objects"].items():
        if o["unusual"] and oid in seen and class_iri(o["class"]) in portable and oid not in flagged:
            scores.fn += 1
            scores.misses.append((truth_patrol["id"], oid, o["region"]))


def seen_objects(truth: dict, patrol_id: str) -> set[str]:
    """Objects with at least one detection on the patrol (the truth maps detection ids to objects)."""
    index = truth.get("_seen_index")
    if index is None:  # built once per truth dict: detection ids are "<patrol id>/<n>"
        index = {}
        for d, o in truth["detections"].items():
            if o is not None:
                index.setdefault(d.rsplit("/", 1)[0], set()).add(o)
        truth["_seen_index"] = index
    return index.get(patrol_id, set())
