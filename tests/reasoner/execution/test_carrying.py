"""Carrying and handling in real MuJoCo physics: what stands on the tray stays there while the arm
moves, the robot stands off from furniture where its base has room, and a hand pointing down goes
over to the tray before it goes down to it."""
from __future__ import annotations

import math

import numpy as np
import pytest

from reasoner.execution import checks
from reasoner.execution.handling import STANDOFF_NEAR, Hand
from reasoner.execution.motions import actuation, arm, base, grasping, kinematics
from sim import robot
from sim.env import HomeEnv


@pytest.fixture()
def env():
    e = HomeEnv()
    yield e
    e.close()


def _tray_spot(env: HomeEnv, obj: str) -> np.ndarray:
    """Where ``obj`` stands upright on the tray's spot (its centre)."""
    h = env.home.object(obj).kind.half_height
    return np.array(kinematics.base_point(env.base_pose(), grasping.TRAY[0], grasping.TRAY[1],
                                          grasping.TRAY_TOP + h + 0.002))


def _record(env: HomeEnv, what) -> list:
    """``what(env)`` after every physics step from now on."""
    out: list = []
    real_step = env.step

    def step(n: int = 1) -> None:
        for _ in range(n):
            real_step(1)
            out.append(what(env))
    env.step = step  # type: ignore[method-assign]
    return out


def test_a_tall_bottle_on_the_tray_stays_upright_while_the_arm_tucks(env) -> None:
    """Folding the arm overhead and swinging it to the middle shook a lightly damped base by 2 cm each
    way, and a bottle just set on the tray slid over its side rim (seed 1's bottle off the TV stand:
    'not on the tray on its resting face'). The base now holds still as a wheeled base does."""
    env.set_base_pose(7.6, 5.7, math.pi)
    env.forward()
    arm.tuck(env)
    at = _tray_spot(env, "bottle_1")
    h = env.home.object("bottle_1").kind.half_height
    # The hand where it has let go of a bottle held from the side and risen clear of its top.
    assert arm.reach(env, at + np.array([0.0, 0.0, h + 0.045]), 0.8, pitch=0.0) < 0.03
    actuation.gripper(env, robot.GRIPPER_OPEN, 0.1)
    env.place({"bottle_1": (tuple(at), math.pi)})
    env.forward()
    env.settle(0.3)
    assert checks.upright(env, "bottle_1")
    shake = _record(env, lambda e: e.base_pose()[:2])
    arm.tuck(env)
    env.settle(0.3)
    moved = float(np.linalg.norm(env.object_pose("bottle_1")[0][:2] - at[:2]))
    spread = float(np.ptp(np.array(shake), axis=0).max())
    assert checks.upright(env, "bottle_1") and moved < 0.02, (moved, spread)
    assert spread < 0.02, spread  # 3.3 cm each way before


def test_the_stand_off_from_the_desk_beside_the_bookshelf_is_shifted_sideways(env) -> None:
    """Straight back from the desk's work pose beside the bookshelf there is room for 12 cm only:
    lowering a banana from there to the tray, the forearm came down on the desk top. The robot now
    stands off at least ``STANDOFF_NEAR`` back, shifted along the desk."""
    work = (7.637, 3.2, -math.pi / 2)
    pose = Hand(env).standoff(work)
    u, v, _ = kinematics.to_base(work, (pose[0], pose[1], 0.0))
    assert -u >= STANDOFF_NEAR - 1e-6 and abs(v) > 0.0, (u, v)
    assert base.free_at(env, pose[0], pose[1])
    straight = kinematics.base_point(work, -STANDOFF_NEAR, 0.0, 0.0)
    assert not base.free_at(env, straight[0], straight[1])  # the case this covers: straight back is blocked


def test_a_hand_pointing_down_goes_over_to_the_tray_before_it_goes_down(env) -> None:
    """From high over the counter to the tray, the straight line down ran the fingers over the
    counter's edge. The hand now goes over at the height it holds the object first."""
    env.set_base_pose(2.894, 4.8, math.pi / 2)
    env.forward()
    env.settle(0.5)
    counter = env.home.region("counter_top")
    start = (2.891, 5.627, counter.floor_z + 0.17)
    assert arm.reach(env, start, 1.0, pitch=math.pi / 2) < 0.03
    target, closing = grasping.tray_point(env, 0.01, 0.014), env.base_pose()[2] + math.pi / 2
    path = _record(env, lambda e: e.grasp_site_pose()[0].copy())
    assert grasping.set_down_from_above(env, target, closing, robot.GRIPPER_OPEN)
    over_counter = [p for p in path if checks.in_region(counter, (p[0], p[1], counter.floor_z + 0.01))]
    assert over_counter and min(p[2] for p in over_counter) > counter.floor_z + 0.12, \
        min(p[2] for p in over_counter)


@pytest.mark.parametrize("obj", ["backpack_1", "handbag_1", "laptop_1", "book_1", "bowl_1"])
def test_the_fingers_pinching_a_carried_object_keep_clear_of_the_torso(env, obj) -> None:
    """A backpack lies on the tray's rims with its 18 cm across the fingers along the base: set 3 mm
    from the plate's back edge, the hand that came down to take it off again met the torso column with
    its rear finger ('could not take backpack_1 from the tray'). Wherever a top grasp closes along the
    base, the object now lies far enough ahead for that finger."""
    from reasoner.execution import grasps
    from reasoner.execution.free_place import geometry_of

    shape, size = geometry_of(env, obj, {})
    grasp = grasps.choose_grasp(shape, size)
    assert grasp.top, grasp
    point, closing = Hand(env).tray_target(shape, size, grasp)
    u, _, _ = kinematics.to_base(env.base_pose(), point)
    rear = u - (grasp.opening + robot.FINGER_OUTER) * abs(math.cos(closing - env.base_pose()[2]))
    assert rear >= robot.TORSO_FRONT + 0.005, (u, rear)
