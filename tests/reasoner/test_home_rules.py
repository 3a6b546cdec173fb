"""Placement rules induced from this home's memory (reasoner.home_rules): asserted in the KB, read back, used
by the resolver for the classes the home never placed (a thermos added under bottle), shown by explain."""
from __future__ import annotations

from pathlib import Path

import pytest
from pyoxigraph import Literal, NamedNode, Triple

from kb import bootstrap, graphs
from kb.queries import select
from kb.store import Store, open_store
from kb.vocab import NAMESPACE, OWL, RDF, RDFS, tidy
from reasoner import home_rules
from reasoner import resolution as r
from reasoner.semantic import map as sm
from tests.reasoner.test_resolution import build, model_triples
from tidykb.cli import main

FRIDGE = sm.furniture_iri("fridge").value
CUPBOARD = sm.furniture_iri("cupboard").value
DINING = sm.furniture_iri("dining_table").value
THERMOS = NamedNode(NAMESPACE + "Thermos")
HOME = {"Bottle": "fridge_shelf_2", "Cake": "fridge_shelf_1", "Cup": "cupboard_shelf_1",
        "WineGlass": "cupboard_shelf_2", "Bowl": "cupboard_shelf_3", "Banana": "dining_table_top",
        "Apple": "dining_table_top", "Book": "bookshelf_level_1"}


def home(s: Store) -> None:
    """This home: bottles and cakes in the fridge, cups, glasses and bowls in the cupboard, fruit on the table;
    and a class the robot never saw placed, tidy:Thermos under tidy:Bottle (as `onto add-class` writes it)."""
    s.replace_graph(graphs.PLACEMENT, [t for cls, region in HOME.items() for t in model_triples(s, cls, [(region, 200)])])
    bootstrap.ensure_ontology(s)
    s.add_to_graph(graphs.ONTOLOGY, [Triple(THERMOS, RDF.type, OWL.Class), Triple(THERMOS, RDFS.subClassOf, tidy.Bottle),
                                     Triple(THERMOS, RDFS.label, Literal("thermos", language="en")),
                                     bootstrap.edited_marker(graphs.ONTOLOGY, bootstrap.ontology().sha256)])


@pytest.fixture()
def store(tmp_path: Path):
    with open_store(tmp_path / "store") as s:
        build(s)
        home(s)
        yield s


def test_rules_are_asserted_and_read_back(store: Store) -> None:
    assert home_rules.assert_rules(store) > 0
    rules = home_rules.stored_rules(store)
    summary = {h.receptacle: h for h in rules if h.rank == 1}
    table = summary[DINING]
    assert table.kind == "class" and table.concept == "onto:" + tidy.Fruit.value
    assert table.covers == (tidy.Apple.value, tidy.Banana.value) and table.examples == 2
    assert table.confidence == pytest.approx(0.75)
    # No rule for the fridge says "drinkware": the cupboard's cups are drinkware too (not a summary of either).
    assert not any(h.concept == "onto:" + tidy.Drinkware.value for h in rules)
    # The rules are data: tidy:PlacementRule individuals in their own graph, each tied to the models.
    rows = select(store, "placement_rule_models", rules=home_rules.RULES).python_rows()
    assert len(rows) == len(HOME)
    assert home_rules.ensure_rules(store) is False  # unchanged models: nothing to redo
    store.replace_graph(graphs.PLACEMENT, model_triples(store, "Bottle", [("fridge_shelf_2", 10)], name="m2"))
    assert home_rules.ensure_rules(store) is True


def test_an_unseen_class_is_placed_by_the_rule_of_its_relative(store: Store) -> None:
    before = r.resolve(store, THERMOS.value)  # no rules yet: borrowed from its ontology relatives
    assert before.rule.startswith("borrowed from")
    home_rules.assert_rules(store)
    res = r.resolve(store, THERMOS.value)
    assert res.winner.furniture == FRIDGE and res.winner.source == "borrowed"
    assert res.rule == "home rule 'fridge holds a kind of bottle (ontology)'"
    assert any("Thermos was never placed here: placed by this home's rules" in line for line in res.explanation)
    assert res.borrowed_from == ("Bottle",)
    # A class with placements of its own keeps them; a rule never overrides the home's evidence.
    assert r.resolve(store, "Cup").rule == "local"


def test_a_class_no_rule_covers_still_borrows_from_relatives(store: Store) -> None:
    home_rules.assert_rules(store)
    assert home_rules.rules_for(store, tidy.Fork.value) == []
    assert r.resolve(store, "Fork").rule.startswith(("borrowed", "commonsense"))


def test_tidykb_explain_shows_the_rule(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    location = tmp_path / "cli-store"
    with open_store(location) as s:
        build(s)
        home(s)
    capsys.readouterr()
    assert main(["--store", str(location), "explain", "thermos"]) == 0
    captured = capsys.readouterr()
    assert "induced this home's placement rules" in captured.err
    first = captured.out.splitlines()[0]
    assert first.startswith("Thermos -> ") and "rule home rule 'fridge holds a kind of bottle (ontology)'" in first
    assert "  rule: fridge holds a kind of bottle (ontology): covers Bottle (1 of the 2 classes" in captured.out
