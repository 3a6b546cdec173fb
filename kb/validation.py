"""SHACL validation (pyshacl) of what is being written, against ``ontologies/shapes.ttl``.

Validate the batch, log or edit being written, not the whole store::

    from kb.validation import require_valid, validate
    report = validate(triples)          # list of pyoxigraph Triples/Quads, an rdflib Graph or a pyoxigraph Store
    require_valid(triples, what="log run-42.mcap")   # raises kb.errors.ValidationError on any violation

The ontology's ``rdfs:subClassOf`` triples are added to the data before validating, so that targets
(``sh:targetClass tidy:Furniture`` reaches a ``tidy:Refrigerator``), ``sh:class`` and the
"is an object class" check (an ``rdfs:subClassOf*`` path to ``tidy:PhysicalObject``) work with
``inference="none"``: no RDFS closure of the data is computed, which keeps ~1000 detections under a
second or two.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import lru_cache

import pyoxigraph as ox
from rdflib import BNode, Graph, Literal, URIRef
from rdflib.namespace import RDF, RDFS, SH, XSD
from rdflib.term import Node

from kb import bootstrap, graphs
from kb.errors import ValidationError
from kb.store import PREFIXES, Store

DataLike = Graph | ox.Store | Iterable[ox.Triple | ox.Quad]


@dataclass(frozen=True)
class Violation:
    """One SHACL result. Terms are in N-Triples-like form with known prefixes (``tidyid:det/1``)."""

    focus_node: str
    path: str | None
    message: str
    value: str | None = None
    severity: str = "Violation"
    shape: str | None = None

    def __str__(self) -> str:
        where = f"{self.focus_node} {self.path}" if self.path else self.focus_node
        value = f" (value: {self.value})" if self.value is not None and self.value != self.focus_node else ""
        return f"{where}: {self.message}{value}"


@dataclass(frozen=True)
class ValidationReport:
    conforms: bool
    violations: tuple[Violation, ...] = field(default_factory=tuple)
    triples: int = 0  # data triples checked (the ontology's added triples not counted)

    def __bool__(self) -> bool:  # `if report:` reads as "if it conforms"
        return self.conforms

    def summary(self, what: str = "data") -> str:
        if self.conforms:
            return f"{what}: conforms ({self.triples} triples)"
        nodes = len({v.focus_node for v in self.violations})
        return (f"{what}: {len(self.violations)} SHACL violation(s) on {nodes} node(s); "
                f"first: {self.violations[0]}")


# -- shapes and ontology ----------------------------------------------------------------------------------
@lru_cache(maxsize=1)
def packaged_shapes() -> Graph:
    return Graph().parse(data=bootstrap.resource_bytes(bootstrap.SHAPES_FILE), format="turtle")


@lru_cache(maxsize=1)
def packaged_hierarchy() -> tuple[tuple[Node, Node, Node], ...]:
    return class_hierarchy(Graph().parse(data=bootstrap.resource_bytes(bootstrap.ONTOLOGY_FILE), format="turtle"))


def class_hierarchy(ontology: Graph) -> tuple[tuple[Node, Node, Node], ...]:
    """The named ``rdfs:subClassOf`` edges of an ontology: all that the shapes need from it."""
    return tuple((s, RDFS.subClassOf, o) for s, o in ontology.subject_objects(RDFS.subClassOf)
                 if isinstance(s, URIRef) and isinstance(o, URIRef))


# -- conversion -------------------------------------------------------------------------------------------
def _to_rdflib(term: ox.NamedNode | ox.BlankNode | ox.Literal | ox.Triple) -> Node:
    if isinstance(term, ox.NamedNode):
        return URIRef(term.value)
    if isinstance(term, ox.BlankNode):
        return BNode(term.value)
    if isinstance(term, ox.Literal):
        if term.language:
            return Literal(term.value, lang=term.language)
        datatype = term.datatype.value
        # rdflib keeps xsd:string and plain literals apart; SHACL's sh:in / sh:hasValue compare them as equal.
        return Literal(term.value) if datatype == _XSD_STRING else Literal(term.value, datatype=URIRef(datatype))
    raise TypeError(f"RDF-star triple terms are not supported in validated data: {term}")


_XSD_STRING = str(XSD.string)


def to_graph(data: DataLike) -> Graph:
    """An rdflib graph (a fresh one) holding the data's triples; quads lose their graph name."""
    graph = Graph()
    if isinstance(data, Graph):
        for triple in data:
            graph.add(triple)
        return graph
    items: Iterable[ox.Triple | ox.Quad] = data.quads_for_pattern(None, None, None) if isinstance(
        data, ox.Store) else data
    add = graph.add
    cache: dict[object, Node] = {}  # subjects, predicates and classes repeat a lot in a batch
    for item in items:
        parts = []
        for term in (item.subject, item.predicate, item.object):
            node = cache.get(term)
            if node is None:
                node = cache[term] = _to_rdflib(term)
            parts.append(node)
        add((parts[0], parts[1], parts[2]))
    return graph


