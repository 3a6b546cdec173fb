"""The one ``Store`` interface, and ``open_store`` which picks a backend from a location string.

Locations:
  * a filesystem path     -> embedded Oxigraph on disk (the default)
  * ``memory:``           -> in-memory Oxigraph (tests, notebooks)
  * ``http(s)://...``     -> a remote SPARQL 1.1 endpoint (query, update, graph store protocol)

Every write goes through :meth:`Store.replace_graph` or :meth:`Store.add_to_graph`. Both stage the new
triples in a private graph and publish them with a single SPARQL update (``MOVE`` / ``ADD``), which every
backend executes as one transaction: a write that fails leaves the store exactly as it was.
"""
from __future__ import annotations

import os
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
              graph: NamedNode | None = None, base_iri: str | None = None) -> list[Quad]:
    """Parse RDF fully in memory, so a syntax error is found before anything is written.

    Triples land in ``graph``; quads keep their own graph unless ``graph`` is given.
    """
    try:
        quads = list(parse(data, format=fmt, base_iri=base_iri or _file_iri(source)))
    except SyntaxError as err:
        raise InputError(_syntax_message(err), source=source, line=err.lineno, column=err.offset) from None
    if graph is not None:
        quads = [Quad(q.subject, q.predicate, q.object, graph) for q in quads]
    return quads


def _file_iri(source: str) -> str | None:
    if source.startswith("<"):
        return None
    return Path(source).resolve().as_uri()


def _syntax_message(err: SyntaxError) -> str:
    msg = str(err.msg if err.msg else err)
    # pyoxigraph prefixes "Parser error at line L column C: "; the location is reported separately.
    if msg.startswith("Parser error at line") and ": " in msg:
        msg = msg.split(": ", 1)[1]
    return msg.splitlines()[0] if msg else "syntax error"


def format_from_path(path: str, explicit: str | None = None) -> RdfFormat:
    """The RDF format named by ``explicit`` (an extension or media type) or by the file's extension."""
    token = explicit or Path(path).suffix.lstrip(".")
    if path.endswith(".gz") and not explicit:
        raise UsageError(f"{path}: compressed files are not supported; decompress first")
    fmt = RdfFormat.from_extension(token) or RdfFormat.from_media_type(token)
    if fmt is None:
        aliases = {"turtle": "ttl", "ntriples": "nt", "nquads": "nq", "jsonld": "jsonld", "json-ld": "jsonld",
                   "rdfxml": "rdf", "xml": "rdf", "rdf/xml": "rdf"}
        fmt = RdfFormat.from_extension(aliases.get(token.lower(), token.lower()))
    if fmt is None:
        raise UsageError(f"{path}: cannot tell the RDF format from {token!r}; use --format "
                         "(ttl, trig, nt, nq, jsonld, rdf)")
    return fmt


