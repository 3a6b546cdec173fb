"""Invariants of the simulated home: the description, the physics of objects and doors, reachability."""
from __future__ import annotations

import csv
import math
from datetime import datetime
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim import furniture as templates
from sim import robot
from sim.env import HomeEnv
from sim.household import Habits, Household
from sim.reach import robot_contacts, solve_reach
from sim.world import load_home

ONTOLOGY_CLASSES = {"Refrigerator", "Cupboard", "Counter", "Sink", "DiningTable", "CoffeeTable", "Sofa", "Bookshelf",
                    "Desk", "TVStand", "EntranceShelf", "Bin", "Shelf", "Table", "Drawer", "Chair"}
CROSSWALK = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "coco80_crosswalk.csv"


@pytest.fixture(scope="module")
def home():
    return load_home()


@pytest.fixture(scope="module")
def settled(home):
    """The home with the household's initial placement, after one second of physics."""
    hh = Household(home, Habits.load(), np.random.default_rng(0))
    hh.settle_initial(datetime(2026, 1, 5, 8, 0))
    env = HomeEnv(home)
    env.place(hh.placements)
    mujoco.mj_forward(env.model, env.data)
    before = env.object_positions()
    env.settle(1.0)
    return env, hh, before


def test_description_is_complete(home):
    assert len(home.coco_classes) == 29
    assert "toaster" not in home.coco_classes
    assert {f.cls for f in home.furniture} <= ONTOLOGY_CLASSES
    required = {"Refrigerator", "Cupboard", "Counter", "Sink", "DiningTable", "CoffeeTable", "Sofa", "Bookshelf",
                "Desk", "TVStand", "EntranceShelf", "Bin"}
    assert required <= {f.cls for f in home.furniture}
    fridge = home.furniture_by_id("fridge")
    assert fridge.door is not None and len(fridge.regions) >= 2
    assert home.furniture_by_id("cupboard").door is not None
    for r in home.regions:
        assert r.relation in ("on_top", "inside") and r.furniture and all(h > 0 for h in r.half_extents)
    # Several instances of common classes.
    assert sum(o.coco == "bottle" for o in home.objects) >= 3


@pytest.mark.skipif(not CROSSWALK.exists(), reason="shared crosswalk not present")
def test_classes_have_commonsense_data(home):
    with open(CROSSWALK) as fh:
        matched = {row["coco_class"] for row in csv.DictReader(fh) if row["hk_match"].strip()}
    assert set(home.coco_classes) <= matched


def test_world_file_agrees_with_templates(home):
    """The regions listed in world.yaml are exactly those the furniture geometry provides."""
    for f in home.furniture:
        tpl = templates.build(f.template, f.size, f.params)
        expected = {f"{f.id}_{r.suffix}": r for r in tpl.regions}
        assert set(expected) == {r.id for r in f.regions}, f.id
        c, s = math.cos(f.pose[2]), math.sin(f.pose[2])
        for r in f.regions:
            e = expected[r.id]
            assert r.kind == e.kind and r.relation == e.relation
            assert np.allclose(r.local_center, e.center, atol=1e-3) and np.allclose(r.half_extents, e.half_extents, atol=1e-3)
            world = (f.pose[0] + c * e.center[0] - s * e.center[1], f.pose[1] + s * e.center[0] + c * e.center[1], e.center[2])
            assert np.allclose(r.center, world, atol=1e-3) and math.isclose(r.yaw, f.pose[2], abs_tol=1e-3)


def test_habits_cover_every_class_and_name_real_regions(home):
    habits = Habits.load()
    assert set(habits.rules) == set(home.coco_classes)
    ids = {r.id for r in home.regions}
    for coco, rules in habits.rules.items():
        for rule in rules:
            assert set(rule["regions"]) <= ids, coco
    # Local rules that contradict commonsense are there.
    assert habits.regions_for("bottle", datetime(2026, 1, 5, 8)).get("fridge_shelf_2", 0) > 0
    assert "tv_stand_top" in habits.support("remote") and "sofa_seat" in habits.support("teddy bear")
    # Time-of-day variation.
    assert habits.regions_for("laptop", datetime(2026, 1, 5, 9)) != habits.regions_for("laptop", datetime(2026, 1, 5, 21))


def _in_region(region, p, tol=0.01) -> bool:
    c, s = math.cos(region.yaw), math.sin(region.yaw)
    dx, dy, dz = p[0] - region.center[0], p[1] - region.center[1], p[2] - region.center[2]
    u, v = c * dx + s * dy, -s * dx + c * dy
    h = region.half_extents
    return abs(u) <= h[0] + tol and abs(v) <= h[1] + tol and abs(dz) <= h[2] + tol


def test_objects_at_rest_on_their_regions(settled, home):
    env, hh, before = settled
    after = env.object_positions()
    moved = np.linalg.norm(after - before, axis=1)
    assert moved.max() < 0.005, [(o.id, m) for o, m in zip(home.objects, moved) if m >= 0.005]
    speed = np.abs(env.data.qvel[env._obj_dadr[:, None] + np.arange(6)]).max()
    assert speed < 0.05
    for o, p in zip(home.objects, after):
        region = home.region(hh.placements[o.id].region_id)
        assert _in_region(region, p), (o.id, region.id)
        assert abs(p[2] - (region.floor_z + o.kind.half_height)) < 0.005, o.id


def test_nothing_interpenetrates(settled):
    env, _, _ = settled
    mujoco.mj_forward(env.model, env.data)
    assert env.penetrations(tolerance=0.002) == []


