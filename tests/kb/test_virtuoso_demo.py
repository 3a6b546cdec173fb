"""The demo's knowledge base on Virtuoso 7 as Debian packages it (benchmarks/server.py) and on the embedded
store, built alike from the same 8 recorded days (what `tidykb --store URL demo --days 8` builds): every
shipped query gives the same rows on both, and so do the misplaced objects and the plan. Skips where
Virtuoso is not installed (scripts/setup.sh installs it)."""
from __future__ import annotations

import json
import re
import shutil
from datetime import datetime
from pathlib import Path

import pytest
from pyoxigraph import Literal

from kb import graphs, queries
from kb.store import open_store, to_python

pytestmark = pytest.mark.skipif(not (shutil.which("virtuoso-t") and shutil.which("isql-vt")),
                                reason="Virtuoso is not installed (scripts/setup.sh installs virtuoso-opensource)")

DAY = ("2026-01-07T00:00:00Z", "2026-01-08T00:00:00Z")
# Parameters for the queries that need some; every other SELECT runs with its defaults.
PARAMS = {
    "class_relatives": {"cls": "tidy:WineGlass"}, "commonsense_for_class": {"cls": "tidy:Bottle"},
    "describe": {"subject": "tidyid:furniture/fridge"}, "detections_by_weekday": {"weekday": 3},
    "detections_between": {"cls": "tidy:Drinkware", "start": DAY[0], "end": DAY[1]},
    "detections_in_box": {"min_x": 0, "max_x": 3, "min_y": 0, "max_y": 3},
    "graph_edited": {"graph": "https://w3id.org/tidykb/graph/ontology"}, "instances": {"cls": "tidy:Cup"},
    "last_seen": {"cls": "tidy:Bottle"}, "last_seen_object": {"object": "tidyid:object/bottle_1"},
    "placement_context_places": {"part": "tidy:Morning", "weekday": 3},
}
MORE = [("last_seen", {"cls": "tidy:Drinkware"}), ("region_containers", {"node": "tidyid:region/bin_inside"}),
        ("spot_facts", {"kind": "tidy:Region"}), ("class_relatives", {"cls": "tidy:Drinkware"}),
        ("patrols", {"patrol": "2026-01-12/4"}), ("placement_places", {"cls": "tidy:Bottle"}),
        ("regions", {"kind": "tidy:Spot"}), ("regions", {"kind": "tidy:Furniture"})]
SELECTS = [n for n in queries.query_names() if not queries.load_query(n).is_update]


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory):
    from benchmarks.server import start_virtuoso, stop
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest_many
    from reasoner.demo import DEMO_MISPLACEMENT
    from reasoner.placement.facts import learn_placements
    from reasoner.semantic.map import export_semantic_map
    from sim.record import record_days

    work = tmp_path_factory.mktemp("virtuoso-demo")
    summary = record_days(work / "logs", days=8, seed=0, mode="fast", final_misplacements=[DEMO_MISPLACEMENT])
    proc, url = start_virtuoso(work)
    stores = {"virtuoso": open_store(url), "embedded": open_store(str(work / "store"))}
    try:
        fits = {}
        for kind, store in stores.items():
            ensure_ontology(store)
            ingest_many(store, summary.files)
            export_semantic_map(store)
            fits[kind] = (learn_placements(store, seed=0), _models(store))
        # The models name the time of their fit: the embedded store takes those fitted on Virtuoso, so both
        # hold the same data (as after `tidykb export` and `load`) for the queries.
        stores["embedded"].replace_graph(graphs.PLACEMENT, list(stores["virtuoso"].quads(graphs.PLACEMENT)))
        yield stores, json.loads(Path(summary.truth).read_text()), work, fits
    finally:
        for store in stores.values():
            store.close()
        stop(proc)


def _models(store) -> list:
    """The learned mixtures, with the time of the fit cut from the model and cluster IRIs."""
    rows = _rows(queries.select(store, "placement_mixtures"), True)
    return [{k: re.sub(r"/\d{8}T\d{6}Z", "/T", v) if isinstance(v, str) else v for k, v in r.items() if k != "fittedAt"}
            for r in rows]


def _value(term):
    value = to_python(term)
    if isinstance(term, Literal) and term.datatype.value.endswith("#dateTime"):
        # Virtuoso writes 08:01:41.670Z where the embedded store keeps 08:01:41.67Z: the same time.
        return datetime.fromisoformat(term.value.replace("Z", "+00:00"))
    return value


def _rows(result, ordered: bool) -> list:
    rows = [{k: _value(v) for k, v in row.items()} for row in result]
    return rows if ordered else sorted(rows, key=lambda r: sorted((k, str(v)) for k, v in r.items()))


@pytest.mark.parametrize(("name", "params"), [(n, PARAMS.get(n, {})) for n in SELECTS] + MORE,
                         ids=lambda x: x if isinstance(x, str) else ",".join(f"{k}={v}" for k, v in x.items()))
def test_every_query_gives_the_same_rows(demo, name, params):
    stores, _, _, _ = demo
    query = queries.load_query(name)
    answers = [query.run(stores[kind], **params) for kind in ("virtuoso", "embedded")]
    if isinstance(answers[0], bool):  # ASK
        assert answers[0] == answers[1]
        return
    ordered = "ORDER BY" in query.text
    assert _rows(answers[0], ordered) == _rows(answers[1], ordered)


def test_learning_fits_the_same_models(demo):
    _, _, _, fits = demo
    (summary_v, models_v), (summary_e, models_e) = fits["virtuoso"], fits["embedded"]
    assert (summary_v.classes, summary_v.clusters) == (summary_e.classes, summary_e.clusters)
    assert models_v == models_e


def test_the_same_misplaced_objects_and_plan(demo):
    from reasoner.demo import plan_tidy
    from reasoner.placement.misplaced import misplaced
    from reasoner.planning.task_builder import name_items

    stores, truth, work, _ = demo
    outcome = {}
    for kind, store in stores.items():
        found = misplaced(store)
        names = name_items(found, truth)
        run = plan_tidy(store, work / f"plan-{kind}", objects=[n for n in names if n == "bottle_1"], truth=truth,
                        name="demo")
        plan = run.output.result
        outcome[kind] = ([(n, m.cls, round(m.probability, 9)) for n, m in zip(names, found)],
                         plan.status, [str(a) for a in plan.actions])
    assert outcome["virtuoso"] == outcome["embedded"]
    assert "bottle_1" in [n for n, _, _ in outcome["embedded"][0]] and outcome["embedded"][2]


