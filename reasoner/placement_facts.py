"""Placement models as facts: fit a mixture per class from episodic memory, write them into
``graphs.PLACEMENT``, read them back, and find the objects of a patrol that are out of place.

* samples: every detection's position per class, with its time and episodic graph
  (``queries/placement_samples.rq``, optionally a time window), fitted with
  ``reasoner.placement.fit_placements`` (optionally recency-weighted, ``half_life`` days);
* facts: one ``tidy:PlacementModel`` per class (covariance type, number of components, BIC, sample count,
  time window, when fitted, ``prov:wasDerivedFrom`` the episodic graphs of its samples) with its
  ``tidy:PlacementCluster`` s (weight, mean, covariance, density at the mean, probability, cost
  ``floor(k / p)``, and the semantic-map region holding the mean, ``tidy:containedInRegion``), replacing
  the graph as a whole (one atomic write);
* places: the latest model's clusters of a class as candidate places (``queries/placement_places.rq``);
* misplaced: a patrol's sightings of portable classes (``queries/portable_classes.rq``), merged per
  object (one object is seen from several stops), whose probability under the stored model of their
  class (``PlacementProbability``, read back from the KB by ``queries/placement_mixtures.rq``) is below
  ``MISPLACED_BELOW``.

A cluster's ``tidy:probability`` is its share of the class's placements among the places asserted:
clusters lighter than ``MIN_WEIGHT`` (BIC will spend a component on a handful of outlier detections)
are not places and are left out, and the others' weights are renormalised. The stored mixture (what
``misplaced`` computes with) is exactly the asserted clusters, so an outlier spot does not make itself
look usual.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone

import numpy as np
from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.errors import UsageError
from kb.queries import select
from kb.store import Store
from kb.vocab import PROV, RDF, XSD, individual, tidy

#: Below this probability a sighting is unusual for its class.
MISPLACED_BELOW = 0.05
#: Covariance floor (m^2) matching the sensor's ~1 cm noise (see fit_placements).
REG_COVAR = 1e-4
#: Clusters lighter than this are outliers, not places.
MIN_WEIGHT = 0.01
#: A place holds detections from at least this many distinct days.
MIN_CLUSTER_DAYS = 2
#: Sightings of one class within this distance (m) in one patrol are one object.
SAME_OBJECT = 0.15
#: Sightings of two classes this close (m) in one patrol are one object seen as two look-alikes.
SAME_SPOT = 0.06
#: A misplaced object needs one detection at least this confident.
MIN_CONFIDENCE = 0.55
#: A region where memory saw a class on this many distinct days is one of its (rare) habits.
MIN_REGION_DAYS = 3
#: Two classes reported at one spot on this many patrols are look-alikes to the detector.
MIN_LOOKALIKE = 3
DEFAULT_K = 100
MAX_COMPONENTS = 8


def _double(v: float) -> Literal:
    return Literal(repr(float(v)), datatype=XSD.double)


def _int(v: int) -> Literal:
    return Literal(str(int(v)), datatype=XSD.integer)


def _datetime(seconds: float) -> Literal:
    t = datetime.fromtimestamp(float(seconds), tz=timezone.utc)
    return Literal(t.strftime("%Y-%m-%dT%H:%M:%S") + (f".{t.microsecond:06d}".rstrip("0") if t.microsecond else "")
                   + "Z", datatype=XSD.dateTime)


def _utc(t: datetime | None) -> datetime | None:
    if t is None:
        return None
    return t.replace(tzinfo=timezone.utc) if t.tzinfo is None else t.astimezone(timezone.utc)


# -- samples ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClassSamples:
    """One class's detections: positions (n, 3), POSIX seconds (n,), and the episodic graph of each."""

    points: np.ndarray
    seconds: np.ndarray
    graph_index: np.ndarray          # (n,) index into ``graphs``
    graphs: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.points)


