"""The probability of an observation: calibrated, high at the habits, low far from them."""
from __future__ import annotations

import numpy as np
import pytest

from reasoner.placement import PlacementProbability
from reasoner.placement.synthetic import HOME_SIZE


def sample_model(model, n, rng):
    counts = rng.multinomial(n, model.weights)
    return np.concatenate([rng.multivariate_normal(m, c, size=k)
                           for m, c, k in zip(model.means, model.covariances, counts)])


def test_calibrated_on_samples_of_the_model(fits):
    rng = np.random.default_rng(11)
    for c in ("class_00", "class_01", "class_05"):
        model = fits["fast"][c]
        prob = PlacementProbability.from_model(model)
        p = np.sort(prob.probability(sample_model(model, 20000, rng)))
        assert abs(np.mean(p < 0.05) - 0.05) < 0.01
        # Uniform on [0, 1]: the empirical CDF stays within a KS band of the diagonal.
        assert np.max(np.abs(p - (np.arange(len(p)) + 0.5) / len(p))) < 0.025


def test_means_are_usual_and_far_points_are_not(fits):
    for model in fits["fast"].values():
        prob = PlacementProbability.from_model(model)
        density = prob.density_at_means()
        assert prob.probability(model.means[[np.argmax(density)]])[0] > 0.999
        far = np.array([[-5.0, -5.0, 5.0], [20.0, 3.0, 1.0]])
        assert np.all(prob.probability(far) == 0.0)


def test_symmetric_mixture_means_have_p_near_one():
    cov = np.diag([0.02, 0.03, 0.004]) ** 2
    prob = PlacementProbability([0.5, 0.5], [[1.0, 1.0, 0.75], [5.0, 3.0, 0.45]], np.stack([cov, cov]))
    assert np.all(prob.probability_at_means() > 0.99)


def test_depends_only_on_stored_parameters(fits):
    """A model read back from the KB as plain numbers gives identical probabilities."""
    model = fits["fast"]["class_03"]
    a = PlacementProbability.from_model(model)
    b = PlacementProbability(model.weights.tolist(), model.means.tolist(), model.covariances.tolist())
    pts = np.random.default_rng(2).uniform((0, 0, 0), HOME_SIZE, size=(100, 3))
    pts[:10] = model.means[0] + 0.01
    assert np.array_equal(a.probability(pts), b.probability(pts))


@pytest.mark.parametrize("engine", ["fast", "sklearn"])
def test_threshold_separates_misplaced_from_usual(fits, memory, engine):
    """Held-out detections: as many at the habits (drawn from the generating spots) as misplaced
    (anywhere in the home); the default threshold 0.05 tells them apart."""
    rng = np.random.default_rng(7)
    tp = fp = fn = 0
    for c, truth in memory.items():
        prob = PlacementProbability.from_model(fits[engine][c])
        n = 50
        spots = rng.choice(len(truth.centres), size=n, p=truth.spot_weights)
        usual = np.stack([rng.multivariate_normal(truth.centres[s], truth.covariances[s]) for s in spots])
        misplaced = rng.uniform((0.0, 0.0, 0.0), HOME_SIZE, size=(n, 3))
        flag_usual, flag_mis = prob.probability(usual) < 0.05, prob.probability(misplaced) < 0.05
        tp += flag_mis.sum()
        fn += (~flag_mis).sum()
        fp += flag_usual.sum()
    assert tp / (tp + fp) >= 0.9 and tp / (tp + fn) >= 0.9
