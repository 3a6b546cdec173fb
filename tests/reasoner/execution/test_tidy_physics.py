"""Whole tidy runs in MuJoCo physics (real planner, real state machine, real executor), each checked in
the physics state afterwards: recovery from a missed grasp and a stuck door, the fallback when the
preferred spot turns out to be full, and several objects of different classes in one plan."""
from __future__ import annotations

import math

import pytest

from reasoner.execution import checks
from reasoner.execution.free_place import free_place_point
from reasoner.execution.sim_task import fill_region, task_from_sim, tidy_in_sim
from reasoner.execution.statemachine import Outcome
from sim.env import HomeEnv

FRIDGE_FIRST = [("fridge_shelf_1", 0.7), ("fridge_shelf_2", 0.2), ("dining_table_top", 0.1)]


def _env(placements: dict[str, tuple]) -> HomeEnv:
    """A home with each object standing in a region at (u, v) in the region's axes (and yaw), at rest."""
    env = HomeEnv()
    put = {}
    for obj, (region_id, u, v, *yaw) in placements.items():
        r = env.home.region(region_id)
        put[obj] = (r.to_world(u, v, r.floor_z + env.home.object(obj).kind.half_height + 0.002), (yaw or [0.0])[0])
    env.place(put)
    env.forward()
    env.settle(0.5)
    return env


def _steps(result) -> list[tuple[str, tuple[str, ...], Outcome]]:
    return [(e.step.action, e.step.args, e.outcome) for e in result.trace]


@pytest.fixture(scope="module")
def recovered(tmp_path_factory):
    """One grasp miss and one stuck door, injected at the first attempt of each."""
    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08)})
    try:
        result = tidy_in_sim(env, task_from_sim(env, {"bottle_1": FRIDGE_FIRST}),
                             tmp_path_factory.mktemp("recover"), forced={"grasp": 1, "door": 1})
        yield env, result
    finally:
        env.close()


def test_missed_grasp_and_stuck_door_are_recovered_in_physics(recovered) -> None:
    env, result = recovered
    assert result.injected == ["grasp", "door"]
    steps = [(a, o) for a, _, o in _steps(result)]
    # The planned-up-front recovery branches ran: re-perceive and grasp again, re-grip and pull again.
    assert steps[1:4] == [("pick", Outcome.EXECUTION_FAILED), ("perceive", Outcome.SUCCEEDED),
                          ("pick", Outcome.SUCCEEDED)]
    i = steps.index(("open", Outcome.EXECUTION_FAILED))
    assert steps[i + 1:i + 3] == [("regrasp-handle", Outcome.SUCCEEDED), ("open", Outcome.SUCCEEDED)]
    assert result.succeeded, (steps, result.checks)
    # Read back from the physics state here, not from the executor's verdict.
    assert checks.resting_in(env, "bottle_1", env.home.region("fridge_shelf_1"))
    assert env.door_angle("fridge_door") < checks.DOOR_SHUT


def test_action_log_records_the_failures_and_their_outcomes(recovered) -> None:
    _, result = recovered
    ends = [r for r in result.log if r["event"] == "action_end"]
    assert [r["outcome"] for r in ends if r["action"] == "pick"] == ["execution_failed", "succeeded"]
    assert any(r["action"] == "open" and "did not open" in r["note"] for r in ends)
    assert result.files["mcap"].stat().st_size > 0


def test_full_preferred_shelf_falls_back_to_the_next_candidate(tmp_path) -> None:
    # The KB believes shelf 1 free (so the plan puts the bottle there), but in the home a cake, bowls
    # and more leave no room for it: the place finds it so, and the fallback branch takes shelf 2.
    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08)})
    try:
        filled = fill_region(env, "fridge_shelf_1", "bottle_1", keep=["bottle_1"])
        assert filled[:2] == ["cake_1", "bowl_1"] and free_place_point(env, "fridge_shelf_1", "bottle_1") is None
        result = tidy_in_sim(env, task_from_sim(env, {"bottle_1": FRIDGE_FIRST}), tmp_path)
        places = [(args[2], o) for a, args, o in _steps(result) if a == "place"]
        assert places == [("fridge_shelf_1", Outcome.PRECONDITION_FAILED), ("fridge_shelf_2", Outcome.SUCCEEDED)]
        assert result.succeeded, result.checks
        assert checks.resting_in(env, "bottle_1", env.home.region("fridge_shelf_2"))
        assert all(checks.in_region(env.home.region("fridge_shelf_1"), env.object_pose(o)[0])
                   for o in filled)  # nothing was pushed out to make room
        assert env.door_angle("fridge_door") < checks.DOOR_SHUT
    finally:
        env.close()


