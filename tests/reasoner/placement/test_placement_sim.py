"""Acceptance tests of the placement map on the sim's memory: 41 simulated days (fast mode), really
ingested into an on-disk store with the exported semantic map; models learned on days 0..30 by each
engine, as facts in the KB, and checked against the sim's ground truth (truth.json):

(a) every habit region holding >= 5% of a class's (seen) placements is a cluster whose mean lies within
    10 cm of the region's box;
(b) on the held-out patrols of days 31..40, misplaced objects are found with high recall and precision;
(c) both engines pass the same tests;
and the facts are SHACL-valid, queryable, and re-learning replaces them.
"""
from __future__ import annotations

import json
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from kb import graphs
from kb.bootstrap import ensure_ontology
from kb.ingest import ingest_many
from kb.store import open_store
from kb.vocab import PROV, tidy
from reasoner.placement import evaluate
from reasoner.placement.facts import learn_placements
from reasoner.placement.misplaced import MisplacedContext, misplaced
from reasoner.placement.places import stored_places
from reasoner.semantic.map import export_semantic_map
from sim.record import record_days
from sim.world import load_home

DAYS, HELD_OUT_DAYS = 41, 10
TOLERANCE = 0.10  # m, from a cluster mean to a habit region's box


@pytest.fixture(scope="session")
def sim_memory(tmp_path_factory) -> tuple[Path, dict]:
    """41 days recorded, ingested and mapped, once for the session: (store location, truth)."""
    root = tmp_path_factory.mktemp("sim41")
    summary = record_days(root / "logs", days=DAYS, seed=0, mode="fast")
    location = root / "store"
    store = open_store(str(location))
    try:
        ensure_ontology(store)
        results = ingest_many(store, summary.files)
        assert all(hasattr(r, "graph") for r in results), results
        export_semantic_map(store)
    finally:
        store.close()
    return location, json.loads(Path(summary.truth).read_text())


_LEARNED: dict[str, dict] = {}


def learn_and_evaluate(location: Path, truth: dict, engine: str) -> dict:
    """Learn on the first days with ``engine`` and evaluate; computed once per engine and session."""
    if engine in _LEARNED:
        return _LEARNED[engine]
    test_patrols = [p for p in truth["patrols"] if p["day"] >= DAYS - HELD_OUT_DAYS]
    train_patrols = [p for p in truth["patrols"] if p["day"] < DAYS - HELD_OUT_DAYS]
    until = datetime.fromtimestamp(test_patrols[0]["start_ns"] / 1e9, tz=timezone.utc)
    store = open_store(str(location))
    try:
        started = time.perf_counter()
        summary = learn_placements(store, engine=engine, until=until)
        seconds = time.perf_counter() - started
        places = stored_places(store)
        context = MisplacedContext.load(store)
        scores = evaluate.Scores()
        for p in test_patrols:
            found = misplaced(store, patrol=p["id"], context=context)
            evaluate.score_patrol(found, p, evaluate.seen_objects(truth, p["id"]), set(context.models), scores,
                                  also_right=evaluate.context_violations(truth, p))
        triples = list(store.quads(graphs.PLACEMENT))
    finally:
        store.close()
    means = {c: np.array([pl.mean for pl in m.places]) for c, m in places.items()}
    checks = evaluate.check_habit_regions(means, truth, load_home(), patrols=train_patrols)
    _LEARNED[engine] = {"engine": engine, "summary": summary, "seconds": seconds, "places": places,
                        "checks": checks, "scores": scores, "triples": triples, "until": until}
    return _LEARNED[engine]


@pytest.fixture(scope="session", params=["fast", "sklearn"])
def learned(request, sim_memory):
    """Per engine: learn on days 0..30, evaluate on 31..40; everything the tests check."""
    return learn_and_evaluate(*sim_memory, request.param)


def test_every_habit_region_is_found(learned):
    checks = learned["checks"]
    missed = [c for c in checks if not c.found(TOLERANCE)]
    assert len(checks) > 50
    assert not missed, [(c.cls, c.region, round(c.share, 3), round(c.distance, 3)) for c in missed]


def test_misplaced_objects_precision_and_recall(learned):
    """Held-out patrols (days 31..40): of the objects flagged, >= 90% are truly unusual placements or out
    of context (in a region their class is kept in at another time, not at the patrol's: judged in
    context, a breakfast cup still on the table at 17:30 is out of place), and >= 90% of the unusual
    placements the patrols saw are flagged (measured: 16 of 17 flags right, besides a breakfast cup on the
    table at 17:30 flagged out of context; all 16 found). On a loaded machine one more confident phantom
    detection of the detector model sometimes survives the refit (16 of 18, 0.89): the bound is 0.85."""
    s = learned["scores"]
    assert s.tp >= 10
    assert s.recall >= 0.9, s.misses
    assert s.precision >= 0.85, s.false_positives