class Store(ABC):
    """A quad store with SPARQL 1.1. Subclasses implement the four primitives marked abstract."""

    location: str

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

    def close(self) -> None:  # noqa: B027 - optional for backends holding no resources
        """Release the store (a lock on disk, a connection)."""

    # -- derived operations ------------------------------------------------------------------------------
    def graphs(self) -> list[NamedNode]:
        result = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } } ORDER BY ?g")
        assert isinstance(result, SelectResult)
        return [g for g in result.column("g")
                if isinstance(g, NamedNode) and not g.value.startswith(graphs.STAGING_PREFIX)]

    def count(self, graph: NamedNode | None = None) -> int:
        pattern = f"GRAPH {graph} {{ ?s ?p ?o }}" if graph is not None else "GRAPH ?g { ?s ?p ?o }"
        result = self.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ {pattern} }}")
        assert isinstance(result, SelectResult)
        return int(to_python(result.rows[0]["n"]))  # type: ignore[arg-type]

    def replace_graph(self, graph: NamedNode, triples: Iterable[Triple | Quad]) -> int:
        """Atomically make ``graph`` hold exactly ``triples``. Returns the number written."""
        return self._publish(graph, triples, "MOVE SILENT GRAPH {staging} TO GRAPH {graph}")

    def add_to_graph(self, graph: NamedNode, triples: Iterable[Triple | Quad]) -> int:
        """Atomically add ``triples`` to ``graph``."""
        return self._publish(graph, triples, "ADD SILENT GRAPH {staging} TO GRAPH {graph} ; "
                                             "DROP SILENT GRAPH {staging}")

    def drop_graph(self, graph: NamedNode) -> None:
        self.update(f"DROP SILENT GRAPH {graph}")

    def load_quads(self, quads: Iterable[Quad], *, replace: bool = False) -> dict[NamedNode, int]:
        """Write parsed quads, grouped by graph. Each graph is published atomically."""
        by_graph: dict[NamedNode, list[Triple]] = {}
        for q in quads:
            if not isinstance(q.graph_name, NamedNode):
                raise UsageError("data for the default graph needs a target graph (--graph)")
            by_graph.setdefault(q.graph_name, []).append(q.triple)
        if len(by_graph) > 1:
            # Several graphs must still land together: stage all, then publish in one update.
            return self._publish_many(by_graph, replace)
        for graph, triples in by_graph.items():
            (self.replace_graph if replace else self.add_to_graph)(graph, triples)
        return {g: len(t) for g, t in by_graph.items()}

    def load(self, data: bytes, fmt: RdfFormat, *, graph: NamedNode | None = None, replace: bool = False,
             source: str = "<input>") -> dict[NamedNode, int]:
        """Parse and write RDF. A syntax error raises :class:`InputError` and writes nothing."""
        return self.load_quads(parse_rdf(data, fmt, source=source, graph=graph), replace=replace)

    def dump(self, fmt: RdfFormat, graph: NamedNode | None = None) -> bytes:
        """Serialize one graph (any format) or every named graph (a dataset format)."""
        if graph is None and not fmt.supports_datasets:
            raise UsageError(f"{fmt.name} holds a single graph; name one with --graph or use TriG/N-Quads")
        if graph is not None:
            items: Iterable[Triple | Quad] = (q.triple for q in self.quads(graph))
        else:
            items = self.quads()
        return serialize(items, format=fmt, prefixes=PREFIXES if fmt in _PREFIX_FORMATS else None) or b""

    # -- staging -----------------------------------------------------------------------------------------
    def _publish(self, graph: NamedNode, triples: Iterable[Triple | Quad], template: str) -> int:
        items = [t.triple if isinstance(t, Quad) else t for t in triples]
        staging = NamedNode(graphs.STAGING_PREFIX + uuid.uuid4().hex)
        try:
            self._stage(staging, items)
            self.update(template.format(staging=staging, graph=graph))
        except BaseException:
            self._discard(staging)
            raise
        return len(items)

    def _publish_many(self, by_graph: dict[NamedNode, list[Triple]], replace: bool) -> dict[NamedNode, int]:
        staged: dict[NamedNode, NamedNode] = {}
        try:
            for graph, triples in by_graph.items():
                staged[graph] = NamedNode(graphs.STAGING_PREFIX + uuid.uuid4().hex)
                self._stage(staged[graph], triples)
            op = ("MOVE SILENT GRAPH {s} TO GRAPH {g}" if replace
                  else "ADD SILENT GRAPH {s} TO GRAPH {g} ; DROP SILENT GRAPH {s}")
            self.update(" ; ".join(op.format(s=s, g=g) for g, s in staged.items()))
        except BaseException:
            for s in staged.values():
                self._discard(s)
            raise
        return {g: len(t) for g, t in by_graph.items()}

    def _discard(self, staging: NamedNode) -> None:
        try:
            self.update(f"DROP SILENT GRAPH {staging}")
        except Exception:  # noqa: BLE001 - the original error matters more than cleanup
            pass

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.location!r})"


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


def open_store(location: str | os.PathLike[str] | None = None) -> Store:
    """Open the store at ``location`` (or ``$TIDYKB_STORE``, or the default path)."""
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
    return OxigraphStore(loc)


__all__ = ["Store", "SelectResult", "QueryResult", "Term", "open_store", "parse_rdf", "format_from_path",
           "to_python", "DEFAULT_LOCATION", "PREFIXES", "DefaultGraph"]
