"""Resolution of local rules against commonsense, on the sim's semantic map in a real on-disk store with the
packaged commonsense priors; placement models are written by hand here, in the shape the ontology gives
(tidy:PlacementModel / tidy:PlacementCluster), one fixture per case."""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import pytest
from pyoxigraph import Literal, NamedNode, Triple

from kb import bootstrap, graphs
from kb.errors import UsageError
from kb.queries import select
from kb.store import Store, open_store
from kb.vocab import RDF, XSD, individual, tidy
from reasoner import resolution as r
from reasoner.semantic import map as sm
from tidykb.cli import main
from tidykb.cli.query import shorten

FRIDGE = sm.furniture_iri("fridge").value
CUPBOARD = sm.furniture_iri("cupboard").value
SOFA = sm.furniture_iri("sofa").value
COUNTER = sm.furniture_iri("counter").value


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory):
    """The sim's map and the commonsense priors in an on-disk store; each test writes its own placement graph."""
    with open_store(tmp_path_factory.mktemp("resolution") / "store") as s:
        build(s)
        yield s


def build(s: Store) -> None:
    sm.export_semantic_map(s)
    bootstrap.ensure_commonsense(s)


@pytest.fixture(autouse=True)
def _no_placements(request: pytest.FixtureRequest) -> None:
    if "store" in request.fixturenames:
        request.getfixturevalue("store").drop_graph(graphs.PLACEMENT)


def centre(s: Store, region_id: str) -> tuple[float, float, float]:
    row = next(x for x in select(s, "regions", kind=tidy.Region).python_rows()
               if x["node"] == sm.region_iri(region_id).value)
    return float(row["x"]), float(row["y"]), float(row["z"])  # type: ignore[arg-type]


def model_triples(s: Store, cls: str, clusters: Sequence[tuple[str, float]], *, name: str = "m1",
                  fitted: str = "2024-05-01T00:00:00Z") -> list[Triple]:
    """A placement model of ``cls``: one cluster per (region id, samples) at the region's centre, with
    weights the samples' shares and sampleCount their sum, as the learning step writes it."""
    total = sum(n for _, n in clusters)
    model = individual(f"placement/{cls}/{name}")
    out = [Triple(model, RDF.type, tidy.PlacementModel), Triple(model, tidy.forClass, getattr(tidy, cls)),
           Triple(model, tidy.covarianceType, Literal("full")),
           Triple(model, tidy.nComponents, Literal(str(len(clusters)), datatype=XSD.integer)),
           Triple(model, tidy.sampleCount, Literal(str(int(total)), datatype=XSD.integer)),
           Triple(model, tidy.fittedAt, Literal(fitted, datatype=XSD.dateTime))]
    for i, (region, n) in enumerate(clusters, start=1):
        cluster = individual(f"placement/{cls}/{name}/cluster-{i}")
        x, y, z = centre(s, region)
        weight = n / total
        out += [Triple(model, tidy.hasCluster, cluster), Triple(cluster, RDF.type, tidy.PlacementCluster),
                Triple(cluster, tidy.meanX, Literal(x)), Triple(cluster, tidy.meanY, Literal(y)),
                Triple(cluster, tidy.meanZ, Literal(z)),
                Triple(cluster, tidy.covariance, Literal("[[0.01,0,0],[0,0.01,0],[0,0,0.01]]")),
                Triple(cluster, tidy.weight, Literal(weight)), Triple(cluster, tidy.probability, Literal(weight)),
                Triple(cluster, tidy.cost, Literal(str(math.floor(100 / weight)), datatype=XSD.integer)),
                Triple(cluster, tidy.containedInRegion, sm.region_iri(region))]
    return out


def placements(s: Store, *models: list[Triple]) -> None:
    s.replace_graph(graphs.PLACEMENT, [t for m in models for t in m])


def cluster_iri(cls: str, i: int, name: str = "m1") -> str:
    return individual(f"placement/{cls}/{name}/cluster-{i}").value


def by_furniture(res: r.Resolution) -> dict[str, r.Candidate]:
    out: dict[str, r.Candidate] = {}
    for c in res.candidates:
        out.setdefault(c.furniture, c)  # type: ignore[arg-type]
    return out


