"""The one entry point: learn a placement mixture per object class."""
from __future__ import annotations

from collections.abc import Hashable, Mapping

import numpy as np

from reasoner.placement.model import MIN_SAMPLES, REG_COVAR, PlacementMixture

ENGINES = ("fast", "sklearn")


def fit_placements(samples: Mapping[Hashable, np.ndarray], weights: Mapping[Hashable, np.ndarray] | None = None,
                   engine: str = "fast", max_components: int = 8, seed: int = 0,
                   device=None, threads: int | None = 1, reg_covar: float = REG_COVAR
                   ) -> dict[Hashable, PlacementMixture]:
    """Fit one lowest-BIC Gaussian mixture per class over k = 1..max_components and 4 covariance types.

    ``samples`` maps a class to its (n, 3) map-frame positions; ``weights`` (optional, fast engine
    only) to per-sample weights, e.g. `recency.half_life_weights`. Classes with fewer than
    ``MIN_SAMPLES`` detections cannot be fitted and are absent from the result (callers report them).
    Same inputs and seed give bitwise-identical results on the same device. ``device`` and
    ``threads`` (torch CPU threads during the fit; see `torch_engine.CPU_THREADS`) are fast-engine only.

    ``reg_covar`` (m^2, added to every covariance diagonal) defaults to scikit-learn's 1e-6, i.e. a
    1 mm floor: BIC then happily spends a component on one or two isolated outlier detections
    (weight ~1/n, 1 mm wide). Consumers listing "places" should ignore clusters of negligible weight,
    or fit with a floor that matches the sensor (e.g. 1e-4 for 1 cm).
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if max_components < 1:
        raise ValueError(f"max_components must be >= 1, got {max_components}")
    names = [c for c, p in samples.items() if len(p) >= MIN_SAMPLES]
    points = [np.asarray(samples[c], dtype=np.float64).reshape(-1, 3) for c in names]
    w = None
    if weights is not None:
        w = [np.asarray(weights[c], dtype=np.float64).reshape(-1) for c in names]
        for c, p, wc in zip(names, points, w):
            if wc.shape[0] != p.shape[0] or not np.all(wc >= 0) or not wc.sum() > 0:
                raise ValueError(f"weights of class {c!r}: need {p.shape[0]} non-negative values, not all zero")
    if not names:
        return {}
    if engine == "fast":
        from reasoner.placement.torch_engine import fit_torch
        fitted = fit_torch(points, w, max_components=max_components, seed=seed, device=device,
                           threads=threads, reg_covar=reg_covar)
    else:
        from reasoner.placement.sklearn_engine import fit_sklearn
        fitted = fit_sklearn(points, w, max_components=max_components, seed=seed, reg_covar=reg_covar)
    return dict(zip(names, fitted))
