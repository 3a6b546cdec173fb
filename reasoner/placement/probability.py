"""The calibrated probability of an observation under a class's placement mixture.

p(x) = P_{y ~ GMM}[ f(y) <= f(x) ]: the mixture's probability mass at densities no higher than the
density at x. It is calibrated by construction (for x drawn from the mixture, p(x) is uniform on
[0, 1], so a threshold of 0.05 flags 5% of the model's own mass) and comparable across classes
whose mixtures have very different spreads, which raw densities are not.

There is no closed form for a mixture, so the distribution of f(Y) is estimated once per model from a
fixed-seed sample of size M (stratified over components: round(M w_k) draws each) and kept sorted;
p(x) is then a binary search. The standard error is sqrt(p (1 - p) / M), 0.0015 at p = 0.05 for
M = 20000. Only weights, means and full covariances are used, so a model read back from the KB gives
the same numbers as the freshly fitted one.
"""
from __future__ import annotations

import math

import numpy as np

N_SAMPLES = 20000


def log_density(weights: np.ndarray, means: np.ndarray, covariances: np.ndarray, points: np.ndarray) -> np.ndarray:
    """log f(x) of the mixture at each of the (n, 3) points."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    chol = np.linalg.cholesky(covariances)                                  # (k, d, d)
    d = means.shape[1]
    diff = points[None, :, :] - means[:, None, :]                           # (k, n, d)
    z = np.linalg.solve(chol, diff.transpose(0, 2, 1))                      # (k, d, n)
    maha = (z ** 2).sum(1)                                                  # (k, n)
    logdet = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(1)
    logp = (np.log(np.asarray(weights))[:, None] - 0.5 * (d * math.log(2 * math.pi) + logdet[:, None] + maha))
    m = logp.max(0)
    return m + np.log(np.exp(logp - m).sum(0))


def _stratified_counts(weights: np.ndarray, n: int) -> np.ndarray:
    """round(n w_k) draws per component, summing exactly to n (largest remainders get the rest)."""
    raw = np.asarray(weights, dtype=np.float64) / np.sum(weights) * n
    counts = np.floor(raw).astype(int)
    rest = n - counts.sum()
    counts[np.argsort(-(raw - counts), kind="stable")[:rest]] += 1
    return counts


class PlacementProbability:
    """The probability map of one class, built from stored mixture parameters."""

    def __init__(self, weights, means, covariances, n_samples: int = N_SAMPLES, seed: int = 0) -> None:
        self.weights = np.asarray(weights, dtype=np.float64)
        self.means = np.asarray(means, dtype=np.float64).reshape(len(self.weights), -1)
        d = self.means.shape[1]
        self.covariances = np.asarray(covariances, dtype=np.float64).reshape(len(self.weights), d, d)
        rng = np.random.default_rng(seed)
        chol = np.linalg.cholesky(self.covariances)
        draws = [self.means[k] + rng.standard_normal((n, d)) @ chol[k].T
                 for k, n in enumerate(_stratified_counts(self.weights, n_samples)) if n > 0]
        self._sorted = np.sort(self.log_density(np.concatenate(draws)))

    @classmethod
    def from_model(cls, model, n_samples: int = N_SAMPLES, seed: int = 0) -> PlacementProbability:
        """From anything with ``weights``, ``means`` and ``covariances`` (a `PlacementMixture`, a KB row)."""
        return cls(model.weights, model.means, model.covariances, n_samples, seed)

    def log_density(self, points: np.ndarray) -> np.ndarray:
        return log_density(self.weights, self.means, self.covariances, points)

    def probability_of_log_density(self, logf: np.ndarray) -> np.ndarray:
        return np.searchsorted(self._sorted, np.asarray(logf), side="right") / len(self._sorted)

    def probability(self, points: np.ndarray) -> np.ndarray:
        """p(x) in [0, 1] for each of the (n, 3) points; low means unusual for this class."""
        return self.probability_of_log_density(self.log_density(points))

    def density_at_means(self) -> np.ndarray:
        """The mixture density f at each component mean (what the KB stores per cluster)."""
        return np.exp(self.log_density(self.means))

    def probability_at_means(self) -> np.ndarray:
        return self.probability(self.means)