def _push_door(env: HomeEnv, door_id: str, force: float, seconds: float) -> None:
    """Pull the handle outward (away from the carcass front) for ``seconds``."""
    door = next(d for d in env.home.doors if d.id == door_id)
    f = env.home.furniture_by_id(door.furniture)
    yaw = f.pose[2]
    outward = np.array([math.sin(yaw), -math.cos(yaw), 0.0])  # the front normal of the furniture
    body = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, door.body)
    for _ in range(int(seconds / env.model.opt.timestep)):
        env.data.qfrc_applied[:] = 0
        handle = env.door_handle_pose(door_id)
        hinge = np.array(door.hinge_pos)
        # Pull perpendicular to the panel, as a hand on the handle would.
        radial = handle - hinge
        radial[2] = 0
        tangent = np.cross([0, 0, door.axis[2]], radial / np.linalg.norm(radial))
        direction = tangent if np.dot(tangent, outward) >= 0 or env.door_angle(door_id) > 0.3 else outward
        mujoco.mj_applyFT(env.model, env.data, force * direction, np.zeros(3), handle, body, env.data.qfrc_applied)
        env.step()
    env.data.qfrc_applied[:] = 0


@pytest.mark.parametrize("door_id", ["fridge_door", "cupboard_door"])
def test_door_swings_on_its_hinge_and_stays_shut(door_id):
    env = HomeEnv()
    mujoco.mj_forward(env.model, env.data)
    env.settle(0.5)
    assert abs(env.door_angle(door_id)) < 0.01  # shut, and it stays shut on its own
    door = next(d for d in env.home.doors if d.id == door_id)
    handle0 = env.door_handle_pose(door_id)
    _push_door(env, door_id, force=15.0, seconds=1.5)
    angle = env.door_angle(door_id)
    assert angle > 0.6, angle  # it swung open...
    handle1 = env.door_handle_pose(door_id)
    hinge = np.array(door.hinge_pos)
    # ...about its hinge: the handle kept its distance from the hinge axis and its height.
    r0 = np.linalg.norm((handle0 - hinge)[:2])
    r1 = np.linalg.norm((handle1 - hinge)[:2])
    assert abs(r0 - r1) < 0.01 and abs(handle0[2] - handle1[2]) < 0.01
    # Closed again, it stays shut.
    env.set_door(door_id, 0.0)
    env.settle(2.0)
    assert abs(env.door_angle(door_id)) < 0.01
    assert env.penetrations(tolerance=0.002) == []


def test_every_region_is_reachable(home):
    env = HomeEnv(home)
    for f in home.furniture:
        if not f.regions:
            continue
        assert f.approach is not None, f.id
        env.reset()
        env.set_base_pose(*f.approach)
        if f.door is not None:
            env.set_door(f.door.id, 1.75)  # the robot opens the door before reaching inside
        assert robot_contacts(env) == [], f.id
        for r in f.regions:
            res = solve_reach(env, (r.center[0], r.center[1], r.floor_z + 0.06))
            assert res.ok, (r.id, res.error)
            assert robot.TORSO_RANGE[0] <= res.torso <= robot.TORSO_RANGE[1]


def test_grasp_and_release(settled, home):
    _, hh, _ = settled
    env = HomeEnv(home)
    env.place(hh.placements)
    mujoco.mj_forward(env.model, env.data)
    target = "remote_1"
    pos, _ = env.object_pose(target)
    f = home.furniture_by_id(home.region(hh.placements[target].region_id).furniture)
    env.set_base_pose(*f.approach)
    res = solve_reach(env, tuple(pos + np.array([0, 0, 0.02])))
    assert res.ok
    env.set_torso(res.torso)
    env.set_arm(res.arm)
    mujoco.mj_forward(env.model, env.data)
    assert env.grasp(target)
    site0, _ = env.grasp_site_pose()
    obj0, _ = env.object_pose(target)
    # Lift the arm at the shoulder: the welded object follows the gripper under physics.
    env.set_arm((res.arm[0], res.arm[1] - 0.25) + res.arm[2:], teleport=False)
    env.step(500)
    site1, _ = env.grasp_site_pose()
    obj1, _ = env.object_pose(target)
    assert site1[2] - site0[2] > 0.03
    assert np.allclose(obj1 - obj0, site1 - site0, atol=0.01)
    assert env.release() == target
    env.step(400)
    obj2, _ = env.object_pose(target)
    assert obj2[2] < obj1[2] - 0.01  # it fell back onto the surface


def test_camera_tf_chain_matches_the_model():
    """The TF tree logged (base -> torso -> pan -> tilt -> camera -> optical) is the MuJoCo camera."""
    env = HomeEnv()
    env.set_base_pose(2.0, 1.5, 0.7)
    env.set_torso(0.25)
    env.set_head(0.4, 0.5)
    env.forward()
    pos, rot = env.camera_pose()

    def T(t, R=np.eye(3)):
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = R, t
        return M

    def Rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    def Ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    optical = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
    bt = np.array(robot.BASE_TO_TORSO) + [0, 0, 0.25]
    M = (T([2.0, 1.5, 0], Rz(0.7)) @ T(bt) @ T(robot.TORSO_TO_HEAD_PAN, Rz(0.4)) @ T(robot.HEAD_PAN_TO_TILT, Ry(0.5))
         @ T(robot.TILT_TO_CAMERA) @ T([0, 0, 0], optical))
    assert np.allclose(M[:3, 3], pos, atol=1e-6)
    assert np.allclose(M[:3, :3], rot, atol=1e-6)
