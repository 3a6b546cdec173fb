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

    def graphs(self) -> list[NamedNode]:
        # The store's index of graph names, not a scan of every quad (minutes on a 100x memory); a graph
        # left empty counts as absent, as in the SPARQL of the base class.
        store = self._live()
        return sorted((g for g in store.named_graphs() if isinstance(g, NamedNode)
                       and not g.value.startswith(graphs.STAGING_PREFIX)
                       and next(iter(store.quads_for_pattern(None, None, None, g)), None) is not None),
                      key=lambda g: g.value)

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

    def write_ntriples(self, texts: dict[NamedNode, bytes], *, replace: bool = True,
                       trusted: bool = False) -> dict[NamedNode, int]:
        """Graphs that do not exist yet are loaded straight into place, with no staging copy, as one TriG
        text (each graph's N-Triples wrapped in a ``<graph> { ... }`` block, so nothing is rewritten line
        by line): in memory by ``Store.load`` (one transaction); on disk by ``Store.bulk_load``, which
        writes index files and adds them to RocksDB without a per-triple transaction (several times faster
        than ``load`` on disk, and it releases the GIL); if it fails, the graphs it was loading (new ones)
        are dropped again, so the store is as before. A kill -9 during the load can leave a new graph
        partly written (there is no transaction to roll back); re-ingesting the log replaces it. Graphs
        that exist (a re-ingest) go through staging and one DROP/ADD update, as every other write. Text
        that is not ``trusted`` (generated by this program: N-Triples, nothing that could close the graph
        block) or that holds blank nodes (loaded as-is they could merge with the store's) takes the
        general path."""
        store = self._live()
        targets = {self._target(g): data for g, data in texts.items()}
        if not trusted or any(b"_:" in data for data in targets.values()):
            return super().write_ntriples(texts, replace=replace, trusted=trusted)
        fresh = {g: d for g, d in targets.items() if not store.contains_named_graph(g)}
        counts = {g: d.count(b"\n") + (0 if not d or d.endswith(b"\n") else 1) for g, d in targets.items()}
        if fresh:
            trig = b"".join(b"<" + g.value.encode() + b"> {\n" + d + b"\n}\n" for g, d in fresh.items())
            try:
                if self.backend == "oxigraph":
                    store.bulk_load(trig, format=pyoxigraph.RdfFormat.TRIG, lenient=True)
                else:
                    store.load(trig, format=pyoxigraph.RdfFormat.TRIG, lenient=True)
            except BaseException as err:
                self._drop_quietly(fresh)
                if isinstance(err, SyntaxError):
                    raise UsageError(f"bad N-Triples: {str(err).splitlines()[0]}") from None
                if isinstance(err, (OSError, RuntimeError)):
                    raise StoreError(f"write failed: {str(err).splitlines()[0]}") from None
                raise
        rest = {g: d for g, d in targets.items() if g not in fresh}
        if rest:
            try:
                super().write_ntriples(rest, replace=replace, trusted=trusted)
            except BaseException:
                self._drop_quietly(fresh)
                raise
        return counts

    def _drop_quietly(self, graphs_: dict[NamedNode, bytes]) -> None:
        for g in graphs_:
            try:
                self._live().update(f"DROP SILENT GRAPH {g}")
            except Exception:  # noqa: BLE001 - the original error matters more than cleanup
                pass

    def close(self) -> None:
        store = getattr(self, "_store", None)
        if store is not None:
            if self.backend == "oxigraph":
                store.flush()
            # Dropping the last reference releases the RocksDB lock, so another process can open it.
            self._store = None