# -- the seed's case --------------------------------------------------------------------------------------
def test_commonsense_alone_ranks_the_bottle_elsewhere(store: Store) -> None:
    rows = select(store, "commonsense_for_class", cls=tidy.Bottle).python_rows()
    strengths = {str(x["receptacle"]): float(x["strength"]) for x in rows}  # type: ignore[arg-type]
    # Housekeep: cabinets, shelves, tables and the counter before the fridge.
    assert max(strengths, key=strengths.get) != tidy.Refrigerator.value  # type: ignore[arg-type]
    assert strengths[tidy.Refrigerator.value] < strengths[tidy.Counter.value] < strengths[tidy.TopCabinet.value]
    prior = r.commonsense_prior(store, tidy.Bottle.value)
    assert prior[0].furniture == CUPBOARD  # TopCabinet + BottomCabinet, grounded to the home's cupboard
    assert math.isclose(sum(p.prior for p in prior), 1.0)
    res = r.resolve(store, "bottle")  # no placement model: commonsense alone
    assert res.rule == "commonsense" and res.evidence == 0
    assert res.winner.furniture == CUPBOARD and res.winner.furniture != FRIDGE  # type: ignore[union-attr]
    assert [c.furniture for c in res.candidates].index(FRIDGE) > 0


def test_the_bottle_goes_to_the_fridge_in_this_home(store: Store) -> None:
    placements(store, model_triples(store, "Bottle", [("fridge_shelf_2", 400), ("dining_table_top", 150)]))
    res = r.resolve(store, tidy.Bottle)
    w = res.winner
    assert w is not None and w.furniture == FRIDGE and w.furniture_class == tidy.Refrigerator.value
    assert res.rule == "local" and w.source == "local"
    assert w.place_iri == cluster_iri("Bottle", 1) and w.region == sm.region_iri("fridge_shelf_2").value
    assert w.spot is not None and w.spot.startswith(sm.region_iri("fridge_shelf_2").value.replace("region", "spot"))
    # posterior = (alpha * prior + n) / (alpha + N): the fridge cluster collects the fridge's prior mass.
    fridge_prior = next(p.prior for p in r.commonsense_prior(store, tidy.Bottle.value) if p.furniture == FRIDGE)
    assert math.isclose(w.probability, (20 * fridge_prior + 400) / (20 + 550))
    assert w.cost == math.floor(100 / w.probability)
    assert w.evidence == pytest.approx(400) and w.prior_mass == pytest.approx(20 * fridge_prior)
    assert sum(c.probability for c in res.candidates) == pytest.approx(1.0)
    # Commonsense still fills in the places this home has no habit for, far behind.
    ranked = [c.furniture for c in res.candidates]
    assert ranked[:2] == [FRIDGE, sm.furniture_iri("dining_table").value] and CUPBOARD in ranked
    # The explanation names the facts and the rule.
    assert cluster_iri("Bottle", 1) in w.facts
    assert "https://w3id.org/tidykb/id/commonsense/Bottle-Refrigerator" in w.facts
    text = "\n".join(res.explanation)
    assert "rule local" in text and cluster_iri("Bottle", 1) in text and "550 samples" in text
    assert res.model == individual("placement/Bottle/m1").value


# -- strong, thin, none -------------------------------------------------------------------------------------
def test_strong_local_evidence_overrides_commonsense(store: Store) -> None:
    # Housekeep never puts a bottle on a sofa; 500 sightings there do.
    placements(store, model_triples(store, "Bottle", [("sofa_seat", 500)]))
    res = r.resolve(store, "tidy:Bottle")
    assert res.winner.furniture == SOFA and res.rule == "local"  # type: ignore[union-attr]
    assert res.winner.probability == pytest.approx(500 / 520)  # type: ignore[union-attr]
    assert res.winner.prior_mass == 0  # type: ignore[union-attr]


def test_thin_evidence_defers_to_commonsense(store: Store) -> None:
    placements(store, model_triples(store, "Bottle", [("sofa_seat", 3)]))
    res = r.resolve(store, "bottle")
    assert res.rule == "commonsense" and res.winner.furniture == CUPBOARD  # type: ignore[union-attr]
    sofa = by_furniture(res)[SOFA]
    assert sofa.source == "local" and sofa.probability == pytest.approx(3 / 23)
    assert sofa.facts == (cluster_iri("Bottle", 1),)
    # The same three sightings win once the prior is switched off (alpha = 0).
    assert r.resolve(store, "bottle", alpha=0).winner.furniture == SOFA  # type: ignore[union-attr]


def test_the_balance_moves_with_alpha(store: Store) -> None:
    placements(store, model_triples(store, "Bottle", [("sofa_seat", 30)]))
    assert r.resolve(store, "bottle").rule == "local"  # 30 samples against 20 pseudo-observations
    assert r.resolve(store, "bottle", alpha=200).rule == "commonsense"


def test_only_the_latest_model_counts(store: Store) -> None:
    placements(store, model_triples(store, "Bottle", [("sofa_seat", 500)], name="old", fitted="2024-01-01T00:00:00Z"),
               model_triples(store, "Bottle", [("fridge_shelf_1", 100)], name="new", fitted="2024-06-01T00:00:00Z"))
    res = r.resolve(store, "bottle")
    assert res.winner.place_iri == cluster_iri("Bottle", 1, "new")  # type: ignore[union-attr]
    assert SOFA not in by_furniture(res)