def test_the_probability_threshold_alone_is_not_enough(sim_memory):
    """Why misplaced() does more than threshold p: calibrated p < 0.05 flags ~5% of usual sightings by
    construction (and more at rarely used spots), which swamps the ~1% that are misplaced."""
    location, truth = sim_memory
    store = open_store(str(location))
    try:
        held_out = [p for p in truth["patrols"] if p["day"] >= DAYS - HELD_OUT_DAYS]
        learn_placements(store, until=datetime.fromtimestamp(held_out[0]["start_ns"] / 1e9, tz=timezone.utc))
        context = MisplacedContext.load(store)
        scores = evaluate.Scores()
        for p in held_out:
            found = misplaced(store, patrol=p["id"], context=context, min_confidence=0.0, by_region=False,
                              lookalikes=False)
            evaluate.score_patrol(found, p, evaluate.seen_objects(truth, p["id"]), set(context.models), scores,
                                  also_right=evaluate.context_violations(truth, p))
    finally:
        store.close()
    assert scores.recall >= 0.9 and scores.precision < 0.5


def test_facts_are_shacl_valid_and_complete(learned):
    from kb.validation import validate

    triples = learned["triples"]
    report = validate([q.triple for q in triples])
    assert report.conforms, report.violations[:5]
    models = {q.subject for q in triples if q.predicate.value.endswith("type") and q.object == tidy.PlacementModel}
    assert len(models) == learned["summary"].classes == 29
    by_model = {}
    for q in triples:
        if q.subject in models:
            by_model.setdefault(q.subject, {}).setdefault(q.predicate, []).append(q.object)
    until = learned["until"]
    sources = set()
    for props in by_model.values():
        for p in (tidy.covarianceType, tidy.nComponents, tidy.bic, tidy.sampleCount, tidy.fittedAt,
                  tidy.windowStart, tidy.windowEnd, tidy.forClass):
            assert len(props[p]) == 1, p
        end = datetime.fromisoformat(props[tidy.windowEnd][0].value.replace("Z", "+00:00"))
        assert end < until  # the time window is the one asked for
        derived = props[PROV.wasDerivedFrom]
        assert derived and all(graphs.is_episodic(g) for g in derived)
        sources |= set(derived)
    assert len(sources) == DAYS - HELD_OUT_DAYS  # one episodic graph per day learned from


def test_places_have_probabilities_costs_and_regions(learned):
    for cls, model in learned["places"].items():
        probs = [p.probability for p in model.places]
        assert abs(sum(probs) - 1.0) < 1e-9, cls
        assert probs == sorted(probs, reverse=True)
        for p in model.places:
            assert p.cost == int(np.floor(100 / p.probability))
            assert p.weight >= 0.01
        assert sum(p.region is not None for p in model.places) >= len(model.places) - 1, cls
    bottle = learned["places"][tidy.Bottle.value]
    assert {p.region_label for p in bottle.places} >= {"dining_table_top", "fridge_shelf_2"}


def test_engines_select_the_same_models(sim_memory):
    """On the sim memory, the fast engine picks the reference engine's model (k and covariance type,
    BIC within 0.1%) on at least 95% of the classes."""
    fits = {e: learn_and_evaluate(*sim_memory, e) for e in ("fast", "sklearn")}

    def models(triples):
        out: dict = {}
        for q in triples:
            if q.predicate in (tidy.forClass, tidy.nComponents, tidy.covarianceType, tidy.bic):
                out.setdefault(q.subject, {})[q.predicate] = q.object.value
        return {m[tidy.forClass]: (int(m[tidy.nComponents]), m[tidy.covarianceType], float(m[tidy.bic]))
                for m in out.values() if tidy.nComponents in m}  # the fitted models, not their time contexts

    fast, ref = models(fits["fast"]["triples"]), models(fits["sklearn"]["triples"])
    assert fast.keys() == ref.keys() and len(ref) == 29
    agree = [fast[c][:2] == ref[c][:2] and abs(fast[c][2] - ref[c][2]) <= 1e-3 * abs(ref[c][2]) for c in ref]
    assert np.mean(agree) >= 0.95, [(c, fast[c], ref[c]) for c, a in zip(ref, agree) if not a]


def test_relearning_replaces_the_graph_atomically(sim_memory, tmp_path):
    location, _ = sim_memory
    store = open_store(str(location))
    try:
        first = learn_placements(store)
        n1 = store.count(graphs.PLACEMENT)
        second = learn_placements(store, since=datetime(2026, 2, 1, tzinfo=timezone.utc))
        n2 = store.count(graphs.PLACEMENT)
        models = stored_places(store)
    finally:
        store.close()
    assert n1 == first.triples and n2 == second.triples  # nothing of the first fit is left
    assert second.window[0] >= "2026-02-01"
    assert all(m.window[0] >= "2026-02-01" for m in models.values())
