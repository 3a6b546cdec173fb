"""Recency weights, so the placement map follows habits that change."""
from __future__ import annotations

from datetime import datetime

import numpy as np

SECONDS_PER_DAY = 86400.0


def _seconds(t) -> np.ndarray:
    """POSIX seconds from datetimes, numpy datetime64 or numbers (already seconds)."""
    a = np.asarray(t)
    if np.issubdtype(a.dtype, np.datetime64):
        return a.astype("datetime64[us]").astype(np.int64) / 1e6
    if a.dtype == object:
        return np.array([x.timestamp() if isinstance(x, datetime) else float(x) for x in a.ravel()]).reshape(a.shape)
    return a.astype(np.float64)


def half_life_weights(timestamps, half_life_days: float, now=None) -> np.ndarray:
    """w = 0.5 ** (age_days / half_life): a detection half a life old counts half.

    ``now`` defaults to the newest timestamp (not the wall clock), so re-learning the same memory
    gives the same map. Detections after ``now`` count fully.
    """
    if not half_life_days > 0:
        raise ValueError(f"half-life must be a positive number of days, got {half_life_days!r}")
    t = _seconds(timestamps)
    ref = float(t.max()) if now is None else float(_seconds(now))
    age_days = np.clip((ref - t) / SECONDS_PER_DAY, 0.0, None)
    return 0.5 ** (age_days / half_life_days)
