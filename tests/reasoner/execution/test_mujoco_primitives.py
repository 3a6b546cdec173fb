"""Physics primitives of the tidy executor, in real MuJoCo (the full tidy run is not wired up yet)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

from reasoner.execution import checks, grasps
from reasoner.execution.motions import grasping, kinematics
from reasoner.execution.action_log import ActionLog
from reasoner.execution.mujoco_executor import MujocoExecutor
from reasoner.execution.statemachine import Outcome
from sim import robot
from sim.env import HomeEnv


@pytest.fixture()
def env():
    e = HomeEnv()
    region = e.home.region("coffee_table_top")
    h = e.home.object("bottle_1").kind.half_height
    e.place({"bottle_1": (region.to_world(0.0, -0.08, region.floor_z + h + 0.002), 0.0)})
    e.forward()
    e.settle(0.5)
    yield e
    e.close()


def test_region_checks_read_the_physics_state(env) -> None:
    table = env.home.region("coffee_table_top")
    assert checks.objects_in(env, table) == ["bottle_1"]
    assert checks.resting_in(env, "bottle_1", table)
    assert not checks.in_region(env.home.region("fridge_shelf_1"), env.object_pose("bottle_1")[0])
    assert checks.door_shut(env, "fridge_door")


def test_level_ik_matches_mujoco_kinematics(env) -> None:
    base, target = (1.2, 4.8, 1.0), (1.35, 5.4, 0.585)
    q = kinematics.solve_level(base, target)
    assert q is not None
    env.set_base_pose(*base)
    env.set_torso(q[0])
    env.set_arm(q[1:])
    env.forward()
    site, rot = env.grasp_site_pose()
    assert np.linalg.norm(site - target) < 1e-6
    assert rot[2, 2] > 0.999  # the hand is level: a held bottle stays upright


def test_drive_and_grasp_under_physics(env, tmp_path) -> None:
    log = ActionLog(tmp_path / "actions.mcap")
    ex = MujocoExecutor(env, log=log)
    assert ex.move_to("robot", "start", "coffee_table") is Outcome.SUCCEEDED
    x, y, _ = env.base_pose()
    assert abs(x - 6.0) < 0.05 and abs(y - 1.45) < 0.05
    seen, _ = env.object_pose("bottle_1")
    grasp = grasps.choose_grasp("cylinder", (0.07, 0.25))
    assert grasping.grasp_at(env, "bottle_1", seen + [0.0, 0.0, grasp.hold], 0.125, grasp.opening, grasp.close)
    assert env.held == "bottle_1"
    log.close()
    msgs = [json.loads(m.ros_msg.data) for m in read_ros2_messages(str(tmp_path / "actions.mcap"), topics=["/tidy/actions"])]
    assert [m["event"] for m in msgs] == ["action_start", "action_end"] and msgs[1]["outcome"] == "succeeded"


def test_injected_grasp_miss_is_a_physical_miss(env) -> None:
    ex = MujocoExecutor(env, forced={"grasp": 1})
    env.set_base_pose(*env.home.furniture_by_id("coffee_table").approach)
    env.forward()
    assert ex.pick("robot", "bottle_1", "coffee_table_top", "coffee_table") is Outcome.EXECUTION_FAILED
    assert env.held is None and ex.injected == ["grasp"]
    assert checks.in_region(env.home.region("coffee_table_top"), env.object_pose("bottle_1")[0])
    env.set_gripper(robot.GRIPPER_OPEN)


@pytest.mark.parametrize("depth", [0.04, 0.12, 0.15, 0.16, 0.175, 0.184])
def test_what_is_set_on_the_tray_keeps_clear_of_its_front_rim_and_the_torso(env, depth) -> None:
    """An object set down on the tray keeps ``TRAY_MARGIN`` from the torso and the front rim, or half the
    room left where it nearly fills the tray's depth: a 16 cm pot set 3 mm from the front rim came down
    with its edge on the rim (the hand and the base are a few millimetres off) and tipped back against
    the torso, where the hand could not close around it again."""
    x, y, yaw = env.base_pose()
    point = grasping.tray_point(env, 0.1, 0.05, depth=depth)
    u = np.cos(yaw) * (point[0] - x) + np.sin(yaw) * (point[1] - y)
    room = min(grasping.TRAY_MARGIN, (grasping.TRAY_FRONT - grasping.TRAY_BACK - depth) / 2)
    assert u - depth / 2 - grasping.TRAY_BACK >= room - 1e-9
    assert grasping.TRAY_FRONT - (u + depth / 2) >= room - 1e-9
