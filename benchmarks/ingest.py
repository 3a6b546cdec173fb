"""Benchmark: ingest the 41-day fast-mode logs into the embedded store, and into rdflib's in-memory store
on the same logs in the same run. Target: <= 1.5 s for the embedded store.

    .venv/bin/python benchmarks/ingest.py [--days 41] [--data benchmarks/data/fast41] [--repeat 3]

The logs are recorded by ``sim.record.record_days`` (seed 0) into the data folder if it has none.
Every run reads, places and turns the logs into triples the same way (``build_log_graph``); they differ in
the write. Ours: ``ingest_many`` (what ``tidykb ingest`` does for several files, SHACL sample included)
into a fresh on-disk Oxigraph store in a temp dir, and into the in-memory Oxigraph store. Baseline: the same
N-Triples parsed into an rdflib ``Dataset``, one graph per log. Each figure is the median of ``--repeat``
runs (fresh store each time; the machine is shared). Counts are checked: every store holds the same
number of triples per log. The position error against the sim's ground truth is reported too.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rdflib  # noqa: E402
from pyoxigraph import NamedNode, RdfFormat  # noqa: E402

from kb import graphs  # noqa: E402
from kb.ingest import IngestOptions, IngestReport, LabelMap, build_log_graph, ingest_many  # noqa: E402
from kb.ingest.evaluate import position_errors  # noqa: E402
from kb.store import open_store  # noqa: E402


def _logs(data: Path, days: int) -> list[Path]:
    files = sorted(data.glob("*.mcap"))
    if len(files) < days:
        from sim.record import record_days

        print(f"recording {days} days (fast mode, seed 0) into {data} ...", file=sys.stderr)
        record_days(data, days=days, seed=0, mode="fast")
        files = sorted(data.glob("*.mcap"))
    return files[:days]


def _median_run(repeat: int, fn) -> tuple[float, list[float], object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=41)
    parser.add_argument("--data", type=Path, default=ROOT / "benchmarks" / "data" / "fast41")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    files = _logs(args.data, args.days)
    ontology = (ROOT / "ontologies" / "tidy.ttl").read_bytes()
    import kb.validation  # noqa: F401 - import cost (pyshacl, rdflib) is not ingest work

    tmp = tempfile.TemporaryDirectory()
    stores = []

    def fresh(location: str):
        store = open_store(location)
        store.load(ontology, RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
        stores.append(store)
        return store

    labels = LabelMap.from_store(fresh("memory:"))
    kb.validation.packaged_shapes(), kb.validation.packaged_hierarchy()  # parsed once per process

    def embedded(options: IngestOptions):
        def run():
            store = fresh(str(Path(tmp.name) / f"store{len(stores)}"))
            reports = ingest_many(store, files, options, labels)
            store.close()  # flushes: the data is on disk when the clock stops
            return store, reports
        return run

    def in_memory():
        store = fresh("memory:")
        return store, ingest_many(store, files, IngestOptions(), labels)

    def in_rdflib():
        dataset = rdflib.Dataset()
        for f in files:
            built = build_log_graph(f, labels)
            dataset.graph(rdflib.URIRef(built.graph.value)).parse(data=built.ntriples, format="nt")
        return dataset

    t_disk, all_disk, (disk, reports) = _median_run(args.repeat, embedded(IngestOptions()))
    t_plain, all_plain, _ = _median_run(args.repeat, embedded(IngestOptions(validate_sample=0)))
    t_mem, all_mem, (mem, mem_reports) = _median_run(args.repeat, in_memory)
    t_rdflib, all_rdflib, dataset = _median_run(max(1, args.repeat // 2), in_rdflib)
    t_build, all_build, _ = _median_run(args.repeat, lambda: [build_log_graph(f, labels) for f in files])

    failed = [r for r in reports if not isinstance(r, IngestReport)]
    assert not failed, failed
    disk = open_store(disk.location)  # reopened: what was flushed to disk
    expected = {r.graph: r.triples for r in reports}
    on_disk = {g: disk.count(NamedNode(g)) for g in expected}
    in_mem = {g: mem.count(NamedNode(g)) for g in expected}
    in_rdf = {str(g.identifier): len(g) for g in dataset.graphs() if str(g.identifier) in expected}
    counts_ok = on_disk == expected == in_mem == in_rdf
    triples = sum(expected.values())
    errors = position_errors(disk, args.data, reports)
    disk.close()

    detections = sum(r.detections for r in reports)
    placed = sum(r.placed for r in reports)
    dropped: dict[str, int] = {}
    for r in reports:
        for why, n in r.dropped.items():
            dropped[why] = dropped.get(why, 0) + n
    messages = sum(r.messages for r in reports)
    fmt = lambda ts: "[" + ", ".join(f"{t:.2f}" for t in ts) + "]"  # noqa: E731
    print(f"logs: {len(files)} files, {messages} messages, {detections} detections, {placed} placed, "
          f"dropped {dropped or 'none'}, {triples} triples")
    print(f"count check (triples per log graph equal in on-disk, memory, rdflib): {'ok' if counts_ok else 'MISMATCH'}")
    print(f"read + place + text only (no store):           {t_build:.3f} s  {fmt(all_build)}")
    print(f"ours: embedded Oxigraph on disk, SHACL sample: {t_disk:.3f} s  {fmt(all_disk)}  (target <= 1.5 s)")
    print(f"ours: embedded Oxigraph on disk, SHACL off:    {t_plain:.3f} s  {fmt(all_plain)}")
    print(f"ours: Oxigraph in memory, SHACL sample:        {t_mem:.3f} s  {fmt(all_mem)}")
    print(f"baseline: rdflib in-memory Dataset:            {t_rdflib:.3f} s  {fmt(all_rdflib)}")
    print(f"ratio rdflib / embedded on disk: {t_rdflib / t_disk:.1f}x; rdflib / Oxigraph in memory: "
          f"{t_rdflib / t_mem:.1f}x")
    print(errors.summary())
    for s in stores:
        s.close()
    tmp.cleanup()
    return 0 if counts_ok else 1


if __name__ == "__main__":
    sys.exit(main())
