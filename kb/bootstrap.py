"""Put the packaged ontology and SHACL shapes into a store: ``ensure_ontology(store)``.

The files ship inside the ``ontologies`` package and are read through ``importlib.resources``, so this
works from an installed wheel as well as from a checkout. Each graph carries one extra triple,
``<graph> tidy:contentSha256 "<hex>"``, naming the file it was loaded from; a graph is rewritten only
when that hash or the graph's size differs from the packaged file (missing, stale or damaged in place).

An ontology the user edited through ``tidykb onto`` carries ``<graph> tidy:editedFrom "<hex>"`` instead
of the content marker; such a graph belongs to the user and is never rewritten here (``force=True``, as
``tidykb onto reset`` uses, goes back to the packaged file).
"""
from __future__ import annotations

import hashlib
import weakref
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from pyoxigraph import Literal, NamedNode, RdfFormat, Triple, parse

from kb import graphs
from kb.store import Store
from kb.vocab import tidy

ONTOLOGY_FILE = "tidy.ttl"
SHAPES_FILE = "shapes.ttl"
COMMONSENSE_FILE = "commonsense.ttl"


@dataclass(frozen=True)
class PackagedGraph:
    """One packaged RDF file, parsed, with the hash triple that marks it in the store."""

    graph: NamedNode
    filename: str
    sha256: str
    triples: tuple[Triple, ...]

    @property
    def marker(self) -> Triple:
        return Triple(self.graph, tidy.contentSha256, Literal(self.sha256))

    def with_marker(self) -> list[Triple]:
        return [*self.triples, self.marker]


def resource_bytes(filename: str) -> bytes:
    """The bytes of a file of the ``ontologies`` package (``tidy.ttl``, ``shapes.ttl``...)."""
    return resources.files("ontologies").joinpath(filename).read_bytes()


@lru_cache(maxsize=None)
def packaged(filename: str, graph: NamedNode) -> PackagedGraph:
    data = resource_bytes(filename)
    base = "https://w3id.org/tidykb/ontology/" + filename
    triples = tuple(q.triple for q in parse(data, format=RdfFormat.TURTLE, base_iri=base))
    return PackagedGraph(graph, filename, hashlib.sha256(data).hexdigest(), triples)


def ontology() -> PackagedGraph:
    return packaged(ONTOLOGY_FILE, graphs.ONTOLOGY)


def shapes() -> PackagedGraph:
    return packaged(SHAPES_FILE, graphs.SHAPES)


def commonsense() -> PackagedGraph:
    return packaged(COMMONSENSE_FILE, graphs.COMMONSENSE)


def is_current(store: Store, item: PackagedGraph) -> bool:
    """True when the store's graph holds exactly this file's triples plus its hash marker."""
    count, marked = 0, False
    marker = item.marker
    for quad in store.quads(item.graph):
        count += 1
        if quad.subject == marker.subject and quad.predicate == marker.predicate:
            marked = marked or quad.object == marker.object
    return marked and count == len(item.triples) + 1


def is_edited(store: Store, graph: NamedNode) -> bool:
    """True when ``graph`` holds a user's edit of a packaged file (the ``tidy:editedFrom`` marker)."""
    from kb.queries import run_query  # kb.queries imports the store; bootstrap stays importable on its own

    return bool(run_query(store, "graph_edited", graph=graph))


def edited_marker(graph: NamedNode, sha256: str) -> Triple:
    """The triple that marks ``graph`` as edited from the packaged file with hash ``sha256``."""
    return Triple(graph, tidy.editedFrom, Literal(sha256))


def ensure_ontology(store: Store, *, force: bool = False) -> dict[NamedNode, bool]:
    """Load tidy.ttl into ``graphs.ONTOLOGY`` and shapes.ttl into ``graphs.SHAPES`` where missing or changed.

    A graph edited by the user (:func:`is_edited`) is kept unless ``force``. Idempotent; returns, per
    graph, whether it was (re)written. The graphs that change are written in one atomic update
    (``replace_graphs``), so a crash never leaves a new ontology beside old shapes. What they held before
    is kept until :func:`forget_undo`, so that a command refused later can put it back (:func:`undo`).
    """
    written: dict[NamedNode, bool] = {}
    changes = {}
    for item in (ontology(), shapes()):
        stale = force or not (is_current(store, item) or is_edited(store, item.graph))
        if stale:
            changes[item.graph] = item.with_marker()
        written[item.graph] = stale
    if changes:
        before = {g: [Triple(q.subject, q.predicate, q.object) for q in store.quads(g)] for g in changes}
        store.replace_graphs(changes)
        held = _undo.setdefault(store, {})
        for graph, triples in before.items():  # the state before the command's first write counts
            held.setdefault(graph, triples)
    return written


#: Store -> the packaged graphs ``ensure_ontology`` rewrote for the command under way, as they were before.
_undo: "weakref.WeakKeyDictionary[Store, dict[NamedNode, list[Triple]]]" = weakref.WeakKeyDictionary()


def undo(store: Store) -> bool:
    """Put the graphs ``ensure_ontology`` rewrote in ``store`` back as they were (one atomic update): a
    command refused after it put the packaged ontology in leaves the store exactly as it was. True when
    anything was put back."""
    before = _undo.pop(store, None)
    if not before:
        return False
    store.replace_graphs(before)
    return True


def forget_undo(store: Store) -> None:
    """The command succeeded: what ``ensure_ontology`` wrote stays."""
    _undo.pop(store, None)


def ensure_commonsense(store: Store) -> bool:
    """Load commonsense.ttl into ``graphs.COMMONSENSE`` where missing or changed; True when (re)written.

    Kept apart from :func:`ensure_ontology`: the commonsense priors are data (about 10k triples), needed
    only by the resolver, and a store may hold priors of its own that the caller chose not to overwrite.
    """
    item = commonsense()
    stale = not is_current(store, item)
    if stale:
        store.replace_graph(item.graph, item.with_marker())
    return stale


__all__ = ["ensure_ontology", "undo", "forget_undo", "is_edited", "edited_marker", "ensure_commonsense",
           "commonsense", "is_current", "ontology", "shapes", "packaged",
           "resource_bytes", "PackagedGraph", "ONTOLOGY_FILE", "SHAPES_FILE", "COMMONSENSE_FILE"]
