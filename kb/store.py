"""The one ``Store`` interface, and ``open_store`` which picks a backend from a location string.

Locations:
  * a filesystem path     -> embedded Oxigraph on disk (the default)
  * ``memory:``           -> in-memory Oxigraph (tests, notebooks)
  * ``http(s)://...``     -> a remote SPARQL 1.1 endpoint (query, update, graph store protocol)

Every write goes through :meth:`Store.replace_graph`, :meth:`Store.add_to_graph`,
:meth:`Store.load_quads` or (bulk N-Triples, see the embedded backend's fast path) :meth:`Store.write_ntriples`. They stage the new triples in private graphs and publish them with a single
SPARQL update (``DROP`` / ``ADD``), which every backend executes as one transaction: a write that fails
leaves the store exactly as it was. Staging graphs are hidden from ``graphs``, ``count``, ``quads`` and
``dump``; a concurrent reader running its own ``GRAPH ?g`` query may glimpse one while a write is under way.
A process killed between staging and publishing leaves its staging graphs behind: the embedded store on
disk drops them when it is next opened for writing (see :mod:`kb.backends.oxigraph_store`, which also
undoes an interrupted bulk load). A remote endpoint may have other writers, so there each write records its
staging graphs in a journal graph (and removes them in the publishing update), and a session's first
write drops those older than a day (``Store.discard_stale_staging``).
"""
from __future__ import annotations

import os
import re
import time
import uuid
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

from pyoxigraph import (BlankNode, DefaultGraph, Literal, NamedNode, Quad, QuerySolutions, RdfFormat,
                        Triple, parse, serialize)

from kb import graphs
from kb.errors import InputError, StoreError, UsageError

Term = Union[NamedNode, BlankNode, Literal, Triple]

# A journal entry: a staging graph and when its write began (remote endpoints; see Store.journals_staging).
_PENDING = NamedNode("https://w3id.org/tidykb/ontology#pendingWrite")

DEFAULT_LOCATION = os.path.join(
    os.environ.get("XDG_DATA_HOME", os.path.join(os.path.expanduser("~"), ".local", "share")), "tidykb", "store")


@dataclass
class SelectResult:
    """Rows of a SELECT query; a missing (unbound) value is ``None``."""

    variables: list[str]
    rows: list[dict[str, Term | None]] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[dict[str, Term | None]]:
        return iter(self.rows)

    def column(self, name: str) -> list[Term | None]:
        return [row.get(name) for row in self.rows]

    def python_rows(self) -> list[dict[str, object]]:
        """Rows with literals turned into Python values (``to_python``) and IRIs into strings."""
        return [{k: to_python(v) for k, v in row.items()} for row in self.rows]

    @classmethod
    def from_solutions(cls, solutions: QuerySolutions) -> "SelectResult":
        variables = [v.value for v in solutions.variables]
        rows = [{name: solution[name] for name in variables} for solution in solutions]
        return cls(variables, rows)


QueryResult = Union[SelectResult, bool, list[Triple]]

_XSD = "http://www.w3.org/2001/XMLSchema#"
_INTEGER_TYPES = {_XSD + t for t in ("integer", "int", "long", "short", "byte", "nonNegativeInteger",
                                     "positiveInteger", "nonPositiveInteger", "negativeInteger",
                                     "unsignedInt", "unsignedLong", "unsignedShort", "unsignedByte")}
_FLOAT_TYPES = {_XSD + t for t in ("double", "float", "decimal")}


def to_python(term: Term | None) -> object:
    """A term as a plain Python value: numbers and booleans as such, IRIs and other literals as str."""
    if term is None:
        return None
    if isinstance(term, Literal):
        dt = term.datatype.value
        try:
            if dt in _INTEGER_TYPES:
                return int(term.value)
            if dt in _FLOAT_TYPES:
                return float(term.value)
            if dt == _XSD + "boolean":
                return term.value in ("true", "1")
        except ValueError:
            return term.value
        return term.value
    if isinstance(term, (NamedNode, BlankNode)):
        return term.value
    return str(term)


