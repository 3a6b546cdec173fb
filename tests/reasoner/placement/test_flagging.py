"""Why objects left where their class is never kept went unflagged (issue 13, part 4), one test per cause,
on a short simulated memory (10 fast days, really recorded and ingested) with objects left out before the
last patrol, judged the way the demo does (learned from all of memory, its last patrol included):

* a patrol vouched for itself: learned from its own sightings, an object left somewhere odd made its
  spot look usual (now it is judged by the facts learned without that patrol);
* components of the mixture metres wide, over the scattered odd spots of a class, made the whole home a
  little usual (now they are not places);
* a sighting placed a little off its surface (inside the table, below its top) was judged as in no
  region of the class, and flagged (a precision loss once the wide components were gone).
"""
from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from kb.bootstrap import ensure_ontology
from kb.ingest import ingest_many
from kb.store import open_store
from reasoner.placement import evaluate
from reasoner.placement.facts import MAX_PLACE_SPREAD, learn_placements
from reasoner.placement.locator import Locator
from reasoner.placement.misplaced import MisplacedContext, misplaced
from reasoner.placement.places import stored_places
from reasoner.semantic.map import export_semantic_map
from sim.record import record_days

DAYS = 10
# Never kept there by the habits (the test does not read them; the sim's truth marks them unusual).
LEFT = [("teddy_bear_1", "coffee_table_top"), ("book_1", "fridge_shelf_2"), ("spoon_1", "entrance_shelf_top")]


@pytest.fixture(scope="module")
def memory(tmp_path_factory):
    """(store, truth) of 10 days with LEFT left out before the last patrol; placements learned on all."""
    root = tmp_path_factory.mktemp("flagging")
    summary = record_days(root / "logs", days=DAYS, seed=0, mode="fast", final_misplacements=LEFT)
    store = open_store("memory:")
    ensure_ontology(store)
    ingest_many(store, summary.files)
    export_semantic_map(store)
    learn_placements(store)
    yield store, json.loads(Path(summary.truth).read_text())
    store.close()


def _flags(found, final) -> dict[str, float]:
    """True object id -> p of the flags that match one."""
    return {oid: m.probability for m, (oid, _) in zip(found, evaluate.match_objects(found, final).values()) if oid}


def test_a_patrol_does_not_vouch_for_itself(memory):
    """The last patrol judged by models learned from it gives exactly what models learned up to it give,
    and the objects left out are flagged."""
    store, truth = memory
    final = truth["patrols"][-1]
    assert all(final["objects"][o]["unusual"] and final["objects"][o]["region"] == r for o, r in LEFT)
    with_it = _flags(misplaced(store), final)
    learn_placements(store, until=datetime.fromtimestamp(final["start_ns"] / 1e9, tz=timezone.utc))
    try:
        without_it = _flags(misplaced(store), final)
    finally:
        learn_placements(store)
    assert with_it == without_it
    seen = evaluate.seen_objects(truth, final["id"])
    assert {o for o, _ in LEFT if o in seen} <= set(with_it), (with_it, seen)


def test_no_place_is_wider_than_a_surface(memory):
    """No asserted place spreads metres over the home, so a spot on no furniture (the middle of the
    floor, at table height) is unusual for every class."""
    store, _ = memory
    models = stored_places(store)
    assert len(models) >= 25
    wide = [(c, p.region_label, np.sqrt(np.linalg.eigvalsh(p.covariance)).round(2).tolist())
            for c, m in models.items() for p in m.places if np.sqrt(np.linalg.eigvalsh(p.covariance)).max() > MAX_PLACE_SPREAD]
    assert not wide
    probability = MisplacedContext.load(store).models
    middle = np.array([[4.0, 3.0, 0.75]])
    assert Locator(store).regions(middle)[0][1] == "home"  # on no furniture
    usual_there = {c.rsplit("#", 1)[-1]: float(p.probability(middle)[0]) for c, p in probability.items()
                   if p.probability(middle)[0] >= 0.05}
    assert not usual_there


