"""Placement samples: every detection's position per class, with its time and episodic graph
(``queries/placement_samples.rq``, optionally a time window), the input of `facts.learn_placements`
and of the per-region day counts of `misplaced`.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone

import numpy as np

from kb.queries import select
from kb.store import Store


def utc(t: datetime | None) -> datetime | None:
    if t is None:
        return None
    return t.replace(tzinfo=timezone.utc) if t.tzinfo is None else t.astimezone(timezone.utc)


# -- samples ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClassSamples:
    """One class's detections: positions (n, 3), POSIX seconds (n,), and the episodic graph of each."""

    points: np.ndarray
    seconds: np.ndarray
    graph_index: np.ndarray          # (n,) index into ``graphs``
    graphs: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.points)


def class_samples(store: Store, *, since: datetime | None = None, until: datetime | None = None,
                  cls: str | None = None) -> dict[str, ClassSamples]:
    """Class IRI -> its detections in [since, until) (None: unbounded); only ``cls`` when given."""
    params: dict[str, object] = {k: utc(v) for k, v in (("since", since), ("until", until)) if v is not None}
    if cls is not None:
        params["cls"] = cls
    rows = select(store, "placement_samples", **params).rows
    # A fixed order (the fit's k-means seeding depends on it): class, time, detection IRI.
    rows.sort(key=lambda r: (r["class"].value, r["time"].value, r["detection"].value))  # type: ignore[union-attr]
    by_class: dict[str, list[int]] = {}
    n = len(rows)
    xyz = np.empty((n, 3))
    times: list[str] = []
    graph_of: list[str] = []
    # Terms straight from the store (``.value``): 14k rows through ``to_python`` cost a second.
    for i, r in enumerate(rows):
        by_class.setdefault(r["class"].value, []).append(i)  # type: ignore[union-attr]
        xyz[i] = (float(r["x"].value), float(r["y"].value), float(r["z"].value))  # type: ignore[union-attr]
        times.append(r["time"].value.rstrip("Z"))  # type: ignore[union-attr]
        graph_of.append(r["graph"].value)  # type: ignore[union-attr]
    seconds = (np.array(times, dtype="datetime64[us]").astype(np.int64) / 1e6) if n else np.zeros(0)
    graph_names = np.array(graph_of, dtype=object)
    out = {}
    for cls, idx in by_class.items():
        g, inverse = np.unique(graph_names[idx].astype(str), return_inverse=True)
        out[cls] = ClassSamples(xyz[idx], seconds[idx], inverse.reshape(-1), tuple(str(x) for x in g))
    return out


def samples(store: Store, *, before: datetime | None = None, since: datetime | None = None) -> dict[str, np.ndarray]:
    """Class IRI -> (n, 3) positions of its detections (in [since, before))."""
    return {c: s.points for c, s in class_samples(store, since=since, until=before).items()}


__all__ = ["ClassSamples", "class_samples", "samples", "utc"]
