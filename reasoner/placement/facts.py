"""Placement models as facts: fit a mixture per class from episodic memory and write them into
``graphs.PLACEMENT``.

* samples (`samples.class_samples`) fitted with ``reasoner.placement.fit_placements`` (optionally
  recency-weighted, ``half_life`` days);
* facts: one ``tidy:PlacementModel`` per class (covariance type, number of components, BIC, sample count,
  time window, when fitted, ``prov:wasDerivedFrom`` the episodic graphs of its samples) with its
  ``tidy:PlacementCluster`` s (weight, mean, covariance, density at the mean, probability, cost
  ``floor(k / p)``, and the semantic-map region holding the mean, ``tidy:containedInRegion``), replacing
  the graph as a whole (one atomic write);
* time contexts (`context.choose_context`, on by default): each model says how its class's placements
  depend on the time (``tidy:contextScheme``, with the held-out evidence: ``tidy:contextGain``,
  ``tidy:contextFoldsWon``); a class that follows a scheme gets one ``tidy:ContextPlacementModel`` per
  context its memory covers (``tidy:inDayPart``, ``tidy:onDayKind``), ``tidy:contextOf`` the pooled model,
  with the pooled model's places reweighted by that context's detections (clusters of its own: weight,
  mean, covariance, density at the mean, probability, cost, region), derived from the same graphs.

A cluster's ``tidy:probability`` is its share of the class's placements among the places asserted:
clusters lighter than ``MIN_WEIGHT`` (BIC will spend a component on a handful of outlier detections)
are not places and are left out, and the others' weights are renormalised. The stored mixture (what
``misplaced`` computes with, read back by `places.stored_models`) is exactly the asserted clusters, so
an outlier spot does not make itself look usual.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np
from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.derived import version_triples
from kb.errors import UsageError
from kb.store import Store
from kb.vocab import PROV, RDF, XSD, individual, tidy
from reasoner.placement.locator import Locator
from reasoner.placement.samples import ClassSamples, class_samples, utc

#: Covariance floor (m^2) matching the sensor's ~1 cm noise (see fit_placements).
REG_COVAR = 1e-4
#: Clusters lighter than this are outliers, not places.
MIN_WEIGHT = 0.01
#: A place holds detections from at least this many distinct days.
MIN_CLUSTER_DAYS = 2
#: A place is no wider than this (m, the largest standard deviation of its cluster): a surface 2.6 m long
#: (uniform over its length). The largest region of the sim's home is 1.7 m (0.48 m) and its places
#: measure below 0.5 m; the components over the scattered odd spots of a class are 1-3 m wide.
MAX_PLACE_SPREAD = 0.75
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
    contexts: dict[str, str] = field(default_factory=dict)  # class local name -> its context scheme


def _places(mix, samples: ClassSamples, min_weight: float, min_days: int,
            max_spread: float = MAX_PLACE_SPREAD, regions: np.ndarray | None = None) -> np.ndarray:
    """The components of a mixture that are places: weight at least ``min_weight``, detections (each
    assigned to its most responsible component) from at least ``min_days`` distinct days, and no axis
    with a standard deviation above ``max_spread``. One patrol's sightings of an object left somewhere
    odd are not a place, however many views saw it; nor is a component BIC spends on the scattered
    sightings of odd spots all over the home (metres wide): kept, it makes everywhere a little usual
    and hides every misplaced object within it.

    ``regions`` (the semantic-map region of each sample, "" outside every region): the days are counted
    in one region, the component's best: a place is where the class is kept, seen there on ``min_days``
    days. A component BIC lays over the sightings of one day on the desk and a few strays of other days
    elsewhere is no place; kept, it makes the desk a region the class is kept in, and a backpack really
    left there is excused."""
    from reasoner.placement.probability import log_density

    logp = np.stack([np.log(w) + log_density(np.ones(1), mu[None], cov[None], samples.points)
                     for w, mu, cov in zip(mix.weights, mix.means, mix.covariances)])
    owner = np.argmax(logp, axis=0)
    day = (samples.seconds // 86400).astype(np.int64)
    if regions is None:
        days = np.array([len(np.unique(day[owner == k])) for k in range(mix.n_components)])
    else:
        regions = np.asarray(regions, dtype=str)
        days = np.array([max((len(np.unique(day[(owner == k) & (regions == r)])) for r in np.unique(regions[owner == k])),
                             default=0) for k in range(mix.n_components)])
    spread = np.sqrt(np.linalg.eigvalsh(mix.covariances).max(axis=1))
    return np.flatnonzero((mix.weights >= min_weight) & (days >= min_days) & (spread <= max_spread))


@dataclass(frozen=True)
class FittedPlaces:
    """One class's fitted mixture and the components of it that are places (`_places`)."""

    mixture: object          # reasoner.placement.PlacementMixture
    keep: np.ndarray         # indices of the components asserted as places

    def probability(self, seed: int = 0):
        """The probability map of the places alone, weights renormalised: what the KB stores."""
        from reasoner.placement import PlacementProbability

        mix = self.mixture
        w = mix.weights[self.keep] / mix.weights[self.keep].sum()  # type: ignore[attr-defined]
        return PlacementProbability(w, mix.means[self.keep], mix.covariances[self.keep], seed=seed)  # type: ignore[attr-defined]


