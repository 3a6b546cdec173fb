"""The same KB on a SPARQL server: start one on loopback, load the 41-day KB through the remote backend, and
run the memory-query benchmark against it (``kb.backends.sparql_endpoint``), beside the embedded store.

    .venv/bin/python benchmarks/server.py [--only oxigraph|virtuoso] [--repeat 5]
    .venv/bin/python benchmarks/server.py --named [--baseline-queries OLD_QUERIES_DIR] [--repeat 3]

Servers: ``oxigraph serve`` (the ``oxigraph`` binary in the venv; root URL, so the backend uses
``/query``, ``/update`` and ``/store``) and Virtuoso 7 (Debian's ``virtuoso-opensource`` with its packaged
``virtuoso.ini``, only ports and files moved: a fresh database in a temp dir, its ``/sparql`` endpoint, the
``SPARQL`` user granted ``SPARQL_UPDATE`` through ``isql``).
A server whose binary is missing is reported as not run. The data is what ``tidykb export`` /
``tidykb --store URL load`` moves: every named graph of the embedded store, as N-Quads, through
``Store.load_quads`` (one atomic write). Each operation of the ``Store`` interface is then tried once
against each server, and whatever fails is reported with the server's message.

``--named`` runs every shipped query (``queries/*.rq``) instead, on the 41-day KB with its semantic map and
placement models, in the embedded store and on Virtuoso: whether the answers are the same, and the times;
``--baseline-queries`` also times an older text of each query on the embedded store in the same run.
"""
from __future__ import annotations

import argparse
import json
import os
import re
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

# Debian's packaged virtuoso.ini (package virtuoso-opensource-7): what a user who runs apt-get install gets.
# The service's copy in /etc is the same file rewritten by the package's postinst; the pristine one is kept in
# /usr/share. Only ports and file locations are moved (see packaged_virtuoso_ini): tests and benchmarks must
# meet the server's own limits (ResultSetMaxRows = 10000, MaxMemPoolSize, the SQL text limit of the SPARQL
# compiler), not settings tuned to hide them.
PACKAGED_VIRTUOSO_INI = (Path("/usr/share/virtuoso-opensource-7/virtuoso.ini"),
                         Path("/etc/virtuoso-opensource-7/virtuoso.ini"))
# (section, key) -> its new value: a file under the database dir {d}, or a port.
_MOVED = {("Database", "DatabaseFile"): "{d}/virtuoso.db", ("Database", "ErrorLogFile"): "{d}/virtuoso.log",
          ("Database", "LockFile"): "{d}/virtuoso.lck", ("Database", "TransactionFile"): "{d}/virtuoso.trx",
          ("Database", "xa_persistent_file"): "{d}/virtuoso.pxa",
          ("TempDatabase", "DatabaseFile"): "{d}/virtuoso-temp.db",
          ("TempDatabase", "TransactionFile"): "{d}/virtuoso-temp.trx",
          ("Parameters", "ServerPort"): "{sql}", ("HTTPServer", "ServerPort"): "{http}",
          ("URIQA", "DefaultHost"): "localhost:{http}"}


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


def packaged_virtuoso_ini(d: Path, sql: int, http: int, source: Path | None = None) -> str:
    """Debian's packaged virtuoso.ini with only its ports (SQL ``sql``, HTTP ``http``) and its database files
    (under ``d``) moved; every other line, comments included, is the package's."""
    if source is None:
        source = next((p for p in PACKAGED_VIRTUOSO_INI if p.exists()), None)
        if source is None:
            raise RuntimeError("no packaged virtuoso.ini (apt-get install virtuoso-opensource)")
    out, section, moved = [], "", set()
    for line in source.read_text().splitlines():
        head = re.match(r"\s*\[([^]]+)\]", line)
        if head:
            section = head.group(1).strip()
        key = re.match(r"\s*([A-Za-z_][\w]*)\s*=", line)
        target = _MOVED.get((section, key.group(1))) if key else None
        if target is not None:
            line = f"{key.group(1)} = {target.format(d=d, sql=sql, http=http)}"
            moved.add((section, key.group(1)))
        out.append(line)
    missing = set(_MOVED) - moved
    if missing:
        raise RuntimeError(f"{source} lacks {sorted(missing)}: not the packaged virtuoso.ini this expects")
    return "\n".join(out) + "\n"


def start_virtuoso(workdir: Path) -> tuple[subprocess.Popen, str]:
    """Virtuoso 7 with the packaged virtuoso.ini (ports and files moved) on free loopback ports, a fresh
    database under ``workdir``, the SPARQL user granted updates as the README says; its /sparql URL."""
    d = workdir / "virtuoso"
    d.mkdir(parents=True)
    sql, http = free_port(), free_port()
    (d / "virtuoso.ini").write_text(packaged_virtuoso_ini(d, sql, http))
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


# -- every named query -----------------------------------------------------------------------------------
# Parameters for the shipped queries that need some (the 41-day memory starts on 2026-01-05); every other
# SELECT and ASK runs with its defaults.
NAMED_PARAMS = {
    "class_relatives": {"cls": "tidy:WineGlass"}, "commonsense_for_class": {"cls": "tidy:Bottle"},
    "describe": {"subject": "tidyid:furniture/fridge"}, "detections_by_weekday": {"weekday": 6, "cls": "tidy:Cup"},
    "detections_between": {"cls": "tidy:Drinkware", "start": "2026-01-25T00:00:00Z", "end": "2026-01-26T00:00:00Z"},
    "detections_in_box": {"min_x": 0, "max_x": 3, "min_y": 0, "max_y": 3, "cls": "tidy:Remote"},
    "detections_by_hour": {"cls": "tidy:Cup", "from_hour": 7, "to_hour": 9},
    "graph_edited": {"graph": "https://w3id.org/tidykb/graph/ontology"}, "instances": {"cls": "tidy:Cup"},
    "last_seen": {"cls": "tidy:Bottle"}, "last_seen_object": {"object": "tidyid:object/bottle_1"},
    "placement_context_places": {"part": "tidy:Morning", "weekday": 3},
    "robot_pose_at_detections": {"cls": "tidy:Bottle"},
}