def class_samples(store: Store, *, since: datetime | None = None, until: datetime | None = None,
                  cls: str | None = None) -> dict[str, ClassSamples]:
    """Class IRI -> its detections in [since, until) (None: unbounded); only ``cls`` when given."""
    params: dict[str, object] = {k: _utc(v) for k, v in (("since", since), ("until", until)) if v is not None}
    if cls is not None:
        params["cls"] = cls
    rows = select(store, "placement_samples", **params).rows
    # A fixed order (the fit's k-means seeding depends on it): class, time, detection IRI.
    rows.sort(key=lambda r: (r["class"].value, r["time"].value, r["detection"].value))  # type: ignore[union-attr]
    by_class: dict[str, list[int]] = {}
    n = len(rows)
    xyz = np.empty((n, 3))
    times: list[str] = []
    graph_of: list[str] = []
    # Terms straight from the store (``.value``): 14k rows through ``to_python`` cost a second.
    for i, r in enumerate(rows):
        by_class.setdefault(r["class"].value, []).append(i)  # type: ignore[union-attr]
        xyz[i] = (float(r["x"].value), float(r["y"].value), float(r["z"].value))  # type: ignore[union-attr]
        times.append(r["time"].value.rstrip("Z"))  # type: ignore[union-attr]
        graph_of.append(r["graph"].value)  # type: ignore[union-attr]
    seconds = (np.array(times, dtype="datetime64[us]").astype(np.int64) / 1e6) if n else np.zeros(0)
    graph_names = np.array(graph_of, dtype=object)
    out = {}
    for cls, idx in by_class.items():
        g, inverse = np.unique(graph_names[idx].astype(str), return_inverse=True)
        out[cls] = ClassSamples(xyz[idx], seconds[idx], inverse.reshape(-1), tuple(str(x) for x in g))
    return out


def samples(store: Store, *, before: datetime | None = None, since: datetime | None = None) -> dict[str, np.ndarray]:
    """Class IRI -> (n, 3) positions of its detections (in [since, before))."""
    return {c: s.points for c, s in class_samples(store, since=since, until=before).items()}


# -- learning ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FitSummary:
    classes: int
    clusters: int
    skipped: tuple[str, ...]  # classes with too few samples
    triples: int
    samples: int = 0
    dropped_clusters: int = 0  # components lighter than min_weight, not asserted as places
    window: tuple[str, str] | None = None  # first and last detection time used
    engine: str = "fast"
    half_life: float | None = None
    seconds: dict[str, float] = field(default_factory=dict)  # time per step


