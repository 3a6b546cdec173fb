"""The household's initial placement works for any seed (regression: seed 1 used to fail with
"no room for potted_plant_1 in any of its habit regions" when random packing left only small gaps)."""
from __future__ import annotations

from datetime import datetime, timezone

import mujoco
import numpy as np
import pytest

from sim import household as hhmod
from sim.env import HomeEnv
from sim.household import Habits, Household
from sim.patrol import load_plan
from sim.record import DEFAULT_START, record_days
from sim.world import load_home


@pytest.fixture(scope="module")
def home():
    return load_home()


@pytest.fixture(scope="module")
def first_patrol(home):
    """The time ``record_days`` settles the household at (the first patrol of the first day)."""
    h, m = load_plan(home).times[0]
    return DEFAULT_START.astimezone(timezone.utc).replace(hour=h, minute=m, second=0, microsecond=0)


def _household(home, seed: int, habits: Habits | None = None) -> Household:
    """The household with the same rng stream ``record_days(seed=seed)`` gives it."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0])
    return Household(home, habits or Habits.load(), rng)


def _check_arrangement(home, hh: Household, habits: Habits, t: datetime) -> None:
    assert set(hh.placements) == {o.id for o in home.objects}
    for rid, occupied in hh._occupied.items():
        hx, hy = home.region(rid).half_extents[:2]
        for i, (a, u, v, ax, ay) in enumerate(occupied):
            assert hh.placements[a].region_id == rid
            assert abs(u) + ax <= hx + 1e-9 and abs(v) + ay <= hy + 1e-9, (a, rid)
            for b, u2, v2, bx, by in occupied[i + 1:]:
                assert not (abs(u - u2) < ax + bx + hhmod.GAP - 1e-9 and abs(v - v2) < ay + by + hhmod.GAP - 1e-9), (a, b)
    for o in home.objects:
        p = hh.placements[o.id]
        assert not p.unusual, o.id
        assert p.region_id in habits.regions_for(o.coco, t), (o.id, p.region_id)


# Seeds 1 and 6 failed before the fix (1: a fresh arrangement is needed; 6: a careful look finds a gap).
@pytest.mark.parametrize("seed", [1, 6])
def test_settle_initial_for_seeds_that_used_to_fail(home, first_patrol, seed):
    habits = Habits.load()
    hh = _household(home, seed, habits)
    hh.settle_initial(first_patrol)
    _check_arrangement(home, hh, habits, first_patrol)


def test_settle_initial_for_many_seeds(home, first_patrol):
    habits = Habits.load()
    for seed in range(40):
        hh = _household(home, seed, habits)
        hh.settle_initial(first_patrol)
        _check_arrangement(home, hh, habits, first_patrol)


def test_object_whose_habit_region_cannot_hold_it_starts_elsewhere_as_unusual(home, first_patrol):
    # A potted plant (0.30 m tall) does not fit in the sink basin (0.30 m inside): it must go elsewhere.
    habits = Habits.load().with_classes({"potted plant": [{"regions": {"sink_basin": 1.0}}]})
    hh = _household(home, 0, habits)
    hh.settle_initial(first_patrol)
    for oid in ("potted_plant_1", "potted_plant_2"):
        p = hh.placements[oid]
        assert p.unusual and p.region_id != "sink_basin"
    assert set(hh.placements) == {o.id for o in home.objects}


def test_rescued_arrangement_is_physically_at_rest(home, first_patrol):
    hh = _household(home, 6, Habits.load())  # uses the careful gap search for potted_plant_2
    hh.settle_initial(first_patrol)
    env = HomeEnv(home)
    env.place(hh.placements)
    mujoco.mj_forward(env.model, env.data)
    assert env.penetrations(tolerance=0.002) == []
    before = env.object_positions()
    env.settle(0.5)
    moved = np.linalg.norm(env.object_positions() - before, axis=1)
    assert moved.max() < 0.005, [(o.id, m) for o, m in zip(home.objects, moved) if m >= 0.005]


def test_record_seed_1_with_final_misplacement(tmp_path):
    summary = record_days(tmp_path, days=1, seed=1, mode="fast", patrols_per_day=1,
                          final_misplacements=[("bottle_1", "coffee_table_top")])
    assert summary.detections > 0
    assert (tmp_path / "truth.json").exists()
