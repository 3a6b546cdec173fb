"""Goal poses from a real KB: simulated days ingested into an on-disk store, six objects left out that
mostly belong on the (already crowded) dining table. Every reserved pose is checked against the sim's
ground truth (true positions, yaws and sizes), which the KB never saw."""
from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from kb import graphs
from kb.queries import select
from reasoner.demo import run_demo
from reasoner.planning.task_builder import build_task
from sim.world import load_home

LEFT_OUT = [("banana_1", "sofa_seat"), ("orange_1", "sofa_seat"), ("apple_1", "coffee_table_top"),
            ("bottle_1", "coffee_table_top"), ("fork_1", "desk_top"), ("bowl_1", "desk_top")]


@pytest.fixture(scope="module")
def kb(tmp_path_factory):
    from kb.store import open_store

    out = tmp_path_factory.mktemp("crowded")
    store = open_store(str(out / "store"))
    run_demo(out, days=8, store=store, execute_in_sim=False, misplacements=LEFT_OUT, objects=None)
    truth = json.loads((out / "logs" / "truth.json").read_text())
    built = build_task(store, truth=truth)
    yield store, truth, built
    store.close()


def _corners(x, y, yaw, size):
    hx, hy = size[0] / 2, size[1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([(x + c * u - s * v, y + s * u + c * v) for u, v in itertools.product((-hx, hx), (-hy, hy))])


def _rect_distance(rect, point) -> float:
    """Distance from a point to an oriented rectangle (0 inside)."""
    x, y, yaw, size = rect
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = point[0] - x, point[1] - y
    u, v = abs(c * dx + s * dy) - size[0] / 2, abs(-s * dx + c * dy) - size[1] / 2
    return math.hypot(max(u, 0.0), max(v, 0.0))


def _overlap(a, b) -> bool:
    """Whether two footprints (x, y, yaw, (sx, sy), round) overlap: discs for cylinders and spheres,
    oriented rectangles (separating axes) for boxes."""
    if a[4] and b[4]:
        return math.dist(a[:2], b[:2]) < (a[3][0] + b[3][0]) / 2
    if a[4] or b[4]:
        disc, rect = (a, b) if a[4] else (b, a)
        return _rect_distance(rect[:4], disc[:2]) < disc[3][0] / 2
    ca, cb = _corners(*a[:4]), _corners(*b[:4])
    for yaw in (a[2], a[2] + math.pi / 2, b[2], b[2] + math.pi / 2):
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        pa, pb = ca @ axis, cb @ axis
        if pa.max() <= pb.min() or pb.max() <= pa.min():
            return False
    return True


def _footprint(kind) -> tuple[tuple[float, float], bool]:
    if kind.shape in ("cylinder", "sphere"):
        return (kind.size[0], kind.size[0]), True
    return (kind.size[0], kind.size[1]), False


def test_several_items_share_a_region_and_nothing_overlaps(kb) -> None:
    store, truth, built = kb
    home = load_home()
    items = {i.name: i for i in built.task.items}
    assert len(items) >= 5, built.skipped
    by_region: dict[str, list] = {}
    for item in items.values():
        kind = home.object(item.name).kind
        for c in item.candidates:
            assert c.pose is not None
            by_region.setdefault(c.spot, []).append((c.pose[0], c.pose[1], c.pose[3], *_footprint(kind), item.name))
    shared = [r for r, poses in by_region.items() if len({p[5] for p in poses}) >= 3]
    assert shared, by_region.keys()  # several items planned into one region
    # The truth's objects that the robot saw on the last three patrols (what the KB can know of; an object
    # hidden on all three is the executor's to find when it looks at the region before placing).
    recent = {p["id"] for p in truth["patrols"][-3:]}
    detected = {oid for det, oid in truth["detections"].items() if det.rsplit("/", 1)[0] in recent}
    seen = {oid: o for oid, o in truth["patrols"][-1]["objects"].items() if oid in detected}
    for region, poses in by_region.items():
        for a, b in itertools.combinations(poses, 2):
            assert not _overlap(a[:5], b[:5]), (region, a, b)
        r = home.region(region)
        for a in poses:
            for oid, o in seen.items():
                if o.get("region") != region or oid in items:
                    continue
                kind = home.object(oid).kind
                assert not _overlap(a[:5], (o["position"][0], o["position"][1], o["yaw"], *_footprint(kind))), (a, oid)
            # Inside the region's box.
            for x, y in _corners(*a[:4]):  # a disc's bounding square: inside means the disc is too
                dx, dy = x - r.center[0], y - r.center[1]
                u = math.cos(r.yaw) * dx + math.sin(r.yaw) * dy
                v = -math.sin(r.yaw) * dx + math.cos(r.yaw) * dy
                assert abs(u) <= r.half_extents[0] + 1e-6 and abs(v) <= r.half_extents[1] + 1e-6


def test_free_space_facts_are_in_the_kb_with_their_patrol(kb) -> None:
    store, _, built = kb
    rows = select(store, "candidate_placements").python_rows()
    assert {i.name for i in built.task.items} <= {r["item"] for r in rows}  # and those with no room at all
    assert all("/episode/" in str(r["patrol"]) for r in rows)
    n = store.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH <{graphs.FREE_SPACE.value}> "
                    "{ ?f a <https://w3id.org/tidykb/ontology#FreeSpace> } }")
    assert int(next(iter(n))["n"].value) >= 2


