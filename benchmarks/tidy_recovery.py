"""Tidy success rate with recovery, under injected failures (a benchmark, not a test).

Each episode: a fresh MuJoCo home, bottle_1 left somewhere on the coffee table (seeded jitter), the
task "bottle to the fridge (shelf 1, else shelf 2, else the dining table)" planned, compiled into the
state machine and executed in physics with missed grasps and stuck doors injected at the given rates
(seeded per episode). Success is read from the physics state afterwards: the bottle at rest in the
region it was placed in, the fridge door shut. Goal: at least 95 % with recovery.

    .venv/bin/python benchmarks/tidy_recovery.py [--episodes 10] [--seed 0] [--grasp-failure-rate 0.3]
                                                 [--door-stuck-rate 0.3] [--json]

``run(episodes, seed)`` is what benchmarks/run.py calls: {"episodes", "succeeded", "rate", "seconds",
"injected", "failures"}.
"""
from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from reasoner.execution.sim_task import task_from_sim, tidy_in_sim  # noqa: E402
from sim.env import HomeEnv  # noqa: E402

CANDIDATES = {"bottle_1": [("fridge_shelf_1", 0.7), ("fridge_shelf_2", 0.2), ("dining_table_top", 0.1)]}
GOAL_RATE = 0.95


def episode(index: int, seed: int, out_dir: Path, *, grasp_failure_rate: float, door_stuck_rate: float) -> dict:
    rng = random.Random(seed * 100_003 + index)
    env = HomeEnv()
    try:
        table = env.home.region("coffee_table_top")
        h = env.home.object("bottle_1").kind.half_height
        u, v = rng.uniform(-0.25, 0.25), rng.uniform(-0.12, -0.02)  # the near half, within reach
        env.place({"bottle_1": (table.to_world(u, v, table.floor_z + h + 0.002), rng.uniform(-3.14, 3.14))})
        env.forward()
        env.settle(0.5)
        result = tidy_in_sim(env, task_from_sim(env, CANDIDATES), out_dir / f"episode{index:03d}",
                             grasp_failure_rate=grasp_failure_rate, door_stuck_rate=door_stuck_rate,
                             seed=rng.randrange(1 << 30))
        return {"episode": index, "succeeded": result.succeeded, "injected": result.injected,
                "checks": result.checks, "replans": len(result.runs) - 1,
                "reason": "" if result.succeeded else result.run.reason}
    finally:
        env.close()


def run(episodes: int = 10, seed: int = 0, *, grasp_failure_rate: float = 0.3,
        door_stuck_rate: float = 0.3) -> dict:
    t0 = time.perf_counter()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(episodes):
            results.append(episode(i, seed, Path(tmp), grasp_failure_rate=grasp_failure_rate,
                                   door_stuck_rate=door_stuck_rate))
    ok = sum(r["succeeded"] for r in results)
    return {"episodes": episodes, "succeeded": ok, "rate": ok / episodes if episodes else 0.0,
            "seconds": round(time.perf_counter() - t0, 1), "grasp_failure_rate": grasp_failure_rate,
            "door_stuck_rate": door_stuck_rate, "goal_rate": GOAL_RATE,
            "injected": sum(len(r["injected"]) for r in results),
            "failures": [r for r in results if not r["succeeded"]]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--grasp-failure-rate", type=float, default=0.3)
    parser.add_argument("--door-stuck-rate", type=float, default=0.3)
    parser.add_argument("--json", action="store_true", help="print the whole result as JSON")
    args = parser.parse_args()
    r = run(args.episodes, args.seed, grasp_failure_rate=args.grasp_failure_rate,
            door_stuck_rate=args.door_stuck_rate)
    if args.json:
        print(json.dumps(r, indent=2))
    print(f"tidy_recovery: {r['succeeded']}/{r['episodes']} succeeded ({100 * r['rate']:.0f} %, goal "
          f"{100 * GOAL_RATE:.0f} %) with {r['injected']} injected failures (grasp {r['grasp_failure_rate']}, "
          f"door {r['door_stuck_rate']}) in {r['seconds']} s")
    return 0 if r["rate"] >= GOAL_RATE else 1


if __name__ == "__main__":
    sys.exit(main())
