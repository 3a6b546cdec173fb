"""What a fitted placement mixture is: plain data, the same whichever engine fitted it."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Order matters: it is the tie-break when two candidates have the same BIC (fewer parameters first
# within a k), and both engines enumerate candidates in it.
COVARIANCE_TYPES: tuple[str, ...] = ("spherical", "diag", "tied", "full")

# EM settings shared by both engines (scikit-learn's defaults, named once so they cannot drift apart).
TOL = 1e-3          # convergence: change of the mean log-likelihood lower bound
REG_COVAR = 1e-6    # added to covariance diagonals
MAX_ITER = 100
MIN_SAMPLES = 2     # scikit-learn refuses to fit fewer


def n_parameters(n_components: int, covariance_type: str, n_features: int = 3) -> int:
    """Free parameters of a mixture, counted exactly as scikit-learn's ``GaussianMixture._n_parameters``."""
    k, d = n_components, n_features
    cov = {"full": k * d * (d + 1) / 2.0, "diag": k * d, "tied": d * (d + 1) / 2.0,
           "spherical": k}[covariance_type]
    return int(cov + d * k + k - 1)


def bic(log_likelihood: float, n_components: int, covariance_type: str, n_samples: float,
        n_features: int = 3) -> float:
    """BIC = -2 log L + p log n; with sample weights L is the weighted likelihood and n the weight sum."""
    return -2.0 * log_likelihood + n_parameters(n_components, covariance_type, n_features) * math.log(n_samples)


def candidate_grid(n_samples: int, max_components: int) -> list[tuple[int, str]]:
    """The (k, covariance type) candidates for a class, in the canonical order both engines use.

    k is bounded by the data (at most one component per distinct sample). For k = 1 the tied
    model is the full model (same parameters, same likelihood), so it is left out: otherwise the
    choice between two identical models would hang on rounding and the engines could disagree.
    """
    k_max = max(1, min(max_components, n_samples))
    return [(k, t) for k in range(1, k_max + 1) for t in COVARIANCE_TYPES if not (k == 1 and t == "tied")]


@dataclass(frozen=True)
class CandidateScore:
    """One fitted candidate of the model-selection sweep."""

    n_components: int
    covariance_type: str
    bic: float
    log_likelihood: float
    n_iter: int
    converged: bool


@dataclass(frozen=True)
class PlacementMixture:
    """A fitted Gaussian mixture of one class's positions (map frame, metres).

    ``covariances`` is always (k, 3, 3), whatever the type (a tied model repeats its matrix, a diagonal
    or spherical one is stored as its diagonal matrix), so downstream code and the KB need one shape.
    ``n_samples`` is the number of detections; ``weight_sum`` the sum of their sample weights (equal to
    ``n_samples`` without recency weighting); ``log_likelihood`` is the total (weighted) log-likelihood.
    """

    covariance_type: str
    weights: np.ndarray       # (k,)
    means: np.ndarray         # (k, 3)
    covariances: np.ndarray   # (k, 3, 3)
    bic: float
    n_samples: int
    log_likelihood: float
    weight_sum: float
    n_iter: int = 0
    converged: bool = True
    engine: str = ""
    candidates: tuple[CandidateScore, ...] = field(default=(), repr=False, compare=False)

    @property
    def n_components(self) -> int:
        return int(self.weights.shape[0])

    @property
    def n_parameters(self) -> int:
        return n_parameters(self.n_components, self.covariance_type, self.means.shape[1])


def select_lowest_bic(candidates: list[CandidateScore]) -> CandidateScore:
    """The lowest-BIC candidate; ties go to the first in canonical order (``min`` is stable)."""
    finite = [c for c in candidates if math.isfinite(c.bic)]
    if not finite:
        raise ValueError("no candidate mixture could be fitted")
    return min(finite, key=lambda c: c.bic)
