"""Embedded Oxigraph: on disk (RocksDB) for real use, in memory for tests and notebooks."""
from __future__ import annotations

import os
from collections.abc import Iterator

import pyoxigraph
from pyoxigraph import NamedNode, Quad, QueryBoolean, QuerySolutions, Triple

from kb.errors import StoreError, UsageError
from kb.store import QueryResult, SelectResult, Store


class OxigraphStore(Store):
    def __init__(self, path: str | None) -> None:
        self.location = "memory:" if path is None else os.path.abspath(path)
        try:
            if path is None:
                self._store = pyoxigraph.Store()
            else:
                os.makedirs(path, exist_ok=True)
                self._store = pyoxigraph.Store(path)
        except OSError as err:
            raise StoreError(f"cannot open store at {self.location}: {str(err).splitlines()[0]}") from None

    @property
    def native(self) -> pyoxigraph.Store:
        """The underlying pyoxigraph store, for bulk work that needs it."""
        return self._store

    def query(self, sparql: str) -> QueryResult:
        try:
            result = self._store.query(sparql)
        except SyntaxError as err:
            raise UsageError(f"SPARQL syntax error: {str(err).splitlines()[0]}") from None
        if isinstance(result, QuerySolutions):
            return SelectResult.from_solutions(result)
        if isinstance(result, QueryBoolean):
            return bool(result)
        return list(result)

    def update(self, sparql: str) -> None:
        try:
            self._store.update(sparql)
        except SyntaxError as err:
            raise UsageError(f"SPARQL update syntax error: {str(err).splitlines()[0]}") from None

    def quads(self, graph: NamedNode | None = None) -> Iterator[Quad]:
        if graph is not None:
            yield from self._store.quads_for_pattern(None, None, None, graph)
            return
        for quad in self._store.quads_for_pattern(None, None, None, None):
            if isinstance(quad.graph_name, NamedNode) and not quad.graph_name.value.startswith(
                    "https://w3id.org/tidykb/graph/staging/"):
                yield quad

    def _stage(self, staging: NamedNode, triples: list[Triple]) -> None:
        # extend() is transactional: the staging graph is either complete or absent.
        self._store.extend(Quad(t.subject, t.predicate, t.object, staging) for t in triples)

    def close(self) -> None:
        if getattr(self, "_store", None) is not None:
            self._store.flush() if self.location != "memory:" else None
            del self._store
            self._store = None  # type: ignore[assignment]