def test_the_plan_puts_every_item_away(kb, tmp_path) -> None:
    from reasoner.planning.solve import plan_task

    store, truth, built = kb
    out = plan_task(built.task, tmp_path)
    assert out.result.solved, out.result.explanation
    placed = [a.args[1] for a in out.result.actions if a.name == "place"]
    assert sorted(placed) == sorted(i.name for i in built.task.items)


def _obj(cls, x, y):
    from reasoner.semantic.goal_poses import SeenObject

    return SeenObject(f"https://w3id.org/tidykb/ontology#{cls}", (x, y, 0.8), ())


def test_an_object_moved_away_leaves_no_ghost_at_its_old_spot() -> None:
    from reasoner.semantic.goal_poses import still_standing

    # Two plants kept side by side; one was left on the TV stand before the latest patrol.
    before = [_obj("PottedPlant", 1.0, 1.0), _obj("PottedPlant", 1.3, 1.0), _obj("Cup", 2.0, 2.0)]
    latest = [_obj("PottedPlant", 1.3, 1.0), _obj("PottedPlant", 4.0, 0.5)]
    assert still_standing(latest, latest, before) == [before[2]]  # the cup, hidden on the latest patrol


def test_an_object_not_seen_again_still_stands_where_it_was() -> None:
    from reasoner.semantic.goal_poses import still_standing

    before = [_obj("Book", 1.0, 1.0), _obj("Book", 1.3, 1.0), _obj("Book", 3.0, 1.0)]
    latest = [_obj("Book", 1.3, 1.0), _obj("Book", 5.0, 0.5)]  # one new book, two not seen again
    assert still_standing(latest, latest, before) == [before[0], before[2]]  # which one moved is unknown


def test_what_stands_on_a_shelf_top_takes_no_room_on_the_level_under_it() -> None:
    """The entrance shelf's second level is 38 cm high; the toothbrush and the umbrella lying on the
    shelf's top, 43 cm above the level's floor, were counted on the level as well, and the hair drier
    found no room on the level it is kept on."""
    from reasoner.semantic.free_space import Surface
    from reasoner.semantic.goal_poses import on_surface

    level = Surface((0.21, 2.6), math.pi / 2, (0.415, 0.175), 0.5, 0.38)
    top = Surface((0.2, 2.6), math.pi / 2, (0.415, 0.165), 0.9, 0.4)
    on_top, on_level = (0.16, 2.62, 0.935), (0.13, 2.53, 0.55)
    assert on_surface(top, on_top, 0.05) and not on_surface(level, on_top, 0.05)
    assert on_surface(level, on_level, 0.05) and not on_surface(top, on_level, 0.05)
    assert on_surface(Surface((0.2, 2.6), 0.0, (0.4, 0.4), 0.5), (0.2, 2.6, 0.93), 0.05)  # no height: 45 cm
