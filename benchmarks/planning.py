"""Planning benchmark: optimal (FD A*+LM-cut) vs satisficing (FD LAMA, cost-aware) on the
bottle case and on multi-object homes. Prints cost, time and the cost ratio.

    .venv/bin/python benchmarks/planning.py [--budget SECONDS]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from reasoner.planning import examples, solve  # noqa: E402


def _row(name: str, task, budget: float, work: Path) -> str:
    cells = []
    costs = {}
    for engine in (solve.OPTIMAL, solve.SATISFICING):
        out = solve.plan_task(task, work / f"{name}_{engine}", engine=engine,
                              optimal_budget_s=budget, satisficing_budget_s=budget)
        r = out.result
        costs[engine] = r.cost
        cells.append(f"{(r.cost if r.solved else r.status.value)!s:>10} {r.time_s:7.2f}s")
    opt, sat = costs[solve.OPTIMAL], costs[solve.SATISFICING]
    ratio = f"{sat / opt:6.3f}" if opt and sat else "     -"
    return f"{name:<22}{task.size:>5}  {cells[0]}  {cells[1]}  {ratio}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--budget", type=float, default=60.0, help="seconds per planner run")
    args = parser.parse_args(argv)
    print(f"{'task':<22}{'size':>5}  {'optimal cost':>10} {'time':>8}  "
          f"{'LAMA cost':>10} {'time':>8}  ratio")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        print(_row("bottle -> fridge", examples.bottle_task(), args.budget, work))
        for n in (3, 5, 8, 10):
            print(_row(f"{n} misplaced objects", examples.multi_task(n), args.budget, work))
    print("ratio = LAMA cost / optimal cost; a status instead of a cost means no plan in budget")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
