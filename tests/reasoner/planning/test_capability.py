"""Carry verdicts in the KB: from the ontology's class geometry and the robot's hand and tray."""
from __future__ import annotations

from kb import graphs
from kb.bootstrap import ensure_ontology
from kb.store import open_store
from reasoner.planning.capability import assert_capabilities, cannot_carry, judge


def test_verdicts_for_every_class_with_a_geometry() -> None:
    store = open_store("memory:")
    ensure_ontology(store)
    verdicts = {v.cls.rsplit("#", 1)[-1]: v for v in assert_capabilities(store)}
    assert len(verdicts) == 29 and store.count(graphs.CAPABILITY) > 29 * 5
    assert verdicts["Cup"].can_carry and verdicts["Cup"].grasp == "side"
    assert verdicts["Knife"].grasp == "top" and verdicts["Bowl"].grasp == "wide"
    limits = cannot_carry(store)
    assert set(limits) == {v.cls for v in verdicts.values() if not v.can_carry}
    assert "https://w3id.org/tidykb/ontology#Umbrella" in limits and "tray" in limits["https://w3id.org/tidykb/ontology#Umbrella"]


def test_an_edited_geometry_changes_the_verdict() -> None:
    """The verdict follows the ontology: a class made heavier than the arm lifts is not carried."""
    store = open_store("memory:")
    ensure_ontology(store)
    store.update("PREFIX tidy: <https://w3id.org/tidykb/ontology#> "
                 "DELETE { GRAPH <https://w3id.org/tidykb/graph/ontology> { tidy:Cup tidy:typicalMass ?m } } "
                 "INSERT { GRAPH <https://w3id.org/tidykb/graph/ontology> { tidy:Cup tidy:typicalMass 9.0 } } "
                 "WHERE { GRAPH <https://w3id.org/tidykb/graph/ontology> { tidy:Cup tidy:typicalMass ?m } }")
    assert_capabilities(store)
    assert "kg" in cannot_carry(store)["https://w3id.org/tidykb/ontology#Cup"]
    assert not judge("box", (0.65, 0.06, 0.06), 0.45).can_carry
