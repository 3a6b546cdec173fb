"""One whole tidy run per grasp in MuJoCo physics (real planner, state machine and executor): each
object picked off a surface it does not belong on with the grasp its geometry calls for, and set
down in its place, checked in the physics state (let go, at rest, on its resting face, inside the
region, touching nothing)."""
from __future__ import annotations

import math

import pytest

from reasoner.execution import checks
from reasoner.execution.free_place import object_yaw
from reasoner.execution.sim_task import task_from_sim, tidy_in_sim
from sim.env import HomeEnv

EPISODES = {
    # object: (left on, put away in, the grasp its geometry calls for)
    "knife_1": ("coffee_table_top", "counter_top", "top"),
    "bowl_1": ("coffee_table_top", "dining_table_top", "wide"),
    "book_1": ("dining_table_top", "bookshelf_level_2", "top"),
    "cup_1": ("coffee_table_top", "counter_top", "side"),
}


@pytest.mark.parametrize("obj", list(EPISODES))
def test_each_grasp_picks_and_places_in_physics(obj, tmp_path) -> None:
    start, goal, grasp = EPISODES[obj]
    env = HomeEnv()
    try:
        r = env.home.region(start)
        env.place({obj: (r.to_world(0.0, -0.06, r.floor_z + env.home.object(obj).kind.half_height + 0.002), r.yaw)})
        env.forward()
        env.settle(0.5)
        result = tidy_in_sim(env, task_from_sim(env, {obj: [(goal, 1.0)]}), tmp_path)
        assert result.succeeded, (result.trace, result.checks)
        region = env.home.region(goal)
        verdict = checks.placed_checks(env, obj, region, round_=False)
        assert all(verdict.values()), verdict
        notes = [e["note"] for e in result.log if e["event"] == "action_end" and e["action"] in ("pick", "place")]
        assert notes and all(n.startswith(f"{grasp} grasp") for n in notes), notes
        if obj == "knife_1":  # a long thing lies along the counter
            assert abs(math.remainder(object_yaw(env, obj) - region.yaw, math.pi)) < math.radians(15)
    finally:
        env.close()
