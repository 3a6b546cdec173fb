"""Synthetic placement memories shaped like the real one, for tests and benchmarks.

29 classes, ~13.8k detections, 50..1500 per class, in an 8 x 6 m home. Each class keeps 1-4 habit
spots on furniture surfaces: a spot is a tight, flat cluster (1-5 cm along the surface, a few mm in
height, rotated in the floor plane) and a few percent of detections are outliers anywhere in the home.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HOME_SIZE = (8.0, 6.0, 2.0)                      # x, y extent of the floor plan, z of the reachable volume
SURFACE_HEIGHTS = (0.0, 0.42, 0.45, 0.74, 0.76, 0.9, 1.1, 1.45, 1.8)   # floor, seats, tables, shelves


@dataclass(frozen=True)
class SyntheticClass:
    points: np.ndarray        # (n, 3)
    is_outlier: np.ndarray    # (n,) bool
    centres: np.ndarray       # (k, 3) generating spot centres
    spot_weights: np.ndarray  # (k,) share of the inlier detections at each spot
    covariances: np.ndarray   # (k, 3, 3) generating covariances
    labels: np.ndarray        # (n,) spot index, -1 for outliers


def spot_covariance(rng: np.random.Generator) -> np.ndarray:
    """A flat cluster: 1-5 cm along the surface in a random direction, 2-5 mm in height."""
    sx, sy = rng.uniform(0.01, 0.05, size=2)
    sz = rng.uniform(0.002, 0.005)
    a = rng.uniform(0.0, np.pi)
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return rot @ np.diag([sx * sx, sy * sy, sz * sz]) @ rot.T


def sample_spots(rng: np.random.Generator, n_spots: int) -> np.ndarray:
    """Spot centres at least 0.5 m apart, on surface heights, inside the walls."""
    centres: list[np.ndarray] = []
    while len(centres) < n_spots:
        c = np.array([rng.uniform(0.3, HOME_SIZE[0] - 0.3), rng.uniform(0.3, HOME_SIZE[1] - 0.3),
                      rng.choice(SURFACE_HEIGHTS)])
        if all(np.linalg.norm(c - o) > 0.5 for o in centres):
            centres.append(c)
    return np.array(centres)


def make_class(rng: np.random.Generator, n: int, n_spots: int, outlier_fraction: float) -> SyntheticClass:
    centres = sample_spots(rng, n_spots)
    # Unequal habits, but every spot keeps >= 8% so "a spot with >= 5% of the points" is well defined.
    shares = rng.dirichlet(np.full(n_spots, 2.0))
    shares = np.maximum(shares, 0.08)
    shares /= shares.sum()
    covs = np.stack([spot_covariance(rng) for _ in range(n_spots)])
    n_out = int(round(outlier_fraction * n))
    counts = rng.multinomial(n - n_out, shares)
    pts, labels = [], []
    for s in range(n_spots):
        pts.append(rng.multivariate_normal(centres[s], covs[s], size=counts[s]))
        labels.append(np.full(counts[s], s))
    pts.append(rng.uniform((0.0, 0.0, 0.0), HOME_SIZE, size=(n_out, 3)))
    labels.append(np.full(n_out, -1))
    points, lab = np.concatenate(pts), np.concatenate(labels)
    order = rng.permutation(len(points))
    return SyntheticClass(points[order], lab[order] < 0, centres, shares, covs, lab[order])


def class_sizes(rng: np.random.Generator, n_classes: int = 29, total: int = 13848,
                smallest: int = 50, largest: int = 1500) -> np.ndarray:
    """Log-uniform sizes in [smallest, largest], rescaled to sum to ``total`` (a long-tailed memory)."""
    raw = np.exp(rng.uniform(np.log(smallest), np.log(largest), size=n_classes))
    raw[0], raw[1] = smallest, largest
    free = raw[2:] * (total - smallest - largest) / raw[2:].sum()
    sizes = np.concatenate([[smallest, largest], np.clip(free, smallest, largest)]).round().astype(int)
    sizes[-1] += total - sizes.sum()
    return sizes


def make_memory(seed: int = 0, n_classes: int = 29, total: int = 13848,
                outlier_fraction: float = 0.03) -> dict[str, SyntheticClass]:
    """A whole synthetic memory: class name -> its detections and ground truth."""
    rng = np.random.default_rng(seed)
    sizes = class_sizes(rng, n_classes, total)
    return {f"class_{i:02d}": make_class(rng, int(n), int(rng.integers(1, 5)), outlier_fraction)
            for i, n in enumerate(sizes)}
