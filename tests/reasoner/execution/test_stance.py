"""Where the base stands (pure geometry over the home's footprints, checked against MuJoCo's own
kinematics where it models the arm): stances around furniture, and door stances with the arm clear
of the panel."""
from __future__ import annotations

import math

import numpy as np
import pytest

from reasoner.execution.motions import base, doors, kinematics, stance
from sim import robot
from sim.env import HomeEnv


@pytest.fixture(scope="module")
def env():
    e = HomeEnv()
    yield e
    e.close()


def _facing(pose, yaw: float) -> bool:
    return abs(math.remainder(pose[2] - yaw, 2 * math.pi)) < 1e-3


def test_a_point_at_the_far_side_of_a_table_is_reached_from_the_far_side(env) -> None:
    table = env.home.region("dining_table_top")
    point = table.to_world(0.48, 0.3, table.floor_z + 0.05)  # the far right corner, seen from the approach
    approach = env.home.furniture_by_id("dining_table").approach
    assert kinematics.solve_level(approach, point, pitch=math.pi / 2) is None  # out of reach from there
    poses = stance.stances(env, table, point, near=approach)
    assert poses and all(base.free_at(env, x, y) for x, y, _ in poses)
    first = poses[0]
    assert _facing(first, approach[2] + math.pi)  # from the table's far side, facing back at it
    assert kinematics.solve_level(first, point, pitch=math.pi / 2) is not None


def test_a_sofa_is_reached_only_over_its_front_and_a_cabinet_level_through_its_front(env) -> None:
    # The sofa's armrests and backrest rise beside its seat; a cabinet level has walls and a shelf above.
    for region_id, furniture in (("sofa_seat", "sofa"), ("cupboard_shelf_2", "cupboard"), ("bookshelf_level_3", "bookshelf")):
        region = env.home.region(region_id)
        approach = env.home.furniture_by_id(furniture).approach
        end = region.to_world(region.half_extents[0] - 0.05, 0.0, region.floor_z)
        poses = stance.stances(env, region, end, near=approach)
        assert poses, region_id
        assert all(_facing(p, approach[2]) for p in poses), region_id
    # Along the sofa: straight in front of the point at its end, not at the sofa's middle.
    sofa = env.home.region("sofa_seat")
    end = sofa.to_world(0.7, 0.0, sofa.floor_z)
    x, y, _ = stance.stances(env, sofa, end)[0]
    assert math.hypot(x - end[0], y - (env.home.furniture_by_id("sofa").approach[1])) < 0.15


def test_the_arm_over_the_floor_matches_mujoco(env) -> None:
    pose, target = (2.4, 2.45, math.pi / 2), (2.2, 3.1, 0.95)
    q = kinematics.solve_level(pose, target)
    assert q is not None
    env.set_base_pose(*pose)
    env.set_torso(q[0])
    env.set_arm(q[1:])
    env.forward()
    shoulder, elbow, wrist = kinematics.arm_on_floor(pose, q)
    names = ("shoulder_pan_link", "elbow_flex_link", "wrist_flex_link")
    for point, body in zip((shoulder, elbow, wrist), names):
        assert np.linalg.norm(env.data.body(body).xpos[:2] - point) < 1e-6, body


def test_segment_distance() -> None:
    assert kinematics.segment_distance((0, 0), (1, 1), (0, 1), (1, 0)) == 0.0  # they cross
    assert kinematics.segment_distance((0, 0), (1, 0), (0, 0.5), (1, 0.5)) == pytest.approx(0.5)
    assert kinematics.segment_distance((0, 0), (1, 0), (2, 1), (3, 1)) == pytest.approx(math.sqrt(2))


def test_a_cupboard_beside_a_wall_opens_in_two_pulls(env) -> None:
    # From the stance for the shut door, the elbow would fold past the hand behind the turning panel
    # (in physics the panel then pushes the arm and the grip slips at about 37 deg); the stance for the
    # angle reached takes it the rest of the way.
    geo = doors.door_geometry(env, "cupboard_door")
    first = geo.outside
    reached = doors.swept_from(geo, first, 0.0)
    assert math.radians(20) < reached < math.radians(60)
    assert base.free_at(env, first[0], first[1])
    second = doors.stance_to_open(env, geo, reached)
    assert doors.swept_from(geo, second, reached) >= math.radians(90)
    hx, hy = geo.hinge
    for x, y, _ in (first, second):  # both outside the panel's sweep
        assert math.hypot(x - hx, y - hy) > env.home.furniture_by_id("cupboard").size[0] + robot.BASE_RADIUS
    # The fridge, with room around it, opens all the way from one stance.
    fridge = doors.door_geometry(env, "fridge_door")
    assert doors.swept_from(fridge, fridge.outside, 0.0) >= math.radians(90)
