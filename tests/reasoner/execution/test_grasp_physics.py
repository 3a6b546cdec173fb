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
    # Down into the sink's basin from above (a level inside, but open at the top), over its front rim.
    "spoon_1": ("coffee_table_top", "sink_basin", "top"),
    # Tall and wide: taken off the tray from straight above, the palm clear of its top.
    "vase_1": ("sofa_seat", "dining_table_top", "wide"),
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


#: Objects out of the arm's reach from their furniture's approach pose (the middle of its front):
#: object -> (left on, where in it (u, v; v > 0 away from the approach), put away in).
OUT_OF_REACH = {
    # The far end and back of the sofa seat; put away behind the cupboard door, which the wall beside it
    # lets be pulled open only partway from one stance.
    "bowl_1": ("sofa_seat", (0.68, 0.2), "cupboard_shelf_1"),
    # The far side of the dining table; too big to sit between the tray's rims, it rides on them.
    "baseball_glove_1": ("dining_table_top", (0.48, 0.22), "sofa_seat"),
    # The back of the counter's end by the sink: from a stance close to the counter, the elbow would
    # push against its edge while the hand lowers the orange onto the tray.
    "orange_1": ("counter_top", (0.56, 0.18), "dining_table_top"),
}


@pytest.mark.parametrize("obj", list(OUT_OF_REACH))
def test_objects_out_of_reach_of_the_approach_pose_are_tidied_from_a_stance(obj, tmp_path) -> None:
    start, (u, v), goal = OUT_OF_REACH[obj]
    env = HomeEnv()
    try:
        r = env.home.region(start)
        env.place({obj: (r.to_world(u, v, r.floor_z + env.home.object(obj).kind.half_height + 0.002), r.yaw)})
        env.forward()
        env.settle(0.5)
        result = tidy_in_sim(env, task_from_sim(env, {obj: [(goal, 1.0)]}), tmp_path)
        assert result.succeeded, (result.trace, result.checks)
        assert all(checks.placed_checks(env, obj, env.home.region(goal), round_=False).values())
        # Picked from a stance, not from the approach pose.
        approach = env.home.furniture_by_id(r.furniture).approach
        picked = next(e for e in result.log if e["event"] == "action_end" and e["action"] == "pick")
        assert math.dist(picked["base"][:2], approach[:2]) > 0.2, picked["base"]
        if goal.startswith("cupboard"):
            assert checks.door_shut(env, "cupboard_door")
    finally:
        env.close()


def test_a_pinch_beside_the_base_on_the_side_without_room_goes_by_way_of_the_front(tmp_path) -> None:
    """A remote at the far end of the entrance shelf, by the wall, lying across the shelf: from the stance
    beside the shelf's end the arm unfolds to the side with room (away from the wall), and the one straight
    line from there to over the remote, the wrist turning across it, left the arm's range: two missed
    grasps, then a pick from the front that left it off the tray. Now the hand goes out in front of the
    shoulder first, then over it."""
    env = HomeEnv()
    try:
        r = env.home.region("entrance_shelf_top")
        h = env.home.object("remote_1").kind.half_height
        env.place({"remote_1": (r.to_world(0.378, 0.072, r.floor_z + h + 0.002), 3.075)})
        env.forward()
        env.settle(0.5)
        result = tidy_in_sim(env, task_from_sim(env, {"remote_1": [("tv_stand_top", 1.0)]}), tmp_path)
        assert result.succeeded, (result.trace, result.checks)
        picks = [e for e in result.log if e["event"] == "action_end" and e["action"] == "pick"]
        assert [e["outcome"] for e in picks] == ["succeeded"], picks
        assert all(checks.placed_checks(env, "remote_1", env.home.region("tv_stand_top"), round_=False).values())
    finally:
        env.close()


def test_a_missed_grasp_leaves_the_object_where_it_can_be_picked_again(tmp_path) -> None:
    """A knife far out on the coffee table, within the arm's reach by IK from the table's approach pose:
    after one missed grasp (a forced perception error) the hand pinching it there stopped a centimetre
    above it, again and again, and tucking from there dragged it off the table. Now a hand that let go
    rises off the table before it tucks, and the next attempt comes from another stance."""
    env = HomeEnv()
    try:
        z = env.home.region("coffee_table_top").floor_z + env.home.object("knife_1").kind.half_height + 0.002
        env.place({"knife_1": ((5.968, 1.929, z), 0.0)})
        env.forward()
        env.settle(0.5)
        result = tidy_in_sim(env, task_from_sim(env, {"knife_1": [("counter_top", 1.0)]}), tmp_path, forced={"grasp": 1})
        assert result.succeeded, (result.trace, result.checks)
        picks = [e for e in result.log if e["event"] == "action_end" and e["action"] == "pick"]
        outcomes = [e["outcome"] for e in picks]
        assert outcomes[0] == "execution_failed" and outcomes[-1] == "succeeded" and len(outcomes) <= 3, outcomes
    finally:
        env.close()
