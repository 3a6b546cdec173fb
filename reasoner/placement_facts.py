"""Placement models as facts: fit a mixture per class from episodic memory, write them into
``graphs.PLACEMENT``, and find the objects of the latest patrol that are out of place.

* samples: every detection's position per class (``queries/placement_samples.rq``), fitted with
  ``reasoner.placement.fit_placements``;
* facts: one ``tidy:PlacementModel`` per class with its ``tidy:PlacementCluster`` s (weight, mean,
  covariance, density and probability at the mean, cost ``floor(k / weight)``, and the semantic-map
  region holding the mean, ``tidy:containedInRegion``), replacing the graph as a whole;
* misplaced: the latest patrol's sightings of portable classes (``queries/portable_classes.rq``),
  merged per object (one object is seen from several stops), whose probability under the stored
  model of their class (``PlacementProbability``, read back from the KB by
  ``queries/placement_mixtures.rq``) is below ``MISPLACED_BELOW``.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone

import numpy as np
from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.queries import select
from kb.store import Store
from kb.vocab import RDF, XSD, individual, tidy

#: Below this probability a sighting is unusual for its class.
MISPLACED_BELOW = 0.05
#: Covariance floor (m^2) matching the sensor's ~1 cm noise (see fit_placements).
REG_COVAR = 1e-4
#: Clusters lighter than this are outliers, not places.
MIN_WEIGHT = 0.02
#: Sightings of one class within this distance (m) in one patrol are one object.
SAME_OBJECT = 0.15
DEFAULT_K = 100


def _double(v: float) -> Literal:
    return Literal(repr(float(v)), datatype=XSD.double)


def _int(v: int) -> Literal:
    return Literal(str(int(v)), datatype=XSD.integer)


def samples(store: Store, *, before: datetime | None = None) -> dict[str, np.ndarray]:
    """Class IRI -> (n, 3) positions of its detections."""
    params = {"before": before} if before is not None else {}
    out: dict[str, list[tuple[float, float, float]]] = {}
    for r in select(store, "placement_samples", **params).python_rows():
        out.setdefault(str(r["class"]), []).append((float(r["x"]), float(r["y"]), float(r["z"])))  # type: ignore[arg-type]
    return {c: np.asarray(p, dtype=float) for c, p in out.items()}


@dataclass(frozen=True)
class FitSummary:
    classes: int
    clusters: int
    skipped: tuple[str, ...]  # classes with too few samples
    triples: int


def _region_of(location) -> str | None:
    """The semantic-map region (or furniture) holding a point: the spot's region, not the cell."""
    if location.node is None:
        return None
    if "/spot/" in location.node and location.chain:
        return location.chain[0].iri
    return location.node


def learn_placements(store: Store, *, engine: str = "fast", k: int = DEFAULT_K, seed: int = 0,
                     before: datetime | None = None, max_components: int = 8) -> FitSummary:
    """Fit every class and replace ``graphs.PLACEMENT`` with the models."""
    from reasoner.containment import locate
    from reasoner.placement import PlacementProbability, fit_placements

    data = samples(store, before=before)
    fitted = fit_placements(data, engine=engine, seed=seed, max_components=max_components, reg_covar=REG_COVAR)
    now = datetime.now(timezone.utc).replace(microsecond=0)
    stamp = now.strftime("%Y%m%dT%H%M%SZ")
    triples: list[Triple] = []
    n_clusters = 0
    for cls, mix in sorted(fitted.items()):
        name = cls.rsplit("#", 1)[-1]
        model = individual(f"placement/{name}/{stamp}")
        triples += [Triple(model, RDF.type, tidy.PlacementModel), Triple(model, tidy.forClass, NamedNode(cls)),
                    Triple(model, tidy.sampleCount, _int(mix.n_samples)),
                    Triple(model, tidy.covarianceType, Literal(mix.covariance_type)),
                    Triple(model, tidy.nComponents, _int(mix.n_components)),
                    Triple(model, tidy.bic, _double(mix.bic)),
                    Triple(model, tidy.fittedAt, Literal(now.strftime("%Y-%m-%dT%H:%M:%SZ"), datatype=XSD.dateTime))]
        prob = PlacementProbability.from_model(mix, seed=seed)
        density, p_mean = prob.density_at_means(), prob.probability_at_means()
        where = locate(store, mix.means)
        for j in range(mix.n_components):
            w = float(mix.weights[j])
            if w < MIN_WEIGHT:
                continue
            c = individual(f"placement/{name}/{stamp}/cluster-{j}")
            mean = mix.means[j]
            triples += [Triple(model, tidy.hasCluster, c), Triple(c, RDF.type, tidy.PlacementCluster),
                        Triple(c, tidy.weight, _double(w)), Triple(c, tidy.meanX, _double(mean[0])),
                        Triple(c, tidy.meanY, _double(mean[1])), Triple(c, tidy.meanZ, _double(mean[2])),
                        Triple(c, tidy.covariance, Literal(json.dumps([round(float(v), 9) for v in
                                                                       mix.covariances[j].reshape(-1)]))),
                        Triple(c, tidy.densityAtMean, _double(density[j])),
                        Triple(c, tidy.probability, _double(p_mean[j])),
                        Triple(c, tidy.cost, _int(math.floor(k / w)))]
            region = _region_of(where[j])
            if region is not None:
                triples.append(Triple(c, tidy.containedInRegion, NamedNode(region)))
            n_clusters += 1
    store.replace_graph(graphs.PLACEMENT, triples)
    skipped = tuple(sorted(c.rsplit("#", 1)[-1] for c in data if c not in fitted))
    return FitSummary(len(fitted), n_clusters, skipped, len(triples))


def stored_models(store: Store) -> dict[str, "PlacementProbability"]:  # noqa: F821
    """Class IRI -> the probability map of its latest stored model."""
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
class Misplaced:
    """An object of the latest patrol that is unusual where it is."""

    cls: str
    position: tuple[float, float, float]
    probability: float
    detections: tuple[str, ...]
    obj: str | None = None  # the instance, when memory knows it


def _merge(sightings: Sequence) -> list[list]:
    """Group one class's sightings of one patrol into objects (greedy, by distance to the group's first)."""
    groups: list[list] = []
    for s in sightings:
        for g in groups:
            if g[0].cls == s.cls and (s.obj == g[0].obj) and math.dist(g[0].position, s.position) < SAME_OBJECT:
                g.append(s)
                break
        else:
            groups.append([s])
    return groups


def misplaced(store: Store, *, below: float = MISPLACED_BELOW) -> list[Misplaced]:
    """The latest patrol's objects of portable classes whose placement probability is below ``below``,
    least probable first."""
    from reasoner.containment import latest_patrol

    portable = {str(r["class"]) for r in select(store, "portable_classes").python_rows()}
    models = stored_models(store)
    sightings = [s for s in latest_patrol(store) if s.cls in portable and s.cls in models]
    out = []
    for g in _merge(sightings):
        pos = np.mean([s.position for s in g], axis=0)
        p = float(models[g[0].cls].probability(pos.reshape(1, 3))[0])
        if p < below:
            out.append(Misplaced(g[0].cls, (float(pos[0]), float(pos[1]), float(pos[2])), p,
                                 tuple(s.detection for s in g), g[0].obj))
    return sorted(out, key=lambda m: (m.probability, m.cls))


__all__ = ["learn_placements", "misplaced", "Misplaced", "stored_models", "samples", "FitSummary",
           "MISPLACED_BELOW"]
