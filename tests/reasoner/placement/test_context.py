"""Context-conditioned placement (reasoner.placement.context): the scheme of time contexts a class
follows is chosen from held-out weeks, asserted in the KB as data, and read back at a time.

A synthetic memory of six weeks, four patrols a day (08:00, 12:30, 17:30, 21:00 UTC, as the sim's):
cups stand on the table at breakfast and in the cupboard otherwise; bananas are on the table or the
counter whatever the hour; donuts are on the coffee table at weekends. The detections are real
tidy:Detection triples in a real store, learned by `learn_placements`.
"""
from __future__ import annotations

from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.bootstrap import ensure_ontology
from kb.store import open_store
from kb.validation import validate
from kb.vocab import PROV, RDF, SOSA, XSD, individual, tidy
from reasoner.placement.context import choose_context, context_at
from reasoner.placement.facts import fit_places, learn_placements
from reasoner.placement.places import stored_models, stored_places, stored_schemes
from reasoner.placement.samples import ClassSamples

START = datetime(2026, 1, 5, tzinfo=timezone.utc)  # a Monday
WEEKS = 6
PATROL_HOURS = (8.0, 12.5, 17.5, 21.0)
TABLE, CUPBOARD, COUNTER, COFFEE = (2.0, 1.0, 0.76), (0.5, 3.0, 1.1), (3.0, 3.0, 0.9), (5.0, 1.5, 0.45)


def _where(cls: str, t: datetime, rng: np.random.Generator) -> tuple[float, float, float]:
    if cls == "Cup":
        spots, p = (TABLE, CUPBOARD), ((0.9, 0.1) if 6 <= t.hour < 11 else (0.01, 0.99))
    elif cls == "Donut":
        spots, p = (COFFEE, COUNTER), ((0.85, 0.15) if t.isoweekday() >= 6 else (0.1, 0.9))
    else:  # Banana: no time dependence
        spots, p = (TABLE, COUNTER), (0.7, 0.3)
    return spots[rng.choice(len(spots), p=p)]


def synthetic_memory(seed: int = 0) -> tuple[dict[str, list], list[tuple[str, datetime, np.ndarray]]]:
    """(episodic graph IRI -> triples, one per week) and every detection (class, time, position)."""
    rng = np.random.default_rng(seed)
    by_graph: dict[str, list] = {}
    made = []
    n = 0
    for day in range(7 * WEEKS):
        graph = graphs.episodic(f"synthetic-week{day // 7}").value
        for index, hour in enumerate(PATROL_HOURS):
            t0 = START + timedelta(days=day, hours=hour)
            episode = individual(f"episode/synthetic/{day}-{index}")
            by_graph.setdefault(graph, []).extend([
                Triple(episode, RDF.type, tidy.Patrol),
                Triple(episode, PROV.startedAtTime, Literal(t0.strftime("%Y-%m-%dT%H:%M:%SZ"), datatype=XSD.dateTime))])
            for cls in ("Cup", "Banana", "Donut"):
                spot = np.array(_where(cls, t0, rng))
                if day == 7 * WEEKS - 1 and index == len(PATROL_HOURS) - 1 and cls == "Cup":
                    spot = np.array(TABLE)  # the last patrol (Sunday 21:00): a breakfast cup left out
                for view in range(4):  # one object seen from a few stops
                    t = t0 + timedelta(seconds=30 * view + (hash(cls) % 7))
                    pos = spot + rng.normal(0, [0.02, 0.02, 0.003])
                    d = individual(f"detection/synthetic/{n}")
                    n += 1
                    by_graph.setdefault(graph, []).extend([
                        Triple(d, RDF.type, tidy.Detection), Triple(d, tidy.detectedClass, getattr(tidy, cls)),
                        Triple(d, SOSA.resultTime, Literal(t.strftime("%Y-%m-%dT%H:%M:%SZ"), datatype=XSD.dateTime)),
                        Triple(d, tidy.x, Literal(repr(float(pos[0])), datatype=XSD.double)),
                        Triple(d, tidy.y, Literal(repr(float(pos[1])), datatype=XSD.double)),
                        Triple(d, tidy.z, Literal(repr(float(pos[2])), datatype=XSD.double)),
                        Triple(d, tidy.inEpisode, episode),
                        Triple(d, tidy.confidence, Literal("0.9", datatype=XSD.double))])
                    made.append((cls, t, pos))
    return by_graph, made


@pytest.fixture(scope="module")
def learned():
    store = open_store("memory:")
    ensure_ontology(store)
    by_graph, made = synthetic_memory()
    for g, triples in by_graph.items():
        store.replace_graph(NamedNode(g), triples)
    summary = learn_placements(store)
    yield store, summary, made
    store.close()