def parse_rdf(data: bytes, fmt: RdfFormat, *, source: str = "<input>",
              graph: NamedNode | None = None, base_iri: str | None = None,
              default_graph: NamedNode | None = None) -> list[Quad]:
    """Parse RDF fully in memory, so a syntax error is found before anything is written.

    ``graph`` puts every triple in that graph (quads of a dataset format included). ``default_graph``
    only retargets the triples that the data leaves in the default graph, so a TriG or N-Quads file keeps
    its own graphs. Blank nodes get fresh identifiers, so two loads never merge their blank nodes.
    """
    check_limits(data, fmt, source=source)
    try:
        quads = list(parse(data, format=fmt, base_iri=base_iri or _file_iri(source), rename_blank_nodes=True))
    except SyntaxError as err:
        raise InputError(_syntax_message(err), source=source, line=err.lineno, column=err.offset) from None
    except ValueError as err:  # e.g. an invalid IRI that the parser reports as a value error
        raise InputError(cut(str(err).splitlines()[0]), source=source) from None
    except MemoryError:
        raise InputError("too large for the parser (a literal or a JSON-LD document over its 16 MiB buffer); "
                         "split the input", source=source) from None
    for q in quads:
        if isinstance(q.subject, Triple) or isinstance(q.object, Triple):
            raise InputError("holds an RDF 1.2 triple term (<<( s p o )>>), which tidykb does not store "
                             f"(in a triple about {cut(str(q.subject), 120)})", source=source)
        if isinstance(q.object, Literal) and len(q.object.value) > MAX_LITERAL:
            raise InputError(f"a literal of {len(q.object.value):,} characters (more than "
                             f"{MAX_LITERAL:,}) on {cut(str(q.subject), 120)}", source=source)
    if graph is not None:
        quads = [Quad(q.subject, q.predicate, q.object, graph) for q in quads]
    elif default_graph is not None:
        quads = [q if isinstance(q.graph_name, NamedNode) else Quad(q.subject, q.predicate, q.object, default_graph)
                 for q in quads]
    return quads


#: Input limits: a literal longer than this (16 MiB) is refused, as is JSON-LD or RDF/XML nested deeper
#: than MAX_NESTING (pyoxigraph's JSON-LD parser overflows its stack near 4,000 levels; its RDF/XML
#: parser is quadratic in the depth: 154 s at 100,000 levels).
MAX_LITERAL = 16 * 1024 * 1024
MAX_NESTING = 1000
_JSON_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')  # unrolled: linear, ~50x faster than (a|b)*
_XML_TAG = re.compile(rb"<(/?)([^>]*?)(/?)>")
_XML_SKIP = re.compile(rb"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>|<![^>]*>", re.S)


def check_limits(data: bytes, fmt: RdfFormat, *, source: str = "<input>") -> None:
    """Refuse input nested deeper than :data:`MAX_NESTING` before a parser sees it (linear time)."""
    import numpy as np  # only for the two nested formats

    if fmt == RdfFormat.JSON_LD:
        longest = max((m.end() - m.start() for m in _JSON_STRING.finditer(data)), default=0)
        if longest > MAX_LITERAL:
            raise InputError(f"a JSON string of {longest:,} bytes (more than {MAX_LITERAL:,}: 16 MiB)", source=source)
        marks = np.frombuffer(_JSON_STRING.sub(b'""', data), dtype=np.uint8)
        step = (np.isin(marks, (ord("["), ord("{"))).astype(np.int32)
                - np.isin(marks, (ord("]"), ord("}"))).astype(np.int32))
    elif fmt == RdfFormat.RDF_XML:
        tags = _XML_TAG.findall(_XML_SKIP.sub(b"", data))
        step = np.array([-1 if close else (0 if empty or name.endswith(b"/") else 1)
                         for close, name, empty in tags], dtype=np.int32)
    else:
        return
    depth = int(np.cumsum(step).max()) if len(step) else 0
    if depth > MAX_NESTING:
        raise InputError(f"nested {depth:,} levels deep (at most {MAX_NESTING:,} are read)", source=source)


