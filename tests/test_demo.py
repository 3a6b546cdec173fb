"""The demo end to end, small: 4 simulated days, a fresh on-disk store, physics execution."""
from __future__ import annotations

import pytest

from reasoner.demo import run_demo


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return run_demo(tmp_path_factory.mktemp("demo"), days=4)


def test_demo_plans_open_and_close_for_the_fridge(report) -> None:
    actions = report.plan.output.result.actions
    assert [a.name for a in actions] == ["move-to", "pick", "move-to", "open", "place", "close"]
    assert ("fridge_door" in actions[3].args) and ("fridge_door" in actions[5].args)
    assert report.execution is not None
    assert report.plan.png is None or report.plan.png.exists()


@pytest.mark.xfail(strict=True, reason="physics executor: pick onto the tray not finished yet (issue 7)")
def test_bottle_ends_in_the_fridge_with_the_door_shut(report) -> None:
    ex = report.execution
    assert ex.checks and all(ex.checks.values()), ex
    assert ex.succeeded, ex