def test_three_objects_of_three_classes_are_tidied_in_one_run(tmp_path) -> None:
    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08), "cup_1": ("desk_top", 0.0, -0.15),
                "wine_glass_1": ("tv_stand_top", 0.2, -0.05)})
    try:
        goals = {"bottle_1": "fridge_shelf_1", "cup_1": "dining_table_top", "wine_glass_1": "counter_top"}
        task = task_from_sim(env, {"bottle_1": FRIDGE_FIRST,
                                   "cup_1": [("dining_table_top", 0.8), ("counter_top", 0.2)],
                                   "wine_glass_1": [("counter_top", 0.9), ("dining_table_top", 0.1)]})
        result = tidy_in_sim(env, task, tmp_path)
        assert [s.split("(")[0] for s in result.plan].count("pick") == 3
        assert result.succeeded, (_steps(result), result.checks)
        for obj, region in goals.items():
            assert checks.resting_in(env, obj, env.home.region(region)), obj
        assert math.degrees(env.door_angle("fridge_door")) < 3
    finally:
        env.close()


def test_an_object_that_cannot_be_picked_does_not_stop_the_others(tmp_path) -> None:
    """Every grasp of the first object picked misses (forced perception errors): after PICK_ATTEMPTS
    failed picks it is left where it is and a replan tidies the other; the other taken from its spot, it
    gets a second round of picks, last (here the misses forced are spent: it is tidied too)."""
    from reasoner.execution.sim_task import PICK_ATTEMPTS

    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08), "cup_1": ("coffee_table_top", 0.25, -0.08)})
    places = [("dining_table_top", 0.9), ("counter_top", 0.1)]
    try:
        task = task_from_sim(env, {"bottle_1": places, "cup_1": places})
        result = tidy_in_sim(env, task, tmp_path, forced={"grasp": PICK_ATTEMPTS})
        picks = [e for r in result.runs for e in r.trace if e.step.action == "pick"]
        first = picks[0].step.args[1]
        other = ({"bottle_1", "cup_1"} - {first}).pop()
        assert [e.step.args[1] for e in picks[:PICK_ATTEMPTS + 1]] == [first] * PICK_ATTEMPTS + [other]
        assert all(e.outcome is not Outcome.SUCCEEDED for e in picks[:PICK_ATTEMPTS])
        assert picks[-1].step.args[1] == first and picks[-1].outcome is Outcome.SUCCEEDED, _steps(result)
        assert result.succeeded and all(result.checks.values()), result.checks
        assert all(any(k.startswith(f"{i} at rest in ") for k in result.checks) for i in (first, other))
    finally:
        env.close()


def test_an_object_that_cannot_be_picked_for_good_is_left_after_its_second_round(tmp_path, monkeypatch) -> None:
    """Every grasp of one object misses, whatever is taken from beside it: two rounds of PICK_ATTEMPTS
    (the second after the other object went), then it is left where it is."""
    from reasoner.execution import handling
    from reasoner.execution.sim_task import PICK_ATTEMPTS

    take = handling.Hand.take
    monkeypatch.setattr(handling.Hand, "take",  # a hand that never closes on the bottle
                        lambda self, item, *a, **k: item != "bottle_1" and take(self, item, *a, **k))
    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08), "cup_1": ("coffee_table_top", 0.25, -0.08)})
    try:
        task = task_from_sim(env, {"bottle_1": [("dining_table_top", 0.9)], "cup_1": [("dining_table_top", 0.9)]})
        result = tidy_in_sim(env, task, tmp_path)
        picks = [(e.step.args[1], e.outcome) for r in result.runs for e in r.trace if e.step.action == "pick"]
        assert sum(o is not Outcome.SUCCEEDED for i, o in picks if i == "bottle_1") == 2 * PICK_ATTEMPTS
        assert result.checks["cup_1 at rest in dining_table_top"] and not result.succeeded
        assert checks.in_region(env.home.region("coffee_table_top"), env.object_pose("bottle_1")[0])
    finally:
        env.close()


