"""The detector's look-alike confusions, read from memory alone.

A detector reports a cup as a wine glass now and then: on one patrol, one spot is then reported as two
classes. Two classes reported at one spot (``SAME_SPOT``) on at least ``MIN_LOOKALIKE`` patrols are
look-alikes to this detector (`lookalike_classes`); `misplaced` takes a single sighting at a spot usual
for a look-alike of its class for that look-alike, unless the look-alike is one object in this home
(`instance_counts`) and the patrol saw it firmly elsewhere.

The confusions are not taken out of the samples placement models are learned from: the places they make
(remotes on the desk, where the mice are) are the detector's habits too, and without them every mouse
reported twice as a remote would be flagged (measured: precision on normal patrols 0.94 -> 0.80).
"""
from __future__ import annotations

from collections import Counter
from typing import NamedTuple

import numpy as np

from reasoner.placement.samples import Detections
from reasoner.semantic.containment import merge_sightings

#: Sightings of two classes this close (m) in one patrol are one object seen as two look-alikes.
SAME_SPOT = 0.06
#: Two classes reported at one spot on this many patrols are look-alikes to the detector.
MIN_LOOKALIKE = 3


def close_pairs(d: Detections, same_spot: float = SAME_SPOT) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of detections of one episode within ``same_spot`` of each other."""
    firsts, seconds = [], []
    has = np.flatnonzero(d.episodes != "")
    if not len(has):
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    _, group = np.unique(d.episodes[has], return_inverse=True)
    order = np.argsort(group, kind="stable")
    bounds = np.flatnonzero(np.diff(group[order])) + 1
    for members in np.split(has[order], bounds):
        xyz = d.points[members]
        close = np.linalg.norm(xyz[:, None] - xyz[None], axis=-1) < same_spot
        i, j = np.nonzero(np.triu(close, 1))
        firsts.append(members[i])
        seconds.append(members[j])
    return np.concatenate(firsts), np.concatenate(seconds)


def lookalike_classes(d: Detections, pairs: tuple[np.ndarray, np.ndarray] | None = None,
                      min_patrols: int = MIN_LOOKALIKE) -> dict[str, set[str]]:
    """Class IRI -> the classes memory has seen it confused with (both at one spot on one patrol, on at
    least ``min_patrols`` patrols)."""
    i, j = close_pairs(d) if pairs is None else pairs
    seen: set[tuple[str, str, str]] = set()
    for a, b, e in zip(d.classes[i], d.classes[j], d.episodes[i]):
        if a != b:
            seen.add((min(a, b), max(a, b), e))
    counts: dict[tuple[str, str], int] = {}
    for a, b, _ in seen:
        counts[(a, b)] = counts.get((a, b), 0) + 1
    out: dict[str, set[str]] = {}
    for (a, b), n in counts.items():
        if n >= min_patrols:
            out.setdefault(a, set()).add(b)
            out.setdefault(b, set()).add(a)
    return out


def outvoted(d: Detections, pairs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(n,) True for a detection that its own patrol saw more often as another class at its spot (within
    ``SAME_SPOT``): one view of a cake that called it a donut, two that called it a cake. A spot seen as
    often as each of two classes stays both."""
    i, j = close_pairs(d) if pairs is None else pairs
    counts: list[dict[str, int]] = [{} for _ in range(len(d))]
    for a, b in zip(i.tolist(), j.tolist()):
        counts[a][d.classes[b]] = counts[a].get(d.classes[b], 0) + 1
        counts[b][d.classes[a]] = counts[b].get(d.classes[a], 0) + 1
    out = np.zeros(len(d), dtype=bool)
    for k, seen in enumerate(counts):
        if seen:
            own = 1 + seen.get(d.classes[k], 0)
            out[k] = any(n > own for c, n in seen.items() if c != d.classes[k])
    return out


class _Seen(NamedTuple):  # a detection as `containment.merge_sightings` groups it
    cls: str
    obj: None
    position: tuple[float, float, float]


def instance_counts(d: Detections, keep: np.ndarray | None = None) -> dict[str, int]:
    """Class IRI -> how many objects of it the home has: the most common number of objects of the class
    (its detections of one patrol grouped as `containment.merge_sightings` groups a patrol's sightings)
    over the patrols that saw it at all. ``keep`` (n,) leaves detections out (the outvoted ones: a cake
    reported once as a donut is no second donut). A patrol misses an object now and then, and a confusion
    adds one now and then: the most common count is neither."""
    keep = np.ones(len(d), dtype=bool) if keep is None else keep
    has = np.flatnonzero(keep & (d.episodes != ""))
    if not len(has):
        return {}
    order = has[np.argsort(d.episodes[has], kind="stable")]
    episodes = d.episodes[order]
    per: dict[str, dict[int, int]] = {}
    for members in np.split(order, np.flatnonzero(episodes[1:] != episodes[:-1]) + 1):
        groups = merge_sightings([_Seen(str(c), None, tuple(x)) for c, x in zip(d.classes[members], d.points[members])])
        for cls, n in Counter(g[0].cls for g in groups).items():
            hist = per.setdefault(cls, {})
            hist[n] = hist.get(n, 0) + 1
    # Ties go to the smaller count: a home is not taken to have an object it only sometimes shows.
    return {c: max(hist, key=lambda n: (hist[n], -n)) for c, hist in per.items()}


__all__ = ["SAME_SPOT", "MIN_LOOKALIKE", "close_pairs", "lookalike_classes", "outvoted", "instance_counts"]
