"""Shared by the benchmark scripts: the 41-day logs, repeated timing, and a description of the machine."""
from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DATA = ROOT / "benchmarks" / "data" / "fast41"


def ensure_logs(data: Path | None = None, days: int = 41, seed: int = 0) -> Path:
    """The folder of ``days`` fast-mode logs (seed 0), recorded by the sim if it holds fewer."""
    data = Path(data) if data is not None else DATA
    if len(list(data.glob("*.mcap"))) < days:
        from sim.record import record_days

        print(f"recording {days} days (fast mode, seed {seed}) into {data} ...", file=sys.stderr)
        record_days(data, days=days, seed=seed, mode="fast")
    return data


@dataclass
class Timing:
    """Wall-clock seconds of repeated runs."""

    runs: list[float] = field(default_factory=list)

    @property
    def median(self) -> float:
        return statistics.median(self.runs)

    @property
    def min(self) -> float:
        return min(self.runs)

    @property
    def max(self) -> float:
        return max(self.runs)

    def as_dict(self) -> dict:
        return {"median": self.median, "min": self.min, "max": self.max, "runs": list(self.runs)}


def repeat(fn: Callable[[], object], n: int) -> tuple[Timing, object]:
    timing, result = Timing(), None
    for _ in range(n):
        t0 = time.perf_counter()
        result = fn()
        timing.runs.append(time.perf_counter() - t0)
    return timing, result


def machine() -> dict:
    """CPU, cores, memory, OS, Python and the store libraries, plus the load when asked."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = 0
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) * 1024
    except OSError:
        pass
    versions = {}
    for mod in ("pyoxigraph", "rdflib", "mujoco", "torch", "sklearn"):
        try:
            versions[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - a missing library is just not listed
            pass
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem / 2**30, 1),
            "os": f"{platform.system()} {platform.release()}", "python": platform.python_version(),
            "versions": versions, "load_average": round(os.getloadavg()[0], 2)}


def machine_line(m: dict | None = None) -> str:
    m = m or machine()
    libs = ", ".join(f"{k} {v}" for k, v in m["versions"].items())
    return (f"{m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB; {m['os']}; Python {m['python']}; {libs}; "
            f"load average {m['load_average']} at the start")


def write_section(name: str, body: str) -> Path:
    """Put ``body`` into ``benchmarks/results/latest.md`` as its ``name`` section (between marker comments,
    replaced on the next run), and into ``benchmarks/results/<name>.md`` on its own."""
    results = ROOT / "benchmarks" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / f"{name}.md").write_text(body.rstrip("\n") + "\n", encoding="utf-8")
    latest = results / "latest.md"
    text = latest.read_text(encoding="utf-8") if latest.exists() else ""
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    block = f"{begin}\n{body.rstrip()}\n\n{end}"
    if begin in text and end in text:
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    latest.write_text(text, encoding="utf-8")
    return latest