def fit_places(data: dict[str, ClassSamples], *, engine: str = "fast", seed: int = 0, half_life: float | None = None,
               ref: float | None = None, max_components: int = MAX_COMPONENTS, min_weight: float = MIN_WEIGHT,
               min_days: int = MIN_CLUSTER_DAYS, reg_covar: float = REG_COVAR, device=None,
               locator: Locator | None = None) -> dict[str, FittedPlaces]:
    """Class IRI -> its lowest-BIC mixture and places, for every class with enough samples. ``half_life``
    (days) weights each sample by its age before ``ref`` (POSIX seconds; default the newest sample).
    ``locator`` (the semantic map): a place's days are counted in one region (`_places`)."""
    from reasoner.placement import fit_placements, half_life_weights

    weights = None
    if half_life is not None and data:
        ref = ref if ref is not None else max(float(s.seconds.max()) for s in data.values())
        weights = {c: half_life_weights(s.seconds, half_life, now=ref) for c, s in data.items()}
    fitted = fit_placements({c: s.points for c, s in data.items()}, weights=weights, engine=engine, seed=seed,
                            max_components=max_components, reg_covar=reg_covar, device=device)
    regions: dict[str, np.ndarray] = {}
    if locator is not None and locator.boxes.iris and fitted:
        names = sorted(fitted)
        where = iter(locator.regions(np.concatenate([data[c].points for c in names])))
        regions = {c: np.array([r or "" for r, _ in (next(where) for _ in range(len(data[c])))], dtype=str)
                   for c in names}
    out = {}
    for c in sorted(fitted):
        keep = _places(fitted[c], data[c], min_weight, min_days, regions=regions.get(c))
        if not len(keep):  # a model keeps at least its heaviest cluster
            keep = np.array([int(np.argmax(fitted[c].weights))])
        out[c] = FittedPlaces(fitted[c], keep)
    return out


def learn_placements(store: Store, *, engine: str = "fast", k: int = DEFAULT_K, seed: int = 0,
                     since: datetime | None = None, until: datetime | None = None,
                     before: datetime | None = None, half_life: float | None = None,
                     max_components: int = MAX_COMPONENTS, min_weight: float = MIN_WEIGHT,
                     min_days: int = MIN_CLUSTER_DAYS, reg_covar: float = REG_COVAR, device=None,
                     contexts: bool = True) -> FitSummary:
    """Fit every class on its detections in [since, until) and replace ``graphs.PLACEMENT`` with the models.

    When no class could be fitted (no detections in the window) the placement graph is left as it was.

    ``before`` is the old name of ``until``. ``half_life`` (days, fast engine only) weights each
    detection by ``0.5 ** (age / half_life)``, the age counted from the newest detection used (or from
    ``until`` when given), so the map follows habits that change. ``k`` scales the planner costs.
    ``contexts``: also learn whether and how each class's places depend on the time (module docstring).
    """
    import time

    from reasoner.semantic.containment import DEFAULT_TOLERANCE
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
    if since is not None and until is not None and utc(since) >= utc(until):
        raise UsageError(f"empty time window: since {since.isoformat()} is not before until {until.isoformat()}")
    steps: dict[str, float] = {}
    t = time.perf_counter()
    data = class_samples(store, since=since, until=until)
    steps["samples"] = time.perf_counter() - t
    t = time.perf_counter()
    locator = Locator(store, tolerance=DEFAULT_TOLERANCE)
    places = fit_places(data, engine=engine, seed=seed, half_life=half_life,
                        ref=utc(until).timestamp() if until is not None else None, max_components=max_components,
                        min_weight=min_weight, min_days=min_days, reg_covar=reg_covar, device=device, locator=locator)
    steps["fit"] = time.perf_counter() - t

    t = time.perf_counter()
    choices = {}
    if contexts:
        from reasoner.placement.context import choose_context

        choices = {c: choose_context(places[c].mixture, places[c].keep, data[c].points, data[c].seconds)
                   for c in places}
    steps["contexts"] = time.perf_counter() - t

    t = time.perf_counter()
    now = datetime.now(timezone.utc).replace(microsecond=0)
    stamp = now.strftime("%Y%m%dT%H%M%SZ")
    classes = list(places)
    fitted = {c: places[c].mixture for c in classes}
    kept = {c: places[c].keep for c in classes}
    # One region lookup for every kept mean of every class (one box query, one vectorised test).
    all_means = np.concatenate([fitted[c].means[kept[c]] for c in classes]) if classes else np.zeros((0, 3))
    where = locator.regions(all_means) if len(all_means) else []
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
        prob = places[cls].probability(seed)
        regions = [where[offset + j][0] for j in range(len(keep))]
        triples += _cluster_triples(model, f"placement/{name}/{stamp}", mix, keep, mix.weights[keep], w,
                                    prob.density_at_means(), regions, k)
        n_clusters += len(keep)
        if cls in choices:
            triples += _context_triples(model, f"placement/{name}/{stamp}", cls, mix, keep, choices[cls], regions,
                                        s.graphs, now, k, seed)
        offset += len(keep)
        dropped += mix.n_components - len(keep)
    if classes:  # nothing learned (an empty window, no memory): keep the models there are
        # With the version of the map the regions come from: a later map makes them stale (kb.derived).
        triples += version_triples(store, graphs.PLACEMENT)
        store.replace_graph(graphs.PLACEMENT, triples)
    steps["write"] = time.perf_counter() - t
    skipped = tuple(sorted(c.rsplit("#", 1)[-1] for c, s in data.items() if len(s) < MIN_SAMPLES))
    used = [data[c] for c in classes]
    window = None
    if used:
        window = (str(_datetime(min(s.seconds.min() for s in used)).value),
                  str(_datetime(max(s.seconds.max() for s in used)).value))
    return FitSummary(len(fitted), n_clusters, skipped, len(triples), sum(len(s) for s in used), dropped,
                      window, engine, half_life, steps,
                      {c.rsplit("#", 1)[-1]: ch.scheme for c, ch in choices.items()})


