"""kb/vocab.py is exactly what scripts/generate_vocab.py makes of tidy.ttl, and mistyped terms fail."""
from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

import pytest
from pyoxigraph import NamedNode
from rdflib import Graph, URIRef
from rdflib.namespace import OWL, RDF

import kb.vocab as vocab
from kb import bootstrap
from kb.vocab import SOSA, TIDY, XSD, coco_class, term, tidy

ROOT = Path(__file__).resolve().parents[2]


def _generator():
    spec = importlib.util.spec_from_file_location("generate_vocab", ROOT / "scripts" / "generate_vocab.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_checked_in_vocab_is_the_generated_one() -> None:
    source = bootstrap.resource_bytes(bootstrap.ONTOLOGY_FILE)
    assert vocab.SOURCE_SHA256 == hashlib.sha256(source).hexdigest(), "run scripts/generate_vocab.py"
    assert (ROOT / "kb" / "vocab.py").read_text(encoding="utf-8") == _generator().render(source)


def test_vocab_terms_are_exactly_the_ontology_terms() -> None:
    graph = Graph().parse(data=bootstrap.resource_bytes(bootstrap.ONTOLOGY_FILE), format="turtle")
    declared = {str(s)[len(vocab.NAMESPACE):] for kind in (OWL.Class, OWL.ObjectProperty, OWL.DatatypeProperty,
                                                             OWL.AnnotationProperty)
                for s in graph.subjects(RDF.type, kind)
                if isinstance(s, URIRef) and str(s).startswith(vocab.NAMESPACE)}
    assert set(vocab.TERMS) == declared
    assert {n for n in TIDY.__annotations__ if not n.startswith("_")} == declared
    assert vocab.CLASSES.isdisjoint(vocab.OBJECT_PROPERTIES | vocab.DATATYPE_PROPERTIES)


def test_a_mistyped_term_is_an_attribute_error() -> None:
    assert TIDY.Bottle == URIRef(vocab.NAMESPACE + "Bottle")
    with pytest.raises(AttributeError):
        TIDY.Botle  # noqa: B018
    with pytest.raises(AttributeError, match="did you mean Bottle"):
        tidy.Botle  # noqa: B018
    with pytest.raises(AttributeError):
        term("isInside")
    with pytest.raises(AttributeError):
        SOSA.resultTim  # noqa: B018


def test_pyoxigraph_helpers() -> None:
    assert tidy.isInsideOf == NamedNode(vocab.NAMESPACE + "isInsideOf")
    assert term("Bottle") is tidy.Bottle and term("tidy:WineGlass") == tidy.WineGlass
    assert SOSA.resultTime == NamedNode("http://www.w3.org/ns/sosa/resultTime")
    assert XSD.dateTime == NamedNode("http://www.w3.org/2001/XMLSchema#dateTime")
    assert vocab.PROV.wasDerivedFrom.value == "http://www.w3.org/ns/prov#wasDerivedFrom"
    assert vocab.RDF.type.value.endswith("#type") and vocab.RDFS.subClassOf.value.endswith("#subClassOf")
    assert vocab.OWL.Class.value.endswith("#Class") and vocab.TIME.Instant.value.endswith("#Instant")
    assert vocab.individual("det/1") == NamedNode("https://w3id.org/tidykb/id/det/1")
    assert "Bottle" in tidy and "Botle" not in tidy
    with pytest.raises(AttributeError):
        tidy.Bottle = NamedNode("urn:x")  # read-only


def test_coco_lookup() -> None:
    assert len(vocab.COCO_CLASSES) == 80 and list(vocab.COCO_CLASSES)[0] == "person"
    assert coco_class("wine glass") == tidy.WineGlass
    assert coco_class("couch") == tidy.Sofa and coco_class("tv") == tidy.TV
    with pytest.raises(KeyError, match="wine glass"):
        coco_class("wineglass")


def test_generator_check_mode(tmp_path: Path) -> None:
    gen = _generator()
    assert gen.main(["--check"]) == 0
    stale = tmp_path / "vocab.py"
    stale.write_text("# old\n", encoding="utf-8")
    assert gen.main(["--check", "--output", str(stale)]) == 1
    assert gen.main(["--output", str(stale)]) == 0 and gen.main(["--check", "--output", str(stale)]) == 0
