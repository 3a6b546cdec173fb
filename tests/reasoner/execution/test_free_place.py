"""Free placement from the objects' real footprints, and the place checks read from the physics state."""
from __future__ import annotations

import math

import numpy as np
import pytest

from reasoner.execution import checks
from reasoner.execution.free_place import free_place_point, free_place_pose, object_yaw
from sim.env import HomeEnv


@pytest.fixture()
def env():
    e = HomeEnv()
    yield e
    e.close()


def _stand(env: HomeEnv, obj: str, region_id: str, u: float, v: float, yaw: float = 0.0) -> None:
    r = env.home.region(region_id)
    env.place({obj: (r.to_world(u, v, r.floor_z + env.home.object(obj).kind.half_height + 0.001), r.yaw + yaw)})
    env.forward()


def _corners(x: float, y: float, yaw: float, size) -> np.ndarray:
    hx, hy = size[0] / 2, size[1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([(x + c * a - s * b, y + s * a + c * b) for a, b in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))])


def _gap(p: np.ndarray, q: np.ndarray) -> float:
    """The largest separation along an edge normal of either rectangle (0 or less: they overlap)."""
    best = -math.inf
    for poly in (p, q):
        for i in range(4):
            e = poly[(i + 1) % 4] - poly[i]
            n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
            a, b = p @ n, q @ n
            best = max(best, b.min() - a.max(), a.min() - b.max())
    return best


def test_a_long_object_lies_along_the_region_and_clear_of_an_oriented_neighbour(env) -> None:
    # A keyboard lying across the middle of the coffee table, turned 90 degrees (so its covering
    # circle would block far more than it does).
    _stand(env, "keyboard_1", "coffee_table_top", 0.0, 0.0, math.pi / 2)
    pose = free_place_pose(env, "coffee_table_top", "knife_1")
    region = env.home.region("coffee_table_top")
    assert pose is not None and checks.in_region(region, (pose.x, pose.y, pose.z))
    assert abs(math.remainder(pose.yaw - region.yaw, math.pi)) < 1e-6  # along the table's long side
    kb = env.object_pose("keyboard_1")[0]
    gap = _gap(_corners(pose.x, pose.y, pose.yaw, env.home.object("knife_1").kind.size),
               _corners(kb[0], kb[1], object_yaw(env, "keyboard_1"), env.home.object("keyboard_1").kind.size))
    assert gap >= 0.019
    # Nearer the front middle than a covering circle would have allowed (0.23 m of radius).
    assert math.hypot(pose.x - kb[0], pose.y - kb[1]) < 0.23 + 0.02 + 0.11


def test_no_room_is_none_and_the_grasp_point_sits_above_the_pose(env) -> None:
    for k, u in enumerate((-0.3, -0.1, 0.1, 0.3)):
        _stand(env, f"bowl_{k % 3 + 1}" if k < 3 else "cake_1", "fridge_shelf_1", u * 0.8, 0.0)
    assert free_place_pose(env, "fridge_shelf_1", "laptop_1") is None
    assert free_place_point(env, "fridge_shelf_1", "laptop_1") is None
    point = free_place_point(env, "dining_table_top", "cup_1")
    pose = free_place_pose(env, "dining_table_top", "cup_1", turnable=False)
    assert point is not None and pose is not None and point[2] > pose.z


def test_geometry_given_for_an_item_replaces_its_kind(env) -> None:
    # The KB says a "cup" is a 0.5 m box: it no longer fits the sink basin (0.47 x 0.35 m).
    assert free_place_pose(env, "sink_basin", "cup_1") is not None
    assert free_place_pose(env, "sink_basin", "cup_1", {"cup_1": ("box", (0.5, 0.3, 0.1))}) is None


def test_place_checks_see_a_tipped_object_and_a_touching_neighbour(env) -> None:
    region = env.home.region("dining_table_top")
    _stand(env, "book_1", "dining_table_top", 0.0, 0.0)
    env.settle(0.5)
    assert checks.placed_checks(env, "book_1", region) == {
        "released": True, "at rest": True, "in region": True, "upright": True, "clear of neighbours": True}
    # A book standing on its spine is not on its resting face.
    r = region.to_world(0.3, 0.0, region.floor_z + 0.12)
    half = math.sqrt(0.5)
    env.data.qpos[env._obj_qadr[env.object_index["book_2"]]:][:7] = [*r, half, half, 0.0, 0.0]
    env.forward()
    assert not checks.upright(env, "book_2") and checks.tilt(env, "book_2") == pytest.approx(math.pi / 2, abs=1e-6)
    # A cup standing against the book (a millimetre into it, as resting contacts are) touches it.
    _stand(env, "cup_1", "dining_table_top", 0.0, 0.08 + 0.04 - 0.001)
    assert checks.touching(env, "cup_1") == ["book_1"]
    assert not checks.placed_checks(env, "cup_1", region)["clear of neighbours"]
