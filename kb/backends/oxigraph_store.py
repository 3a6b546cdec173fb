"""Embedded Oxigraph: on disk (RocksDB) for real use, in memory for tests and notebooks.

Crash safety on disk. Every write is one RocksDB transaction except the bulk load of a new log's graph
(``write_ntriples``), which writes index files and adds them without one. Before a bulk load, the graphs
it will create are recorded in a journal (a hidden graph, written in its own transaction); the entry is
removed when the load has finished. Opening the store for writing finishes what a killed process left:
graphs still in the journal are dropped (they did not exist before the load), staging graphs (a write
whose publishing update never committed) are dropped, and the ``bulk-*.sst`` files of an interrupted
bulk load are deleted. The store is then as it was before the interrupted write, or after it.

Processes. A store on disk is opened for writing by one process at a time; read-only verbs
(``open_store(..., read_only=True)``) share it with each other but not with a writer (Oxigraph calls a
read-only open beside a writing process undefined behaviour). The sharing is an ``flock`` on the store's
``tidykb-lock`` file (shared for readers, exclusive for a writer), and each process leaves a
``tidykb-holder-PID`` file saying what it runs, so a refused open names the process in the way.
"""
from __future__ import annotations

import fcntl
import glob
import os
import sys
from collections.abc import Iterator

import pyoxigraph
from pyoxigraph import Literal, NamedNode, Quad, QueryBoolean, QuerySolutions, Triple

from kb import crashpoints, graphs
from kb.errors import StoreError, UsageError
from kb.store import QueryResult, SelectResult, Store
from kb.store import cut as _cut

_PENDING = NamedNode("https://w3id.org/tidykb/ontology#pendingBulkLoad")
LOCK_FILE = "tidykb-lock"
HOLDER_PREFIX = "tidykb-holder-"


