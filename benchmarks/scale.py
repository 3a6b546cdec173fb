"""Scale: a memory 100x the 41-day one in the embedded store, its load rate, disk and memory per detection,
and the memory queries on it.

    .venv/bin/python benchmarks/scale.py [--replicas 100] [--keep DIR]

How the 100x memory is made (recording 4,100 sim days would take far longer than the harness may run):
the 41 recorded fast-mode logs are read and placed once by the real ingest (``build_log_graph``: MCAP
decoding, TF interpolation, placement, N-Triples text). Each replica ``r`` of them is a new recording of
the same home ``42 * r`` days later (six weeks, so weekdays line up with the habits): every timestamp
of the log shifts by that many days, and the log gets its own identity (file name ``dayNNNN_DATE.mcap``,
log id, graph, message and detection IRIs), exactly as ``log_identity`` names a real log. The replicas
are then written through the same store call as ``tidykb ingest`` (``Store.write_ntriples``, bulk load,
batches of ``kb.ingest.ingest._BATCH_TRIPLES`` triples, the writer overlapping with the next batch's
text). So 100 replicas hold 100 x 13,848 detections in 4,100 log graphs over ~13 years of log time.

The load is timed in this process; the store is then reopened in a fresh process that reports its own
resident memory before and after opening the store and running the queries (so the figure is the store's,
not the generator's).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import Future, ThreadPoolExecutor
from datetime import date, timedelta
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

SHIFT_DAYS = 42
_DATE = re.compile(rb'"(\d{4}-\d{2}-\d{2})T')
_DAY = re.compile(r"^day(\d+)_(\d{4}-\d{2}-\d{2})$")


def _shifted_name(stem: str, replica: int, shift_days: int) -> str:
    m = _DAY.match(stem)
    if not m:
        return f"r{replica:03d}_{stem}.mcap"
    day = int(m[1]) + replica * shift_days
    when = date.fromisoformat(m[2]) + timedelta(days=replica * shift_days)
    return f"day{day:04d}_{when.isoformat()}.mcap"


def first_time(path: Path) -> int | None:
    """The log time of a log's first message: with its file name, what ``log_identity`` is made of."""
    from kb.ingest import LogReader

    reader = LogReader(str(path), recover=True)
    for _ in reader:
        break
    return reader.first_time


def replica_text(built, replica: int, start_ns: int | None, shift_days: int = SHIFT_DAYS):
    """(graph, N-Triples) of one log ``built`` (a LogGraph, whose first message was logged at ``start_ns``)
    recorded ``replica * shift_days`` days later, under its own log identity."""
    from kb import graphs
    from kb.ingest import log_identity
    from kb.ingest.events import segment

    text = built.ntriples
    if replica == 0:
        return built.graph, text
    report = built.report
    old_id = report.log_id
    old_name = Path(report.path).name
    new_name = _shifted_name(Path(report.path).stem, replica, shift_days)
    shift_ns = replica * shift_days * 86_400 * 10**9
    new_id = log_identity(new_name, (start_ns or 0) + shift_ns).log_id
    # Every xsd:dateTime literal starts with "YYYY-MM-DDT: map each date of the log once, in one pass.
    mapping = {}
    for d in set(_DATE.findall(text)):
        mapping[d] = (date.fromisoformat(d.decode()) + timedelta(days=replica * shift_days)).isoformat().encode()
    text = _DATE.sub(lambda m: b'"' + mapping[m[1]] + b"T", text)
    text = text.replace(segment(old_id).encode(), segment(new_id).encode())
    text = text.replace(json.dumps(old_name).encode(), json.dumps(new_name).encode())
    return graphs.episodic(new_id), text


