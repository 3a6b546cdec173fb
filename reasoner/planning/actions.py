"""A ground plan step, independent of any planner's plan classes."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GroundAction:
    """One step of a plan: the domain action's name and its arguments (PDDL names)."""

    name: str
    args: tuple[str, ...]

    def ipc(self) -> str:
        """The IPC plan-file line, e.g. ``(move-to r l1 l2)``."""
        return f"({' '.join((self.name, *self.args))})"

    @classmethod
    def parse(cls, line: str) -> GroundAction:
        parts = line.strip().strip("()").split()
        return cls(parts[0].lower(), tuple(p.lower() for p in parts[1:]))