def test_an_item_crowded_by_another_is_picked_once_that_is_tidied(tmp_path) -> None:
    """An orange at the back of the TV stand with a baseball glove in front of it, both left there: the
    plan takes the orange first (its goal is nearer) and the hand cannot get at it; once the glove is
    tidied, the orange's second round of picks gets it."""
    env = HomeEnv()
    env.place({"orange_1": ((6.762, 5.895, 0.5405), -2.235), "baseball_glove_1": ((6.722, 5.716, 0.5505), 3.103)})
    env.forward()
    env.settle(0.5)
    try:
        task = task_from_sim(env, {"orange_1": [("coffee_table_top", 1.0)],
                                   "baseball_glove_1": [("dining_table_top", 1.0)]})
        result = tidy_in_sim(env, task, tmp_path)
        picks = [(e.step.args[1], e.outcome) for r in result.runs for e in r.trace if e.step.action == "pick"]
        assert picks[0] == ("orange_1", Outcome.EXECUTION_FAILED), picks  # crowded: the premise of the test
        glove = picks.index(("baseball_glove_1", Outcome.SUCCEEDED))
        assert ("orange_1", Outcome.SUCCEEDED) in picks[glove:], picks
        assert result.succeeded, result.checks
    finally:
        env.close()


def test_an_object_knocked_onto_the_floor_does_not_stop_the_others(tmp_path, monkeypatch) -> None:
    """The first grasp knocks its object off the table onto the floor (as a top grasp can do to a soft
    toy): the re-perception does not find it in its region, and the replan leaves it (no region to plan
    it from) and tidies the other object."""
    from reasoner.execution.mujoco_executor import MujocoExecutor

    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08), "cup_1": ("coffee_table_top", 0.25, -0.08)})
    real_pick = MujocoExecutor.pick
    knocked: list[str] = []

    def pick(self, robot, item, spot, location):
        if not knocked:
            knocked.append(item)
            env.place({item: ((5.0, 1.2, env.home.object(item).kind.half_height + 0.01), 0.0)})
            env.forward()
            env.settle(0.3)
            return Outcome.EXECUTION_FAILED
        return real_pick(self, robot, item, spot, location)

    monkeypatch.setattr(MujocoExecutor, "pick", pick)
    try:
        task = task_from_sim(env, {"bottle_1": [("dining_table_top", 0.9)], "cup_1": [("dining_table_top", 0.9)]})
        result = tidy_in_sim(env, task, tmp_path)
        (fallen,) = knocked
        other = ({"bottle_1", "cup_1"} - {fallen}).pop()
        assert len(result.runs) == 2, _steps(result)
        assert checks.resting_in(env, other, env.home.region("dining_table_top")), _steps(result)
        assert result.checks[f"{other} at rest in dining_table_top"]
        assert not result.checks[f"{fallen} at rest in its goal"] and not result.succeeded
    finally:
        env.close()


def test_an_object_with_no_place_left_is_put_back_and_the_others_tidied(tmp_path) -> None:
    """The bottle's one candidate, the TV stand, turns out full once the robot has it on its tray: the
    replan has nowhere to put it, so the robot sets it back where it was found (reported as not
    tidied) and still tidies the cup."""
    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08), "cup_1": ("coffee_table_top", 0.25, -0.08)})
    try:
        fill_region(env, "tv_stand_top", "bottle_1", keep=["bottle_1", "cup_1"])
        task = task_from_sim(env, {"bottle_1": [("tv_stand_top", 0.9)], "cup_1": [("dining_table_top", 0.9)]})
        result = tidy_in_sim(env, task, tmp_path)
        assert checks.resting_in(env, "cup_1", env.home.region("dining_table_top")), _steps(result)
        assert checks.resting_in(env, "bottle_1", env.home.region("coffee_table_top")), _steps(result)
        assert result.checks["cup_1 at rest in dining_table_top"]
        back = [k for k in result.checks if k.startswith("bottle_1 put back on coffee_table_top")]
        assert back and not result.checks[back[0]] and not result.succeeded
    finally:
        env.close()


