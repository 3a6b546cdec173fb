"""The reference engine: scikit-learn's GaussianMixture, one fit per candidate, lowest BIC wins.

It starts every fit from the shared k-means labels (see `kmeans`) by passing the parameters sklearn's
own k-means init would compute from them as ``weights_init``/``means_init``/``precisions_init``;
``init_params="random"`` then only feeds a throwaway responsibility matrix, so sklearn runs no
k-means of its own. scikit-learn has no sample weights: weighted fits are the fast engine's job.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import torch
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

from reasoner.placement.batching import make_blocks
from reasoner.placement.kmeans import kmeans_init
from reasoner.placement.model import (MAX_ITER, REG_COVAR, TOL, CandidateScore, PlacementMixture,
                                      candidate_grid, select_lowest_bic)


def init_from_labels(x: np.ndarray, labels: np.ndarray, k: int, covariance_type: str,
                     reg_covar: float = REG_COVAR) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sklearn's ``_estimate_gaussian_parameters`` on one-hot labels, returned as init arguments."""
    resp = np.zeros((len(x), k))
    resp[np.arange(len(x)), labels] = 1.0
    nk = resp.sum(0) + 10 * np.finfo(resp.dtype).eps
    means = resp.T @ x / nk[:, None]
    if covariance_type == "full":
        cov = np.empty((k, 3, 3))
        for m in range(k):
            diff = x - means[m]
            cov[m] = (resp[:, m] * diff.T) @ diff / nk[m] + reg_covar * np.eye(3)
        prec = np.linalg.inv(cov)
    elif covariance_type == "tied":
        cov = (x.T @ x - (nk * means.T) @ means) / nk.sum() + reg_covar * np.eye(3)
        prec = np.linalg.inv(cov)
    else:
        var = resp.T @ (x * x) / nk[:, None] - means ** 2 + reg_covar
        prec = 1.0 / (var if covariance_type == "diag" else var.mean(1))
    if covariance_type in ("full", "tied"):
        # inv() of a covariance that is almost exactly reg_covar * I (every point its own component) is off
        # symmetric by ~1e-3 after the 1e6 blow-up, and sklearn then rejects it as not symmetric.
        prec = (prec + np.swapaxes(prec, -1, -2)) / 2
    # nk / nk.sum(), not nk / n: with the +10 eps a single component would weigh 1 + 1e-15, and
    # sklearn rejects user weights outside [0, 1].
    return nk / nk.sum(), means, prec


def full_covariances(gm: GaussianMixture) -> np.ndarray:
    """sklearn's per-type covariance storage -> (k, 3, 3)."""
    k, cov = gm.n_components, gm.covariances_
    if gm.covariance_type == "full":
        return cov.copy()
    if gm.covariance_type == "tied":
        return np.repeat(cov[None], k, 0)
    if gm.covariance_type == "diag":
        return np.stack([np.diag(c) for c in cov])
    return cov[:, None, None] * np.eye(3)[None]


def fit_one(x: np.ndarray, labels: np.ndarray, k: int, covariance_type: str, seed: int,
            max_iter: int = MAX_ITER, tol: float = TOL, reg_covar: float = REG_COVAR) -> GaussianMixture:
    w0, mu0, p0 = init_from_labels(x, labels, k, covariance_type, reg_covar)
    gm = GaussianMixture(n_components=k, covariance_type=covariance_type, tol=tol, reg_covar=reg_covar,
                         max_iter=max_iter, n_init=1, init_params="random", weights_init=w0,
                         means_init=mu0, precisions_init=p0, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gm.fit(x)
    return gm


def fit_sklearn(samples: list[np.ndarray], weights: list[np.ndarray] | None = None, max_components: int = 8,
                seed: int = 0, max_iter: int = MAX_ITER, tol: float = TOL, reg_covar: float = REG_COVAR
                ) -> list[PlacementMixture]:
    """One lowest-BIC mixture per entry of ``samples``, by scikit-learn."""
    if weights is not None:
        raise ValueError("the sklearn engine has no sample weights (scikit-learn's GaussianMixture takes "
                         "none); use engine='fast' for recency weighting")
    samples = [np.asarray(p, dtype=np.float64) for p in samples]
    grids = [candidate_grid(len(np.unique(p, axis=0)), max_components) for p in samples]
    km = kmeans_init(make_blocks(samples, None, torch.device("cpu")), [max(k for k, _ in g) for g in grids], seed)
    out = []
    for c, (x, grid) in enumerate(zip(samples, grids)):
        scores, models = [], []
        for k, t in grid:
            try:
                gm = fit_one(x, km.labels(c, k), k, t, seed, max_iter, tol, reg_covar)
            except ValueError as err:     # only an ill-defined covariance disqualifies a candidate
                if "ill-defined empirical covariance" not in str(err):
                    raise
                scores.append(CandidateScore(k, t, math.inf, -math.inf, 0, False))
                models.append(None)
                continue
            ll = float(gm.score(x) * len(x))
            scores.append(CandidateScore(k, t, float(gm.bic(x)), ll, int(gm.n_iter_), bool(gm.converged_)))
            models.append(gm)
        best = select_lowest_bic(scores)
        gm = models[scores.index(best)]
        out.append(PlacementMixture(
            covariance_type=best.covariance_type, weights=gm.weights_.copy(), means=gm.means_.copy(),
            covariances=full_covariances(gm), bic=best.bic, n_samples=len(x), log_likelihood=best.log_likelihood,
            weight_sum=float(len(x)), n_iter=best.n_iter, converged=best.converged, engine="sklearn",
            candidates=tuple(scores)))
    return out
