"""The fast reliability suite: a small run of benchmarks/reliability.py (damaged and truncated sim logs,
random kills of an ingest, fuzzed RDF and query parameters) must find no failure and no detection doubled,
nor one lost that the damage left intact.
The crash points of every writing verb are tests/kb/test_crash_points.py; the long soak is
``benchmarks/reliability.py`` (>= 500 corruptions, >= 100 truncations, >= 10,000 fuzzed inputs)."""
from __future__ import annotations

from pathlib import Path

from benchmarks.reliability import run, table


def test_a_small_soak_finds_no_failure(tmp_path: Path) -> None:
    parts = run(days=2, corruptions=40, truncations=15, fuzz=800, kills=2, crash_points=False, seed=1,
                work=tmp_path)
    by_name = {p.name: p for p in parts}
    assert set(by_name) == {"random kills", "corruptions", "truncations", "fuzzed RDF", "fuzzed parameters"}
    assert all(p.trials > 0 for p in parts), table(parts)
    assert sum(p.failures for p in parts) == 0 and sum(p.doubled + p.lost for p in parts) == 0, (
        table(parts) + "\n" + "\n".join(e for p in parts for e in p.examples))
    # Every truncation is refused by strict ingest; most corruptions are too (a flipped byte that nothing
    # reads, in padding of a record, may be harmless and is then read exactly as the intact log).
    assert by_name["truncations"].detected == by_name["truncations"].trials
    assert by_name["corruptions"].detected >= by_name["corruptions"].trials * 0.8
