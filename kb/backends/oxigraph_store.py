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

    def write_ntriples(self, texts: dict[NamedNode, bytes], *, replace: bool = True,
                       trusted: bool = False) -> dict[NamedNode, int]:
        """Graphs that do not exist yet are loaded straight into place as one N-Quads text, with no staging
        copy: in memory by ``Store.load`` (one transaction); on disk by ``Store.bulk_load``, which writes
        index files and adds them to RocksDB without a per-triple transaction (several times faster than
        ``load`` on disk); if it fails, the graphs it was loading (new ones) are dropped again, so the store
        is as before. Graphs that exist (a re-ingest) go through staging and one DROP/ADD update, as every
        other write. Text that is not one ``... .`` statement per line (comments, blank nodes, which must
        not merge with the store's), or text not ``trusted`` (two statements on a line would defeat the
        line-wise conversion), takes the general path."""
        store = self._live()
        targets = {self._target(g): data for g, data in texts.items()}
        if not trusted or not all(_plain_lines(data) for data in targets.values()):
            return super().write_ntriples(texts, replace=replace, trusted=trusted)
        fresh = {g: d for g, d in targets.items() if not store.contains_named_graph(g)}
        counts = {g: d.count(b"\n") for g, d in targets.items()}
        if fresh:
            nquads = b"".join(d.replace(b" .\n", b" " + str(g).encode() + b" .\n") for g, d in fresh.items())
            try:
                if self.backend == "oxigraph":
                    store.bulk_load(nquads, format=pyoxigraph.RdfFormat.N_QUADS, lenient=trusted)
                else:
                    store.load(nquads, format=pyoxigraph.RdfFormat.N_QUADS, lenient=trusted)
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


def _plain_lines(data: bytes) -> bool:
    """One ``S P O .`` statement per line (what ingest writes): then appending the graph name to each line
    turns N-Triples into N-Quads. Blank nodes are excluded (loaded as-is they could merge with the store's)."""
    return (not data or data.endswith(b"\n")) and data.count(b"\n") == data.count(b" .\n") \
        and b"\n\n" not in data and b"_:" not in data and not data.startswith(b"#") and b"\n#" not in data
