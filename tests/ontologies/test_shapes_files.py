"""shapes.ttl is well-formed SHACL, and the generated commonsense.ttl conforms to it."""
from __future__ import annotations

import pytest
from pyoxigraph import RdfFormat, parse
from rdflib import Graph
from rdflib.namespace import SH

from kb import bootstrap, validation


def test_shapes_parse_and_target_the_main_classes() -> None:
    shapes = Graph().parse(data=bootstrap.resource_bytes(bootstrap.SHAPES_FILE), format="turtle")
    targets = {str(o).rsplit("#", 1)[1] for o in shapes.objects(None, SH.targetClass)}
    assert {"Detection", "LogMessage", "Episode", "PlacementModel", "PlacementCluster", "CommonsensePlacement",
            "Furniture", "Region", "Door"} <= targets


def test_shapes_only_use_terms_of_the_ontology() -> None:
    from kb.vocab import TERMS

    text = bootstrap.resource_bytes(bootstrap.SHAPES_FILE)
    used = {t.value[len("https://w3id.org/tidykb/ontology#"):]
            for q in parse(text, format=RdfFormat.TURTLE) for t in (q.subject, q.predicate, q.object)
            if getattr(t, "value", "").startswith("https://w3id.org/tidykb/ontology#")}
    assert used and used <= TERMS, used - TERMS


def test_commonsense_priors_conform() -> None:
    try:
        data = bootstrap.resource_bytes(bootstrap.COMMONSENSE_FILE)
    except FileNotFoundError:
        pytest.skip("ontologies/commonsense.ttl not generated yet")
    report = validation.validate(q.triple for q in parse(data, format=RdfFormat.TURTLE))
    assert report.conforms, report.summary("commonsense.ttl")
    assert report.triples > 1000