# -- borrowing ------------------------------------------------------------------------------------------------
def test_an_unseen_class_borrows_from_its_siblings(store: Store) -> None:
    # Cups live on the counter here; a wine glass was never seen. Housekeep: cabinets.
    placements(store, model_triples(store, "Cup", [("counter_top", 300)]))
    alone = r.resolve(store, "wine glass", borrow=False)
    assert alone.rule == "commonsense" and alone.winner.furniture == CUPBOARD  # type: ignore[union-attr]
    res = r.resolve(store, "wine glass")
    assert res.cls == tidy.WineGlass.value
    assert res.rule == "borrowed from siblings: Cup"
    w = res.winner
    assert w.furniture == COUNTER and w.source == "borrowed" and w.borrowed == pytest.approx(150)  # type: ignore[union-attr]
    assert w.place_iri == sm.region_iri("counter_top").value and cluster_iri("Cup", 1) in w.facts  # type: ignore[union-attr]
    assert res.borrowed_from == ("Cup",) and res.evidence == 0
    text = "\n".join(res.explanation)
    assert "borrowed from Cup (sibling via Drinkware, x0.5)" in text and "local evidence: none" in text


def test_relatives_further_away_lend_less(store: Store) -> None:
    # A bowl is only a relative of the wine glass (both tableware, not both drinkware): a quarter weight.
    placements(store, model_triples(store, "Bowl", [("dining_table_top", 100)]))
    res = r.resolve(store, "WineGlass")
    table = by_furniture(res)[sm.furniture_iri("dining_table").value]
    assert table.borrowed == pytest.approx(25) and table.borrowed_from == ("Bowl",)
    assert res.rule == "borrowed from relatives: Bowl"


def test_own_evidence_stops_borrowing(store: Store) -> None:
    placements(store, model_triples(store, "Cup", [("counter_top", 300)]),
               model_triples(store, "WineGlass", [("tv_stand_top", 3)]))
    res = r.resolve(store, "wine glass")
    assert res.borrowed == 0 and res.borrowed_from == () and res.rule == "commonsense"
    assert COUNTER not in by_furniture(res)


def test_relatives_come_from_the_ontology(store: Store) -> None:
    rel = {x.cls.rsplit("#")[-1]: x.relation for x in r.relatives(store, tidy.WineGlass.value)}
    assert rel["Cup"] == rel["Bottle"] == "sibling" and rel["Bowl"] == "relative"
    assert "Book" not in rel  # not tableware: the ontology's roots do not make relatives
    assert {x.cls.rsplit("#")[-1]: x.relation for x in r.relatives(store, tidy.Drinkware.value)}["Cup"] == "subclass"


# -- API details ------------------------------------------------------------------------------------------------
def test_k_max_candidates_and_names(store: Store) -> None:
    res = r.resolve(store, "Bottle", k=1000, max_candidates=2)
    assert len(res.candidates) == 2
    assert all(c.cost == math.floor(1000 / c.probability) for c in res.candidates)
    assert r.class_iri("wine glass") == r.class_iri("WineGlass") == r.class_iri("tidy:WineGlass") == tidy.WineGlass.value
    with pytest.raises(UsageError):
        r.resolve(store, "flux capacitor")
    with pytest.raises(UsageError):
        r.resolve(store, "bottle", k=0)


def test_the_fixture_is_what_the_shapes_allow(store: Store) -> None:
    from kb.validation import require_valid

    require_valid(model_triples(store, "Bottle", [("fridge_shelf_2", 400), ("dining_table_top", 150)]),
                  what="placement fixture")


# -- the command line -----------------------------------------------------------------------------------------------
def test_tidykb_explain_bottle(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    location = tmp_path / "store"
    with open_store(location) as s:
        build(s)
        placements(s, model_triples(s, "Bottle", [("fridge_shelf_2", 400), ("dining_table_top", 150)]))
    assert main(["--store", str(location), "explain", "bottle"]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith("Bottle -> fridge_shelf_2 (fridge): rule local; p = 0.7")
    # The facts behind it, as prefixed names (the JSON output keeps full IRIs).
    assert shorten(cluster_iri("Bottle", 1)) in out and "Bottle-Refrigerator" in out
    table = out.split("\n\n", 1)[1].splitlines()
    assert table[0].split()[:3] == ["#", "place", "p"] and "fridge_shelf_2 (fridge)" in table[1]

    assert main(["--store", str(location), "explain", "tidy:Bottle", "--format", "json", "--max", "3"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rule"] == "local" and len(data["candidates"]) == 3
    assert data["candidates"][0]["furniture"] == FRIDGE and data["candidates"][0]["source"] == "local"

    assert main(["--store", str(location), "explain", "no such thing"]) == 2
    assert "unknown class" in capsys.readouterr().err
