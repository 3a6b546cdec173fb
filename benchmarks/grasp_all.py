"""A grasp for every object in the home: each of the 29 kinds picked off a surface it is not kept on
and put away in its usual places, in MuJoCo physics (a benchmark, not a test).

Each episode: a fresh home, the kind's first object lying on a surface where the household never
keeps it (``PICK_FROM``, default the coffee table), the task "put it away" with the kind's usual
regions as candidates (the default rule of ``sim/scenes/habits.yaml``, most probable first), planned
by the real planner, compiled into the state machine and executed by ``MujocoExecutor`` (doors opened
and shut where the place is behind one). The verdict is read from the physics state afterwards: the
object let go of, at rest, on its resting face, inside the region it was placed in, touching no
other object (``checks.placed_checks``), every door that was shut shut again. A kind the robot cannot
carry (``grasps.can_carry``) is reported, not attempted.

    .venv/bin/python benchmarks/grasp_all.py [--kinds knife,bowl,...] [--json]

Results (a markdown table, then the totals) go to stdout; progress to stderr.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MUJOCO_GL", "egl")

from reasoner.execution import checks, grasps  # noqa: E402
from reasoner.execution.sim_task import task_from_sim, tidy_in_sim  # noqa: E402
from reasoner.execution.statemachine import Outcome  # noqa: E402
from sim.env import HomeEnv  # noqa: E402
from sim.household import Habits  # noqa: E402

#: Where each kind is left, when the coffee table is one of its usual places.
PICK_FROM = {"wine_glass": "desk_top", "donut": "desk_top", "laptop": "counter_top", "mouse": "sofa_seat",
             "remote": "dining_table_top", "book": "dining_table_top"}
DEFAULT_PICK = "coffee_table_top"
#: Where on the pick surface (region frame: u along, v across, m; v < 0 nearer the robot).
PICK_AT = (0.0, -0.06)
#: How many of the kind's usual regions are candidates.
CANDIDATES = 3
TARGET = 27


def usual_regions(habits: Habits, coco: str) -> list[tuple[str, float]]:
    """The kind's default rule (the one without ``when``), most probable first."""
    rules = habits.rules[coco]
    default = next((r for r in rules if "when" not in r), rules[-1])
    return sorted(default["regions"].items(), key=lambda kv: -kv[1])


def episode(kind_name: str, out_dir: Path, habits: Habits) -> dict:
    env = HomeEnv()
    try:
        obj = next(o for o in env.home.objects if o.kind.name == kind_name)
        kind = obj.kind
        row = {"kind": kind_name, "object": obj.id, "shape": kind.shape}
        try:
            row["grasp"] = grasps.choose_grasp(kind.shape, kind.size).kind.value
        except grasps.NoGrasp:
            row["grasp"] = "none"
        carry, why = grasps.can_carry(kind.shape, kind.size, kind.mass)
        cands = usual_regions(habits, kind.coco)[:CANDIDATES]
        pick_from = PICK_FROM.get(kind_name, DEFAULT_PICK)
        row.update(pick_from=pick_from, usual=[r for r, _ in cands])
        if not carry:
            row.update(attempted=False, picked=False, placed=None, ok=False, reason=f"cannot carry: {why}")
            return row
        r = env.home.region(pick_from)
        env.place({obj.id: (r.to_world(*PICK_AT, r.floor_z + kind.half_height + 0.002), r.yaw)})
        env.forward()
        env.settle(0.5)
        t0 = time.perf_counter()
        result = tidy_in_sim(env, task_from_sim(env, {obj.id: cands}), out_dir / kind_name)
        row["seconds"] = round(time.perf_counter() - t0, 1)
        trace = [(e.step.action, e.step.args, e.outcome) for e in result.trace]
        row["picked"] = any(a == "pick" and o is Outcome.SUCCEEDED for a, _, o in trace)
        used = [e["note"].split(" grasp")[0] for e in result.log if e["event"] == "action_end"
                and e["action"] == "pick" and e["outcome"] == "succeeded" and " grasp" in e.get("note", "")]
        if used:  # the grasp the executor used (it also weighs how the object faces the arm)
            row["grasp"] = used[0]
        placed = [args[2] for a, args, o in trace if a == "place" and o is Outcome.SUCCEEDED]
        row["placed"] = placed[-1] if placed else None
        row["rank"] = [c for c, _ in cands].index(row["placed"]) + 1 if row["placed"] else None
        verdict = dict(result.checks)
        if row["placed"]:
            region = env.home.region(row["placed"])
            verdict.update(checks.placed_checks(env, obj.id, region, round_=kind.shape == "sphere"))
        row["checks"] = verdict
        row["ok"] = bool(result.succeeded and verdict and all(verdict.values()))
        notes = [f"{e['action']}: {e['outcome']} ({e['note']})" for e in result.log
                 if e["event"] == "action_end" and e.get("note") and e["outcome"] != "succeeded"]
        row["reason"] = "; ".join(notes[-2:]) if not row["ok"] else ""
        if not row["ok"] and not row["reason"]:
            row["reason"] = result.run.reason or ", ".join(k for k, v in verdict.items() if not v)
        row["attempted"] = True
        return row
    finally:
        env.close()


def table(rows: list[dict]) -> str:
    lines = ["| kind | grasp | from | picked | placed (rank) | checks | reason |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        placed = f"{r['placed']} ({r['rank']})" if r.get("placed") else "-"
        ch = r.get("checks") or {}
        checks_s = "all" if ch and all(ch.values()) else ", ".join(f"not {k}" for k, v in ch.items() if not v) or "-"
        picked = "yes" if r.get("picked") else ("not attempted" if not r.get("attempted") else "no")
        lines.append(f"| {r['kind']} | {r['grasp']} | {r['pick_from']} | {picked} | {placed} | {checks_s} | "
                     f"{(r.get('reason') or '').replace('|', '/')} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kinds", help="comma-separated kind names (default: all 29)")
    ap.add_argument("--json", action="store_true", help="rows as JSON instead of the table")
    args = ap.parse_args(argv)
    habits = Habits.load()
    env = HomeEnv()
    names = list(env.home.kinds)
    env.close()
    if args.kinds:
        names = [n for n in args.kinds.split(",") if n]
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            row = episode(name, Path(tmp), habits)
            rows.append(row)
            print(f"{name}: {'ok' if row['ok'] else 'FAILED'} {row.get('placed') or ''} {row.get('reason', '')} "
                  f"({row.get('seconds', 0)} s)", file=sys.stderr)
    ok = sum(r["ok"] for r in rows)
    refused = sum(not r["attempted"] for r in rows)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print(table(rows))
        print()
        print(f"{ok} of {len(rows)} kinds picked and placed with every physical check passed; "
              f"{refused} reported by can_carry and not attempted; "
              f"{sum(r.get('rank') == 1 for r in rows if r['ok'])} in their most probable region; "
              f"{time.perf_counter() - t0:.0f} s.")
    return 0 if ok >= min(TARGET, len(rows) - refused) else 1


if __name__ == "__main__":
    sys.exit(main())