def test_a_sighting_inside_furniture_rests_in_its_nearest_region(memory):
    store, _ = memory
    locator = Locator(store)
    table = [b for b in locator.boxes.iris if locator.label.get(b) == "dining_table_top"][0]
    center = locator.boxes.centers[locator.boxes.iris.index(table)]
    below_top = center - np.array([0.0, 0.0, locator.boxes.halves[locator.boxes.iris.index(table)][2] + 0.10])
    node, label = locator.regions(below_top)[0]
    assert label == "dining_table"  # in the table's box, under its top: in no region
    assert locator.resting_region(node, below_top) == table
    assert locator.resting_region(table, center) == table  # a region is where it rests
    floor = locator.regions([[4.0, 3.0, 0.75]])[0][0]
    assert locator.resting_region(floor, [4.0, 3.0, 0.75]) == floor  # the room is no furniture


def test_held_out_contexts_are_per_patrol(memory):
    """Each patrol of the models' memory is judged without itself alone, whichever context asks."""
    store, truth = memory
    ctx = MisplacedContext.load(store)
    last, before = (ctx.episode(p["id"]) for p in (truth["patrols"][-1], truth["patrols"][-2]))
    held = ctx.without(last)
    assert held is not ctx and held.excluded == last and held.without(last) is held
    assert held.without(before) is ctx.without(before) and ctx.without(before).excluded == before
    assert ctx.without("https://example.org/no-such-patrol") is ctx  # not in memory: the stored facts


def test_a_look_alike_outvoted_at_its_spot_is_no_sighting_of_its_class():
    """One view calls the cake on the table a donut, two call it a cake: that donut is the detector's
    confusion, and no day donuts were seen on the table. A spot seen once as each stays both."""
    from reasoner.placement.lookalikes import outvoted
    from reasoner.placement.samples import Detections

    t = "https://w3id.org/tidykb/ontology#"
    rows = [("Cake", (1.0, 1.0, 0.8), "p1"), ("Cake", (1.01, 1.0, 0.8), "p1"), ("Donut", (1.0, 1.02, 0.8), "p1"),
            ("Cake", (1.0, 1.0, 0.8), "p2"), ("Donut", (1.0, 1.01, 0.8), "p2"),  # one each: undecided
            ("Donut", (1.0, 1.0, 0.8), "p3"),  # another patrol: not outvoted by p1's cakes
            ("Cup", (3.0, 1.0, 0.8), "p1")]
    d = Detections(np.array([t + c for c, _, _ in rows]), np.array([p for _, p, _ in rows], dtype=float),
                   np.arange(len(rows), dtype=float), np.array(["g"] * len(rows)), np.array([e for *_, e in rows]))
    assert outvoted(d).tolist() == [False, False, True, False, False, False, False]


def test_a_place_is_seen_on_enough_days_in_one_region():
    """A component over one day's sightings on the desk and two strays of other days on the floor beside
    it spans three days, but the desk saw the class on one: no place. Three days on the sofa are."""
    from types import SimpleNamespace

    from reasoner.placement.facts import _places
    from reasoner.placement.samples import ClassSamples

    day = 86400.0
    points = np.array([[7.8, 2.5, 0.95]] * 4 + [[7.9, 2.9, 0.2], [7.6, 2.9, 0.2]] + [[6.0, 0.5, 0.6]] * 3)
    seconds = np.array([5 * day] * 4 + [2 * day, 9 * day] + [1 * day, 3 * day, 6 * day])
    regions = np.array(["desk_top"] * 4 + ["home"] * 2 + ["sofa_seat"] * 3)
    mix = SimpleNamespace(n_components=2, weights=np.array([0.6, 0.4]),
                          means=np.array([[7.8, 2.6, 0.7], [6.0, 0.5, 0.6]]),
                          covariances=np.array([np.diag([0.02, 0.04, 0.1]), np.diag([0.01, 0.01, 0.01])]))
    samples = ClassSamples(points, seconds, np.zeros(len(points), dtype=int), ("g",))
    assert _places(mix, samples, 0.05, 3).tolist() == [0, 1]  # days counted anywhere
    assert _places(mix, samples, 0.05, 3, regions=regions).tolist() == [1]