def _samples(made, cls):
    rows = [(t.timestamp(), p) for c, t, p in made if c == cls]
    return ClassSamples(np.array([p for _, p in rows]), np.array([s for s, _ in rows]),
                        np.zeros(len(rows), dtype=np.int64), ("g",))


def test_the_data_chooses_the_scheme(learned):
    """Cups follow the day part, donuts the kind of day; bananas (no habit by time) keep one model."""
    _, summary, _ = learned
    assert summary.contexts["Cup"] in ("daypart", "daypart-daykind")
    assert summary.contexts["Donut"] in ("daykind", "daypart-daykind")
    assert summary.contexts["Banana"] == "pooled"


def test_a_class_without_time_dependence_keeps_a_single_model(learned):
    store, _, _ = learned
    schemes = stored_schemes(store)
    banana = schemes[str(tidy.Banana.value)]
    assert banana.scheme == "pooled" and banana.contexts == ()
    at = datetime(2026, 2, 17, 8, 5, tzinfo=timezone.utc)
    model = stored_places(store, str(tidy.Banana.value), at=at)[str(tidy.Banana.value)]
    assert model.context is None
    pooled = stored_places(store, str(tidy.Banana.value))[str(tidy.Banana.value)]
    assert [(p.cluster, p.probability) for p in model.places] == [(p.cluster, p.probability) for p in pooled.places]


def test_places_follow_the_time(learned):
    """At breakfast the table is the cup's likeliest place, in the evening the cupboard; a weekend's
    donut is on the coffee table."""
    store, _, _ = learned
    cup = str(tidy.Cup.value)

    def first(cls, t):
        m = stored_places(store, cls, at=t)[cls]
        return m, m.places[0].mean

    m, mean = first(cup, datetime(2026, 2, 17, 8, 0, tzinfo=timezone.utc))
    assert np.allclose(mean[:2], TABLE[:2], atol=0.05) and m.day_part == str(tidy.Morning.value)
    assert m.places[0].probability > 0.7
    m, mean = first(cup, datetime(2026, 2, 17, 21, 0, tzinfo=timezone.utc))
    assert np.allclose(mean[:2], CUPBOARD[:2], atol=0.05) and m.day_part == str(tidy.Evening.value)
    donut = str(tidy.Donut.value)
    _, mean = first(donut, datetime(2026, 2, 21, 12, 30, tzinfo=timezone.utc))  # a Saturday
    assert np.allclose(mean[:2], COFFEE[:2], atol=0.05)
    _, mean = first(donut, datetime(2026, 2, 18, 12, 30, tzinfo=timezone.utc))  # a Wednesday
    assert np.allclose(mean[:2], COUNTER[:2], atol=0.05)


def test_a_cup_on_the_table_is_less_usual_in_the_evening(learned):
    """The calibrated p of the table spot falls from morning to evening (the spot keeps its shape; its
    weight is the evening's share)."""
    store, _, _ = learned
    cup = str(tidy.Cup.value)
    table = np.array([TABLE])
    morning = stored_models(store, at=datetime(2026, 2, 17, 8, tzinfo=timezone.utc))[cup]
    evening = stored_models(store, at=datetime(2026, 2, 17, 21, tzinfo=timezone.utc))[cup]
    pooled = stored_models(store)[cup]
    assert morning.probability(table)[0] > 0.5
    assert evening.probability(table)[0] < pooled.probability(table)[0] < morning.probability(table)[0]


def test_context_facts_are_shacl_valid_with_provenance(learned):
    store, _, _ = learned
    triples = [q.triple for q in store.quads(graphs.PLACEMENT)]
    report = validate(triples)
    assert report.conforms, report.violations[:5]
    contexts = {t.subject for t in triples if t.predicate == RDF.type and t.object == tidy.ContextPlacementModel}
    assert contexts
    for c in contexts:
        props = {t.predicate for t in triples if t.subject == c}
        assert {tidy.contextOf, tidy.forClass, tidy.sampleCount, tidy.hasCluster}.issubset(props)
        assert any(t.predicate.value.endswith("wasDerivedFrom") for t in triples if t.subject == c)
        clusters = [t.object for t in triples if t.subject == c and t.predicate == tidy.hasCluster]
        probs = [float(t.object.value) for t in triples if t.subject in clusters and t.predicate == tidy.probability]
        assert len(probs) == len(clusters) and abs(sum(probs) - 1) < 1e-6


def test_night_has_no_memory_and_falls_back_to_the_pooled_model(learned):
    store, _, _ = learned
    cup = str(tidy.Cup.value)
    night = stored_places(store, cup, at=datetime(2026, 2, 17, 3, tzinfo=timezone.utc))[cup]
    assert night.context is None


def test_context_at_uses_the_vocabulary():
    t = datetime(2026, 1, 9, 21, 0, tzinfo=timezone.utc)  # a Friday evening
    assert context_at("daypart-daykind", t).key == "Evening-Weekday"
    assert context_at("daypart-dayofweek", t).key == "Evening-Friday"
    assert context_at("daykind", t).key == "Weekday"
    assert context_at("pooled", t).key == "any"


