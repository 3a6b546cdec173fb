"""Context-conditioned placement: where a class is kept at an hour of a kind of day.

A household keeps the same places all week (the cupboard shelf, the dining table), but uses them by the
clock: cups stand on the dining table at breakfast and in the cupboard otherwise. A class's context
models therefore share the components of its pooled mixture (`facts.FittedPlaces`, the places) and
differ in their weights: the share of each place in the detections of that context, smoothed towards
the coarser model by ``SMOOTHING`` pseudo-detections. That is one E-step per class, not a fit per
context, so learning every context costs little beside the pooled fit.

Contexts come from a small vocabulary (``ontologies/tidy.ttl``, block "Time contexts"): the day parts
``DAY_PARTS`` (UTC hours, the clock of the recordings) and the day kinds ``DAY_KINDS`` (weekdays and
weekends, or single days of the week). A *scheme* is a way of cutting the week into contexts
(``SCHEMES``: none, by day part, by day kind, by both, by day part and day of the week). Which scheme
a class follows is chosen by the data: the held-out log-likelihood of its detections over folds of
whole days (a day's detections are never scored by weights learned from that day), against the
pooled model; a scheme is taken only when it beats the coarser ones by ``MIN_GAIN`` nats per held-out
day. A class without time dependence keeps its single (pooled) model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone

import numpy as np

#: (name, from hour, to hour): [from, to) in UTC. The names are tidy: classes (tidy:DayPart).
DAY_PARTS: tuple[tuple[str, int, int], ...] = (
    ("Night", 0, 6), ("Morning", 6, 11), ("Midday", 11, 15), ("Afternoon", 15, 19), ("Evening", 19, 24))
#: name -> ISO weekdays (1 = Monday). The names are tidy: classes (tidy:DayKind).
DAY_KINDS: dict[str, tuple[int, ...]] = {
    "Weekday": (1, 2, 3, 4, 5), "Weekend": (6, 7),
    "Monday": (1,), "Tuesday": (2,), "Wednesday": (3,), "Thursday": (4,), "Friday": (5,),
    "Saturday": (6,), "Sunday": (7,)}
#: scheme -> (split by day part, day kinds of the split or None), coarsest first. Each scheme's weights
#: are smoothed towards those of its parent (the scheme named second).
SCHEMES: dict[str, tuple[bool, tuple[str, ...] | None, str | None]] = {
    "pooled": (False, None, None),
    "daypart": (True, None, "pooled"),
    "daykind": (False, ("Weekday", "Weekend"), "pooled"),
    "daypart-daykind": (True, ("Weekday", "Weekend"), "daypart"),
    "daypart-dayofweek": (True, ("Monday", "Tuesday", "Wednesday", "Thursday", "Friday", "Saturday", "Sunday"),
                          "daypart-daykind"),
}
#: Pseudo-detections pulling a context's weights towards its parent's (a context seen on few patrols
#: says little).
SMOOTHING = 20.0
#: Held-out folds of whole weeks.
FOLDS = 5
#: A finer scheme must gain this many nats of held-out log-likelihood per day of memory...
MIN_GAIN = 0.25
#: ...and beat the pooled model in this share of the held-out weeks (a gain in one odd week is noise:
#: objects stay put for days, so a week's arrangement is one draw, not hundreds).
MIN_WINS = 0.8


@dataclass(frozen=True)
class Context:
    """A time context: a day part and a day kind, either absent (any)."""

    day_part: str | None
    day_kind: str | None

    @property
    def key(self) -> str:
        return "-".join(x for x in (self.day_part, self.day_kind) if x) or "any"

    def label(self) -> str:
        """In words: "weekday mornings (06:00-11:00 UTC)", "evening (19:00-24:00 UTC, every day)", "weekends"."""
        kind = {"Weekday": "weekday", "Weekend": "weekend"}.get(self.day_kind or "", self.day_kind or "")
        part = (self.day_part or "").lower()
        if part and kind:
            return f"{kind} {part}s ({hours(self.day_part)})"  # type: ignore[arg-type]
        if part:
            return f"{part} ({hours(self.day_part)}, every day)"  # type: ignore[arg-type]
        return f"{kind}s" if kind else "any time"


def context_from_key(key: str) -> Context:
    """The context of a key such as "Morning-Weekday", "Weekend" or "any"."""
    part = kind = None
    for name in key.split("-"):
        if any(name == n for n, _, _ in DAY_PARTS):
            part = name
        elif name in DAY_KINDS:
            kind = name
        elif name != "any":
            raise ValueError(f"not a time context: {key!r}")
    return Context(part, kind)


def in_context(key: str, seconds: np.ndarray) -> np.ndarray:
    """Which of these times (POSIX seconds) fall in the context of ``key``."""
    ctx = context_from_key(key)
    seconds = np.asarray(seconds, dtype=float)
    inside = np.ones(len(seconds), dtype=bool)
    if ctx.day_part is not None:
        _, a, b = next(p for p in DAY_PARTS if p[0] == ctx.day_part)
        hour = (seconds % 86400) // 3600
        inside &= (hour >= a) & (hour < b)
    if ctx.day_kind is not None:
        dow = ((seconds // 86400).astype(np.int64) + 3) % 7 + 1
        inside &= np.isin(dow, DAY_KINDS[ctx.day_kind])
    return inside


def hours(part: str) -> str:
    start, end = next((a, b) for n, a, b in DAY_PARTS if n == part)
    return f"{start:02d}:00-{end:02d}:00 UTC"


def day_part(t: datetime) -> str:
    h = t.hour
    return next(n for n, a, b in DAY_PARTS if a <= h < b)


def _utc(t: datetime) -> datetime:
    return t.replace(tzinfo=timezone.utc) if t.tzinfo is None else t.astimezone(timezone.utc)


def context_at(scheme: str, t: datetime) -> Context:
    """The context of ``scheme`` that time ``t`` falls in."""
    by_part, kinds, _ = SCHEMES[scheme]
    t = _utc(t)
    kind = None
    if kinds is not None:
        kind = next(k for k in kinds if t.isoweekday() in DAY_KINDS[k])
    return Context(day_part(t) if by_part else None, kind)


def _labels(scheme: str, seconds: np.ndarray) -> np.ndarray:
    """An integer context label per detection time (POSIX seconds) under ``scheme``."""
    by_part, kinds, _ = SCHEMES[scheme]
    hour = ((seconds % 86400) // 3600).astype(np.int64)
    dow = ((seconds // 86400).astype(np.int64) + 3) % 7 + 1  # 1970-01-01 was a Thursday (ISO 4)
    label = np.zeros(len(seconds), dtype=np.int64)
    if by_part:
        part = np.zeros(len(seconds), dtype=np.int64)
        for i, (_, a, b) in enumerate(DAY_PARTS):
            part[(hour >= a) & (hour < b)] = i
        label = part
    if kinds is not None:
        kind = np.zeros(len(seconds), dtype=np.int64)
        for i, k in enumerate(kinds):
            kind[np.isin(dow, DAY_KINDS[k])] = i
        label = label * len(kinds) + kind
    return label


def _context_of_label(scheme: str, label: int) -> Context:
    by_part, kinds, _ = SCHEMES[scheme]
    part = kind = None
    if kinds is not None:
        kind = kinds[label % len(kinds)]
        label //= len(kinds)
    if by_part:
        part = DAY_PARTS[label][0]
    return Context(part, kind)


def _chain(scheme: str) -> list[str]:
    """The scheme and its ancestors, coarsest first."""
    out = [scheme]
    while SCHEMES[out[-1]][2] is not None:
        out.append(SCHEMES[out[-1]][2])  # type: ignore[arg-type]
    return out[::-1]


def _weights(scheme: str, resp: np.ndarray, seconds: np.ndarray, train: np.ndarray,
             smoothing: float) -> dict[int, np.ndarray]:
    """Context label -> smoothed weights over the components, learned on the ``train`` detections; each
    level of the scheme's chain is smoothed towards the level above (the pooled weights at the top)."""
    pooled = resp[train].sum(axis=0) + 1e-9
    pooled = pooled / pooled.sum()
    levels: dict[str, tuple[np.ndarray, dict[int, np.ndarray]]] = {}
    for s in _chain(scheme)[1:]:
        labels = _labels(s, seconds)
        table: dict[int, np.ndarray] = {}
        up = SCHEMES[s][2]
        for lab in np.unique(labels):
            sel = train & (labels == lab)
            # The parent's weights at this context (any detection of it carries the parent's label).
            anyone = np.flatnonzero(labels == lab)[0]
            prior = pooled if up == "pooled" else levels[up][1].get(int(levels[up][0][anyone]), pooled)  # type: ignore[index]
            w = resp[sel].sum(axis=0) + smoothing * prior
            table[int(lab)] = w / w.sum()
        levels[s] = (labels, table)
    return levels[scheme][1] if scheme in levels else {0: pooled}


