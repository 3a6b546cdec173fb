"""The same KB on a SPARQL server: start one on loopback, load the 41-day KB through the remote backend, and
run the memory-query benchmark against it (``kb.backends.sparql_endpoint``), beside the embedded store.

    .venv/bin/python benchmarks/server.py [--only oxigraph|virtuoso] [--repeat 5]

Servers: ``oxigraph serve`` (the ``oxigraph`` binary in the venv; root URL, so the backend uses
``/query``, ``/update`` and ``/store``) and Virtuoso 7 (Debian's ``virtuoso-opensource``: a fresh database
in a temp dir, its ``/sparql`` endpoint, the ``SPARQL`` user granted ``SPARQL_UPDATE`` through ``isql``).
A server whose binary is missing is reported as not run. The data is what ``tidykb export`` /
``tidykb --store URL load`` moves: every named graph of the embedded store, as N-Quads, through
``Store.load_quads`` (one atomic write). Each operation of the ``Store`` interface is then tried once
against each server, and whatever fails is reported with the server's message.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

VIRTUOSO_INI = """[Database]
DatabaseFile = {d}/virtuoso.db
ErrorLogFile = {d}/virtuoso.log
LockFile = {d}/virtuoso.lck
TransactionFile = {d}/virtuoso.trx
xa_persistent_file = {d}/virtuoso.pxa
ErrorLogLevel = 7
FileExtend = 200
MaxCheckpointRemap = 2000
Striping = 0
TempStorage = TempDatabase
[TempDatabase]
DatabaseFile = {d}/virtuoso-temp.db
TransactionFile = {d}/virtuoso-temp.trx
MaxCheckpointRemap = 2000
Striping = 0
[Parameters]
ServerPort = {sql}
DisableUnixSocket = 1
CheckpointInterval = 60
CaseMode = 2
DirsAllowed = ., {d}
NumberOfBuffers = 170000
MaxDirtyBuffers = 130000
MaxQueryMem = 1G
ThreadsPerQuery = 2
[HTTPServer]
ServerPort = {http}
ServerRoot = /var/lib/virtuoso-opensource-7/vsp
ServerThreads = 10
MaxClientConnections = 10
EnabledDavVSP = 0
[SPARQL]
ResultSetMaxRows = 1000000
MaxQueryCostEstimationTime = 0
MaxQueryExecutionTime = 300
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url: str, seconds: float, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited with code {proc.returncode}")
        try:
            urllib.request.urlopen(url, timeout=2).read()
            return
        except OSError as err:
            if getattr(err, "code", None):  # an HTTP error: the server answers
                return
            time.sleep(0.3)
    raise RuntimeError(f"no answer from {url} after {seconds:.0f} s")


def oxigraph_binary() -> str | None:
    local = Path(sys.executable).parent / "oxigraph"
    return str(local) if local.exists() else shutil.which("oxigraph")