def cut(text: str, limit: int = 300) -> str:
    """A message part of a sane length: parsers and inputs can be tens of kilobytes long."""
    return text if len(text) <= limit else text[:limit] + f"... ({len(text) - limit:,} more characters)"


def _file_iri(source: str) -> str | None:
    if source.startswith("<"):
        return None
    return Path(source).resolve().as_uri()


def _syntax_message(err: SyntaxError) -> str:
    msg = str(err.msg if err.msg else err)
    # pyoxigraph prefixes "Parser error at line L column C: " (or "between line ... and line ...: ");
    # the location is reported separately, as FILE:LINE:COL.
    if msg.startswith("Parser error ") and ": " in msg:
        msg = msg.split(": ", 1)[1]
    return cut(msg.splitlines()[0]) if msg else "syntax error"


# Our own table rather than RdfFormat.from_extension, which also takes .txt for N-Triples.
_FORMAT_NAMES = {
    "ttl": RdfFormat.TURTLE, "turtle": RdfFormat.TURTLE,
    "trig": RdfFormat.TRIG,
    "nt": RdfFormat.N_TRIPLES, "ntriples": RdfFormat.N_TRIPLES, "n-triples": RdfFormat.N_TRIPLES,
    "nq": RdfFormat.N_QUADS, "nquads": RdfFormat.N_QUADS, "n-quads": RdfFormat.N_QUADS,
    "jsonld": RdfFormat.JSON_LD, "json-ld": RdfFormat.JSON_LD, "json": RdfFormat.JSON_LD,
    "rdf": RdfFormat.RDF_XML, "rdfxml": RdfFormat.RDF_XML, "rdf/xml": RdfFormat.RDF_XML, "xml": RdfFormat.RDF_XML,
    "owl": RdfFormat.RDF_XML,  # OWL files in the wild are RDF/XML unless they say otherwise
    "n3": RdfFormat.N3,
}


def format_from_path(path: str, explicit: str | None = None) -> RdfFormat:
    """The RDF format named by ``explicit`` (a name, an extension or a media type) or by the file's extension."""
    if path.endswith((".gz", ".bz2", ".xz", ".zst")) and not explicit:
        raise UsageError(f"{path}: compressed files are not supported; decompress first")
    token = (explicit or Path(path).suffix.lstrip(".")).strip().lower()
    fmt = _FORMAT_NAMES.get(token) or (RdfFormat.from_media_type(token) if "/" in token else None)
    if fmt is None:
        what = f"format {explicit!r}" if explicit else f"the extension {Path(path).suffix!r}" \
            if Path(path).suffix else "a file without an extension"
        raise UsageError(f"{path}: cannot tell the RDF format from {what}; use --format "
                         "(ttl, trig, nt, nq, jsonld, rdf)")
    return fmt


