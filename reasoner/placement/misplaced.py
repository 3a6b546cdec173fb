"""Misplaced objects: a patrol's sightings of portable classes (``queries/portable_classes.rq``), merged per
object (one object is seen from several stops), whose probability under the stored model of their class
(``PlacementProbability``, read back from the KB by `places.stored_models`) is below ``MISPLACED_BELOW``,
with a few semantic rules on top (see `misplaced`).

Placement depends on the time (`context`): a patrol is judged by the context models in force at its own
time (its first sighting), or at the time asked for; a class without time dependence by its pooled model.
In context, a region is one of the class's usual ones when a place in it holds at least
``MIN_CONTEXT_SHARE`` of the context's placements, and the days memory saw the class there are counted
within the same context: the breakfast cups' table is no usual place for a cup at 21:00.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta

import numpy as np

from kb.queries import select
from kb.store import Store
from reasoner.placement.locator import Locator
from reasoner.placement.patrols import find_patrol, patrols
from reasoner.placement.places import stored_models, stored_places
from reasoner.placement.lookalikes import (MIN_LOOKALIKE, SAME_SPOT, close_pairs, instance_counts, lookalike_classes,
                                           outvoted)
from reasoner.placement.samples import Detections, class_samples, detections
from reasoner.semantic.containment import SAME_OBJECT, merge_sightings

#: Below this probability a sighting is unusual for its class.
MISPLACED_BELOW = 0.05
#: A misplaced object needs one detection at least this confident.
MIN_CONFIDENCE = 0.55
#: A region where memory saw a class on this many distinct days is one of its (rare) habits.
MIN_REGION_DAYS = 3
#: In a time context, a place holding less than this share of the context's placements is not usual.
MIN_CONTEXT_SHARE = 0.05
#: An object at one of its class's places is out of context when the place's share now is below this
#: fraction of its share at the class's peak time for it (the breakfast table at 21:00) and is not one of
#: its usual places now (``MIN_CONTEXT_SHARE``).
OUT_OF_CONTEXT_RATIO = 0.35
#: Mahalanobis distance within which an object is at a place (out-of-context test).
AT_PLACE = 3.0


@dataclass(frozen=True)
class Misplaced:
    """An object of a patrol that is unusual where it is."""

    cls: str
    position: tuple[float, float, float]
    probability: float
    detections: tuple[str, ...]
    obj: str | None = None  # the instance, when memory knows it
    region: str | None = None  # the semantic-map node it is in (a region or furniture), if any
    region_label: str | None = None
    context: str | None = None  # the time context it was judged in ("Morning-Weekday"), None: pooled
    out_of_context: float | None = None  # at a place of its class: share there now / at its peak time

    def as_dict(self) -> dict[str, object]:
        return {"class": self.cls, "position": list(self.position), "probability": self.probability,
                "region": self.region, "region_label": self.region_label, "object": self.obj,
                "detections": list(self.detections), "context": self.context, "out_of_context": self.out_of_context}


@dataclass(frozen=True)
class _Sighting:
    detection: str
    cls: str
    obj: str | None
    position: tuple[float, float, float]
    confidence: float
    episode: str | None = None
    time: datetime | None = None


def _seen_as_other(group: list[_Sighting], groups: list[list[_Sighting]]) -> bool:
    """The same spot was seen, more confidently, as another class on this patrol: a look-alike
    confusion of the detector (a cup reported as a wine glass), not a second object."""
    mine = sum(s.confidence for s in group)
    pos = np.mean([s.position for s in group], axis=0)
    for other in groups:
        if other is group or other[0].cls == group[0].cls:
            continue
        if (np.linalg.norm(np.mean([s.position for s in other], axis=0) - pos) < SAME_SPOT
                and sum(s.confidence for s in other) > mine):
            return True
    return False


def _seen_firmly_elsewhere(cls: str, group: list[_Sighting], groups: list[list[_Sighting]]) -> bool:
    """The patrol saw an object of ``cls`` away from ``group`` (beyond ``SAME_OBJECT``) firmly: from two
    views, or from one more confident than ``group``'s best, at a spot it saw as no other class. The
    home's one laptop seen so beside a keyboard on the sofa: that keyboard is no misread laptop. Seen once,
    less surely, a look-alike may itself be the misread one (a donut on the counter reported as the cake
    while the cake in the fridge is reported as a donut)."""
    pos = np.mean([s.position for s in group], axis=0)
    own = max(s.confidence for s in group)
    centres = [np.mean([s.position for s in g], axis=0) for g in groups]
    for g, c in zip(groups, centres):
        if g[0].cls != cls or np.linalg.norm(c - pos) < SAME_OBJECT:
            continue
        best = max(s.confidence for s in g)
        if best < MIN_CONFIDENCE or (len(g) < 2 and best <= own):
            continue
        if not any(h[0].cls != cls and np.linalg.norm(d - c) < SAME_SPOT for h, d in zip(groups, centres)):
            return True
    return False


def patrol_sightings(store: Store, episode: str | None = None) -> list[_Sighting]:
    rows = select(store, "patrol_sightings", episode=episode).rows
    out = []
    for r in rows:
        conf = r["confidence"]
        obj = r["object"]
        t = r.get("time")
        out.append(_Sighting(r["detection"].value, r["class"].value, None if obj is None else obj.value,  # type: ignore[union-attr]
                             (float(r["x"].value), float(r["y"].value), float(r["z"].value)),  # type: ignore[union-attr]
                             1.0 if conf is None else float(conf.value),
                             None if r["episode"] is None else r["episode"].value,  # type: ignore[union-attr]
                             None if t is None else datetime.fromisoformat(t.value.replace("Z", "+00:00"))))  # type: ignore[union-attr]
    return out

@dataclass
class MisplacedContext:
    """What `misplaced` reads from the KB besides the patrol: built once, reused over many patrols.

    ``excluded``: the patrol this context's evidence leaves out (`without`), None for the stored facts."""

    models: dict
    portable: set[str]
    usual: dict[str, set[str]]          # class -> regions holding one of its places
    locator: Locator
    store: Store
    excluded: str | None = None
    #: class -> its context choice (`context.ContextChoice`) and kept means, for a held-out context; the
    #: loaded context reads the stored context models instead (`at`).
    choices: dict | None = None

    def peaks(self, cls: str) -> np.ndarray | None:
        """Per place of ``cls`` (in the order of its model in force at any time), its largest share over
        the class's contexts; None for a class without contexts."""
        if not hasattr(self, "_peaks"):
            self._peaks: dict[str, np.ndarray] = {}
            if self.choices is None:
                from kb.queries import select as _select

                latest = {c: m.model for c, m in stored_places(self.store).items()}
                share: dict[str, dict[str, float]] = {}
                for r in _select(self.store, "placement_context_weights").python_rows():
                    c = str(r["class"])
                    if latest.get(c) != str(r["pooled"]):
                        continue
                    k = str(r["cluster"]).rsplit("/", 1)[-1]
                    share.setdefault(c, {})[k] = max(share.get(c, {}).get(k, 0.0), float(r["weight"]))  # type: ignore[arg-type]
                self._peak_by_cluster = share
            else:
                for c, (choice, _, _) in self.choices.items():
                    if choice.weights:
                        self._peaks[c] = np.max(np.stack(list(choice.weights.values())), axis=0)
        if self.choices is None:
            return None
        return self._peaks.get(cls)

    def at(self, t: datetime | None) -> tuple[dict, dict[str, set[str]], dict[str, str]]:
        """The models, usual regions and context keys (class -> "Morning-Weekday", for the classes that
        have one) in force at time ``t``: the pooled ones where a class has no context then."""
        if t is None:
            return self.models, self.usual, {}
        from reasoner.placement.context import _utc, day_part

        t = _utc(t)
        key = (day_part(t), t.isoweekday())
        if not hasattr(self, "_at"):
            self._at: dict[tuple[str, int], tuple[dict, dict[str, set[str]], dict[str, str]]] = {}
        if key not in self._at:
            models, usual, keys = dict(self.models), dict(self.usual), {}
            if self.choices is None:
                for c, m in stored_places(self.store, at=t).items():
                    if m.context is None or c not in models:
                        continue
                    models[c] = _probability(m.places)
                    usual[c] = {p.region for p in m.places if p.region and p.probability >= MIN_CONTEXT_SHARE}
                    keys[c] = m.context.rsplit("/context-", 1)[-1]
                    self.peaks(c)
                    peak = self._peak_by_cluster.get(c, {})
                    self._peaks_at = getattr(self, "_peaks_at", {})
                    self._peaks_at[(key, c)] = np.array([peak.get(p.cluster.rsplit("/", 1)[-1], 0.0) for p in m.places])
            else:
                from reasoner.placement import PlacementProbability
                from reasoner.placement.context import context_at

                for c, (choice, fitted, regions) in self.choices.items():
                    if choice.scheme == "pooled":
                        continue
                    ctx = context_at(choice.scheme, t)
                    if ctx not in choice.weights:
                        continue
                    w = choice.weights[ctx]
                    mix, keep = fitted.mixture, fitted.keep
                    models[c] = PlacementProbability(w, mix.means[keep], mix.covariances[keep])
                    usual[c] = {r for r, share in zip(regions, w) if r and share >= MIN_CONTEXT_SHARE}
                    keys[c] = ctx.key
                    self._peaks_at = getattr(self, "_peaks_at", {})
                    self._peaks_at[(key, c)] = self.peaks(c)
            self._at[key] = (models, usual, keys)
        return self._at[key]

    def out_of_context(self, cls: str, model, position: np.ndarray, t: datetime) -> float | None:
        """For a class judged in context at ``t`` (by `at`): when ``position`` is at one of its places
        (within ``AT_PLACE`` standard deviations) that holds less than ``MIN_CONTEXT_SHARE`` now, the
        place's share now over its peak share at the class's other times; else None."""
        from reasoner.placement.context import _utc, day_part

        t = _utc(t)
        peak = getattr(self, "_peaks_at", {}).get(((day_part(t), t.isoweekday()), cls))
        if peak is None or not len(peak):
            return None
        d = _mahalanobis(model, position)
        j = int(np.argmin(d))
        # A place holding MIN_CONTEXT_SHARE now is one of the class's usual ones now (as for the region
        # rules), however much more it is used at other times: a coarse scheme (day kinds alone) lumps the
        # evenings a laptop spends on the sofa in with the weekday's desk hours.
        if d[j] > AT_PLACE or peak[j] <= 0 or model.weights[j] >= MIN_CONTEXT_SHARE:
            return None
        return float(model.weights[j] / peak[j])

    @classmethod
    def load(cls, store: Store, tolerance: float = 0.05) -> "MisplacedContext":
        places = stored_places(store)
        return cls(models=stored_models(store),
                   portable={str(r["class"]) for r in select(store, "portable_classes").python_rows()},
                   usual={c: {p.region for p in m.places if p.region} for c, m in places.items()},
                   locator=Locator(store, tolerance), store=store)

    def window(self) -> tuple[datetime | None, datetime | None]:
        """The span of the stored models' samples (the memory they were learned from)."""
        if not hasattr(self, "_window"):
            ends = [m.window for m in stored_places(self.store).values() if m.window[0] and m.window[1]]
            self._window = (None, None)
            if ends:
                self._window = (datetime.fromisoformat(min(e[0] for e in ends).replace("Z", "+00:00")),  # type: ignore[assignment]
                                datetime.fromisoformat(max(e[1] for e in ends).replace("Z", "+00:00"))
                                + timedelta(seconds=1))
        return self._window

    def memory(self) -> Detections:
        """Every detection of the models' window (read once)."""
        if not hasattr(self, "_memory"):
            since, until = self.window()
            self._memory = detections(self.store, since=since, until=until)
        return self._memory

    def spot_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The memory's detections at one spot on one patrol (`lookalikes.close_pairs`), found once for
        the look-alikes and for the outvoted detections alike."""
        if not hasattr(self, "_spot_pairs"):
            self._spot_pairs = close_pairs(self.memory())
        return self._spot_pairs

    def lookalikes(self, cls: str) -> set[str]:
        """Classes memory has seen ``cls`` confused with (`lookalikes.lookalike_classes` over the models'
        window)."""
        if not hasattr(self, "_lookalikes"):
            self._lookalikes = lookalike_classes(self.memory(), self.spot_pairs())
        return self._lookalikes.get(cls, set())

    def instances(self, cls: str) -> int:
        """How many objects of ``cls`` the home has, by memory without the excluded patrol
        (`lookalikes.instance_counts`, outvoted detections left out); 0 for a class never seen."""
        if not hasattr(self, "_instances"):
            keep = ~self.outvoted()
            if self.excluded is not None:
                keep &= self.memory().episodes != self.excluded
            self._instances = instance_counts(self.memory(), keep)
        return self._instances.get(cls, 0)

    def outvoted(self) -> np.ndarray:
        """(n,) over `memory`: the detections their own patrol saw more often as another class at their
        spot (`lookalikes.outvoted`), found once for the region days and the instance counts alike."""
        if not hasattr(self, "_outvoted"):
            self._outvoted = outvoted(self.memory(), self.spot_pairs())
        return self._outvoted

    def region_days(self, cls: str, context: str | None = None) -> dict[str, int]:
        """Region IRI -> on how many distinct days memory saw ``cls`` there, within the models' window and
        without the excluded patrol (every class at once, on first use: one vectorised box test); with
        ``context`` (a key such as "Morning-Weekday"), only the detections made in that context.

        A detection its own patrol outvoted (`lookalikes.outvoted`: the spot seen more often as a
        look-alike) counts for no day: the cakes kept on the dining table, now and then reported as a
        donut, made the table a region donuts are seen in, and a donut really left there went unflagged."""
        if not hasattr(self, "_days_by_class"):
            days: dict[str, dict[str, set[int]]] = {}
            self._region_of: dict[str, tuple[list, np.ndarray]] = {}
            memory = self.memory()
            keep = ~self.outvoted()
            memory = Detections(memory.classes[keep], memory.points[keep], memory.seconds[keep], memory.graphs[keep],
                                memory.episodes[keep])
            for c, data in class_samples(self.store, memory=memory, exclude_episode=self.excluded).items():
                per = days.setdefault(c, {})
                regions = [r for r, _ in self.locator.regions(data.points)]
                self._region_of[c] = (regions, data.seconds)
                for region, t in zip(regions, data.seconds):
                    if region is not None:
                        per.setdefault(region, set()).add(int(t // 86400))
            self._days_by_class = {c: {r: len(d) for r, d in per.items()} for c, per in days.items()}
        if context is None:
            return self._days_by_class.get(cls, {})
        from reasoner.placement.context import in_context

        regions, seconds = self._region_of.get(cls, ([], np.zeros(0)))
        keys = in_context(context, seconds)
        per: dict[str, set[int]] = {}
        for region, t, k in zip(regions, seconds, keys):
            if region is not None and k:
                per.setdefault(region, set()).add(int(t // 86400))
        return {r: len(d) for r, d in per.items()}

    def without(self, episode: str | None) -> "MisplacedContext":
        """The evidence for judging ``episode``: this context when the models' memory does not hold that
        patrol; else the same facts learned again without it (`facts.fit_places` with the default
        settings, on the models' window less the patrol's detections). A patrol must not vouch for
        itself: learned from its own sightings, an object left somewhere odd makes its spot look usual
        (a component of its own, or a wider one drawn over to it) and its region one the class is seen in.
        The held-out contexts are kept, one per patrol."""
        if self.excluded is not None:  # a held-out context: ask the one it was made from
            return self if episode == self.excluded else self._base.without(episode)
        if episode is None or not (self.memory().episodes == episode).any():
            return self
        if not hasattr(self, "_held_out"):
            self._held_out: dict[str, MisplacedContext] = {}
        if episode not in self._held_out:
            from reasoner.placement.facts import fit_places

            from reasoner.placement.context import choose_context

            data = class_samples(self.store, memory=self.memory(), exclude_episode=episode)
            places = fit_places(data, locator=self.locator)
            means = {c: f.mixture.means[f.keep] for c, f in places.items()}  # type: ignore[attr-defined]
            flat = [m for c in places for m in means[c]]
            regions = iter(self.locator.regions(flat) if flat else [])
            region_of = {c: [r for r, _ in (next(regions) for _ in means[c])] for c in places}
            usual = {c: {r for r in region_of[c] if r} for c in places}
            # The time contexts learned again too, when the stored facts have them.
            choices = {}
            if self._has_contexts():
                choices = {c: (choose_context(f.mixture, f.keep, data[c].points, data[c].seconds), f, region_of[c])
                           for c, f in places.items()}
            held = MisplacedContext({c: f.probability() for c, f in places.items()}, self.portable, usual,
                                    self.locator, self.store, excluded=episode, choices=choices)
            held._window, held._memory, held._base = self.window(), self.memory(), self
            if hasattr(self, "_lookalikes"):
                held._lookalikes = self._lookalikes
            if hasattr(self, "_spot_pairs"):
                held._spot_pairs = self._spot_pairs
            if hasattr(self, "_outvoted"):
                held._outvoted = self._outvoted
            if hasattr(self, "_patrols"):
                held._patrols = self._patrols
            self._held_out[episode] = held
        return self._held_out[episode]

    def _has_contexts(self) -> bool:
        if not hasattr(self, "_contexts_stored"):
            from reasoner.placement.places import stored_schemes

            self._contexts_stored = bool(stored_schemes(self.store))
        return self._contexts_stored

    def episode(self, patrol: str | None) -> str | None:
        """`find_patrol`, with the patrols read once."""
        if patrol in (None, "", "latest") or str(patrol).startswith(("http://", "https://")):
            return find_patrol(self.store, patrol)
        if not hasattr(self, "_patrols"):
            self._patrols = {p.label: p.episode for p in patrols(self.store) if p.label}
        if patrol not in self._patrols:
            return find_patrol(self.store, patrol)  # raises with the hint
        return self._patrols[patrol]


def misplaced(store: Store, *, below: float = MISPLACED_BELOW, patrol: str | None = None,
              min_confidence: float = MIN_CONFIDENCE, by_region: bool = True, min_days: int = MIN_REGION_DAYS,
              lookalikes: bool = True, context: MisplacedContext | None = None,
              models: dict | None = None, held_out: bool = True, at: datetime | None = None,
              contexts: bool = True) -> list[Misplaced]:
    """The objects of portable classes seen on a patrol (default the latest; a label or episode IRI)
    whose placement probability is below ``below``, least probable first, with the region they are in.

    An object is the patrol's sightings of one class within ``SAME_OBJECT`` of each other, at their
    mean position; its probability is the calibrated p of that position under the class's stored
    model. Below ``below`` it is reported, unless
    * its best detection is below ``min_confidence`` (single low-score detections are mostly the
      detector's false positives), or the spot was seen more confidently as another class on the
      patrol (a look-alike confusion);
    * ``by_region`` (`usual_in_region`): memory saw the class in the semantic-map region it rests in
      (`Locator.resting_region`) on at least ``min_days`` distinct days of the model's window (a
      low-density spot of a region where the class is kept, or a rare habit too sparse for a mixture
      component, such as forks on the dining table at lunch; a misplaced object is put away within a
      day or so), or the region holds one of the class's places and the object is at that place;
    * ``lookalikes``: it was seen once, at a spot usual for a class memory has seen this one confused
      with (`MisplacedContext.lookalikes`: a hair drier reported as a toothbrush where hair driers are
      kept), unless the home has one object of that class (`MisplacedContext.instances`) and the patrol
      saw it firmly elsewhere (`_seen_firmly_elsewhere`: the laptop beside a keyboard left on the sofa);
      an object reported as the same class from two views is taken at its word.
    ``held_out``: when the stored models were learned from the patrol itself (the demo learns from all
    of memory, its latest patrol included), the patrol is judged by the facts learned without it
    (`MisplacedContext.without`); given ``models`` are used as they are.
    ``context`` (`MisplacedContext.load`) carries the facts when evaluating many patrols.
    ``at``: judge by the placement in force at this time (default the patrol's own time, its first
    sighting); ``contexts`` False: by the pooled models whatever the time (the context-free judgement).
    """
    ctx = context if context is not None else MisplacedContext.load(store)
    sightings = patrol_sightings(store, ctx.episode(patrol))
    if models is None and sightings and held_out:
        ctx = ctx.without(sightings[0].episode)
    when = None
    if contexts:
        when = at if at is not None else min((s.time for s in sightings if s.time is not None), default=None)
    in_force, usual, keys = ctx.at(when) if models is None else (models, ctx.usual, {})
    models = in_force
    groups = merge_sightings([s for s in sightings if s.cls in ctx.portable])
    found = []
    for g in groups:
        if g[0].cls not in models or max(s.confidence for s in g) < min_confidence or _seen_as_other(g, groups):
            continue
        pos = np.mean([s.position for s in g], axis=0)
        p = float(models[g[0].cls].probability(pos.reshape(1, 3))[0])
        ratio = None
        if p >= below and g[0].cls in keys:
            ratio = ctx.out_of_context(g[0].cls, models[g[0].cls], pos, when)  # type: ignore[arg-type]
        if p < below or (ratio is not None and ratio < OUT_OF_CONTEXT_RATIO):
            found.append((g, pos, p, ratio))
    where = ctx.locator.regions([pos for _, pos, _, _ in found]) if found else []
    out = []
    for (g, pos, p, ratio), (region, label) in zip(found, where):
        cls = g[0].cls
        rests = ctx.locator.resting_region(region, pos)
        if ratio is not None and ratio < OUT_OF_CONTEXT_RATIO:
            pass  # at a place of its class that belongs to another time: the region rules do not excuse it
        elif by_region and rests is not None and usual_in_region(
                models[cls], pos, rests in usual.get(cls, ()), ctx.region_days(cls, keys.get(cls)).get(rests, 0),
                min_days):
            continue
        if lookalikes and len(g) == 1 and any(
                other in models and models[other].probability(pos.reshape(1, 3))[0] >= below
                and not (ctx.instances(other) == 1 and _seen_firmly_elsewhere(other, g, groups))
                for other in ctx.lookalikes(cls)):
            continue  # usual for a class the detector takes this one for: most likely that object
        out.append(Misplaced(cls, (float(pos[0]), float(pos[1]), float(pos[2])), p,
                             tuple(s.detection for s in g), g[0].obj, region, label, keys.get(cls), ratio))
    return sorted(out, key=lambda m: (m.probability, m.cls))


__all__ = ["misplaced", "Misplaced", "MisplacedContext", "patrol_sightings", "usual_in_region", "MISPLACED_BELOW", "MIN_CONFIDENCE",
           "MIN_REGION_DAYS", "MIN_CONTEXT_SHARE", "MIN_LOOKALIKE", "SAME_OBJECT", "SAME_SPOT"]


def usual_in_region(model, position: np.ndarray, has_place: bool, days: int, min_days: int = MIN_REGION_DAYS) -> bool:
    """Whether the region an object of a class rests in excuses its low probability: memory saw the class
    there on at least ``min_days`` days (a habit, however sparse), or the region holds one of the class's
    places (``has_place``) and the object is at it, within ``AT_PLACE`` standard deviations of a place of
    ``model``. A place seen on fewer days excuses no more than its own spot: the clock seen on the
    coffee table on two days made a place there, and a clock left 40 cm from it went unflagged."""
    if days >= min_days:
        return True
    return has_place and bool(np.min(_mahalanobis(model, position)) <= AT_PLACE)


def _mahalanobis(model, position: np.ndarray) -> np.ndarray:
    """Distance of ``position`` to each component of a `PlacementProbability`, in standard deviations."""
    d = np.asarray(position, dtype=float).reshape(1, 3) - np.asarray(model.means)
    inv = np.linalg.inv(np.asarray(model.covariances))
    return np.sqrt(np.einsum("ki,kij,kj->k", d, inv, d))


def _probability(places) -> "PlacementProbability":  # noqa: F821
    from reasoner.placement import PlacementProbability

    w = np.array([p.weight for p in places])
    return PlacementProbability(w / w.sum(), [list(p.mean) for p in places], [p.covariance for p in places])
