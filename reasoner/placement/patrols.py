"""The patrols in episodic memory (``queries/patrols.rq``), and a patrol named by its label."""
from __future__ import annotations

from dataclasses import dataclass

from kb.errors import UsageError
from kb.queries import select
from kb.store import Store


@dataclass(frozen=True)
class Patrol:
    episode: str
    label: str | None
    start: str | None


def patrols(store: Store) -> list[Patrol]:
    """The patrols in memory, oldest first."""
    return [Patrol(str(r["episode"]), _opt(r["label"]), _opt(r["start"]))
            for r in select(store, "patrols").python_rows()]


def find_patrol(store: Store, patrol: str | None) -> str | None:
    """The episode IRI of ``patrol`` (its label such as ``2026-02-14/4``, or an episode IRI); None or
    ``latest``: None (the latest patrol)."""
    if patrol in (None, "", "latest"):
        return None
    assert patrol is not None
    if patrol.startswith(("http://", "https://")):
        return patrol
    found = [str(r["episode"]) for r in select(store, "patrols", patrol=patrol).python_rows()]
    if not found:
        known = [p.label for p in patrols(store) if p.label]
        hint = f" (the latest is {known[-1]})" if known else " (memory holds no patrol)"
        raise UsageError(f"no patrol {patrol!r} in memory{hint}")
    return found[-1]


def _opt(v: object) -> str | None:
    return None if v is None else str(v)


__all__ = ["Patrol", "patrols", "find_patrol"]