class Store(ABC):
    """A quad store with SPARQL 1.1. Subclasses implement the four primitives marked abstract.

    Only named graphs hold data: triples always belong to a graph (see :mod:`kb.graphs`).
    """

    location: str
    #: A short name for the kind of backend: ``oxigraph`` (on disk), ``memory`` or ``sparql-endpoint``.
    backend: str = "unknown"

    # -- primitives --------------------------------------------------------------------------------------
    @abstractmethod
    def query(self, sparql: str) -> QueryResult:
        """Run a SPARQL query: ``SelectResult`` for SELECT, ``bool`` for ASK, triples for CONSTRUCT."""

    @abstractmethod
    def update(self, sparql: str) -> None:
        """Run a SPARQL update as one transaction."""

    @abstractmethod
    def quads(self, graph: NamedNode | None = None) -> Iterator[Quad]:
        """All quads of one named graph, or of every named graph."""

    @abstractmethod
    def _stage(self, staging: NamedNode, triples: list[Triple]) -> None:
        """Write triples into a fresh staging graph (invisible to users until published)."""

    def _stage_many(self, staged: dict[NamedNode, list[Triple]]) -> None:
        """Write several staging graphs. A backend overrides this when one request must carry them all,
        e.g. so that a blank node shared by two graphs stays one node on a remote endpoint."""
        for staging, triples in staged.items():
            self._stage(staging, triples)

    def close(self) -> None:  # noqa: B027 - optional for backends holding no resources
        """Release the store (a lock on disk, a connection)."""

    # -- derived operations ------------------------------------------------------------------------------
    def graphs(self) -> list[NamedNode]:
        result = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } } ORDER BY ?g")
        assert isinstance(result, SelectResult)
        return [g for g in result.column("g")
                if isinstance(g, NamedNode) and not g.value.startswith(graphs.STAGING_PREFIX)]

    def count(self, graph: NamedNode | None = None) -> int:
        """Triples in ``graph``, or in every named graph together (staging graphs excluded)."""
        if graph is not None:
            pattern = f"GRAPH {graph} {{ ?s ?p ?o }}"
        else:
            pattern = (f'GRAPH ?g {{ ?s ?p ?o }} FILTER(!STRSTARTS(STR(?g), "{graphs.STAGING_PREFIX}"))')
        result = self.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ {pattern} }}")
        assert isinstance(result, SelectResult)
        return int(to_python(result.rows[0]["n"]))  # type: ignore[arg-type]

    def replace_graph(self, graph: NamedNode, triples: Iterable[Triple | Quad]) -> int:
        """Atomically make ``graph`` hold exactly ``triples`` (none: the graph is emptied).

        Returns the number of triples given (duplicates included)."""
        return self._publish_many({self._target(graph): _triples(triples)}, replace=True)[graph]

    def replace_graphs(self, changes: dict[NamedNode, Iterable[Triple | Quad]]) -> dict[NamedNode, int]:
        """Atomically make each graph of ``changes`` hold exactly its triples: all graphs change or none."""
        if not changes:
            return {}
        return self._publish_many({self._target(g): _triples(t) for g, t in changes.items()}, replace=True)

    def add_to_graph(self, graph: NamedNode, triples: Iterable[Triple | Quad]) -> int:
        """Atomically add ``triples`` to ``graph``. Returns the number of triples given."""
        return self._publish_many({self._target(graph): _triples(triples)}, replace=False)[graph]

    def drop_graph(self, graph: NamedNode) -> None:
        """Remove ``graph`` and all its triples; a graph that does not exist is not an error."""
        self.update(f"DROP SILENT GRAPH {self._target(graph)}")

    def load_quads(self, quads: Iterable[Quad], *, replace: bool = False) -> dict[NamedNode, int]:
        """Write parsed quads, grouped by graph, all graphs in one atomic update: all land or none.

        ``replace`` makes each graph named in ``quads`` hold exactly its quads; other graphs are untouched.
        """
        by_graph: dict[NamedNode, list[Triple]] = {}
        for q in quads:
            if not isinstance(q.graph_name, NamedNode):
                raise UsageError("data for the default graph needs a target graph (--graph)")
            by_graph.setdefault(self._target(q.graph_name), []).append(q.triple)
        if not by_graph:
            return {}
        return self._publish_many(by_graph, replace)

    def load(self, data: bytes, fmt: RdfFormat, *, graph: NamedNode | None = None, replace: bool = False,
             source: str = "<input>", default_graph: NamedNode | None = None) -> dict[NamedNode, int]:
        """Parse and write RDF (see :func:`parse_rdf` for ``graph`` and ``default_graph``).

        A syntax error raises :class:`InputError` and writes nothing."""
        quads = parse_rdf(data, fmt, source=source, graph=graph, default_graph=default_graph)
        return self.load_quads(quads, replace=replace)

    def write_ntriples(self, texts: dict[NamedNode, bytes], *, replace: bool = True,
                       trusted: bool = False) -> dict[NamedNode, int]:
        """Write N-Triples text into graphs: each graph is written whole or not at all, and if any graph
        fails none is left written. ``replace`` makes each graph hold exactly its text.

        The bulk path of ingest: a backend may load the text without building Python objects per triple.
        ``trusted`` says the text was generated by this program (IRIs already valid), so a backend may
        skip re-validating them. Returns the number of triples per graph.
        """
        by_graph: dict[NamedNode, list[Triple]] = {}
        for graph, data in texts.items():
            target = self._target(graph)
            by_graph[target] = [q.triple for q in parse_rdf(data, RdfFormat.N_TRIPLES, source=f"<{target.value}>")]
        if not by_graph:
            return {}
        return self._publish_many(by_graph, replace)

    def dump(self, fmt: RdfFormat, graph: NamedNode | None = None) -> bytes:
        """Serialize one graph (any format) or every named graph (a dataset format).

        A dataset format (TriG, N-Quads) keeps graph names, also for a single graph, so that re-importing
        the file puts the triples back where they were."""
        if graph is None and not fmt.supports_datasets:
            raise UsageError(f"{fmt.name} holds a single graph; name one with --graph or use TriG/N-Quads")
        items: Iterable[Triple | Quad]
        if graph is None:
            items = self.quads()
        elif fmt.supports_datasets and fmt != RdfFormat.JSON_LD:
            items = self.quads(graph)
        else:
            items = (q.triple for q in self.quads(graph))
        try:
            return serialize(items, format=fmt, prefixes=PREFIXES if fmt in _PREFIX_FORMATS else None) or b""
        except (OSError, ValueError) as err:  # e.g. JSON-LD and RDF/XML cannot hold RDF 1.2 triple terms
            raise UsageError(f"cannot write {fmt.name}: {cut(str(err).splitlines()[0] if str(err) else '')}; "
                             "use N-Quads or TriG") from None

    # -- staging -----------------------------------------------------------------------------------------
    @staticmethod
    def _target(graph: NamedNode) -> NamedNode:
        if not isinstance(graph, NamedNode):
            raise UsageError(f"a graph must be named by an IRI, not {graph!r}")
        if graph.value.startswith(graphs.STAGING_PREFIX):
            raise UsageError(f"{graph.value} is a staging graph, reserved for atomic writes")
        return graph

    #: Whether writes record their staging graphs in the journal graph (``discard_stale_staging``). The
    #: embedded store does not need to: it drops every staging graph when opened for writing, which it
    #: can because one process at a time writes it.
    journals_staging = False
    #: A staging graph older than this is a killed writer's, not a live one's (a write of a whole 100x
    #: memory takes minutes).
    STALE_STAGING_S = 24 * 3600

    def _publish_many(self, by_graph: dict[NamedNode, list[Triple]], replace: bool) -> dict[NamedNode, int]:
        """Stage every graph, then publish all of them in one SPARQL update (one transaction)."""
        staged = {graph: NamedNode(graphs.STAGING_PREFIX + uuid.uuid4().hex) for graph in by_graph}
        journal = " ".join(f'{s} {_PENDING} "{time.time_ns()}" .' for s in staged.values())
        try:
            if self.journals_staging:
                if not getattr(self, "_swept", False):  # once per session, before its first write
                    self._swept = True
                    self.discard_stale_staging()
                self.update(f"INSERT DATA {{ GRAPH {graphs.JOURNAL} {{ {journal} }} }}")
            self._stage_many({staged[graph]: triples for graph, triples in by_graph.items()})
            # DROP + ADD rather than MOVE: endpoints differ on MOVE SILENT from a graph that was never
            # created (no triples staged); dropping the target first empties it on every one of them.
            ops = []
            for g, s in staged.items():
                if replace:
                    ops.append(f"DROP SILENT GRAPH {g}")
                ops += [f"ADD SILENT GRAPH {s} TO GRAPH {g}", f"DROP SILENT GRAPH {s}"]
            if self.journals_staging:  # in the same transaction as the publish
                ops.append(f"DELETE DATA {{ GRAPH {graphs.JOURNAL} {{ {journal} }} }}")
            self.update(" ;\n".join(ops))
        except BaseException:
            for s in staged.values():
                self._discard(s)
            raise
        return {g: len(t) for g, t in by_graph.items()}

    def _discard(self, staging: NamedNode) -> None:
        try:
            drop = f"DROP SILENT GRAPH {staging}"
            if self.journals_staging:
                drop += f" ; DELETE WHERE {{ GRAPH {graphs.JOURNAL} {{ {staging} {_PENDING} ?t }} }}"
            self.update(drop)
        except Exception:  # noqa: BLE001 - the original error matters more than cleanup
            pass

    def discard_stale_staging(self, max_age_s: float | None = None) -> list[NamedNode]:
        """Drop the staging graphs that writers killed before publishing left behind (those in the journal
        for longer than ``max_age_s``, default :attr:`STALE_STAGING_S`), in one update; returns them.
        Reads one small graph: cheap enough for every session's first write, which calls it."""
        if not self.journals_staging:
            return []
        limit = time.time_ns() - int((self.STALE_STAGING_S if max_age_s is None else max_age_s) * 1e9)
        result = self.query(f"SELECT ?s ?t WHERE {{ GRAPH {graphs.JOURNAL} {{ ?s {_PENDING} ?t }} }}")
        assert isinstance(result, SelectResult)
        stale = []
        for row in result.rows:
            try:
                started = int(row["t"].value)  # type: ignore[union-attr]
            except (TypeError, ValueError, AttributeError):
                started = 0  # an entry that cannot be read is nobody's live write
            if isinstance(row["s"], NamedNode) and started < limit:
                stale.append(row["s"])
        if stale:
            self.update(" ;\n".join([f"DROP SILENT GRAPH {s}" for s in stale] + [
                f"DELETE WHERE {{ GRAPH {graphs.JOURNAL} {{ {s} {_PENDING} ?t }} }}" for s in stale]))
        return stale

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.location!r})"


