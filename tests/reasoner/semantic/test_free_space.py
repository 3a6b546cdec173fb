"""Free space on a surface and goal poses reserved in rank order: pure geometry, checked exactly."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from reasoner.semantic.free_space import CLEARANCE, Geometry, Obstacle, Surface, covered_area, free_pose
from reasoner.semantic.goal_poses import ItemRequest, PlaceRequest, SeenObject, cluster_spread, reserve

TABLE = Surface((0.0, 0.0), 0.0, (0.6, 0.4), 0.75)  # 1.2 x 0.8 m
CUP = Geometry("cylinder", (0.08, 0.08, 0.10))
BOOK = Geometry("box", (0.23, 0.16, 0.035))
KEYBOARD = Geometry("box", (0.44, 0.14, 0.03))


def _rect_corners(x, y, yaw, g):
    hx, hy = (g.size[0] / 2, g.size[1] / 2) if not g.round else (g.radius, g.radius)
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * u - s * v, y + s * u + c * v) for u, v in itertools.product((-hx, hx), (-hy, hy))]


def _overlap(a, b) -> bool:
    """Exact separating-axis test of two oriented rectangles (x, y, yaw, geometry)."""
    ca, cb = _rect_corners(*a), _rect_corners(*b)
    for yaw in (a[2], a[2] + math.pi / 2, b[2], b[2] + math.pi / 2):
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        pa, pb = np.array(ca) @ axis, np.array(cb) @ axis
        if pa.max() <= pb.min() or pb.max() <= pa.min():
            return False
    return True


def _min_distance(rect, point) -> float:
    """The distance from a point to the nearest of 2,500 points sampled over an oriented rectangle."""
    x, y, yaw, g = rect
    hx, hy = (g.size[0] / 2, g.size[1] / 2) if not g.round else (g.radius, g.radius)
    u, v = np.meshgrid(np.linspace(-hx, hx, 50), np.linspace(-hy, hy, 50))
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = x + c * u - s * v, y + s * u + c * v
    return float(np.min(np.hypot(px - point[0], py - point[1])))


def test_an_empty_table_takes_the_mean_itself() -> None:
    pose = free_pose(TABLE, CUP, [], (0.1, -0.05), within=0.2)
    assert pose is not None and pose.offset < 0.015 and pose.z == pytest.approx(0.75 + 0.05)


def test_one_apple_does_not_fill_a_table() -> None:
    apple = Obstacle.seen(0.1, -0.05, Geometry("sphere", (0.08, 0.08, 0.08)))
    pose = free_pose(TABLE, CUP, [apple], (0.1, -0.05), within=0.3)
    assert pose is not None
    assert math.hypot(pose.x - 0.1, pose.y + 0.05) >= 0.04 + 0.04 + CLEARANCE - 1e-9
    assert pose.offset < 0.12  # moved just aside, not across the table


def test_no_pose_within_the_spread_is_occupied() -> None:
    crowd = [Obstacle.seen(x, y, BOOK) for x in np.arange(-0.5, 0.6, 0.2) for y in (-0.25, 0.0, 0.25)]
    assert free_pose(TABLE, CUP, crowd, (0.0, 0.0), within=0.3) is None


def test_a_long_object_turns_to_fit_a_deep_narrow_shelf() -> None:
    shelf = Surface((0.0, 0.0), 0.3, (0.1, 0.3), 0.4)  # 0.2 m wide along its x, 0.6 m deep
    pose = free_pose(shelf, KEYBOARD, [], (0.0, 0.0), within=0.3)
    assert pose is not None and abs(math.remainder(pose.yaw - (0.3 + math.pi / 2), math.pi)) < 1e-9
    assert free_pose(Surface((0.0, 0.0), 0.0, (0.1, 0.1), 0.4), KEYBOARD, [], (0.0, 0.0), within=1.0) is None


def test_covered_area_of_one_disc() -> None:
    disc = Obstacle.seen(0.0, 0.0, Geometry("cylinder", (0.2, 0.2, 0.1)))
    assert covered_area(TABLE, [disc], step=0.005) == pytest.approx(math.pi * 0.01, rel=0.03)


def test_cluster_spread_is_two_sigma_of_the_widest_axis() -> None:
    cov = np.diag([0.04, 0.01, 0.0001])
    assert cluster_spread(cov) == pytest.approx(0.4)
    assert cluster_spread(np.diag([1e-4, 1e-4, 1e-4])) == pytest.approx(0.15)  # the floor


def test_reserved_poses_on_a_crowded_table_never_overlap() -> None:
    rng = np.random.default_rng(3)
    seen = [SeenObject("tidy#Book", (float(x), float(y), 0.78), ("d",))
            for x, y in rng.uniform([-0.5, -0.3], [0.5, 0.3], size=(5, 2))]
    geometries = {"tidy#Book": BOOK, "tidy#Cup": CUP, "tidy#Keyboard": KEYBOARD}
    kinds = ["tidy#Cup", "tidy#Keyboard", "tidy#Book"] * 4
    items = [ItemRequest(f"item_{n}", cls, (5.0, 5.0, 0.5), (), (
        PlaceRequest(f"cluster_{n}", "table", 0.6, tuple(rng.uniform(-0.3, 0.3, 2)), 0.8),)) for n, cls in enumerate(kinds)]
    plan = reserve(items, seen, {"table": TABLE}, geometries)
    placed = [(c.pose.x, c.pose.y, c.pose.yaw, geometries[c.cls]) for c in plan.candidates if c.pose]
    assert 3 <= len(placed) < len(items)  # the table fills up: later items find no room
    for a, b in itertools.combinations(placed, 2):
        assert not _overlap(a, b)
    for a in placed:
        for o in seen:  # the seen books as their covering discs (orientation unknown), on a fine sample
            assert _min_distance(a, o.position[:2]) >= BOOK.radius
        u, v = TABLE.to_local(np.array([a[:2]]))[0]
        assert all(abs(cu) <= 0.6 and abs(cv) <= 0.4 for cu, cv in TABLE.to_local(np.array(_rect_corners(*a))))
    assert [c for c in plan.candidates if c.pose is None]


def test_reservation_goes_by_rank_over_all_items() -> None:
    """Every item's likeliest place is reserved before any item's second place."""
    small = Surface((0.0, 0.0), 0.0, (0.06, 0.06), 0.4)  # room for one cup
    big = Surface((3.0, 0.0), 0.0, (0.5, 0.5), 0.4)
    a = ItemRequest("a", "tidy#Cup", (9, 9, 0), (), (PlaceRequest("pa1", "big", 0.5, (3.0, 0.0), 0.5),
                                                    PlaceRequest("pa2", "small", 0.4, (0.0, 0.0), 0.2)))
    b = ItemRequest("b", "tidy#Cup", (9, 9, 0), (), (PlaceRequest("pb1", "small", 0.9, (0.0, 0.0), 0.2),))
    plan = reserve([a, b], [], {"small": small, "big": big}, {"tidy#Cup": CUP})
    got = {(c.item, c.request.region): c.has_room for c in plan.candidates}
    assert got == {("a", "big"): True, ("a", "small"): False, ("b", "small"): True}
