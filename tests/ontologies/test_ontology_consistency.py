"""HermiT (through owlready2) finds tidy.ttl consistent, and finds planted contradictions.

Each reasoner run starts a JVM (about 2-4 s), so this module keeps to three runs.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from rdflib import Graph, Namespace
from rdflib.namespace import OWL, RDF, RDFS

from kb import bootstrap

TIDY = Namespace("https://w3id.org/tidykb/ontology#")
ID = Namespace("https://w3id.org/tidykb/id/")

owlready2 = pytest.importorskip("owlready2")


def _java() -> str:
    java = os.environ.get("JAVA_EXE") or shutil.which("java") or ("/usr/bin/java" if Path("/usr/bin/java").exists()
                                                                    else None)
    if java is None:
        pytest.skip("no Java runtime for HermiT (the README's test command installs one)")
    return java


def _ontology() -> Graph:
    return Graph().parse(data=bootstrap.resource_bytes(bootstrap.ONTOLOGY_FILE), format="turtle")


def _reason(graph: Graph, tmp_path: Path):
    """Run HermiT on ``graph``; returns the owlready2 World (raises on inconsistency)."""
    owlready2.JAVA_EXE = _java()
    path = tmp_path / "tidy.nt"
    graph.serialize(path, format="nt", encoding="utf-8")
    world = owlready2.World()
    onto = world.get_ontology(path.as_uri()).load()
    with onto:
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    return world


def test_hermit_finds_the_ontology_consistent_and_every_class_satisfiable(tmp_path: Path) -> None:
    world = _reason(_ontology(), tmp_path)
    assert {c.name for c in world.inconsistent_classes()} - {"Nothing"} == set()


def test_hermit_rejects_an_object_that_is_both_portable_and_furniture(tmp_path: Path) -> None:
    graph = _ontology()
    graph.add((ID["thing"], RDF.type, OWL.NamedIndividual))
    graph.add((ID["thing"], RDF.type, TIDY.Bottle))
    graph.add((ID["thing"], RDF.type, TIDY.Refrigerator))
    with pytest.raises(owlready2.OwlReadyInconsistentOntologyError):
        _reason(graph, tmp_path)


def test_hermit_finds_a_class_under_door_and_region_unsatisfiable(tmp_path: Path) -> None:
    graph = _ontology()
    graph.add((TIDY.DoorRegion, RDF.type, OWL.Class))
    graph.add((TIDY.DoorRegion, RDFS.subClassOf, TIDY.Door))  # Door is a PhysicalObject,
    graph.add((TIDY.DoorRegion, RDFS.subClassOf, TIDY.Spot))  # Spot a Region: declared disjoint
    world = _reason(graph, tmp_path)
    assert {c.name for c in world.inconsistent_classes()} - {"Nothing"} == {"DoorRegion"}