def named_cases() -> list[tuple[str, dict]]:
    from kb import queries

    return [(n, NAMED_PARAMS.get(n, {})) for n in queries.query_names() if not queries.load_query(n).is_update]


def _answer(result):
    """A query's answer as comparable Python values (rows sorted where the query orders none)."""
    from datetime import datetime

    from pyoxigraph import Literal

    from kb.store import to_python

    if isinstance(result, bool):
        return result

    def value(term):
        if isinstance(term, Literal) and term.datatype.value.endswith("#dateTime"):
            return datetime.fromisoformat(term.value.replace("Z", "+00:00"))  # 41.670Z is 41.67Z
        return to_python(term)
    return [{k: value(v) for k, v in row.items()} for row in result]


def time_named(stores: dict, repeat_n: int = 3, slow_s: float = 20.0, baseline: Path | None = None) -> list[dict]:
    """Every shipped query on each store of ``stores`` (name -> Store): median ms, rows, and whether each
    store's answer is that of the first. With ``baseline`` (a folder of .rq files, e.g. an older
    ``queries/``), the first store also runs that text of each query: "before" timings in the same run."""
    from kb import queries

    out = []
    for name, params in named_cases():
        query = queries.load_query(name)
        ordered = "ORDER BY" in query.text
        variants = {kind: (query, store) for kind, store in stores.items()}
        first = next(iter(stores))
        if baseline is not None and (baseline / f"{name}.rq").exists():
            variants[f"{first} (before)"] = (queries.load_query(str(baseline / f"{name}.rq")), stores[first])
        row: dict = {"query": name, "params": params}
        reference = None
        for kind, (q, store) in variants.items():
            try:
                t0 = time.perf_counter()
                result = q.run(store, **params)
                runs = [time.perf_counter() - t0]
                if runs[0] < slow_s:
                    for _ in range(repeat_n):
                        t0 = time.perf_counter()
                        q.run(store, **params)
                        runs.append(time.perf_counter() - t0)
                answer = _answer(result)
                if not ordered and isinstance(answer, list):
                    answer = sorted(answer, key=lambda r: sorted((k, str(v)) for k, v in r.items()))
                reference = answer if reference is None else reference
                row[kind] = {"median_ms": sorted(runs)[len(runs) // 2] * 1e3, "runs": len(runs),
                             "rows": answer if isinstance(answer, bool) else len(answer),
                             "same_as_" + first: _same_answer(answer, reference)}
            except Exception as err:  # noqa: BLE001 - a query a store cannot run is a result
                row[kind] = {"error": f"{type(err).__name__}: {str(err).splitlines()[0][:200]}"}
        out.append(row)
    return out


def _same_answer(a, b) -> bool:
    return a == b  # Python values: numbers exact, times as datetimes


def run_named(store41: Path | None = None, data: Path | None = None, repeat_n: int = 3,
              baseline: Path | None = None) -> dict:
    """Every shipped query on the 41-day KB (with its semantic map and placement models) in the embedded
    store and on Virtuoso 7 as packaged, loaded with the same quads."""
    from kb.store import open_store
    from reasoner.placement.facts import learn_placements
    from reasoner.semantic.map import export_semantic_map

    from benchmarks.memory_queries import open_41

    tmp = tempfile.TemporaryDirectory(prefix="tidykb-named-")
    work = Path(tmp.name)
    proc = None
    try:
        source = open_41(store41, work, data)
        quads = list(source.quads())
        source.close()
        embedded = open_store(str(work / "embedded"))
        embedded.load_quads(quads)
        export_semantic_map(embedded)
        learn_placements(embedded, seed=0)
        stores = {"embedded": embedded}
        result: dict = {"triples": embedded.count()}
        if shutil.which("virtuoso-t") and shutil.which("isql-vt"):
            proc, url = start_virtuoso(work)
            remote = open_store(url)
            remote.timeout = 300.0
            t0 = time.perf_counter()
            remote.load_quads(list(embedded.quads()))
            result["virtuoso_load_s"] = time.perf_counter() - t0
            stores["Virtuoso 7 (packaged ini)"] = remote
        result["queries"] = time_named(stores, repeat_n, baseline=baseline)
        embedded.close()
        return result
    finally:
        if proc is not None:
            stop(proc)
        tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", type=Path, default=None, help="an embedded store holding the 41-day KB")
    ap.add_argument("--only", nargs="+", choices=["oxigraph", "virtuoso"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--named", action="store_true",
                    help="every shipped query, embedded and on Virtuoso as packaged (answers and times)")
    ap.add_argument("--baseline-queries", type=Path, default=None, metavar="DIR",
                    help="with --named: also time these .rq files (an older queries/) on the embedded store")
    args = ap.parse_args(argv)
    if args.named:
        result = run_named(args.store, repeat_n=args.repeat, baseline=args.baseline_queries)
    else:
        result = run(args.store, repeat_n=args.repeat, only=args.only)
    json.dump(result, sys.stdout, indent=1, default=str)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
