"""Benchmark: reading the same messages from each log format, the fast MCAP reader against ``rosbags``.

    .venv/bin/python benchmarks/ingest_formats.py [--days 8] [--repeat 3]

The sim records ``--days`` days (seed 0, fast mode) into a temp folder; each day's MCAP is rewritten by
``rosbags``' own writers (:func:`kb.ingest.testing.write_bag`) as a rosbag2 folder with one MCAP file, one
split in 3 files, a message-compressed one, an SQLite ``.db3`` one and a ROS 1 ``.bag``. Each format is
turned into triples by ``build_log_graph`` (read, place, text: everything but the store write, which is
the same for every format); the figure is the median over ``repeat`` runs of the seconds for all days,
with CPU seconds beside it. Baseline: the same MCAP files through ``BagReader`` (rosbags), the path every
compressed, SQLite or ROS 1 bag takes; ours: ``LogReader``, which ``tidykb ingest`` uses for a single
``.mcap`` and, file after file, for a rosbag2 folder of plain MCAP files (``McapBagReader``). Every format
must give the same number of placed detections, or the run fails.

2 shared cores, 8 days (2576 detections), median of 3, wall seconds: MCAP file 0.130 (rosbags on the
same files 0.337, x2.6); rosbag2 MCAP folder 0.165, split in 3 0.184; message-compressed 0.472; SQLite
0.498; ROS 1 .bag 1.029.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import importlib  # noqa: E402

from kb.ingest import build_log_graph  # noqa: E402
from kb.ingest.bags import BagReader  # noqa: E402
from kb.ingest.testing import write_bag  # noqa: E402

FORMATS = {
    "rosbag2 mcap, 1 file": dict(),
    "rosbag2 mcap, split in 3": dict(split=3),
    "rosbag2 mcap, message-compressed": dict(compression="message"),
    "rosbag2 sqlite (.db3)": dict(storage="sqlite3"),
    "ROS 1 .bag": dict(ros1=True),
}


def _timed(paths: list[Path], labels, repeat: int) -> tuple[float, float, int]:
    walls, cpus, placed = [], [], 0
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        placed = sum(build_log_graph(p, labels).report.placed for p in paths)
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus), placed


def run(days: int = 8, repeat: int = 3) -> dict[str, tuple[float, float, int]]:
    from sim.record import record_days
    from tidykb.cli.ingest import _packaged_labels

    labels = _packaged_labels()
    out: dict[str, tuple[float, float, int]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp) / "logs"
        record_days(logs, days=days)
        mcaps = sorted(logs.glob("*.mcap"))
        out["MCAP file, fast reader (ours)"] = _timed(mcaps, labels, repeat)
        # The same files through rosbags: what open_log would pick if it had no fast path.
        ingest_module = importlib.import_module("kb.ingest.ingest")  # the module (kb.ingest.ingest is a function)
        fast_open = ingest_module.open_log
        ingest_module.open_log = lambda path, recover=False: BagReader(path, recover=recover)
        try:
            out["MCAP file, rosbags (baseline)"] = _timed(mcaps, labels, repeat)
        finally:
            ingest_module.open_log = fast_open
        for name, kw in FORMATS.items():
            folder = Path(tmp) / name.replace(" ", "_").replace(",", "").replace("(", "").replace(")", "")
            folder.mkdir()
            bags = [write_bag(m, folder / (m.stem + (".bag" if kw.get("ros1") else "")), **kw) for m in mcaps]
            out[name] = _timed(bags, labels, repeat)
    placed = {v[2] for v in out.values()}
    if len(placed) != 1:
        raise SystemExit(f"formats disagree on placed detections: {out}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    figures = run(args.days, args.repeat)
    fast = figures["MCAP file, fast reader (ours)"][0]
    print(f"{args.days} days, median of {args.repeat}; read + place + triples, no store write")
    print(f"{'format':36} {'wall s':>8} {'cpu s':>8} {'x ours':>7} {'placed':>7}")
    for name, (wall, cpu, placed) in figures.items():
        print(f"{name:36} {wall:8.3f} {cpu:8.3f} {wall / fast:7.2f} {placed:7d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
