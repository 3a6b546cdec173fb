"""Derived facts record the version of the map they were derived from (kb.derived): placement models
learned before the map was exported are refused with a message, not joined with every region."""
from __future__ import annotations

from pathlib import Path

import pytest

from sim.record import record_days


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("derived")
    record_days(root / "logs", days=2, seed=0, mode="fast")
    return root / "logs"


def test_learn_then_export_map_is_refused_until_learned_again(cli, logs: Path, tmp_path: Path) -> None:
    store = str(tmp_path / "store")
    assert cli("--store", store, "-q", "ingest", str(logs)).code == 0
    assert cli("--store", store, "-q", "learn").code == 0  # no map yet: clusters in no region
    assert cli("--store", store, "-q", "sim", "export-map").code == 0
    for argv in (["where", "bottle"], ["misplaced"], ["explain", "bottle"],
                 ["plot", "placement", "bottle", "-o", str(tmp_path / "bottle.png")]):
        stale = cli("--store", store, *argv)
        assert stale.code == 1, (argv, stale)
        assert "run `tidykb learn` again" in stale.err and stale.out == ""
    assert cli("--store", store, "-q", "learn").code == 0
    fresh = cli("--store", store, "where", "bottle")
    assert fresh.code == 0, fresh.err
    places = int(fresh.out.split(" places", 1)[0].rsplit(" ", 1)[1])
    assert 0 < places < 20  # not every cluster joined with every region (432 for this log before)
    # A door opened or shut is a change of state, not of the regions: the models stay current.
    assert cli("--store", store, "-q", "map", "set-door", "fridge_door", "open").code == 0
    assert cli("--store", store, "where", "bottle").code == 0
    # Exporting the same map again changes nothing either.
    assert cli("--store", store, "-q", "sim", "export-map").code == 0
    assert cli("--store", store, "where", "bottle").code == 0