def _cluster_triples(model: NamedNode, path: str, mix, keep: np.ndarray, weights: np.ndarray, probability: np.ndarray,
                     density: np.ndarray, regions: list[str | None], k: int) -> list[Triple]:
    """The ``tidy:PlacementCluster`` s of a model (pooled or context): the kept components of ``mix`` with
    these weights, probabilities (shares of the places, sum 1) and densities at the means."""
    triples = []
    for j, m in enumerate(keep):
        c = individual(f"{path}/cluster-{int(m)}")
        mean = mix.means[m]
        cov = [[round(float(v), 12) for v in row] for row in mix.covariances[m]]
        p = float(probability[j])
        triples += [Triple(model, tidy.hasCluster, c), Triple(c, RDF.type, tidy.PlacementCluster),
                    Triple(c, tidy.weight, _double(weights[j])), Triple(c, tidy.meanX, _double(mean[0])),
                    Triple(c, tidy.meanY, _double(mean[1])), Triple(c, tidy.meanZ, _double(mean[2])),
                    Triple(c, tidy.covariance, Literal(json.dumps(cov))),
                    Triple(c, tidy.densityAtMean, _double(density[j])),
                    Triple(c, tidy.probability, _double(p)),
                    Triple(c, tidy.cost, _int(math.floor(k / max(p, 1e-12))))]
        if regions[j] is not None:
            triples.append(Triple(c, tidy.containedInRegion, NamedNode(regions[j])))  # type: ignore[arg-type]
    return triples


def _context_triples(model: NamedNode, path: str, cls: str, mix, keep: np.ndarray, choice, regions: list[str | None],
                     derived_from: tuple[str, ...], now: datetime, k: int, seed: int) -> list[Triple]:
    """The context scheme of a pooled model and, when it is not "pooled", its context models."""
    from reasoner.placement import PlacementProbability

    triples = [Triple(model, tidy.contextScheme, Literal(choice.scheme)),
               Triple(model, tidy.contextGain, _double(choice.gains[choice.scheme])),
               Triple(model, tidy.contextFoldsWon, Literal(f"{choice.wins[choice.scheme]}/{choice.folds}"))]
    for ctx, w in sorted(choice.weights.items(), key=lambda kv: kv[0].key):
        cm = individual(f"{path}/context-{ctx.key}")
        triples += [Triple(cm, RDF.type, tidy.ContextPlacementModel), Triple(cm, tidy.contextOf, model),
                    Triple(cm, tidy.forClass, NamedNode(cls)), Triple(cm, tidy.sampleCount, _int(choice.counts[ctx])),
                    Triple(cm, tidy.fittedAt, Literal(now.strftime("%Y-%m-%dT%H:%M:%SZ"), datatype=XSD.dateTime))]
        if ctx.day_part:
            triples.append(Triple(cm, tidy.inDayPart, getattr(tidy, ctx.day_part)))
        if ctx.day_kind:
            triples.append(Triple(cm, tidy.onDayKind, getattr(tidy, ctx.day_kind)))
        triples += [Triple(cm, PROV.wasDerivedFrom, NamedNode(g)) for g in derived_from]
        prob = PlacementProbability(w, mix.means[keep], mix.covariances[keep], seed=seed)
        triples += _cluster_triples(cm, f"{path}/context-{ctx.key}", mix, keep, w, w, prob.density_at_means(),
                                    regions, k)
    return triples


__all__ = ["learn_placements", "fit_places", "FittedPlaces", "FitSummary", "DEFAULT_K", "MAX_COMPONENTS",
           "MAX_PLACE_SPREAD", "MIN_CLUSTER_DAYS", "MIN_WEIGHT",
           "REG_COVAR"]