def build_store(location: Path, data: Path, replicas: int, shift_days: int = SHIFT_DAYS,
                progress=None) -> dict:
    """Write ``replicas`` copies of the logs in ``data`` into a fresh embedded store at ``location``."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import IngestOptions, LabelMap, build_log_graph
    from kb.ingest.ingest import _BATCH_TRIPLES
    from kb.store import open_store

    if location.exists():
        shutil.rmtree(location)
    files = sorted(data.glob("*.mcap"))
    store = open_store(str(location))
    ensure_ontology(store)
    labels = LabelMap.from_store(store)
    t0 = time.perf_counter()
    built = [build_log_graph(f, labels, IngestOptions()) for f in files]
    starts = [first_time(f) for f in files]
    t_read = time.perf_counter() - t0
    detections = sum(b.report.placed for b in built) * replicas
    triples = 0
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    pending: Future | None = None
    with ThreadPoolExecutor(max_workers=1) as writer:
        batch: dict = {}
        size = 0

        def flush():
            nonlocal pending, batch, size
            if pending is not None:
                pending.result()
            if batch:
                pending = writer.submit(store.write_ntriples, batch, replace=True, trusted=True)
            batch, size = {}, 0

        for r in range(replicas):
            for b, start in zip(built, starts):
                graph, text = replica_text(b, r, start, shift_days)
                n = text.count(b"\n")
                batch[graph] = text
                size += n
                triples += n
                if size >= _BATCH_TRIPLES:
                    flush()
            if progress:
                progress(r + 1, replicas)
        flush()
        if pending is not None:
            pending.result()
    store.close()  # flushes: on disk when the clock stops
    seconds = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    disk = sum(p.stat().st_size for p in location.rglob("*") if p.is_file())
    import resource
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"replicas": replicas, "logs": len(files) * replicas, "detections": detections,
            "episodic_triples": triples, "read_place_seconds_41": round(t_read, 2),
            "load_seconds": round(seconds, 2), "load_cpu_seconds": round(cpu, 2),
            "triples_per_second": round(triples / seconds), "detections_per_second": round(detections / seconds),
            "disk_bytes": disk, "disk_bytes_per_detection": round(disk / detections, 1),
            "loader_peak_rss_bytes": peak_kb * 1024}


def _rss() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def measure_queries(location: Path, case: int, repeat_n: int = 3, slow_s: float = 5.0) -> dict:
    """In a fresh process (``--measure``): one query case, the triple count, and this process's memory."""
    from benchmarks import memory_queries as qbench
    from kb.store import open_store

    before = _rss()
    store = open_store(str(location))
    total = store.count() if case == 0 else None  # a scan of every triple: once
    cases = qbench.cases(store, whole=True)
    result = qbench.time_cases(store, [cases[case]], repeat_n, slow_s=slow_s)[0]
    after = _rss()
    store.close()
    return {"triples": total, "rss_before_open": before, "rss_after": after, "query": result}


def run(replicas: int = 100, data: Path | None = None, keep: Path | None = None, repeat: int = 3,
        query_timeout_s: float = 120.0, progress=None, reuse: bool = False) -> dict:
    """Build the scaled store (in a temp dir unless ``keep``), then time each memory query in a fresh process
    (one per query; a query still running after ``query_timeout_s`` is stopped and reported as such).
    With ``reuse`` and a store already at ``keep`` (built by an earlier run), only the queries are timed:
    to re-measure changed queries without reloading (the store must hold what the current ingest writes)."""
    from benchmarks.common import ensure_logs
    from benchmarks.memory_queries import cases

    data = ensure_logs(data)
    tmp = None
    if keep is None:
        tmp = tempfile.TemporaryDirectory(prefix="tidykb-scale-")
        location = Path(tmp.name) / "store"
    else:
        location = keep
    try:
        if reuse and keep is not None and keep.exists():
            saved = keep.with_name(keep.name + ".load.json")  # what the run that built it measured
            load = json.loads(saved.read_text()) if saved.exists() else {"replicas": replicas, "detections": 1}
            load["reused_store"] = str(keep)
        else:
            load = build_store(location, data, replicas, progress=progress)
            if keep is not None:
                keep.with_name(keep.name + ".load.json").write_text(json.dumps(load))
        results, rss, triples = [], 0, None
        for i, (label, name, _) in enumerate(cases(whole=True)):
            try:
                proc = subprocess.run([sys.executable, __file__, "--measure", str(location), "--case", str(i),
                                       "--repeat", str(repeat)], capture_output=True, text=True, check=True, cwd=ROOT,
                                      timeout=query_timeout_s)
            except subprocess.TimeoutExpired:
                results.append({"label": label, "query": name, "error": f"still running after {query_timeout_s:.0f} s"})
                continue
            m = json.loads(proc.stdout)
            triples = m["triples"] if m["triples"] is not None else triples
            rss = max(rss, m["rss_after"] - m["rss_before_open"])
            results.append(m["query"])
        load.update(triples=triples, query_rss_bytes=rss,
                    query_rss_bytes_per_detection=round(rss / load["detections"], 1), queries=results)
        return load
    finally:
        if tmp is not None:
            tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicas", type=int, default=100)
    ap.add_argument("--data", type=Path, default=None)
    ap.add_argument("--keep", type=Path, default=None, help="build the store here and keep it")
    ap.add_argument("--reuse", action="store_true", help="with --keep: time the queries on the store already there")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--query-timeout", type=float, default=120.0)
    ap.add_argument("--measure", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--case", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.measure is not None:
        json.dump(measure_queries(args.measure, args.case, args.repeat), sys.stdout)
        return 0
    out = run(args.replicas, args.data, args.keep, args.repeat, args.query_timeout,
              progress=lambda r, n: print(f"replica {r}/{n}", file=sys.stderr) if r % 10 == 0 else None,
              reuse=args.reuse)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
