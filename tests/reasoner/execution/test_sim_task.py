"""Sim tidy tasks (real planner) and the door actions under physics (real MuJoCo)."""
from __future__ import annotations

import math

import pytest

from reasoner.execution.mujoco_executor import OPENED, MujocoExecutor
from reasoner.execution.sim_task import task_from_sim
from reasoner.execution.statemachine import Outcome, compile_plan
from reasoner.planning.solve import plan_task
from sim.env import HomeEnv


@pytest.fixture()
def env():
    e = HomeEnv()
    r = e.home.region("coffee_table_top")
    h = e.home.object("bottle_1").kind.half_height
    e.place({"bottle_1": (r.to_world(0.0, -0.08, r.floor_z + h + 0.002), 0.0)})
    e.forward()
    yield e
    e.close()


CANDS = {"bottle_1": [("fridge_shelf_1", 0.7), ("fridge_shelf_2", 0.2), ("dining_table_top", 0.1)]}


def test_sim_task_plans_open_place_close(env, tmp_path) -> None:
    task = task_from_sim(env, CANDS)
    out = plan_task(task, tmp_path)
    steps = [(a.name, [out.names.kb(x) for x in a.args]) for a in out.result.actions]
    assert ("open", ["robot", "fridge_door", "fridge"]) in steps
    assert ("place", ["robot", "bottle_1", "fridge_shelf_1", "fridge"]) in steps
    assert steps[-1][0] == "close"


def test_occupied_preferred_spot_plans_the_next_candidate(env, tmp_path) -> None:
    task = task_from_sim(env, CANDS, occupied=["fridge_shelf_1"])
    out = plan_task(task, tmp_path)
    places = [[out.names.kb(x) for x in a.args] for a in out.result.actions if a.name == "place"]
    assert places == [["robot", "bottle_1", "fridge_shelf_2", "fridge"]]
    machine = compile_plan(out.result.actions, task, out.names)
    assert any(s.step.action == "place" and s.step.args[2] == "dining_table_top" for s in machine.states.values())


def test_stuck_door_is_recovered_by_regrasp_and_retry(env) -> None:
    ex = MujocoExecutor(env, forced={"door": 1})
    assert ex.move_to("robot", "start", "fridge") is Outcome.SUCCEEDED
    assert ex.open("robot", "fridge_door", "fridge") is Outcome.EXECUTION_FAILED
    assert env.door_angle("fridge_door") < math.radians(10)  # friction really held it
    assert ex.regrasp_handle("robot", "fridge_door", "fridge") is Outcome.SUCCEEDED
    assert ex.open("robot", "fridge_door", "fridge") is Outcome.SUCCEEDED
    env.settle(1.0)
    assert env.door_angle("fridge_door") > OPENED  # read back from the hinge: it stays open
    assert ex.injected == ["door"]


def test_replanned_task_closes_the_door_the_robot_opened(env, tmp_path) -> None:
    # Replanning after the robot opened the fridge: the door is open now, but was shut at the start,
    # so it must end shut; without close= the planner would rightly leave it as it is.
    env.set_door("fridge_door", math.radians(90))
    env.forward()
    for close, expect in (((), False), (("fridge_door",), True)):
        task = task_from_sim(env, CANDS, close=close)
        out = plan_task(task, tmp_path / str(expect))
        steps = [a.name for a in out.result.actions]
        assert ("open" in steps) is False and ("close" in steps) is expect, steps