def _places(mix, samples: ClassSamples, min_weight: float, min_days: int) -> np.ndarray:
    """The components of a mixture that are places: weight at least ``min_weight`` and detections
    (each assigned to its most responsible component) from at least ``min_days`` distinct days. One
    patrol's sightings of an object left somewhere odd are not a place, however many views saw it."""
    from reasoner.placement.probability import log_density

    logp = np.stack([np.log(w) + log_density(np.ones(1), mu[None], cov[None], samples.points)
                     for w, mu, cov in zip(mix.weights, mix.means, mix.covariances)])
    owner = np.argmax(logp, axis=0)
    day = (samples.seconds // 86400).astype(np.int64)
    days = np.array([len(np.unique(day[owner == k])) for k in range(mix.n_components)])
    return np.flatnonzero((mix.weights >= min_weight) & (days >= min_days))


def learn_placements(store: Store, *, engine: str = "fast", k: int = DEFAULT_K, seed: int = 0,
                     since: datetime | None = None, until: datetime | None = None,
                     before: datetime | None = None, half_life: float | None = None,
                     max_components: int = MAX_COMPONENTS, min_weight: float = MIN_WEIGHT,
                     min_days: int = MIN_CLUSTER_DAYS, reg_covar: float = REG_COVAR, device=None) -> FitSummary:
    """Fit every class on its detections in [since, until) and replace ``graphs.PLACEMENT`` with the models.

    When no class could be fitted (no detections in the window) the placement graph is left as it was.

    ``before`` is the old name of ``until``. ``half_life`` (days, fast engine only) weights each
    detection by ``0.5 ** (age / half_life)``, the age counted from the newest detection used (or from
    ``until`` when given), so the map follows habits that change. ``k`` scales the planner costs.
    """
    import time

    from reasoner.containment import DEFAULT_TOLERANCE
    from reasoner.placement import PlacementProbability, fit_placements, half_life_weights
    from reasoner.placement.model import MIN_SAMPLES

    if k <= 0:
        raise UsageError(f"k must be > 0, not {k}")
    if half_life is not None and not half_life > 0:
        raise UsageError(f"the half-life must be a positive number of days, not {half_life}")
    if half_life is not None and engine != "fast":
        raise UsageError("recency weighting (--half-life) needs the fast engine: scikit-learn's "
                         "GaussianMixture takes no sample weights")
    if not 0 <= min_weight < 1:
        raise UsageError(f"min_weight must be in [0, 1), not {min_weight}")
    until = until if until is not None else before
    if since is not None and until is not None and _utc(since) >= _utc(until):
        raise UsageError(f"empty time window: since {since.isoformat()} is not before until {until.isoformat()}")
    steps: dict[str, float] = {}
    t = time.perf_counter()
    data = class_samples(store, since=since, until=until)
    steps["samples"] = time.perf_counter() - t
    weights = None
    if half_life is not None and data:
        ref = _utc(until).timestamp() if until is not None else max(float(s.seconds.max()) for s in data.values())
        weights = {c: half_life_weights(s.seconds, half_life, now=ref) for c, s in data.items()}
    t = time.perf_counter()
    fitted = fit_placements({c: s.points for c, s in data.items()}, weights=weights, engine=engine, seed=seed,
                            max_components=max_components, reg_covar=reg_covar, device=device)
    steps["fit"] = time.perf_counter() - t

    t = time.perf_counter()
    now = datetime.now(timezone.utc).replace(microsecond=0)
    stamp = now.strftime("%Y%m%dT%H%M%SZ")
    classes = sorted(fitted)
    kept = {c: _places(fitted[c], data[c], min_weight, min_days) for c in classes}
    for c in classes:  # a model keeps at least its heaviest cluster
        if not len(kept[c]):
            kept[c] = np.array([int(np.argmax(fitted[c].weights))])
    # One region lookup for every kept mean of every class (one box query, one vectorised test).
    all_means = np.concatenate([fitted[c].means[kept[c]] for c in classes]) if classes else np.zeros((0, 3))
    where = Locator(store, tolerance=DEFAULT_TOLERANCE).regions(all_means) if len(all_means) else []
    steps["regions"] = time.perf_counter() - t

    t = time.perf_counter()
    triples: list[Triple] = []
    n_clusters = dropped = 0
    offset = 0
    for cls in classes:
        mix, keep, s = fitted[cls], kept[cls], data[cls]
        name = cls.rsplit("#", 1)[-1]
        model = individual(f"placement/{name}/{stamp}")
        triples += [Triple(model, RDF.type, tidy.PlacementModel), Triple(model, tidy.forClass, NamedNode(cls)),
                    Triple(model, tidy.sampleCount, _int(mix.n_samples)),
                    Triple(model, tidy.covarianceType, Literal(mix.covariance_type)),
                    Triple(model, tidy.nComponents, _int(mix.n_components)),
                    Triple(model, tidy.bic, _double(mix.bic)),
                    Triple(model, tidy.fittedAt, Literal(now.strftime("%Y-%m-%dT%H:%M:%SZ"), datatype=XSD.dateTime)),
                    Triple(model, tidy.windowStart, _datetime(s.seconds.min())),
                    Triple(model, tidy.windowEnd, _datetime(s.seconds.max()))]
        if half_life is not None:
            triples.append(Triple(model, tidy.halfLifeDays, _double(half_life)))
        triples += [Triple(model, PROV.wasDerivedFrom, NamedNode(g)) for g in s.graphs]
        w = mix.weights[keep] / mix.weights[keep].sum()
        prob = PlacementProbability(w, mix.means[keep], mix.covariances[keep], seed=seed)
        density = prob.density_at_means()
        for j, (m, p) in enumerate(zip(keep, w)):
            c = individual(f"placement/{name}/{stamp}/cluster-{int(m)}")
            mean = mix.means[m]
            cov = [[round(float(v), 12) for v in row] for row in mix.covariances[m]]
            triples += [Triple(model, tidy.hasCluster, c), Triple(c, RDF.type, tidy.PlacementCluster),
                        Triple(c, tidy.weight, _double(mix.weights[m])), Triple(c, tidy.meanX, _double(mean[0])),
                        Triple(c, tidy.meanY, _double(mean[1])), Triple(c, tidy.meanZ, _double(mean[2])),
                        Triple(c, tidy.covariance, Literal(json.dumps(cov))),
                        Triple(c, tidy.densityAtMean, _double(density[j])),
                        Triple(c, tidy.probability, _double(p)),
                        Triple(c, tidy.cost, _int(math.floor(k / p)))]
            region = where[offset + j][0]
            if region is not None:
                triples.append(Triple(c, tidy.containedInRegion, NamedNode(region)))
            n_clusters += 1
        offset += len(keep)
        dropped += mix.n_components - len(keep)
    if classes:  # nothing learned (an empty window, no memory): keep the models there are
        store.replace_graph(graphs.PLACEMENT, triples)
    steps["write"] = time.perf_counter() - t
    skipped = tuple(sorted(c.rsplit("#", 1)[-1] for c, s in data.items() if len(s) < MIN_SAMPLES))
    used = [data[c] for c in classes]
    window = None
    if used:
        window = (str(_datetime(min(s.seconds.min() for s in used)).value),
                  str(_datetime(max(s.seconds.max() for s in used)).value))
    return FitSummary(len(fitted), n_clusters, skipped, len(triples), sum(len(s) for s in used), dropped,
                      window, engine, half_life, steps)


# -- reading the facts back -------------------------------------------------------------------------------
def stored_models(store: Store) -> dict[str, "PlacementProbability"]:  # noqa: F821
    """Class IRI -> the probability map of its latest stored model (its asserted clusters)."""
    from reasoner.placement import PlacementProbability

    latest: dict[str, str] = {}
    parts: dict[str, list[tuple[float, list[float], list[float]]]] = {}
    for r in select(store, "placement_mixtures").python_rows():
        cls, model = str(r["class"]), str(r["model"])
        if latest.setdefault(cls, model) != model:
            continue  # an older model of the class
        parts.setdefault(cls, []).append((float(r["weight"]), [float(r["x"]), float(r["y"]), float(r["z"])],  # type: ignore[arg-type]
                                          json.loads(str(r["covariance"]))))
    out = {}
    for cls, rows in parts.items():
        w = np.array([p[0] for p in rows])
        out[cls] = PlacementProbability(w / w.sum(), [p[1] for p in rows], [p[2] for p in rows])
    return out


@dataclass(frozen=True)
class Place:
    """A candidate place of a class: one asserted cluster of its latest model."""

    cluster: str
    model: str
    cls: str
    probability: float
    cost: int | None
    weight: float
    mean: tuple[float, float, float | None]
    covariance: np.ndarray
    density: float | None
    region: str | None
    region_label: str | None
    furniture: str | None
    furniture_label: str | None

    def as_dict(self) -> dict[str, object]:
        return {"cluster": self.cluster, "class": self.cls, "probability": self.probability, "cost": self.cost,
                "weight": self.weight, "mean": list(self.mean), "density_at_mean": self.density,
                "region": self.region, "region_label": self.region_label, "furniture": self.furniture,
                "furniture_label": self.furniture_label}


@dataclass(frozen=True)
class StoredModel:
    model: str
    cls: str
    fitted_at: str | None
    sample_count: int
    covariance_type: str
    n_components: int
    window: tuple[str | None, str | None]
    places: tuple[Place, ...]


def _opt(v: object) -> str | None:
    return None if v is None else str(v)


def stored_places(store: Store, cls: str | None = None) -> dict[str, StoredModel]:
    """Class IRI -> its latest stored model with its places, most probable first."""
    rows = select(store, "placement_places", cls=cls).python_rows()
    latest: dict[str, tuple[str, str]] = {}
    for r in rows:
        key = (str(r["fittedAt"] or ""), str(r["model"]))
        if key > latest.get(str(r["class"]), ("", "")):
            latest[str(r["class"])] = key
    out: dict[str, StoredModel] = {}
    places: dict[str, list[Place]] = {}
    for r in rows:
        c = str(r["class"])
        if latest[c][1] != str(r["model"]):
            continue
        if c not in out:
            out[c] = StoredModel(str(r["model"]), c, _opt(r["fittedAt"]), int(r["sampleCount"]),  # type: ignore[arg-type]
                                 str(r["covarianceType"]), int(r["nComponents"]),  # type: ignore[arg-type]
                                 (_opt(r["windowStart"]), _opt(r["windowEnd"])), ())
        z = r["z"]
        w = float(r["weight"])  # type: ignore[arg-type]
        places.setdefault(c, []).append(Place(
            str(r["cluster"]), str(r["model"]), c, float(r["probability"]) if r["probability"] is not None else w,  # type: ignore[arg-type]
            None if r["cost"] is None else int(r["cost"]), w,  # type: ignore[arg-type]
            (float(r["x"]), float(r["y"]), None if z is None else float(z)),  # type: ignore[arg-type]
            np.asarray(json.loads(str(r["covariance"])), dtype=float),
            None if r["density"] is None else float(r["density"]),  # type: ignore[arg-type]
            _opt(r["region"]), _opt(r["regionLabel"]), _opt(r["furniture"]), _opt(r["furnitureLabel"])))
    for c, m in out.items():
        ordered = tuple(sorted(places[c], key=lambda p: (-p.probability, p.cluster)))
        out[c] = StoredModel(m.model, m.cls, m.fitted_at, m.sample_count, m.covariance_type, m.n_components,
                             m.window, ordered)
    return out


# -- misplaced objects ------------------------------------------------------------------------------------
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

    def as_dict(self) -> dict[str, object]:
        return {"class": self.cls, "position": list(self.position), "probability": self.probability,
                "region": self.region, "region_label": self.region_label, "object": self.obj,
                "detections": list(self.detections)}


@dataclass(frozen=True)
class _Sighting:
    detection: str
    cls: str
    obj: str | None
    position: tuple[float, float, float]
    confidence: float


def _merge(sightings: Sequence[_Sighting]) -> list[list[_Sighting]]:
    """Group one patrol's sightings of a class into objects (greedy, by distance to the group's first):
    one object is seen from several stops."""
    groups: list[list[_Sighting]] = []
    for s in sightings:
        for g in groups:
            if g[0].cls == s.cls and (s.obj == g[0].obj) and math.dist(g[0].position, s.position) < SAME_OBJECT:
                g.append(s)
                break
        else:
            groups.append([s])
    return groups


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


def patrol_sightings(store: Store, episode: str | None = None) -> list[_Sighting]:
    rows = select(store, "patrol_sightings", episode=episode).rows
    out = []
    for r in rows:
        conf = r["confidence"]
        obj = r["object"]
        out.append(_Sighting(r["detection"].value, r["class"].value, None if obj is None else obj.value,  # type: ignore[union-attr]
                             (float(r["x"].value), float(r["y"].value), float(r["z"].value)),  # type: ignore[union-attr]
                             1.0 if conf is None else float(conf.value)))
    return out


@dataclass(frozen=True)
class Patrol:
    episode: str
    label: str | None
    start: str | None


def patrols(store: Store) -> list[Patrol]:
    """The patrols in memory, oldest first."""
    return [Patrol(str(r["episode"]), _opt(r["label"]), _opt(r["start"]))
            for r in select(store, "patrols").python_rows()]


def find_patrol(store: Store, patrol: str | None) -> str | None:
    """The episode IRI of ``patrol`` (its label such as ``2026-02-14/4``, or an episode IRI); None or
    ``latest``: None (the latest patrol)."""
    if patrol in (None, "", "latest"):
        return None
    assert patrol is not None
    if patrol.startswith(("http://", "https://")):
        return patrol
    found = [str(r["episode"]) for r in select(store, "patrols", patrol=patrol).python_rows()]
    if not found:
        known = [p.label for p in patrols(store) if p.label]
        hint = f" (the latest is {known[-1]})" if known else " (memory holds no patrol)"
        raise UsageError(f"no patrol {patrol!r} in memory{hint}")
    return found[-1]


class Locator:
    """Which semantic-map region holds each of many points: the innermost box (``containment.Boxes``),
    read once from ``queries/map_boxes.rq``; a spot stands for the region it is in."""

    def __init__(self, store: Store, tolerance: float = 0.05) -> None:
        from reasoner.containment import POINT_SPOT_HALF, Boxes

        rows: dict[str, dict] = {}
        for r in select(store, "map_boxes").python_rows():
            rows.setdefault(str(r["node"]), r)
        iris = tuple(rows)
        n = len(iris)
        centers, yaws, halves = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))
        for i, r in enumerate(rows.values()):
            z = r["z"]
            centers[i] = (r["x"], r["y"], 0.0 if z is None else z)
            yaws[i] = r["yaw"] or 0.0
            halves[i] = (POINT_SPOT_HALF if r["hx"] is None else r["hx"], POINT_SPOT_HALF if r["hy"] is None else r["hy"],
                         np.inf if z is None or r["hz"] is None else r["hz"])
        self.parent = {iri: _opt(r["parent"]) for iri, r in rows.items()}
        self.label = {iri: _opt(r["label"]) for iri, r in rows.items()}
        self.boxes = Boxes(iris, tuple(self.label[i] for i in iris), (None,) * n, centers, yaws, halves)
        self.depth = [self._depth(i) for i in iris]
        self.tolerance = tolerance

    def _depth(self, iri: str) -> int:
        d, seen = 0, {iri}
        while (up := self.parent.get(iri)) is not None and up not in seen:
            d, iri = d + 1, up
            seen.add(up)
        return d

    def regions(self, points) -> list[tuple[str | None, str | None]]:
        """(region IRI, label) holding each point: the spot's region, not the spot itself."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        out: list[tuple[str | None, str | None]] = []
        for j in self.boxes.innermost(pts, self.tolerance, self.depth) if len(pts) else []:
            if j is None:
                out.append((None, None))
                continue
            iri = self.boxes.iris[j]
            up = self.parent.get(iri)
            if "/spot/" in iri and up is not None:
                iri = up
            out.append((iri, self.label.get(iri)))
        return out


@dataclass
class MisplacedContext:
    """What `misplaced` reads from the KB besides the patrol: built once, reused over many patrols."""

    models: dict
    portable: set[str]
    usual: dict[str, set[str]]          # class -> regions holding one of its places
    locator: Locator
    store: Store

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

    def lookalikes(self, cls: str) -> set[str]:
        """Classes memory has seen ``cls`` confused with: both reported at one spot (``SAME_SPOT``) on
        one patrol, on at least ``MIN_LOOKALIKE`` patrols of the models' window."""
        if not hasattr(self, "_lookalikes"):
            since, until = self.window()
            params = {k: v for k, v in (("since", since), ("until", until)) if v is not None}
            by_episode: dict[str, list[tuple[str, float, float, float]]] = {}
            for r in select(self.store, "episode_detections", **params).rows:
                by_episode.setdefault(r["episode"].value, []).append(  # type: ignore[union-attr]
                    (r["class"].value, float(r["x"].value), float(r["y"].value), float(r["z"].value)))  # type: ignore[union-attr]
            pairs: dict[tuple[str, str], int] = {}
            for rows in by_episode.values():
                names = [r[0] for r in rows]
                xyz = np.array([r[1:] for r in rows])
                close = np.linalg.norm(xyz[:, None] - xyz[None], axis=-1) < SAME_SPOT
                seen = set()
                for i, j in zip(*np.nonzero(np.triu(close, 1))):
                    a, b = names[i], names[j]
                    if a != b:
                        seen.add((min(a, b), max(a, b)))
                for pair in seen:
                    pairs[pair] = pairs.get(pair, 0) + 1
            self._lookalikes: dict[str, set[str]] = {}
            for (a, b), n in pairs.items():
                if n >= MIN_LOOKALIKE:
                    self._lookalikes.setdefault(a, set()).add(b)
                    self._lookalikes.setdefault(b, set()).add(a)
        return self._lookalikes.get(cls, set())

    def region_days(self, cls: str) -> dict[str, int]:
        """Region IRI -> on how many distinct days memory saw ``cls`` there, within the models' window
        (every class at once, on first use: one query and one vectorised box test)."""
        if not hasattr(self, "_days_by_class"):
            since, until = self.window()
            days: dict[str, dict[str, set[int]]] = {}
            for c, data in class_samples(self.store, since=since, until=until).items():
                per = days.setdefault(c, {})
                for (region, _), t in zip(self.locator.regions(data.points), data.seconds):
                    if region is not None:
                        per.setdefault(region, set()).add(int(t // 86400))
            self._days_by_class = {c: {r: len(d) for r, d in per.items()} for c, per in days.items()}
        return self._days_by_class.get(cls, {})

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
              models: dict | None = None) -> list[Misplaced]:
    """The objects of portable classes seen on a patrol (default the latest; a label or episode IRI)
    whose placement probability is below ``below``, least probable first, with the region they are in.

    An object is the patrol's sightings of one class within ``SAME_OBJECT`` of each other, at their
    mean position; its probability is the calibrated p of that position under the class's stored
    model. Below ``below`` it is reported, unless
    * its best detection is below ``min_confidence`` (single low-score detections are mostly the
      detector's false positives), or the spot was seen more confidently as another class on the
      patrol (a look-alike confusion);
    * ``by_region``: the semantic-map region it is in holds one of the class's places (a low-density
      spot of a region where the class is kept), or memory saw the class in that region on at least
      ``min_days`` distinct days of the model's window (a rare habit too sparse for a mixture component,
      such as forks on the dining table at lunch; a misplaced object is put away within a day or so);
    * ``lookalikes``: it was seen once, at a spot usual for a class memory has seen this one confused
      with (`MisplacedContext.lookalikes`: a hair drier reported as a toothbrush where hair driers are
      kept); an object reported as the same class from two views is taken at its word.
    ``context`` (`MisplacedContext.load`) carries the facts when evaluating many patrols.
    """
    ctx = context if context is not None else MisplacedContext.load(store)
    models = ctx.models if models is None else models
    sightings = patrol_sightings(store, ctx.episode(patrol))
    groups = _merge([s for s in sightings if s.cls in ctx.portable])
    found = []
    for g in groups:
        if g[0].cls not in models or max(s.confidence for s in g) < min_confidence or _seen_as_other(g, groups):
            continue
        pos = np.mean([s.position for s in g], axis=0)
        p = float(models[g[0].cls].probability(pos.reshape(1, 3))[0])
        if p < below:
            found.append((g, pos, p))
    where = ctx.locator.regions([pos for _, pos, _ in found]) if found else []
    out = []
    for (g, pos, p), (region, label) in zip(found, where):
        cls = g[0].cls
        if by_region and region is not None and (region in ctx.usual.get(cls, ())
                                                 or ctx.region_days(cls).get(region, 0) >= min_days):
            continue
        if lookalikes and len(g) == 1 and any(other in models and models[other].probability(pos.reshape(1, 3))[0] >= below
                              for other in ctx.lookalikes(cls)):
            continue  # usual for a class the detector takes this one for: most likely that object
        out.append(Misplaced(cls, (float(pos[0]), float(pos[1]), float(pos[2])), p,
                             tuple(s.detection for s in g), g[0].obj, region, label))
    return sorted(out, key=lambda m: (m.probability, m.cls))


__all__ = ["learn_placements", "misplaced", "Misplaced", "stored_models", "stored_places", "StoredModel", "Place",
           "samples", "class_samples", "ClassSamples", "FitSummary", "patrols", "find_patrol", "Patrol",
           "MISPLACED_BELOW", "MIN_WEIGHT", "REG_COVAR", "DEFAULT_K", "MisplacedContext", "Locator"]