def test_choice_without_enough_weeks_is_pooled():
    """One week of memory cannot hold out a week: no scheme is taken."""
    _, made = synthetic_memory()
    made = [m for m in made if m[1] < START + timedelta(days=7)]
    s = _samples(made, "Cup")
    fitted = fit_places({"c": s})["c"]
    assert choose_context(fitted.mixture, fitted.keep, s.points, s.seconds).scheme == "pooled"


def test_explanations_say_which_context_decided(learned):
    from reasoner.placement.places import context_in_force
    from reasoner.resolution import resolve

    store, _, _ = learned
    cup, banana = str(tidy.Cup.value), str(tidy.Banana.value)
    morning = datetime(2026, 2, 17, 8, tzinfo=timezone.utc)
    model, why = context_in_force(store, cup, morning)
    assert model is not None and "morning" in why[0] and "held-out weeks" in why[0]
    model, why = context_in_force(store, banana, morning)
    assert model is None and "does not depend on the time" in why[0]
    # The resolver's own evidence follows the context: the table at breakfast, the cupboard at night.
    at_breakfast = resolve(store, cup, alpha=0, at=morning)
    at_night = resolve(store, cup, alpha=0, at=datetime(2026, 2, 17, 21, tzinfo=timezone.utc))
    assert any("morning" in line for line in at_breakfast.explanation)
    means = {p.cluster: p.mean for t in (morning, datetime(2026, 2, 17, 21, tzinfo=timezone.utc))
             for p in stored_places(store, cup, at=t)[cup].places}
    assert np.allclose(means[at_breakfast.candidates[0].place_iri][:2], TABLE[:2], atol=0.05)
    assert np.allclose(means[at_night.candidates[0].place_iri][:2], CUPBOARD[:2], atol=0.05)


def test_a_cup_left_on_the_breakfast_table_at_night_is_out_of_context(learned):
    """The last patrol (Sunday 21:00) sees a cup on the table: usual at breakfast, out of context now.
    The context-free judgement lets it pass (the table is one of the cup's places)."""
    from reasoner.placement.misplaced import misplaced

    store, _, _ = learned
    cup = str(tidy.Cup.value)
    aware = [m for m in misplaced(store) if m.cls == cup]
    assert len(aware) == 1 and np.allclose(aware[0].position[:2], TABLE[:2], atol=0.05)
    assert aware[0].context == "Evening" and aware[0].out_of_context < 0.35
    assert not [m for m in misplaced(store, contexts=False) if m.cls == cup]
    # Judged at breakfast time instead, it is where it belongs.
    assert not [m for m in misplaced(store, at=datetime(2026, 2, 15, 8, tzinfo=timezone.utc)) if m.cls == cup]


@pytest.fixture(scope="module")
def on_disk(tmp_path_factory):
    """The synthetic memory in an embedded store on disk, learned, for the command line."""
    location = str(tmp_path_factory.mktemp("context") / "store")
    store = open_store(location)
    try:
        ensure_ontology(store)
        by_graph, _ = synthetic_memory()
        for g, triples in by_graph.items():
            store.replace_graph(NamedNode(g), triples)
        learn_placements(store)
    finally:
        store.close()
    return location


def test_command_line_takes_a_time(on_disk, capsys, tmp_path):
    import json as _json

    from tidykb.cli import main

    assert main(["--store", on_disk, "where", "cup", "--at", "2026-02-17T08:00:00Z", "--format", "json"]) == 0
    morning = _json.loads(capsys.readouterr().out)
    assert morning["day_part"] == str(tidy.Morning.value)
    assert np.allclose(morning["places"][0]["mean"][:2], TABLE[:2], atol=0.05)
    assert main(["--store", on_disk, "where", "cup", "--at", "2026-02-17T21:00"]) == 0
    out = capsys.readouterr().out
    assert "evening (19:00-24:00 UTC, every day) model" in out
    assert main(["--store", on_disk, "explain", "banana", "--at", "2026-02-17T21:00"]) == 0
    assert "does not depend on the time" in capsys.readouterr().out
    assert main(["--store", on_disk, "misplaced", "--format", "json"]) == 0
    flagged = _json.loads(capsys.readouterr().out)
    assert [m["context"] for m in flagged if m["class"] == str(tidy.Cup.value)] == ["Evening"]
    assert main(["--store", on_disk, "misplaced", "--context-free", "--format", "json"]) == 0
    assert not [m for m in _json.loads(capsys.readouterr().out) if m["class"] == str(tidy.Cup.value)]
    png = tmp_path / "cup.png"
    assert main(["--store", on_disk, "plot", "placement", "cup", "--at", "2026-02-17T08:00", "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
