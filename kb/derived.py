"""Derived graphs remember the versions of the graphs they were derived from, so a stale one is refused.

The placement models (``graphs.PLACEMENT``) tie each cluster to the regions of the semantic map as it was
when ``tidykb learn`` ran. A map exported, loaded or edited afterwards makes those ties wrong (learned
before any map, then ``sim export-map``: ``where bottle`` joined every cluster with every region, 864
"places"). So the writer of a derived graph adds :func:`version_triples` (``<source graph>
dcterms:hasVersion "sha256:..."``, a hash of the source graph's content, in the derived graph), and the
readers call :func:`require_current`, which refuses with a message saying what to run again.

A version is the SHA-256 of the source graph's canonical N-Quads (blank nodes canonicalised, lines
sorted), so every way of changing the map counts (export, load, onto edits, SPARQL updates) and
rewriting the same content does not. A door opened or shut (``map door``) changes the map too, but not
the regions: those two predicates are left out of the hash. A derived graph written before versions
were recorded has none and is not checked.
"""
from __future__ import annotations

from hashlib import sha256

from pyoxigraph import CanonicalizationAlgorithm, Dataset, Literal, NamedNode, Quad, Triple

from kb import graphs
from kb.errors import StoreError
from kb.store import Store

HAS_VERSION = NamedNode("http://purl.org/dc/terms/hasVersion")
_TIDY = "https://w3id.org/tidykb/ontology#"
# Door state: changed by `tidykb map door` while the regions stay where they are.
_VOLATILE = {NamedNode(_TIDY + "isOpen"), NamedNode(_TIDY + "openingAngle")}

#: What each derived graph is derived from, and the command that derives it again.
SOURCES: dict[NamedNode, tuple[tuple[NamedNode, ...], str]] = {
    graphs.PLACEMENT: ((graphs.SEMANTIC_MAP,), "tidykb learn"),
}


def graph_version(store: Store, graph: NamedNode) -> str:
    """``sha256:HEX`` of the graph's content (an empty or absent graph has a version too)."""
    dataset = Dataset(Quad(q.subject, q.predicate, q.object, graph) for q in store.quads(graph)
                      if q.predicate not in _VOLATILE)
    dataset.canonicalize(CanonicalizationAlgorithm.UNSTABLE)
    lines = sorted(str(q) for q in dataset)
    return "sha256:" + sha256("\n".join(lines).encode()).hexdigest()


def version_triples(store: Store, derived: NamedNode) -> list[Triple]:
    """The triples a writer of ``derived`` adds to it: the current version of each of its sources."""
    sources, _ = SOURCES[derived]
    return [Triple(source, HAS_VERSION, Literal(graph_version(store, source))) for source in sources]


def stale_sources(store: Store, derived: NamedNode) -> list[NamedNode]:
    """The sources of ``derived`` whose content changed since it was written (none recorded: none)."""
    sources, _ = SOURCES[derived]
    recorded = {q.subject: q.object.value for q in store.quads(derived)
                if q.predicate == HAS_VERSION and q.subject in sources and isinstance(q.object, Literal)}
    return [s for s in sources if s in recorded and recorded[s] != graph_version(store, s)]


def require_current(store: Store, derived: NamedNode = graphs.PLACEMENT) -> None:
    """Raise :class:`StoreError` when ``derived`` was made from another version of one of its sources."""
    stale = stale_sources(store, derived)
    if stale:
        _, command = SOURCES[derived]
        names = ", ".join(graphs.short_name(g) for g in stale)
        raise StoreError(f"the {graphs.short_name(derived)} graph was derived from another version of {names} "
                         f"({names} changed since); run `{command}` again")


__all__ = ["HAS_VERSION", "SOURCES", "graph_version", "version_triples", "stale_sources", "require_current"]