class OxigraphStore(Store):
    def __init__(self, path: str | None, *, read_only: bool = False) -> None:
        self.location = "memory:" if path is None else os.path.abspath(path)
        self.backend = "memory" if path is None else "oxigraph"
        self.read_only = read_only and path is not None
        #: What opening the store cleaned up after an interrupted write (one line each).
        self.recovered: list[str] = []
        self._store = None
        self._lock_fd: int | None = None
        self._holder: str | None = None
        if path is None:
            self._store = pyoxigraph.Store()
            return
        if os.path.exists(path) and not os.path.isdir(path):
            raise StoreError(f"cannot open store at {self.location}: not a directory")
        if self.read_only and not os.path.exists(os.path.join(path, "CURRENT")):
            self.read_only = False  # nothing to share yet: create it as a writer would
        os.makedirs(path, exist_ok=True)
        self._lock(exclusive=not self.read_only)
        try:
            if self.read_only:
                self._store = self._open_native(read_only=True)
                if any(self._leftovers()):
                    self._recover_shared()
            else:
                self._store = self._open_native(read_only=False)
                self._recover()
            self._write_holder()
        except BaseException:
            self._unlock()
            raise

    # -- opening -----------------------------------------------------------------------------------------
    def _open_native(self, *, read_only: bool) -> pyoxigraph.Store:
        try:
            return pyoxigraph.Store.read_only(self.location) if read_only else pyoxigraph.Store(self.location)
        except OSError as err:
            text = str(err).splitlines()[0]
            if "lock" in text.lower():
                raise StoreError(f"cannot open store at {self.location}: it is locked by another process "
                                 "that is not a tidykb command (an oxigraph server?)") from None
            raise StoreError(f"cannot open store at {self.location}: {_cut(text)}") from None

    def _lock(self, *, exclusive: bool) -> None:
        fd = os.open(os.path.join(self.location, LOCK_FILE), os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, (fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH) | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            others = self._holders()
            if os.path.exists(os.path.join(self.location, f"{HOLDER_PREFIX}{os.getpid()}")) and not others:
                raise StoreError(f"cannot open store at {self.location}: this process has it open "
                                 "already") from None
            who = f"another tidykb process ({'; '.join(others)})" if others else "another tidykb process"
            raise StoreError(f"cannot open store at {self.location}: it is in use by {who}; wait for it "
                             "to finish, or serve the store to share it (README: 'Moving to a SPARQL "
                             "server')") from None
        self._lock_fd = fd

    def _unlock(self) -> None:
        if self._holder is not None:
            try:
                os.unlink(self._holder)
            except OSError:
                pass
            self._holder = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    def _holders(self) -> list[str]:
        """The other live tidykb processes on this store, as ``pid N: tidykb VERB ...``."""
        found = []
        for name in sorted(glob.glob(os.path.join(glob.escape(self.location), HOLDER_PREFIX + "*"))):
            try:
                pid = int(name.rsplit("-", 1)[1])
                os.kill(pid, 0)
                with open(name, encoding="utf-8", errors="replace") as fh:
                    what = fh.read(200).strip()
            except (ValueError, OSError):
                continue  # a holder file left by a killed process
            if pid != os.getpid():
                found.append(f"pid {pid}: {_cut(what, 120)}")
        return found

    def _write_holder(self) -> None:
        path = os.path.join(self.location, f"{HOLDER_PREFIX}{os.getpid()}")
        argv = [os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "python", *sys.argv[1:]]
        mode = "reading" if self.read_only else "writing"
        try:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(f"{' '.join(argv)} ({mode})\n")
            self._holder = path
        except OSError:
            pass  # only used to name this process in another's error message

    # -- recovery ----------------------------------------------------------------------------------------
    def _leftovers(self) -> tuple[list[NamedNode], list[NamedNode], list[str]]:
        """Graphs of unfinished bulk loads (from the journal), staging graphs, orphan bulk-load files."""
        store = self._live()
        pending = sorted({q.subject for q in store.quads_for_pattern(None, _PENDING, None, graphs.JOURNAL)
                          if isinstance(q.subject, NamedNode)}, key=lambda g: g.value)
        staging = sorted((g for g in store.named_graphs()
                          if isinstance(g, NamedNode) and g.value.startswith(graphs.STAGING_PREFIX)),
                         key=lambda g: g.value)
        orphans = glob.glob(os.path.join(glob.escape(self.location), "bulk-*.sst"))
        return pending, staging, orphans

    def _recover(self) -> None:
        """Undo what a killed writer left (see the module docstring), in one transaction."""
        pending, staging, orphans = self._leftovers()
        if pending or staging:
            self._live().update(" ;\n".join(f"DROP SILENT GRAPH {g}" for g in [*pending, *staging]))
            if pending:
                self.recovered.append("dropped the unfinished bulk load of " + ", ".join(
                    graphs.short_name(g) for g in pending))
            left = [g for g in staging if g != graphs.JOURNAL]
            if left:
                self.recovered.append(f"discarded {len(left)} staging graph(s) of an unpublished write")
        for name in orphans:
            try:
                os.unlink(name)
            except OSError:
                pass
        if orphans:
            self.recovered.append(f"deleted {len(orphans)} orphan bulk-load file(s)")

    def _recover_shared(self) -> None:
        """A reader found leftovers: recover them as a writer if no other reader is in, then read on."""
        fd = self._lock_fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # converts our shared lock
        except BlockingIOError:
            # Other readers: leave it to the next writer (graphs() hides staging graphs). A conversion is
            # not atomic (flock(2)): the shared lock may be gone, so take it again.
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                self._store = None
                raise StoreError(f"cannot open store at {self.location}: a writer took it while it was "
                                 "being opened; try again") from None
            return
        self._store = None
        self._store = self._open_native(read_only=False)
        self._recover()
        self._store = None
        self._store = self._open_native(read_only=True)
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)

    @property
    def native(self) -> pyoxigraph.Store:
        """The underlying pyoxigraph store, for bulk work that needs it."""
        return self._live()

    def _live(self) -> pyoxigraph.Store:
        if self._store is None:
            raise StoreError(f"store {self.location} is closed")
        return self._store

    def query(self, sparql: str) -> QueryResult:
        # Results are read inside the try: errors of a lazy evaluation (a SERVICE that cannot be reached,
        # a failing function) are raised while the solutions are iterated, not by query().
        try:
            result = self._live().query(sparql)
            if isinstance(result, QuerySolutions):
                return SelectResult.from_solutions(result)
            if isinstance(result, QueryBoolean):
                return bool(result)
            return list(result)
        except SyntaxError as err:
            raise UsageError(f"SPARQL syntax error: {_cut(str(err).splitlines()[0])}") from None
        except (OSError, RuntimeError, ValueError) as err:
            raise StoreError(f"query failed: {_cut(str(err).splitlines()[0])}") from None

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
        store = self._writable()
        crashpoints.boundary("before update")
        try:
            store.update(sparql)
        except SyntaxError as err:
            raise UsageError(f"SPARQL update syntax error: {_cut(str(err).splitlines()[0])}") from None
        except (OSError, RuntimeError, ValueError) as err:
            raise StoreError(f"update failed: {_cut(str(err).splitlines()[0])}") from None
        crashpoints.boundary("after update")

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
        store = self._writable()
        crashpoints.boundary("before staging")
        try:
            store.extend(Quad(t.subject, t.predicate, t.object, staging) for t in triples)
        except (OSError, RuntimeError) as err:
            raise StoreError(f"write failed: {_cut(str(err).splitlines()[0])}") from None
        # No boundary after staging: the next one (before the publishing update) sees the same state.

    def write_ntriples(self, texts: dict[NamedNode, bytes], *, replace: bool = True,
                       trusted: bool = False) -> dict[NamedNode, int]:
        """Graphs that do not exist yet are loaded straight into place, with no staging copy, as one TriG
        text (each graph's N-Triples wrapped in a ``<graph> { ... }`` block, so nothing is rewritten line
        by line): in memory by ``Store.load`` (one transaction); on disk by ``Store.bulk_load``, which
        writes index files and adds them to RocksDB without a per-triple transaction (several times faster
        than ``load`` on disk, and it releases the GIL); if it fails, the graphs it was loading (new ones)
        are dropped again, so the store is as before. They are journalled first, so a kill -9 during the
        load is undone when the store is next opened for writing (see the module docstring). Graphs
        that exist (a re-ingest) go through staging and one DROP/ADD update, as every other write. Text
        that is not ``trusted`` (generated by this program: N-Triples, nothing that could close the graph
        block) or that holds blank nodes (loaded as-is they could merge with the store's) takes the
        general path."""
        store = self._writable()
        targets = {self._target(g): data for g, data in texts.items()}
        if not trusted or any(b"_:" in data for data in targets.values()):
            return super().write_ntriples(texts, replace=replace, trusted=trusted)
        fresh = {g: d for g, d in targets.items() if not store.contains_named_graph(g)}
        counts = {g: d.count(b"\n") + (0 if not d or d.endswith(b"\n") else 1) for g, d in targets.items()}
        if fresh:
            trig = b"".join(b"<" + g.value.encode() + b"> {\n" + d + b"\n}\n" for g, d in fresh.items())
            journal = [Quad(g, _PENDING, Literal(str(os.getpid())), graphs.JOURNAL) for g in fresh]
            try:
                if self.backend == "oxigraph":
                    # The journal entry commits before the load starts, and goes when it has ended:
                    # a process killed in between leaves it for the next open to undo (_recover).
                    crashpoints.boundary("before journal")
                    store.extend(journal)
                    crashpoints.boundary("before bulk load")
                    store.bulk_load(trig, format=pyoxigraph.RdfFormat.TRIG, lenient=True)
                    crashpoints.boundary("after bulk load")
                    for q in journal:
                        store.remove(q)
                    crashpoints.boundary("after journal")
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
                self._live().update(f"DROP SILENT GRAPH {g} ; DELETE WHERE {{ GRAPH {graphs.JOURNAL} "
                                    f"{{ {g} {_PENDING} ?pid }} }}")
            except Exception:  # noqa: BLE001 - the original error matters more than cleanup
                pass

    def _writable(self) -> pyoxigraph.Store:
        if self.read_only:
            raise StoreError(f"store {self.location} is open read-only")
        return self._live()

    def close(self) -> None:
        store = getattr(self, "_store", None)
        if store is not None:
            if self.backend == "oxigraph" and not self.read_only:
                store.flush()
            # Dropping the last reference releases the RocksDB lock, so another process can open it.
            self._store = None
        self._unlock()

