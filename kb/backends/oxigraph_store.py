"""Embedded Oxigraph: on disk (RocksDB) for real use, in memory for tests and notebooks."""
from __future__ import annotations

import os
from collections.abc import Iterator

import pyoxigraph
from pyoxigraph import NamedNode, Quad, QueryBoolean, QuerySolutions, Triple

from kb import graphs
from kb.errors import StoreError, UsageError
from kb.store import QueryResult, SelectResult, Store


class OxigraphStore(Store):
    def __init__(self, path: str | None) -> None:
        self.location = "memory:" if path is None else os.path.abspath(path)
        self.backend = "memory" if path is None else "oxigraph"
        try:
            if path is None:
                self._store = pyoxigraph.Store()
            else:
                if os.path.exists(path) and not os.path.isdir(path):
                    raise StoreError(f"cannot open store at {self.location}: not a directory")
                os.makedirs(path, exist_ok=True)
                self._store = pyoxigraph.Store(path)
        except OSError as err:
            # The usual cause is another process holding the RocksDB lock.
            raise StoreError(f"cannot open store at {self.location}: {str(err).splitlines()[0]}") from None

    @property
    def native(self) -> pyoxigraph.Store:
        """The underlying pyoxigraph store, for bulk work that needs it."""
        return self._live()

    def _live(self) -> pyoxigraph.Store:
        if self._store is None:
            raise StoreError(f"store {self.location} is closed")
        return self._store

    def query(self, sparql: str) -> QueryResult:
        try:
            result = self._live().query(sparql)
        except SyntaxError as err:
            raise UsageError(f"SPARQL syntax error: {str(err).splitlines()[0]}") from None
        except (OSError, RuntimeError) as err:
            raise StoreError(f"query failed: {str(err).splitlines()[0]}") from None
        if isinstance(result, QuerySolutions):
            return SelectResult.from_solutions(result)
        if isinstance(result, QueryBoolean):
            return bool(result)
        return list(result)

    def update(self, sparql: str) -> None:
        # pyoxigraph runs the whole update (all its operations) in one transaction.
        try:
            self._live().update(sparql)
        except SyntaxError as err:
            raise UsageError(f"SPARQL update syntax error: {str(err).splitlines()[0]}") from None
        except (OSError, RuntimeError) as err:
            raise StoreError(f"update failed: {str(err).splitlines()[0]}") from None

    def quads(self, graph: NamedNode | None = None) -> Iterator[Quad]:
        store = self._live()
        if graph is not None:
            yield from store.quads_for_pattern(None, None, None, graph)
            return
        for quad in store.quads_for_pattern(None, None, None, None):
            if isinstance(quad.graph_name, NamedNode) and not quad.graph_name.value.startswith(
                    graphs.STAGING_PREFIX):
                yield quad

    def _stage(self, staging: NamedNode, triples: list[Triple]) -> None:
        # extend() is transactional: the staging graph is either complete or absent.
        try:
            self._live().extend(Quad(t.subject, t.predicate, t.object, staging) for t in triples)
        except (OSError, RuntimeError) as err:
            raise StoreError(f"write failed: {str(err).splitlines()[0]}") from None

    def close(self) -> None:
        store = getattr(self, "_store", None)
        if store is not None:
            if self.backend == "oxigraph":
                store.flush()
            # Dropping the last reference releases the RocksDB lock, so another process can open it.
            self._store = None
