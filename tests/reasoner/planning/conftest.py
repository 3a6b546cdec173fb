"""A simulated executor for the state-machine tests.

It keeps its own world state and checks each action's preconditions against it, so a
machine that sends the robot somewhere wrong fails here as it would in physics. Failures
are injected per action name, in order ("fail the first pick with EXECUTION_FAILED").
"""
from __future__ import annotations

from collections import defaultdict

import pytest

from reasoner.execution.statemachine import Outcome
from reasoner.planning.problem import TidyTask


class SimulatedExecutor:
    def __init__(self, task: TidyTask, failures: dict[str, list[Outcome]] | None = None,
                 occupied_on_arrival: set[str] | None = None) -> None:
        self.robot_at = task.robot_location
        self.holding: str | None = None
        self.item_at = {i.name: i.spot for i in task.items}
        self.occupied = {s.name for s in task.spots if s.occupied} | set(self.item_at.values())
        # Spots the KB believed free but that someone filled meanwhile.
        self.occupied |= occupied_on_arrival or set()
        self.open_doors = {d.name for d in task.doors if d.open}
        self.task = task
        self.failures = defaultdict(list, {k: list(v) for k, v in (failures or {}).items()})
        self.calls: list[str] = []

    def _injected(self, action: str) -> Outcome | None:
        queue = self.failures[action]
        return queue.pop(0) if queue else None

    def _reachable(self, spot: str) -> bool:
        door = self.task.door_of(spot)
        return door.name in self.open_doors if door else self.task.spot(spot).accessible

    def move_to(self, robot: str, origin: str, target: str) -> Outcome:
        self.calls.append(f"move-to {target}")
        if self.robot_at != origin:
            return Outcome.PRECONDITION_FAILED
        self.robot_at = target
        return self._injected("move-to") or Outcome.SUCCEEDED

    def pick(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        self.calls.append(f"pick {item}")
        if (self.robot_at != location or self.holding or self.item_at.get(item) != spot
                or not self._reachable(spot)):
            return Outcome.PRECONDITION_FAILED
        if (injected := self._injected("pick")) is not None:
            return injected
        self.holding, self.item_at[item] = item, "hand"
        self.occupied.discard(spot)
        return Outcome.SUCCEEDED

    def place(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        self.calls.append(f"place {item} {spot}")
        if self.robot_at != location or self.holding != item or not self._reachable(spot):
            return Outcome.PRECONDITION_FAILED
        if spot in self.occupied:
            return Outcome.PRECONDITION_FAILED
        if (injected := self._injected("place")) is not None:
            return injected
        self.holding, self.item_at[item] = None, spot
        self.occupied.add(spot)
        return Outcome.SUCCEEDED

    def open(self, robot: str, door: str, location: str) -> Outcome:
        self.calls.append(f"open {door}")
        if self.robot_at != location or door in self.open_doors:
            return Outcome.PRECONDITION_FAILED
        if (injected := self._injected("open")) is not None:
            return injected
        self.open_doors.add(door)
        return Outcome.SUCCEEDED

    def close(self, robot: str, door: str, location: str) -> Outcome:
        self.calls.append(f"close {door}")
        if self.robot_at != location or door not in self.open_doors:
            return Outcome.PRECONDITION_FAILED
        self.open_doors.discard(door)
        return self._injected("close") or Outcome.SUCCEEDED

    def perceive(self, robot: str, item: str, spot: str, location: str) -> Outcome:
        self.calls.append(f"perceive {item}")
        return self._injected("perceive") or Outcome.SUCCEEDED

    def regrasp_handle(self, robot: str, door: str, location: str) -> Outcome:
        self.calls.append(f"regrasp {door}")
        return self._injected("regrasp-handle") or Outcome.SUCCEEDED


@pytest.fixture
def executor_for():
    return SimulatedExecutor