def _triples(items: Iterable[Triple | Quad]) -> list[Triple]:
    return [t.triple if isinstance(t, Quad) else t for t in items]


PREFIXES = {
    "tidy": "https://w3id.org/tidykb/ontology#",
    "tidyid": "https://w3id.org/tidykb/id/",
    "rdf": "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
    "rdfs": "http://www.w3.org/2000/01/rdf-schema#",
    "owl": "http://www.w3.org/2002/07/owl#",
    "xsd": "http://www.w3.org/2001/XMLSchema#",
    "sosa": "http://www.w3.org/ns/sosa/",
    "prov": "http://www.w3.org/ns/prov#",
    "time": "http://www.w3.org/2006/time#",
    "sh": "http://www.w3.org/ns/shacl#",
}
_PREFIX_FORMATS = {RdfFormat.TURTLE, RdfFormat.TRIG, RdfFormat.RDF_XML}


def open_store(location: str | os.PathLike[str] | None = None, *, read_only: bool = False) -> Store:
    """Open the store at ``location`` (or ``$TIDYKB_STORE``, or the default path).

    ``read_only`` (a store on disk): share the store with other readers instead of taking it alone;
    writes then raise :class:`StoreError`. Other backends ignore it."""
    loc = str(location) if location is not None else os.environ.get("TIDYKB_STORE") or DEFAULT_LOCATION
    if loc.startswith(("http://", "https://")):
        from kb.backends.sparql_endpoint import SparqlEndpointStore

        return SparqlEndpointStore(loc)
    from kb.backends.oxigraph_store import OxigraphStore

    if loc == "memory:":
        return OxigraphStore(None)
    if loc.startswith("memory:") or (":" in loc.split("/")[0] and not os.path.isabs(loc) and len(loc) > 2
                                     and loc.split(":")[0].isalpha() and len(loc.split(":")[0]) > 1):
        raise UsageError(f"unknown store location {loc!r}: use a path, 'memory:' or an http(s):// endpoint")
    return OxigraphStore(loc, read_only=read_only)


__all__ = ["Store", "SelectResult", "QueryResult", "Term", "open_store", "parse_rdf", "format_from_path",
           "to_python", "DEFAULT_LOCATION", "PREFIXES", "DefaultGraph"]
