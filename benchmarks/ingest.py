"""Benchmark: ingest the 41-day fast-mode logs into the embedded store, and into rdflib's in-memory store
on the same logs in the same run. Target: <= 1.5 s for the embedded store.

    .venv/bin/python benchmarks/ingest.py [--days 41] [--data benchmarks/data/fast41]

The logs are recorded by ``sim.record.record_days`` (seed 0) into the data folder if it has none.
Both runs read, place and turn the logs into triples the same way (``build_log_graph``); they differ in
the write: ``store.replace_graph`` into an on-disk Oxigraph store (what ``tidykb ingest`` does, with its
SHACL sample validation), versus parsing the same N-Triples into an rdflib ``Dataset``. The position
error against the sim's ground truth is reported too.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pyoxigraph import RdfFormat  # noqa: E402

from kb import graphs  # noqa: E402
from kb.ingest import IngestOptions, LabelMap, build_log_graph, ingest  # noqa: E402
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=41)
    parser.add_argument("--data", type=Path, default=ROOT / "benchmarks" / "data" / "fast41")
    args = parser.parse_args()
    files = _logs(args.data, args.days)
    ontology = (ROOT / "ontologies" / "tidy.ttl").read_bytes()

    with tempfile.TemporaryDirectory() as tmp:
        store = open_store(Path(tmp) / "store")
        store.load(ontology, RdfFormat.TURTLE, graph=graphs.ONTOLOGY)
        labels = LabelMap.from_store(store)
        import kb.validation  # noqa: F401 - import cost (pyshacl, rdflib) is not ingest work

        t0 = time.perf_counter()
        reports = [ingest(store, f, IngestOptions(), labels) for f in files]
        embedded = time.perf_counter() - t0
        triples = store.count() - store.count(graphs.ONTOLOGY)
        t0 = time.perf_counter()
        plain = [ingest(store, f, IngestOptions(validate_sample=0), labels) for f in files]
        embedded_no_shacl = time.perf_counter() - t0
        errors = position_errors(store, args.data, reports)
        store.close()

    import rdflib

    t0 = time.perf_counter()
    dataset = rdflib.Dataset()
    for f in files:
        built = build_log_graph(f, labels)
        graph = dataset.graph(rdflib.URIRef(built.graph.value))
        graph.parse(data=built.ntriples, format="nt")
    in_rdflib = time.perf_counter() - t0
    rdflib_triples = len(dataset)

    detections = sum(r.detections for r in reports)
    placed = sum(r.placed for r in reports)
    dropped: dict[str, int] = {}
    for r in reports:
        for why, n in r.dropped.items():
            dropped[why] = dropped.get(why, 0) + n
    messages = sum(r.messages for r in reports)
    print(f"logs: {len(files)} files, {messages} messages, {detections} detections, {placed} placed, "
          f"dropped {dropped or 'none'}, {triples} triples ({rdflib_triples} in rdflib)")
    print(f"embedded Oxigraph (on disk), SHACL sample on: {embedded:.3f} s  (target <= 1.5 s)")
    print(f"embedded Oxigraph (on disk), SHACL off:       {embedded_no_shacl:.3f} s")
    print(f"rdflib in-memory Dataset:                     {in_rdflib:.3f} s")
    print(f"ratio rdflib / embedded: {in_rdflib / embedded:.2f}")
    print(errors.summary())
    assert len(plain) == len(reports)
    return 0


if __name__ == "__main__":
    sys.exit(main())