def test_a_home_has_as_many_objects_of_a_class_as_its_patrols_see_most_often():
    """One laptop: seen alone on most patrols, with a second (a keyboard reported as a laptop) on one;
    a patrol that saw none does not count; a detection left out (outvoted) makes no object."""
    from reasoner.placement.lookalikes import instance_counts
    from reasoner.placement.samples import Detections

    t = "https://w3id.org/tidykb/ontology#"
    rows = [("Laptop", (1.0, 1.0, 0.8), "p1"), ("Laptop", (1.02, 1.0, 0.8), "p1"),  # two views, one laptop
            ("Laptop", (1.0, 1.0, 0.8), "p2"), ("Laptop", (3.0, 1.0, 0.8), "p2"),  # and a misread keyboard
            ("Laptop", (5.0, 2.0, 0.4), "p3"), ("Laptop", (1.0, 1.0, 0.8), "p4"),
            ("Cup", (2.0, 2.0, 0.8), "p5"), ("Cup", (2.5, 2.0, 0.8), "p5"), ("Cup", (2.0, 3.0, 0.8), "p5"),
            ("Cup", (2.0, 2.0, 0.8), "p6"), ("Cup", (2.5, 2.0, 0.8), "p6"), ("Cup", (2.0, 3.0, 0.8), "p6"),
            ("Cup", (2.0, 2.0, 0.8), "p7"), ("Cup", (4.0, 4.0, 0.8), "p7")]
    d = Detections(np.array([t + c for c, _, _ in rows]), np.array([p for _, p, _ in rows], dtype=float),
                   np.arange(len(rows), dtype=float), np.array(["g"] * len(rows)), np.array([e for *_, e in rows]))
    assert instance_counts(d) == {t + "Laptop": 1, t + "Cup": 3}
    keep = np.ones(len(rows), dtype=bool)
    keep[[1, 2, 3]] = False  # p2's sightings outvoted: no patrol of two laptops
    assert instance_counts(d, keep)[t + "Laptop"] == 1


def test_a_look_alike_seen_firmly_elsewhere_is_not_what_a_single_sighting_misread():
    """A keyboard seen once on the sofa, where the laptop is kept: it is no misread laptop when the
    patrol saw the laptop elsewhere from two views, or from one more confident view at a spot it saw as
    nothing else; it may be when that laptop sighting is less sure, also seen as another class, or the
    same spot."""
    from reasoner.placement.misplaced import _Sighting, _seen_firmly_elsewhere

    t = "https://w3id.org/tidykb/ontology#"

    def group(cls, xyz, *conf):
        return [_Sighting(f"d-{cls}-{i}", t + cls, None, xyz, c) for i, c in enumerate(conf)]

    keyboard = group("Keyboard", (5.96, 0.73, 0.43), 0.90)
    laptop = t + "Laptop"
    assert _seen_firmly_elsewhere(laptop, keyboard, [keyboard, group("Laptop", (6.38, 0.50, 0.41), 0.99)])
    assert _seen_firmly_elsewhere(laptop, keyboard, [keyboard, group("Laptop", (6.38, 0.50, 0.41), 0.70, 0.72)])
    assert not _seen_firmly_elsewhere(laptop, keyboard, [keyboard, group("Laptop", (6.38, 0.50, 0.41), 0.80)])
    assert not _seen_firmly_elsewhere(laptop, keyboard, [keyboard, group("Laptop", (6.38, 0.50, 0.41), 0.99),
                                                         group("Book", (6.39, 0.50, 0.41), 0.90)])
    assert not _seen_firmly_elsewhere(laptop, keyboard, [keyboard, group("Laptop", (6.00, 0.75, 0.43), 0.99)])
    assert not _seen_firmly_elsewhere(laptop, keyboard, [keyboard, group("Laptop", (6.38, 0.50, 0.41), 0.40, 0.50)])


def test_a_place_seen_on_few_days_excuses_only_its_own_spot():
    """The clock is kept on the bookshelf; memory saw it on the coffee table on two days, enough for a
    small place there. A clock left 40 cm from that place was excused as 'in a region of its places'
    and went unflagged; now a region seen on fewer than MIN_REGION_DAYS days excuses the place's spot
    only, and a region seen on enough days excuses anywhere in it."""
    from reasoner.placement import PlacementProbability
    from reasoner.placement.misplaced import MIN_REGION_DAYS, usual_in_region

    model = PlacementProbability(np.array([0.97, 0.03]), [[7.85, 3.9, 1.4], [6.08, 2.02, 0.53]],
                                 [np.diag([0.01, 0.02, 0.001]), np.diag([0.004, 0.004, 0.0004])])
    at_place, beside = np.array([6.1, 2.05, 0.53]), np.array([5.73, 2.24, 0.53])
    assert usual_in_region(model, at_place, True, 2)
    assert not usual_in_region(model, beside, True, 2)
    assert usual_in_region(model, beside, True, MIN_REGION_DAYS)
    assert usual_in_region(model, beside, False, MIN_REGION_DAYS)
    assert not usual_in_region(model, at_place, False, 2)
