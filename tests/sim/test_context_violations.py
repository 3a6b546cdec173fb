"""Context violations in the sim (issue 16, item 3): an object left where it belongs at another time is
put there (at a chosen time, or by the violation mode) and truth.json marks it; default recordings keep
their truth file as it was."""
from __future__ import annotations

import json
from datetime import datetime, timezone

from sim.household import Habits
from sim.record import record_days


def test_habits_other_times():
    habits = Habits.load()
    tuesday_10 = datetime(2026, 1, 6, 10, tzinfo=timezone.utc)
    assert habits.other_times("laptop", tuesday_10) == {"sofa_seat", "coffee_table_top"}
    assert "dining_table_top" in habits.other_times("cup", datetime(2026, 1, 6, 21, tzinfo=timezone.utc))
    assert habits.other_times("banana", tuesday_10) == set()  # no `when`: no other time


def test_timed_misplacement_and_violation_mode_are_marked(tmp_path):
    summary = record_days(tmp_path / "cv", days=2, seed=0, mode="fast", context_violations=1.0,
                          misplacements=[("laptop_1", "sofa_seat", datetime(2026, 1, 6, 10, tzinfo=timezone.utc))])
    truth = json.loads(summary.truth.read_text())
    habits = Habits(truth["habits"])
    forced = truth["context_misplacements"]
    timed = [m for m in forced if m["timed"]]
    assert timed == [{"patrol": "2026-01-06/2", "object": "laptop_1", "region": "sofa_seat", "timed": True}]
    assert len([m for m in forced if not m["timed"]]) >= 6  # one before (almost) every patrol
    patrols = {p["id"]: p for p in truth["patrols"]}
    for m in forced:
        p = patrols[m["patrol"]]
        start = datetime.fromisoformat(p["start"].replace("Z", "+00:00"))
        obj = p["objects"][m["object"]]
        if obj["region"] == m["region"]:  # not moved on by a later violation before the patrol
            assert obj["context_violation"] is True
            assert m["region"] in habits.other_times(obj["class"], start)
    for p in truth["patrols"]:
        start = datetime.fromisoformat(p["start"].replace("Z", "+00:00"))
        for o in p["objects"].values():
            assert o["context_violation"] == (o["region"] in habits.other_times(o["class"], start))


def test_default_truth_has_no_context_marks(tmp_path):
    summary = record_days(tmp_path / "plain", days=1, seed=0, mode="fast", patrols_per_day=1)
    truth = json.loads(summary.truth.read_text())
    assert "context_misplacements" not in truth
    assert all("context_violation" not in o for p in truth["patrols"] for o in p["objects"].values())
