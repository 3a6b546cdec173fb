"""Memory queries: the questions `tidykb memory` asks, timed on one store, and the same query text on rdflib.

    .venv/bin/python benchmarks/memory_queries.py [--store DIR] [--repeat 5] [--no-rdflib]

Each case is a shipped query (``queries/*.rq``) with parameters. Ours is what ``tidykb memory`` runs:
``kb.memory.ask``, the query's bound text (VALUES blocks) over the logs that can hold the answer. Without
``--store``, the 41-day logs are ingested into a fresh embedded store in a temp dir. The rdflib baseline
loads the store's N-Quads into an ``rdflib.Dataset`` and runs the query's bound text on all of it (once
per case: it is slow); row counts are checked.
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from datetime import date, timedelta
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import Timing, ensure_logs, repeat  # noqa: E402

# One day in the middle of the 41-day memory (it starts on 2026-01-05): "class in a time window".
WINDOW = ("2026-01-25T00:00:00Z", "2026-01-26T00:00:00Z")
REGION = "coffee_table_top"


def region_box(region_id: str = REGION) -> dict:
    """The axis-aligned bounds of a region of the sim home (its oriented box, turned by its yaw)."""
    from sim.world import load_home

    r = load_home().region(region_id)
    c, s = abs(math.cos(r.yaw)), abs(math.sin(r.yaw))
    hx, hy, hz = r.half_extents
    ex, ey = c * hx + s * hy, s * hx + c * hy
    x, y, z = r.center
    return {"min_x": x - ex, "max_x": x + ex, "min_y": y - ey, "max_y": y + ey, "min_z": z - hz, "max_z": z + hz}


def recent_window(store=None, days: int = 42) -> tuple[str, str]:
    """The last ``days`` days of the memory in ``store`` (up to the end of its latest detection day): the whole
    41-day memory, the newest replica of a scaled one. Without a store, that of the 41-day memory."""
    from kb import queries

    last = date(2026, 2, 14)  # the 41-day memory's last day
    if store is not None:
        rows = store.query(queries.load_query("logs_by_detection_day").bind() + "\nLIMIT 1").rows
        if rows:
            last = date.fromisoformat(rows[0]["day"].value[:10])
    end = last + timedelta(days=1)
    return f"{end - timedelta(days=days)}T00:00:00Z", f"{end}T00:00:00Z"


def cases(store=None, whole: bool = False) -> list[tuple[str, str, dict]]:
    """(label, query name, parameters): the memory questions of the issue, one or two of each kind. The per
    region, hour and weekday questions are asked of the last six weeks (the whole 41-day memory); ``whole``
    adds them over the whole memory (for a scaled one: a hundred times the rows)."""
    start, end = recent_window(store)
    recent = {"start": start, "end": end}
    last = [
        (f"per region: remotes on the {REGION.replace('_', ' ')}", "detections_in_box",
         {"cls": "tidy:Remote", **region_box()}),
        ("per hour: cups 07:00-09:59", "detections_by_hour", {"cls": "tidy:Cup", "from_hour": 7, "to_hour": 9}),
        ("per weekday: cups on Saturdays", "detections_by_weekday", {"cls": "tidy:Cup", "weekday": 6}),
    ]
    return [
        ("last seen: bottle", "last_seen", {"cls": "tidy:Bottle"}),
        ("last seen: any drinkware (superclass)", "last_seen", {"cls": "tidy:Drinkware"}),
        ("class in a time window: cups on one day", "detections_between",
         {"cls": "tidy:Cup", "start": WINDOW[0], "end": WINDOW[1]}),
        *[(f"{label}, last 6 weeks", name, {**params, **recent}) for label, name, params in last],
        ("latest patrol (the planner's input)", "latest_patrol_detections", {}),
        *([(f"{label}, whole memory", name, params) for label, name, params in last] if whole else []),
    ]


def time_cases(store, case_list, repeat_n: int = 5, slow_s: float | None = None) -> list[dict]:
    """Each case once to warm up, then ``repeat_n`` timed runs (ms: median, min, max). A case whose warm-up
    run took more than ``slow_s`` is reported from that one run (``runs`` says how many)."""
    from kb import memory

    out = []
    for label, name, params in case_list:
        t0 = time.perf_counter()
        rows = len(memory.ask(store, name, **params))
        first = time.perf_counter() - t0
        if slow_s is not None and first > slow_s:
            runs = [first]
        else:
            timing, _ = repeat(lambda: memory.ask(store, name, **params), repeat_n)
            runs = timing.runs
        t = Timing(runs)
        out.append({"label": label, "query": name, "rows": rows, "median_ms": t.median * 1e3,
                    "min_ms": t.min * 1e3, "max_ms": t.max * 1e3, "runs": len(runs)})
    return out


def rdflib_dataset(store):
    import rdflib
    from pyoxigraph import RdfFormat

    data = store.dump(RdfFormat.N_QUADS)
    dataset = rdflib.Dataset()
    dataset.parse(data=data, format="nquads")
    return dataset


def time_rdflib(dataset, case_list, budget_s: float = 120.0) -> list[dict]:
    """The same bound query text on rdflib, once per case; cases after ``budget_s`` are skipped."""
    from kb import queries

    out, started = [], time.perf_counter()
    for label, name, params in case_list:
        if time.perf_counter() - started > budget_s:
            out.append({"label": label, "query": name, "rows": None, "ms": None, "skipped": True})
            continue
        text = queries.load_query(name).bind(**params)
        t0 = time.perf_counter()
        rows = len(list(dataset.query(text)))
        out.append({"label": label, "query": name, "rows": rows, "ms": (time.perf_counter() - t0) * 1e3})
    return out


def build_41(location: Path, data: Path | None = None):
    """A fresh embedded store with the ontology and the 41-day memory (what `tidykb ingest` writes)."""
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest_many
    from kb.store import open_store

    files = sorted(ensure_logs(data).glob("*.mcap"))
    store = open_store(str(location))
    ensure_ontology(store)
    ingest_many(store, files)
    return store


def open_41(location: Path | None, scratch: Path, data: Path | None = None):
    """The 41-day store at ``location`` when there is one, else a fresh one built under ``scratch``."""
    from kb.store import open_store

    if location is not None and Path(location).exists():
        return open_store(str(location))
    return build_41(scratch / "store41", data)


def run(store_location: Path | None = None, repeat_n: int = 5, with_rdflib: bool = True, data: Path | None = None,
        rdflib_budget_s: float = 120.0) -> dict:
    """Ours (embedded Oxigraph on disk) and, optionally, rdflib on the same data and query text."""
    tmp = tempfile.TemporaryDirectory(prefix="tidykb-queries-")
    try:
        store = open_41(store_location, Path(tmp.name), data)
        case_list = cases(store)
        ours = time_cases(store, case_list, repeat_n)
        result = {"ours": ours, "triples": store.count()}
        if with_rdflib:
            t0 = time.perf_counter()
            dataset = rdflib_dataset(store)
            result["rdflib_load_s"] = time.perf_counter() - t0
            result["rdflib"] = time_rdflib(dataset, case_list, rdflib_budget_s)
        store.close()
        return result
    finally:
        tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", type=Path, default=None)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-rdflib", action="store_true")
    args = ap.parse_args(argv)
    result = run(args.store, args.repeat, not args.no_rdflib)
    base = {r["label"]: r for r in result.get("rdflib", [])}
    print(f"store: {result['triples']} triples")
    print(f"{'case':44} {'rows':>6} {'ours ms (median [min, max])':>30} {'rdflib ms':>10} {'ratio':>7}")
    for r in result["ours"]:
        b = base.get(r["label"], {})
        ms = b.get("ms")
        ratio = f"{ms / r['median_ms']:.0f}x" if ms else "-"
        print(f"{r['label']:44} {r['rows']:>6} {r['median_ms']:10.1f} [{r['min_ms']:.1f}, {r['max_ms']:.1f}]"
              f"{'' if ms is None else f'{ms:>12.0f}':>12} {ratio:>7}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