def _log_components(mixture, keep: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, K) log density of each kept component at each point (unweighted)."""
    from reasoner.placement.probability import log_density

    return np.stack([log_density(np.ones(1), mixture.means[k][None], mixture.covariances[k][None], points)
                     for k in keep], axis=1)


@dataclass(frozen=True)
class ContextChoice:
    """A class's chosen scheme, the held-out evidence for it, and the weights per context."""

    scheme: str
    gains: dict[str, float]                  # scheme -> held-out log-likelihood gain over pooled, nats per day
    wins: dict[str, int]                     # scheme -> held-out weeks in which it beat the pooled model
    folds: int
    weights: dict[Context, np.ndarray]       # context -> weights over the kept components (sum 1)
    counts: dict[Context, int]               # context -> detections in it


def choose_context(mixture, keep: np.ndarray, points: np.ndarray, seconds: np.ndarray, *,
                   smoothing: float = SMOOTHING, folds: int = FOLDS, min_gain: float = MIN_GAIN) -> ContextChoice:
    """The scheme of time contexts a class's detections follow (held-out log-likelihood over folds of
    whole days), with its weights per context learned on all of them."""
    logc = _log_components(mixture, keep, points)
    w0 = mixture.weights[keep] / mixture.weights[keep].sum()
    joint = logc + np.log(w0)
    resp = np.exp(joint - joint.max(axis=1, keepdims=True))
    resp /= resp.sum(axis=1, keepdims=True)
    day = (seconds // 86400).astype(np.int64)
    days = np.unique(day)
    # Folds of whole weeks (Monday to Sunday): objects stay put for days, so a held-out day beside a
    # training day would be scored by its own neighbour's arrangement.
    week = (day + 3) // 7
    weeks = np.unique(week)
    fold_of_week = {int(w): i % folds for i, w in enumerate(weeks)}
    fold = np.array([fold_of_week[int(w)] for w in week])
    held = {s: 0.0 for s in SCHEMES}
    per_fold: dict[str, list[float]] = {s: [] for s in SCHEMES}
    if len(weeks) >= 2:
        for f in range(min(folds, len(weeks))):
            train, test = fold != f, fold == f
            if not train.any() or not test.any():
                continue
            for s in SCHEMES:
                table = _weights(s, resp, seconds, train, smoothing)
                pooled = _weights("pooled", resp, seconds, train, smoothing)[0]
                labels = _labels(s, seconds[test])
                # A context the training days never saw is judged by the pooled weights.
                w = np.stack([table.get(int(lab), pooled) for lab in labels])
                x = logc[test] + np.log(w)
                m = x.max(axis=1, keepdims=True)
                ll = float((m[:, 0] + np.log(np.exp(x - m).sum(axis=1))).sum())
                held[s] += ll
                per_fold[s].append(ll)
    n_days = max(len(days), 1)
    gains = {s: (held[s] - held["pooled"]) / n_days for s in SCHEMES}
    wins = {s: sum(a > b for a, b in zip(per_fold[s], per_fold["pooled"])) for s in SCHEMES}
    n_folds = len(per_fold["pooled"])
    # A scheme is taken when it beats the pooled model in most held-out weeks (MIN_WINS of them) and
    # gains min_gain nats per day over the scheme chosen so far (coarser schemes first).
    best = "pooled"
    for s in SCHEMES:
        if (s != "pooled" and n_folds and wins[s] >= math.ceil(MIN_WINS * n_folds)
                and gains[s] >= gains[best] + min_gain):
            best = s
    weights: dict[Context, np.ndarray] = {}
    counts: dict[Context, int] = {}
    if best != "pooled":
        everything = np.ones(len(points), dtype=bool)
        table = _weights(best, resp, seconds, everything, smoothing)
        labels = _labels(best, seconds)
        for lab, w in table.items():
            ctx = _context_of_label(best, lab)
            weights[ctx] = w
            counts[ctx] = int((labels == lab).sum())
    return ContextChoice(best, gains, wins, n_folds, weights, counts)


__all__ = ["Context", "ContextChoice", "DAY_KINDS", "DAY_PARTS", "SCHEMES", "choose_context", "context_at",
           "context_from_key", "day_part", "hours", "in_context"]
