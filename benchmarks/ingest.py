"""Benchmark: ingest the 41-day fast-mode logs into the embedded store, and into rdflib's in-memory store
on the same logs in the same run. Target: <= 1.5 s for the embedded store on disk.

    .venv/bin/python benchmarks/ingest.py [--days 41] [--data benchmarks/data/fast41] [--repeat 5] [--json]

or from Python: ``from benchmarks.ingest import run; figures = run(repeat=5)`` (a dict, see :func:`run`).

The logs are recorded by ``sim.record.record_days`` (seed 0) into the data folder if it has none.
Every run reads, places and turns the logs into triples the same way (``build_log_graph``); they differ in
the write. Ours: ``ingest_many`` (what ``tidykb ingest`` does for several files, SHACL sample included)
into a fresh on-disk Oxigraph store in a temp dir (closed, i.e. flushed, before the clock stops), and
into the in-memory Oxigraph store. Baseline: the same N-Triples parsed into an rdflib ``Dataset``, one
graph per log. Each figure is the median of ``repeat`` runs, the runs of the different stores
interleaved so that load from other processes falls on all of them alike; CPU seconds (all threads) are
reported too, being much less sensitive to a shared machine than wall time. Counts are checked: every
store holds the same number of triples per log. The stages (read + place + text, SHACL sample, write)
are timed apart as well, and the position error against the sim's ground truth is reported.
"""
from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import rdflib  # noqa: E402
from pyoxigraph import NamedNode, RdfFormat  # noqa: E402

from kb import graphs  # noqa: E402
from kb.ingest import IngestOptions, IngestReport, LabelMap, build_log_graph, ingest_many  # noqa: E402
from kb.ingest.evaluate import position_errors  # noqa: E402
from kb.store import open_store  # noqa: E402

TARGET_S = 1.5
DATA = ROOT / "benchmarks" / "data" / "fast41"


def _logs(data: Path, days: int) -> list[Path]:
    files = sorted(data.glob("*.mcap"))
    if len(files) < days:
        from sim.record import record_days

        print(f"recording {days} days (fast mode, seed 0) into {data} ...", file=sys.stderr)
        record_days(data, days=days, seed=0, mode="fast")
        files = sorted(data.glob("*.mcap"))
    return files[:days]


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _timed(fn) -> tuple[float, float, float, object]:
    """Wall seconds, CPU seconds of the process (all threads) and of this thread, and the result."""
    c0, m0, t0 = _cpu(), time.thread_time(), time.perf_counter()
    result = fn()
    return time.perf_counter() - t0, _cpu() - c0, time.thread_time() - m0, result


