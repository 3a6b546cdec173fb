"""``tidykb learn``, ``where``, ``misplaced`` and ``plot placement`` on a real recording, and the map
following a habit that changes (``--half-life``).

The recording: 12 simulated days (fast mode) in which the remotes live on the TV stand (and the coffee
table and sofa in the evening) for 8 days and on the desk from day 8 on; the bottle is put on the coffee table
(never its place) just before the last patrol. Really ingested into an on-disk store.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim.household import Habits
from sim.record import record_days

DAYS, CHANGE_DAY = 12, 8


@pytest.fixture(scope="module")
def changed_habits(tmp_path_factory, ingested_store) -> tuple[str, dict]:
    root = tmp_path_factory.mktemp("habits")
    new = Habits.load().with_classes({"remote": [{"regions": {"desk_top": 1.0}}]})
    summary = record_days(root / "logs", days=DAYS, seed=3, mode="fast", habit_changes={CHANGE_DAY: new},
                          final_misplacements=[("bottle_1", "coffee_table_top")])
    location = str(root / "store")
    ingested_store(location, summary.files)
    return location, json.loads(Path(summary.truth).read_text())


def remote_regions(cli, location: str) -> dict[str, float]:
    """Region -> the remote's probability there (its places' probabilities summed)."""
    r = cli("--store", location, "where", "remote", "--format", "json")
    assert r.code == 0, r.err
    out: dict[str, float] = {}
    for p in json.loads(r.out)["places"]:
        out[p["region_label"]] = out.get(p["region_label"], 0.0) + p["probability"]
    return out


def test_the_truth_records_the_change(changed_habits):
    _, truth = changed_habits
    assert [c["day"] for c in truth["habit_changes"]] == [CHANGE_DAY]
    assert truth["habits"]["classes"]["remote"][-1]["regions"] == {"tv_stand_top": 0.85, "coffee_table_top": 0.15}
    late = [o["region"] for p in truth["patrols"] if p["day"] >= CHANGE_DAY + 1
            for o in p["objects"].values() if o["class"] == "remote"]
    assert late and late.count("desk_top") >= 0.9 * len(late)


_HALF_LIVES = ("PREFIX tidy: <https://w3id.org/tidykb/ontology#>\n"
               "SELECT DISTINCT ?h WHERE { GRAPH ?g { ?m a tidy:PlacementModel ; tidy:halfLifeDays ?h } }")


def test_the_map_moves_after_the_habit_changes(cli, changed_habits, tmp_path):
    location, _ = changed_habits
    r = cli("--store", location, "learn")
    assert r.code == 0, r.err
    plain = remote_regions(cli, location)
    assert max(plain, key=plain.get) == "tv_stand_top"  # 8 days of the old habit outweigh 4 of the new
    assert plain.get("desk_top", 0.0) > 0.1  # the new one is already there

    r = cli("--store", location, "learn", "--half-life", "1")
    assert r.code == 0, r.err
    recent = remote_regions(cli, location)
    assert max(recent, key=recent.get) == "desk_top" and recent["desk_top"] > 0.8
    assert recent.get("tv_stand_top", 0.0) < 0.1
    # The half-life is part of the model's provenance.
    (tmp_path / "half_lives.rq").write_text(_HALF_LIVES)
    lives = cli("--store", location, "query", str(tmp_path / "half_lives.rq"), "-f", "csv")
    assert lives.code == 0 and [float(v) for v in lives.out.split()[1:]] == [1.0], lives.out

    # The old habits only: before the change, the desk is no place for remotes.
    r = cli("--store", location, "learn", "--until", "2026-01-13")
    assert r.code == 0, r.err
    old = remote_regions(cli, location)
    assert old.get("desk_top", 0.0) < 0.05 and old["tv_stand_top"] > 0.5


def test_half_life_needs_the_fast_engine(cli, changed_habits):
    location, _ = changed_habits
    r = cli("--store", location, "learn", "--half-life", "3", "--engine", "sklearn")
    assert r.code == 2 and "fast engine" in r.err
    r = cli("--store", location, "learn", "--since", "yesterday")
    assert r.code == 2 and "ISO" in r.err
    r = cli("--store", location, "learn", "--since", "2026-01-10", "--until", "2026-01-09")
    assert r.code == 2 and "empty time window" in r.err


def test_learn_where_misplaced_and_plot(cli, changed_habits, tmp_path):
    location, truth = changed_habits
    r = cli("--store", location, "learn")
    assert r.code == 0, r.err
    lines = r.out.splitlines()
    assert lines[0].split()[:3] == ["class", "samples", "type"]
    assert "learned" in lines[-1] and "classes" in lines[-1]
    assert any(line.startswith("Bottle ") for line in lines)

    r = cli("--store", location, "where", "bottle")
    assert r.code == 0, r.err
    assert r.out.startswith("Bottle: ") and "dining_table_top" in r.out and "cost" in r.out
    r = cli("--store", location, "where", "giraffe cup")  # a free-text name: its head noun is a class
    assert r.code == 0 and r.out.startswith("Cup: ") and "taken as tidy:Cup" in r.err, (r.out, r.err)
    r = cli("--store", location, "where", "qwzxv")
    assert r.code == 2 and "qwzxv" in r.err

    r = cli("--store", location, "misplaced", "--format", "json")
    assert r.code == 0, r.err
    found = json.loads(r.out)
    bottles = [m for m in found if m["class"].endswith("#Bottle")]
    assert bottles and bottles[0]["region_label"] == "coffee_table_top" and bottles[0]["probability"] < 0.05
    r = cli("--store", location, "misplaced")
    assert r.code == 0 and "Bottle" in r.out and "coffee_table_top" in r.out
    first = truth["patrols"][0]["id"]
    r = cli("--store", location, "misplaced", "--patrol", first, "--format", "json")
    assert r.code == 0, r.err
    assert not any(m["class"].endswith("#Bottle") and m["region_label"] == "coffee_table_top"
                   for m in json.loads(r.out))
    r = cli("--store", location, "misplaced", "--patrol", "1999-01-01/1")
    assert r.code == 2 and "no patrol" in r.err

    png = tmp_path / "bottle.png"
    r = cli("--store", location, "plot", "placement", "bottle", "-o", str(png))
    assert r.code == 0, r.err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    grid = tmp_path / "all.png"
    r = cli("--store", location, "plot", "placement", "--all", "-o", str(grid))
    assert r.code == 0, r.err
    assert grid.stat().st_size > 50_000
    r = cli("--store", location, "plot", "placement", "-o", str(grid))
    assert r.code == 2


def test_verbs_without_models(cli, tmp_path):
    location = str(tmp_path / "empty")
    # No models is a failure (exit 1) for every verb that needs them, each one "tidykb: error:" line.
    for verb in (("where", "cup"), ("misplaced",)):
        result = cli("--store", location, *verb)
        assert result.code == 1 and result.err.startswith("tidykb: error: no placement model"), result
    assert cli("--store", location, "learn").code == 1
    assert cli("--store", location, "plot", "placement", "cup", "-o", str(tmp_path / "c.png")).code == 1