def test_a_door_to_end_shut_is_shut_when_nothing_can_be_tidied(tmp_path) -> None:
    """The fridge stands open and is to end shut; the one object cannot be picked up (every grasp
    misses): the robot gives up on it and still shuts the fridge, by a last plan of its own."""
    from reasoner.execution.motions.doors import DOOR_OPEN
    from reasoner.execution.sim_task import PICK_ATTEMPTS

    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08)})
    try:
        env.set_door("fridge_door", DOOR_OPEN)  # as open as the robot leaves it when it opens it
        env.forward()
        task = task_from_sim(env, {"bottle_1": FRIDGE_FIRST}, close=["fridge_door"])
        result = tidy_in_sim(env, task, tmp_path, forced={"grasp": 3 * PICK_ATTEMPTS})
        assert [a for a, _, _ in _steps(result)][-2:] == ["move-to", "close"], _steps(result)
        assert env.door_angle("fridge_door") < checks.DOOR_SHUT and result.checks["fridge_door shut"]
        assert not result.checks["bottle_1 at rest in its goal"] and not result.succeeded
        assert (tmp_path / "shut_doors" / "plan.txt").exists()
    finally:
        env.close()


def test_a_stance_the_item_could_not_be_brought_onto_the_tray_from_is_tried_last(tmp_path, monkeypatch) -> None:
    """A backpack on a crowded desk (as a random multi-object episode of tidy_all left it): the arm takes
    it up from the stance in front of it but cannot bring it onto the tray (there the forearm came down
    on the desk; here the first try is made to fail the same way), and sets it back. The next attempt
    goes from another stance, as after a missed grasp (from the same one, all three attempts failed
    alike in that episode), and the backpack is tidied."""
    from reasoner.execution.handling import Hand

    real = Hand.onto_tray
    tries: list[int] = []

    def onto_tray(self, item, *args):
        tries.append(1)
        return False if len(tries) == 1 else real(self, item, *args)
    monkeypatch.setattr(Hand, "onto_tray", onto_tray)
    env = _env({})
    try:
        env.place({"apple_1": ((7.881, 1.728, 0.78), 2.4771), "potted_plant_1": ((7.643, 1.875, 0.89), -2.6035),
                   "potted_plant_2": ((7.648, 2.645, 0.89), 2.5591), "mouse_1": ((7.808, 2.674, 0.758), 1.7504),
                   "keyboard_1": ((7.671, 2.13, 0.755), -0.0277), "backpack_1": ((7.683, 2.404, 0.91), -0.2859)})
        env.forward()
        env.settle(0.5)
        result = tidy_in_sim(env, task_from_sim(env, {"backpack_1": [("sofa_seat", 0.9)]}), tmp_path)
        picks = [r for r in result.log if r.get("action") == "pick" and r["event"] == "action_end"]
        assert picks[0]["outcome"] == "postcondition_failed" and "not on the tray" in picks[0]["note"]
        assert math.dist(picks[1]["base"][:2], picks[0]["base"][:2]) > 0.08  # not the same stance again
        assert picks[-1]["outcome"] == "succeeded"
        assert result.succeeded and checks.resting_in(env, "backpack_1", env.home.region("sofa_seat"))
    finally:
        env.close()


def test_an_item_that_fell_off_the_tray_is_no_longer_carried() -> None:
    """The bottle slides off the tray on the way (onto the floor): taking it "from the tray" at the start
    of the next plan fails and the robot no longer counts it as carried, so that plan can pick up
    another object instead of asking for the tray, emptied, again and again."""
    from reasoner.execution.mujoco_executor import TRAY_SPOT, MujocoExecutor

    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08)})
    try:
        ex = MujocoExecutor(env)
        assert ex.move_to("robot", "start", "coffee_table") is Outcome.SUCCEEDED
        assert ex.pick("robot", "bottle_1", "coffee_table_top", "coffee_table") is Outcome.SUCCEEDED
        assert ex.carrying == "bottle_1" and ex.pick("robot", "bottle_1", TRAY_SPOT, "start") is Outcome.SUCCEEDED
        env.place({"bottle_1": ((5.0, 1.2, 0.14), 0.0)})  # off the tray, on the floor
        env.forward()
        env.settle(0.3)
        assert ex.pick("robot", "bottle_1", TRAY_SPOT, "start") is Outcome.EXECUTION_FAILED
        assert ex.carrying is None
        # The state machine's recovery for a failed pick looks again: not on the tray, so replan.
        assert ex.perceive("robot", "bottle_1", TRAY_SPOT, "start") is Outcome.PRECONDITION_FAILED
    finally:
        env.close()