# -- validation -------------------------------------------------------------------------------------------
def validate(data: DataLike, *, shapes: Graph | None = None, ontology: Graph | None = None) -> ValidationReport:
    """Validate ``data`` against the shapes (default: the packaged shapes.ttl) and ontology (tidy.ttl)."""
    graph = to_graph(data)
    count = len(graph)
    hierarchy = class_hierarchy(ontology) if ontology is not None else packaged_hierarchy()
    for triple in hierarchy:
        graph.add(triple)
    import pyshacl  # imported here: it takes ~0.5 s and only validation needs it

    conforms, results, _ = pyshacl.validate(graph, shacl_graph=shapes if shapes is not None else packaged_shapes(),
                                            inference="none", inplace=True, advanced=False,
                                            allow_warnings=False)
    violations = tuple(sorted(_violations(results), key=_sort_key))
    return ValidationReport(bool(conforms), violations, count)


def require_valid(data: DataLike, *, what: str = "data", shapes: Graph | None = None,
                  ontology: Graph | None = None) -> ValidationReport:
    """Validate and raise :class:`kb.errors.ValidationError` (summary line + every violation) unless it conforms."""
    report = validate(data, shapes=shapes, ontology=ontology)
    if not report.conforms:
        raise ValidationError(report.summary(what), violations=[str(v) for v in report.violations])
    return report


def data_graphs(store: Store) -> list[ox.NamedNode]:
    """The store's named graphs that hold data (everything but the ontology and the shapes)."""
    return [g for g in store.graphs() if g not in (graphs.ONTOLOGY, graphs.SHAPES)]


def validate_store(store: Store, graph: ox.NamedNode | None = None) -> dict[ox.NamedNode, ValidationReport]:
    """Validate each data graph of the store (or only ``graph``) on its own.

    Uses the store's own shapes and ontology graphs when it has them (they may extend the packaged ones),
    else the packaged files.
    """
    present = set(store.graphs())
    shapes = to_graph(store.quads(graphs.SHAPES)) if graphs.SHAPES in present else None
    ontology = to_graph(store.quads(graphs.ONTOLOGY)) if graphs.ONTOLOGY in present else None
    targets = [graph] if graph is not None else data_graphs(store)
    return {g: _validate_graph(store, g, shapes, ontology) for g in targets}


def _validate_graph(store: Store, graph: ox.NamedNode, shapes: Graph | None, ontology: Graph | None) -> ValidationReport:
    try:
        return validate(store.quads(graph), shapes=shapes, ontology=ontology)
    except TypeError:  # an RDF 1.2 triple term (written by a SPARQL update): rdflib and pyshacl lack them
        return ValidationReport(False, (Violation(graphs.short_name(graph), None, "holds RDF 1.2 triple terms, "
                                                  "which SHACL validation cannot read; the graph was not checked"),))


