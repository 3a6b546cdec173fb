"""Placement samples: every detection's position per class, with its time, episodic graph and patrol
(``queries/placement_samples.rq``, optionally a time window), the input of
`facts.learn_placements` and of the per-region day counts of `misplaced`.

``exclude_episode`` leaves out the patrol being judged, when it lies inside the memory learned from (a
patrol must not vouch for itself: an object left somewhere odd would make that spot look usual).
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


@dataclass(frozen=True)
class Detections:
    """Every detection of a time window as arrays, in a fixed order (class, time, detection IRI)."""

    classes: np.ndarray      # (n,) class IRIs (str)
    points: np.ndarray       # (n, 3)
    seconds: np.ndarray      # (n,) POSIX seconds
    graphs: np.ndarray       # (n,) episodic graph IRIs (str)
    episodes: np.ndarray     # (n,) episode IRIs (str; "" when the detection names none)

    def __len__(self) -> int:
        return len(self.points)


def detections(store: Store, *, since: datetime | None = None, until: datetime | None = None,
               cls: str | None = None) -> Detections:
    """The detections in [since, until) (None: unbounded); only ``cls`` when given."""
    params: dict[str, object] = {k: utc(v) for k, v in (("since", since), ("until", until)) if v is not None}
    if cls is not None:
        params["cls"] = cls
    rows = select(store, "placement_samples", **params).rows
    # A fixed order (the fit's k-means seeding depends on it): class, time, detection IRI.
    rows.sort(key=lambda r: (r["class"].value, r["time"].value, r["detection"].value))  # type: ignore[union-attr]
    n = len(rows)
    xyz = np.empty((n, 3))
    classes, times, graph_of, episodes = [], [], [], []
    # Terms straight from the store (``.value``): 14k rows through ``to_python`` cost a second.
    for i, r in enumerate(rows):
        classes.append(r["class"].value)  # type: ignore[union-attr]
        xyz[i] = (float(r["x"].value), float(r["y"].value), float(r["z"].value))  # type: ignore[union-attr]
        times.append(r["time"].value.rstrip("Z"))  # type: ignore[union-attr]
        graph_of.append(r["graph"].value)  # type: ignore[union-attr]
        episodes.append("" if r["episode"] is None else r["episode"].value)  # type: ignore[union-attr]
    seconds = (np.array(times, dtype="datetime64[us]").astype(np.int64) / 1e6) if n else np.zeros(0)
    return Detections(np.array(classes, dtype=str).reshape(n), xyz, seconds, np.array(graph_of, dtype=str).reshape(n),
                      np.array(episodes, dtype=str).reshape(n))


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
                  cls: str | None = None, exclude_episode: str | None = None,
                  memory: Detections | None = None) -> dict[str, ClassSamples]:
    """Class IRI -> its detections in [since, until) (None: unbounded); only ``cls`` when given; without
    the detections of ``exclude_episode``. ``memory``: the detections of the window (`detections`), when
    the caller has them already (``since`` and ``until`` are then not used)."""
    d = memory if memory is not None else detections(store, since=since, until=until, cls=cls)
    keep = np.ones(len(d), dtype=bool)
    if exclude_episode is not None:
        keep &= d.episodes != exclude_episode
    if cls is not None:
        keep &= d.classes == cls
    out = {}
    for c in np.unique(d.classes[keep]):
        idx = np.flatnonzero(keep & (d.classes == c))
        g, inverse = np.unique(d.graphs[idx], return_inverse=True)
        out[str(c)] = ClassSamples(d.points[idx], d.seconds[idx], inverse.reshape(-1), tuple(str(x) for x in g))
    return out


def samples(store: Store, *, before: datetime | None = None, since: datetime | None = None) -> dict[str, np.ndarray]:
    """Class IRI -> (n, 3) positions of its detections (in [since, before))."""
    return {c: s.points for c, s in class_samples(store, since=since, until=before).items()}


__all__ = ["ClassSamples", "Detections", "class_samples", "detections", "samples", "utc"]