def test_an_item_fallen_off_the_tray_between_plans_is_given_up_and_the_others_tidied(tmp_path, monkeypatch) -> None:
    """The bottle's one place, the TV stand, is full: the robot keeps it on its tray and replans. Before
    the next plan takes it "from the tray", it slides off onto the floor. That step fails, its
    re-perception says the tray is empty, and the plan after leaves the bottle (on the floor: no
    region) instead of asking the emptied tray for it again plan after plan; the cup is tidied."""
    from reasoner.execution.mujoco_executor import TRAY_SPOT, MujocoExecutor

    env = _env({"bottle_1": ("coffee_table_top", 0.0, -0.08), "cup_1": ("coffee_table_top", 0.25, -0.08)})
    real_pick = MujocoExecutor.pick
    dropped: list[str] = []

    def pick(self, robot, item, spot, location):
        if spot == TRAY_SPOT and not dropped:
            dropped.append(item)
            env.place({item: ((4.6, 3.2, env.home.object(item).kind.half_height + 0.01), 0.0)})
            env.forward()
            env.settle(0.3)
        return real_pick(self, robot, item, spot, location)

    monkeypatch.setattr(MujocoExecutor, "pick", pick)
    try:
        fill_region(env, "tv_stand_top", "bottle_1", keep=["bottle_1", "cup_1"])
        task = task_from_sim(env, {"bottle_1": [("tv_stand_top", 0.9)], "cup_1": [("dining_table_top", 0.9)]})
        result = tidy_in_sim(env, task, tmp_path)
        assert dropped == ["bottle_1"], _steps(result)
        assert checks.resting_in(env, "cup_1", env.home.region("dining_table_top")), _steps(result)
        assert result.checks["cup_1 at rest in dining_table_top"] and not result.succeeded
        from_tray = [e for e in result.trace if e.step.action == "pick" and e.step.args[2] == TRAY_SPOT
                     and e.outcome is not Outcome.SUCCEEDED]
        assert len(from_tray) == 1, _steps(result)
    finally:
        env.close()


@pytest.mark.parametrize("obj,u,v", [("bottle_1", 0.0, 0.0), ("vase_1", 0.3, 0.1)])
def test_a_tall_object_taken_off_the_counter_comes_onto_the_tray_upright(tmp_path, obj, u, v) -> None:
    """Held from the side near its top and lifted clear of the counter, a bottle or a vase hangs far
    below the hand. Coming in to the tray with the arm folded, the forearm came down onto it and
    tipped it over in the hand: every pick off the counter failed ("not on the tray on its resting
    face"). Now the first pick brings it onto the tray upright, and it is tidied."""
    env = _env({obj: ("counter_top", u, v)})
    try:
        result = tidy_in_sim(env, task_from_sim(env, {obj: [("sofa_seat", 0.9)]}), tmp_path)
        picks = [r for r in result.log if r.get("action") == "pick" and r["event"] == "action_end"]
        assert picks[0]["outcome"] == "succeeded", picks[0]
        assert result.succeeded and checks.resting_in(env, obj, env.home.region("sofa_seat"))
    finally:
        env.close()


@pytest.mark.parametrize("obj,goal", [("apple_1", "fridge_shelf_1"), ("orange_1", "bookshelf_level_1")])
def test_a_ball_goes_onto_a_low_shelf_with_the_elbow_that_reaches(tmp_path, obj, goal) -> None:
    """Held low to go in under the shelf above, the elbow bent down runs out of reach short of the
    approach pose for a ball on the fridge's lowest shelf or the bookshelf's: the other elbow is tried
    (before, both were 'cannot reach', and the ball went back where it was found)."""
    env = _env({obj: ("coffee_table_top", 0.0, -0.08)})
    try:
        result = tidy_in_sim(env, task_from_sim(env, {obj: [(goal, 1.0)]}), tmp_path)
        assert result.checks.get(f"{obj} at rest in {goal}") and result.succeeded, (result.checks, _steps(result))
    finally:
        env.close()
