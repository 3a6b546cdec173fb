"""The grasp chosen from an object's geometry, and what the robot can carry (pure: no physics)."""
from __future__ import annotations

import math

import pytest

from reasoner.execution import grasps
from reasoner.execution.grasps import GraspKind
from sim import robot
from sim.world import load_home

KINDS = load_home().kinds


def _grasp(name: str) -> grasps.Grasp:
    k = KINDS[name]
    return grasps.choose_grasp(k.shape, k.size)


@pytest.mark.parametrize("name", ["knife", "fork", "spoon", "scissors", "remote", "toothbrush", "book",
                                  "keyboard", "laptop", "banana", "mouse", "donut"])
def test_flat_and_long_things_are_pinched_from_above(name) -> None:
    g = _grasp(name)
    assert g.kind is GraspKind.TOP
    k = KINDS[name]
    # Across the footprint's narrow side: the fingers close along the object's y (its x is the longer).
    assert g.width == pytest.approx(min(k.size[0], k.size[1]))
    assert g.across == pytest.approx(math.pi / 2)
    # The fingertips end between the surface it lies on and its top.
    tips = k.half_height + g.hold - robot.FINGER_TIP  # above the surface
    assert 0.0 < tips < k.size[2]


@pytest.mark.parametrize("name", ["bowl", "cake", "vase", "potted_plant", "sports_ball", "teddy_bear"])
def test_wide_things_are_held_with_the_fingers_opened_wide(name) -> None:
    g = _grasp(name)
    assert g.kind is GraspKind.WIDE
    assert grasps.finger_gap(robot.GRIPPER_OPEN) < g.width + 2 * grasps.CLEARANCE <= grasps.finger_gap(g.opening) + 1e-9
    assert g.opening <= robot.GRIPPER_WIDE


@pytest.mark.parametrize("name", ["bottle", "cup", "wine_glass", "apple", "clock"])
def test_upright_narrow_things_keep_the_side_grasp(name) -> None:
    g = _grasp(name)
    assert g.kind is GraspKind.SIDE and g.opening == robot.GRIPPER_OPEN
    k = KINDS[name]
    # Near the top, the palm's lower edge above the surface.
    assert g.hold < k.half_height and k.half_height + g.hold - grasps.PALM_HALF > 0


def test_the_fingers_close_inside_the_object_and_open_clear_of_it() -> None:
    for k in KINDS.values():
        try:
            g = grasps.choose_grasp(k.shape, k.size)
        except grasps.NoGrasp:
            continue
        assert grasps.finger_gap(g.close) < g.width < grasps.finger_gap(g.opening), k.name


def test_boxes_too_long_to_stand_forwards_on_the_tray_are_held_from_above() -> None:
    for name in ("backpack", "handbag", "hair_drier", "baseball_glove"):
        g = _grasp(name)
        assert g.kind is GraspKind.TOP and "tray" in g.reason, name


def test_can_carry_says_no_with_a_reason() -> None:
    u = KINDS["umbrella"]
    ok, why = grasps.can_carry(u.shape, u.size, u.mass)
    assert not ok and "tray" in why
    ok, why = grasps.can_carry("box", (0.2, 0.1, 0.1), 5.0)
    assert not ok and "kg" in why
    ok, why = grasps.can_carry("cylinder", (0.4, 0.4, 0.1), 0.5)
    assert not ok and "opens" in why
    with pytest.raises(grasps.NoGrasp):
        grasps.choose_grasp("cylinder", (0.4, 0.4, 0.1))
    carried = [k.name for k in KINDS.values() if grasps.can_carry(k.shape, k.size, k.mass)[0]]
    assert len(carried) == 28 and "umbrella" not in carried


def test_geometry_forms_and_extents() -> None:
    assert grasps.footprint("cylinder", (0.16, 0.07)) == grasps.footprint("cylinder", (0.16, 0.16, 0.07))
    assert grasps.footprint("sphere", (0.08,)) == (0.08, 0.08, 0.08)
    assert grasps.footprint("box", (0.1, 0.3, 0.05)) == (0.3, 0.1, 0.05)
    with pytest.raises(ValueError):
        grasps.footprint("torus", (0.1, 0.1, 0.1))
    assert grasps.extent_along("box", (0.2, 0.06, 0.2), 0.0) == pytest.approx(0.2)
    assert grasps.extent_along("box", (0.2, 0.06, 0.2), math.pi / 2) == pytest.approx(0.06)
    assert grasps.extent_along("cylinder", (0.1, 0.1, 0.03), 1.0) == pytest.approx(0.1)


def test_headroom_from_above_includes_the_wrist() -> None:
    b = KINDS["book"]
    top = grasps.headroom(_grasp("book"), b.shape, b.size)
    assert top > robot.HAND and top < 0.38  # fits a bookshelf level (0.38 m)
    bp = KINDS["backpack"]
    assert grasps.headroom(_grasp("backpack"), bp.shape, bp.size) > 0.38  # not into an entrance shelf level