def run(days: int = 41, data: str | Path | None = None, repeat: int = 5) -> dict:
    """Run the benchmark; returns its figures (seconds are medians over ``repeat`` runs)::

        {"oxigraph_disk_s", "oxigraph_disk_cpu_s", "oxigraph_disk_main_thread_cpu_s",
         "oxigraph_disk_two_free_cores_estimate_s", "oxigraph_disk_runs_s", "oxigraph_disk_no_shacl_s",
         "oxigraph_memory_s", "oxigraph_memory_cpu_s", "rdflib_s", "rdflib_cpu_s", "ratio_rdflib_disk",
         "ratio_rdflib_memory", "stage_build_s", "stage_shacl_s", "stage_write_disk_s", "stage_write_disk_cpu_s",
         "target_s", "meets_target", "logs", "messages", "detections", "placed", "dropped", "triples",
         "counts_ok", "position_error_median_m", "position_error_p95_m", "position_error_p99_m"}
    """
    import importlib

    import kb.validation

    ingest_mod = importlib.import_module("kb.ingest.ingest")
    data = Path(data) if data is not None else DATA
    files = _logs(data, days)
    ontology = (ROOT / "ontologies" / "tidy.ttl").read_bytes()
    # Parsed once per process, like the import of pyshacl and rdflib: not ingest work.
    kb.validation.packaged_shapes(), kb.validation.packaged_hierarchy()

    tmp = tempfile.TemporaryDirectory(prefix="tidykb-bench-")
    opened = []

    def fresh(location: str):
        store = open_store(location)
        store.load(ontology, RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
        opened.append(store)
        return store

    labels = LabelMap.from_store(fresh("memory:"))

    def on_disk(options: IngestOptions):
        def go():
            store = fresh(str(Path(tmp.name) / f"store{len(opened)}"))
            reports = ingest_many(store, files, options, labels)
            store.close()  # flushes: the data is on disk when the clock stops
            return store, reports
        return go

    def in_memory():
        store = fresh("memory:")
        return store, ingest_many(store, files, IngestOptions(), labels)

    def in_rdflib():
        dataset = rdflib.Dataset()
        for f in files:
            built = build_log_graph(f, labels)
            dataset.graph(rdflib.URIRef(built.graph.value)).parse(data=built.ntriples, format="nt")
        return dataset

    def stages():
        c0, t0 = _cpu(), time.perf_counter()
        built = [build_log_graph(f, labels, IngestOptions(validate_sample=0)) for f in files]
        t1 = time.perf_counter()
        quota = ingest_mod.sample_quota(IngestOptions().validate_sample, len(built))
        sampled = [(b, q) for b, q in zip(built, quota) if q]
        ingest_mod._validate_samples([b for b, _ in sampled], [q for _, q in sampled],
                                     [b.report.path for b, _ in sampled])
        t2, c2 = time.perf_counter(), _cpu()
        store = fresh(str(Path(tmp.name) / f"store{len(opened)}"))
        size, batch = 0, []
        for b in built:  # one write after the other: the write's own cost, no overlap
            batch.append(b)
            size += b.report.triples
            if size >= ingest_mod._BATCH_TRIPLES:
                ingest_mod._write(store, batch)
                size, batch = 0, []
        if batch:
            ingest_mod._write(store, batch)
        store.close()
        return t1 - t0, t2 - t1, time.perf_counter() - t2, _cpu() - c2

    runs: dict[str, list[tuple[float, float, float]]] = {k: [] for k in ("disk", "plain", "memory", "rdflib")}
    stage_runs = []
    disk = reports = mem = dataset = None
    for i in range(repeat):
        wall, cpu, main_cpu, (disk, reports) = _timed(on_disk(IngestOptions()))
        runs["disk"].append((wall, cpu, main_cpu))
        wall, cpu, main_cpu, _ = _timed(on_disk(IngestOptions(validate_sample=0)))
        runs["plain"].append((wall, cpu, main_cpu))
        wall, cpu, main_cpu, (mem, _) = _timed(in_memory)
        runs["memory"].append((wall, cpu, main_cpu))
        if i < max(1, repeat // 2):  # the slow baseline fewer times
            wall, cpu, main_cpu, dataset = _timed(in_rdflib)
            runs["rdflib"].append((wall, cpu, main_cpu))
        stage_runs.append(stages())

    med = {k: tuple(statistics.median(r[j] for r in v) for j in range(3)) for k, v in runs.items()}
    # On a shared machine the wall time says more about the other processes than about ingest. The work
    # itself: CPU seconds in all threads, and in the main thread (reading, placing, SHACL); the writes run
    # in two other threads, so on two free cores the wall time is about max(main thread, all / 2).
    idle_estimate = max(med["disk"][2], med["disk"][1] / 2)
    failed = [r for r in reports if not isinstance(r, IngestReport)]
    assert not failed, failed
    disk = open_store(disk.location)  # reopened: what was flushed to disk
    expected = {r.graph: r.triples for r in reports}
    on_disk_counts = {g: disk.count(NamedNode(g)) for g in expected}
    in_mem = {g: mem.count(NamedNode(g)) for g in expected}
    in_rdf = {str(g.identifier): len(g) for g in dataset.graphs() if str(g.identifier) in expected}
    counts_ok = on_disk_counts == expected == in_mem == in_rdf
    errors = position_errors(disk, data, reports)
    disk.close()
    for s in opened:
        s.close()
    tmp.cleanup()

    dropped: dict[str, int] = {}
    for r in reports:
        for why, n in r.dropped.items():
            dropped[why] = dropped.get(why, 0) + n
    q = [float(v) for v in (statistics.median(errors.errors), *_percentiles(errors.errors, (95, 99)))] \
        if len(errors.errors) else [float("nan")] * 3
    return {
        "oxigraph_disk_s": med["disk"][0], "oxigraph_disk_cpu_s": med["disk"][1],
        "oxigraph_disk_main_thread_cpu_s": med["disk"][2], "oxigraph_disk_two_free_cores_estimate_s": idle_estimate,
        "oxigraph_disk_runs_s": [r[0] for r in runs["disk"]],
        "oxigraph_disk_no_shacl_s": med["plain"][0],
        "oxigraph_memory_s": med["memory"][0], "oxigraph_memory_cpu_s": med["memory"][1],
        "rdflib_s": med["rdflib"][0], "rdflib_cpu_s": med["rdflib"][1],
        "ratio_rdflib_disk": med["rdflib"][0] / med["disk"][0],
        "ratio_rdflib_memory": med["rdflib"][0] / med["memory"][0],
        "stage_build_s": statistics.median(s[0] for s in stage_runs),
        "stage_shacl_s": statistics.median(s[1] for s in stage_runs),
        "stage_write_disk_s": statistics.median(s[2] for s in stage_runs),
        "stage_write_disk_cpu_s": statistics.median(s[3] for s in stage_runs),
        "target_s": TARGET_S, "meets_target": med["disk"][0] <= TARGET_S,
        "logs": len(files), "messages": sum(r.messages for r in reports),
        "detections": sum(r.detections for r in reports), "placed": sum(r.placed for r in reports),
        "dropped": dropped, "triples": sum(expected.values()), "counts_ok": counts_ok,
        "position_error_median_m": q[0], "position_error_p95_m": q[1], "position_error_p99_m": q[2],
        "position_error_summary": errors.summary(),
    }


def _percentiles(values, qs) -> list[float]:
    import numpy as np

    return [float(v) for v in np.percentile(values, qs)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=41)
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = parser.parse_args()
    r = run(args.days, args.data, args.repeat)
    if args.json:
        print(json.dumps(r, indent=1))
        return 0 if r["counts_ok"] else 1
    runs = "[" + ", ".join(f"{t:.2f}" for t in r["oxigraph_disk_runs_s"]) + "]"
    print(f"logs: {r['logs']} files, {r['messages']} messages, {r['detections']} detections, {r['placed']} placed, "
          f"dropped {r['dropped'] or 'none'}, {r['triples']} triples")
    print("count check (triples per log graph equal in on-disk, memory, rdflib): "
          + ("ok" if r["counts_ok"] else "MISMATCH"))
    print(f"stages, one after the other: read + place + text {r['stage_build_s']:.3f} s, SHACL sample "
          f"{r['stage_shacl_s']:.3f} s, write on disk {r['stage_write_disk_s']:.3f} s "
          f"({r['stage_write_disk_cpu_s']:.3f} CPU s)")
    print(f"ours: embedded Oxigraph on disk, SHACL sample: {r['oxigraph_disk_s']:.3f} s "
          f"({r['oxigraph_disk_cpu_s']:.2f} CPU s) {runs}  (target <= {TARGET_S} s: "
          f"{'met' if r['meets_target'] else 'NOT met'})")
    print(f"      CPU in the main thread {r['oxigraph_disk_main_thread_cpu_s']:.2f} s: on two free cores about "
          f"{r['oxigraph_disk_two_free_cores_estimate_s']:.2f} s (max of main thread, all threads / 2)")
    print(f"ours: embedded Oxigraph on disk, SHACL off:    {r['oxigraph_disk_no_shacl_s']:.3f} s")
    print(f"ours: Oxigraph in memory, SHACL sample:        {r['oxigraph_memory_s']:.3f} s "
          f"({r['oxigraph_memory_cpu_s']:.2f} CPU s)")
    print(f"baseline: rdflib in-memory Dataset:            {r['rdflib_s']:.3f} s ({r['rdflib_cpu_s']:.2f} CPU s)")
    print(f"ratio rdflib / embedded on disk: {r['ratio_rdflib_disk']:.1f}x; rdflib / Oxigraph in memory: "
          f"{r['ratio_rdflib_memory']:.1f}x")
    print(r["position_error_summary"])
    return 0 if r["counts_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