def check_write(store: Store, quads: Iterable[ox.Quad], *, replace: bool = False) -> None:
    """Refuse a write (``Store.load_quads``) that would add SHACL violations to a data graph.

    Each data graph the quads touch is validated as it would be after the write (its current triples
    plus the new ones, or only the new ones with ``replace``), with the store's own shapes and ontology.
    A violation that the graph already had before is not the write's doing and is let through, so one
    old mistake does not block every later load. Raises :class:`ValidationError`, writing nothing."""
    by_graph: dict[ox.NamedNode, list[ox.Triple]] = {}
    for q in quads:
        if isinstance(q.graph_name, ox.NamedNode):
            by_graph.setdefault(q.graph_name, []).append(q.triple)
    targets = {g: t for g, t in by_graph.items() if g not in (graphs.ONTOLOGY, graphs.SHAPES)}
    if not targets:
        return
    present = set(store.graphs())
    shapes = to_graph(store.quads(graphs.SHAPES)) if graphs.SHAPES in present else None
    ontology = to_graph(store.quads(graphs.ONTOLOGY)) if graphs.ONTOLOGY in present else None
    for graph, triples in targets.items():
        old = [q.triple for q in store.quads(graph)] if graph in present else []
        report = validate(triples if replace else old + triples, shapes=shapes, ontology=ontology)
        if report.conforms:
            continue
        had = {str(v) for v in validate(old, shapes=shapes, ontology=ontology).violations} if old else set()
        new = [v for v in report.violations if str(v) not in had]
        if new:
            first = str(new[0])
            more = f" (and {len(new) - 1} more)" if len(new) > 1 else ""
            raise ValidationError(f"{graphs.short_name(graph)}: {first[:300]}{more}; nothing was loaded "
                                  "(--no-validate loads it anyway)", [str(v) for v in new])


def _sort_key(v: Violation) -> tuple[str, str, str, str]:
    return (v.focus_node, v.path or "", v.message, v.value or "")


# -- reading pyshacl's results graph ---------------------------------------------------------------------
def _violations(results: Graph) -> Iterable[Violation]:
    nested = set(results.objects(None, SH.detail))  # why an sh:node check failed: reported by its parent
    for result in results.subjects(RDF.type, SH.ValidationResult):
        if result in nested:
            continue
        focus = results.value(result, SH.focusNode)
        path = results.value(result, SH.resultPath)
        value = results.value(result, SH.value)
        message = results.value(result, SH.resultMessage)
        severity = results.value(result, SH.resultSeverity)
        shape = results.value(result, SH.sourceShape)
        component = results.value(result, SH.sourceConstraintComponent)
        yield Violation(
            focus_node=render(focus, results),
            path=render_path(path, results) if path is not None else None,
            message=str(message) if message is not None else _local(component) or "constraint violated",
            value=render(value, results) if value is not None else None,
            severity=_local(severity) or "Violation",
            shape=render(shape, results) if isinstance(shape, URIRef) else None,
        )


def _local(term: Node | None) -> str:
    if term is None:
        return ""
    text = str(term)
    return text.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


_PREFIXES = sorted(PREFIXES.items(), key=lambda item: -len(item[1])) + [("tsh", "https://w3id.org/tidykb/shapes#")]


def render(term: Node | None, graph: Graph | None = None) -> str:
    """A term for people: a prefixed name where a known prefix fits, else N-Triples."""
    if term is None:
        return ""
    if isinstance(term, URIRef):
        for prefix, base in _PREFIXES:
            local = term[len(base):]
            if term.startswith(base) and local and all(c.isalnum() or c in "_-./" for c in local):
                return f"{prefix}:{local}"
        return f"<{term}>"
    if isinstance(term, Literal):
        if term.datatype is None or term.language:
            return term.n3()
        return Literal(str(term)).n3() + "^^" + render(term.datatype)
    return f"_:{term}"


def render_path(path: Node, graph: Graph) -> str:
    """A SHACL property path in SPARQL syntax (``^tidy:hasCluster``, ``rdfs:subClassOf*``)."""
    if isinstance(path, URIRef):
        return render(path)
    inverse = graph.value(path, SH.inversePath)
    if inverse is not None:
        return "^" + render_path(inverse, graph)
    for predicate, suffix in ((SH.zeroOrMorePath, "*"), (SH.oneOrMorePath, "+"), (SH.zeroOrOnePath, "?")):
        inner = graph.value(path, predicate)
        if inner is not None:
            return render_path(inner, graph) + suffix
    alternatives = graph.value(path, SH.alternativePath)
    if alternatives is not None:
        return "(" + "|".join(render_path(p, graph) for p in graph.items(alternatives)) + ")"
    if graph.value(path, RDF.first) is not None:
        return "/".join(render_path(p, graph) for p in graph.items(path))
    return render(path)


__all__ = ["Violation", "ValidationReport", "validate", "require_valid", "validate_store", "data_graphs",
           "to_graph", "packaged_shapes", "class_hierarchy", "render", "DataLike"]