def start_oxigraph(workdir: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    proc = subprocess.Popen([oxigraph_binary(), "serve", "--location", str(workdir / "oxigraph"),
                             "--bind", f"127.0.0.1:{port}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    wait_http(url + "/query?query=ASK%7B%7D", 30, proc)
    return proc, url


def start_virtuoso(workdir: Path) -> tuple[subprocess.Popen, str]:
    d = workdir / "virtuoso"
    d.mkdir(parents=True)
    sql, http = free_port(), free_port()
    (d / "virtuoso.ini").write_text(VIRTUOSO_INI.format(d=d, sql=sql, http=http))
    proc = subprocess.Popen(["virtuoso-t", "+foreground", "+configfile", str(d / "virtuoso.ini")], cwd=d,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{http}/sparql"
    wait_http(url + "?query=ASK%7B%7D", 120, proc)
    # A fresh database's dba password is "dba". Updates on /sparql run as the user SPARQL.
    grant = subprocess.run(["isql-vt", str(sql), "dba", "dba", 'exec=GRANT SPARQL_UPDATE TO "SPARQL";'],
                           capture_output=True, text=True, timeout=60)
    if grant.returncode != 0 or "Error" in grant.stdout + grant.stderr:
        raise RuntimeError(f"isql-vt could not grant SPARQL_UPDATE: {(grant.stdout + grant.stderr).strip()[:200]}")
    return proc, url


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _same(a, b) -> bool:
    """Rows equal as Python values (a server may write 2.5e0 where Oxigraph writes 2.5)."""
    from kb.store import to_python

    if len(a) != len(b):
        return False
    for ra, rb in zip(a, b):
        for k in set(ra) | set(rb):
            va, vb = to_python(ra.get(k)), to_python(rb.get(k))
            if isinstance(va, float) and isinstance(vb, float):
                if abs(va - vb) > 1e-9 * max(1.0, abs(va)):
                    return False
            elif isinstance(va, str) and isinstance(vb, str) and va.endswith("Z") and vb[:19] == va[:19]:
                continue  # the same xsd:dateTime, written with or without milliseconds / as +00:00
            elif va != vb:
                return False
    return True


def store_operations(remote, embedded) -> dict[str, str]:
    """Each operation of the Store interface once on ``remote``: "ok" or the error it raised."""
    from pyoxigraph import BlankNode, Literal, NamedNode, RdfFormat, Triple

    g = NamedNode("https://w3id.org/tidykb/graph/file/server-check")
    b = BlankNode()
    triples = [Triple(NamedNode("https://w3id.org/tidykb/id/x"), NamedNode("https://w3id.org/tidykb/ontology#p"),
                      Literal("1")),
               Triple(NamedNode("https://w3id.org/tidykb/id/x"), NamedNode("https://w3id.org/tidykb/ontology#q"), b),
               Triple(b, NamedNode("https://w3id.org/tidykb/ontology#p"), Literal("2"))]
    checks = {
        "replace_graph (with a blank node)": lambda: remote.replace_graph(g, triples) == 3 and remote.count(g) == 3,
        "add_to_graph": lambda: remote.add_to_graph(g, triples[:1]) and remote.count(g) == 3,
        "quads": lambda: len(list(remote.quads(g))) == 3,
        "dump (TriG)": lambda: b"server-check" in remote.dump(RdfFormat.TRIG),
        "load (Turtle)": lambda: remote.load(b"<urn:a> <urn:b> <urn:c> .", RdfFormat.TURTLE, graph=g,
                                             replace=True) is not None and remote.count(g) == 1,
        "ASK": lambda: remote.query("ASK { GRAPH ?g { <urn:a> ?p ?o } }") is True,
        "CONSTRUCT": lambda: len(remote.query(f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH {g} {{ ?s ?p ?o }} }}")) == 1,
        "drop_graph": lambda: remote.drop_graph(g) is None and g not in remote.graphs(),
        "graphs (no staging graph left)": lambda: not any("staging" in x.value for x in remote.graphs()),
    }
    out = {}
    for name, fn in checks.items():
        try:
            out[name] = "ok" if fn() else "wrong result"
        except Exception as err:  # noqa: BLE001 - reported, one line each
            out[name] = f"{type(err).__name__}: {str(err).splitlines()[0][:300]}"
    return out


def bench_server(url: str, quads: list, embedded_store, case_list, repeat_n: int, slow_s: float = 20.0) -> dict:
    from kb import queries
    from kb.store import open_store

    from benchmarks.memory_queries import time_cases

    remote = open_store(url)
    remote.timeout = 300.0
    t0 = time.perf_counter()
    remote.load_quads(quads)
    load_s = time.perf_counter() - t0
    triples = remote.count()
    out = {"url": url, "load_s": load_s, "triples": triples, "queries": []}
    for case in case_list:
        try:
            r = time_cases(remote, [case], repeat_n, slow_s=slow_s)[0]
            label, name, params = case
            r["same_rows_as_embedded"] = _same(queries.select(remote, name, **params).rows,
                                               queries.select(embedded_store, name, **params).rows)
        except Exception as err:  # noqa: BLE001 - a query this server cannot run is a result
            r = {"label": case[0], "query": case[1], "error": f"{type(err).__name__}: {str(err).splitlines()[0][:300]}"}
        out["queries"].append(r)
    out["operations"] = store_operations(remote, embedded_store)
    return out


def run(store41: Path | None = None, data: Path | None = None, repeat_n: int = 5, embedded: list | None = None,
        only: list[str] | None = None) -> dict:
    """Both servers (or ``only``) against the 41-day KB at ``store41`` (built here when None)."""
    from benchmarks.memory_queries import cases, open_41, time_cases

    tmp = tempfile.TemporaryDirectory(prefix="tidykb-server-")
    work = Path(tmp.name)
    try:
        store = open_41(store41, work, data)
        case_list = cases(store)
        if embedded is None:
            embedded = time_cases(store, case_list, repeat_n)
        quads = list(store.quads())
        result = {"embedded": embedded, "servers": {}}
        starters = {"oxigraph serve": (start_oxigraph, oxigraph_binary()),
                    "Virtuoso 7": (start_virtuoso, shutil.which("virtuoso-t") and shutil.which("isql-vt"))}
        for name, (start, binary) in starters.items():
            if only and not any(o in name.lower() for o in only):
                continue
            if not binary:
                result["servers"][name] = {"error": "binary not installed (scripts/setup.sh installs it)"}
                continue
            proc = None
            try:
                t0 = time.perf_counter()
                proc, url = start(work)
                started = time.perf_counter() - t0
                r = bench_server(url, quads, store, case_list, repeat_n)
                r["start_s"] = started
                result["servers"][name] = r
            except Exception as err:  # noqa: BLE001 - reported as the server's row
                result["servers"][name] = {"error": f"{type(err).__name__}: {str(err).splitlines()[0][:300]}"}
            finally:
                if proc is not None:
                    stop(proc)
        store.close()
        return result
    finally:
        tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", type=Path, default=None, help="an embedded store holding the 41-day KB")
    ap.add_argument("--only", nargs="+", choices=["oxigraph", "virtuoso"])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    result = run(args.store, repeat_n=args.repeat, only=args.only)
    json.dump(result, sys.stdout, indent=1, default=str)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
