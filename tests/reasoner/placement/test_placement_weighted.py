"""Weighted EM: integer weights equal duplicated samples, and recency weighting follows a moved habit."""
from __future__ import annotations

from datetime import datetime, timedelta, timezone

import numpy as np

from reasoner.placement import fit_placements, half_life_weights
from reasoner.placement.synthetic import make_class


def test_half_life_weights():
    t0 = datetime(2025, 1, 1, tzinfo=timezone.utc)
    ts = np.array([t0, t0 + timedelta(days=7), t0 + timedelta(days=14)], dtype=object)
    assert np.allclose(half_life_weights(ts, 7.0), [0.25, 0.5, 1.0])
    secs = np.array([t.timestamp() for t in ts])
    assert np.allclose(half_life_weights(secs, 14.0, now=secs[-1]), [0.5, 2 ** -0.5, 1.0])


def test_integer_weights_equal_duplicated_samples():
    rng = np.random.default_rng(3)
    x = make_class(rng, 300, 3, 0.0).points
    w = rng.integers(1, 4, size=len(x)).astype(float)
    weighted = fit_placements({"a": x}, weights={"a": w})["a"]
    duplicated = fit_placements({"a": np.repeat(x, w.astype(int), axis=0)})["a"]
    assert (weighted.n_components, weighted.covariance_type) == (duplicated.n_components, duplicated.covariance_type)
    assert abs(weighted.bic - duplicated.bic) <= 1e-6 * abs(duplicated.bic)
    order_w, order_d = np.argsort(weighted.means[:, 0]), np.argsort(duplicated.means[:, 0])
    assert np.allclose(weighted.means[order_w], duplicated.means[order_d], atol=1e-6)
    assert np.allclose(weighted.weights[order_w], duplicated.weights[order_d], atol=1e-6)


def test_map_follows_a_moved_habit():
    """A mug on the kitchen table for 30 days, then on the desk for 10: a short half-life moves the map."""
    rng = np.random.default_rng(5)
    a, b = np.array([2.0, 1.5, 0.75]), np.array([6.0, 4.0, 0.74])
    per_day = 12
    days = np.repeat(np.arange(40), per_day) + rng.uniform(0, 1, 40 * per_day)
    at_b = days >= 30
    spread = np.array([0.03, 0.02, 0.003])
    x = np.where(at_b[:, None], b, a) + rng.normal(size=(len(days), 3)) * spread
    seconds = days * 86400.0

    plain = fit_placements({"mug": x})["mug"]
    assert np.linalg.norm(plain.means[np.argmax(plain.weights)] - a) < 0.05

    recent = fit_placements({"mug": x}, weights={"mug": half_life_weights(seconds, 3.0)})["mug"]
    dominant = recent.means[np.argmax(recent.weights)]
    assert np.linalg.norm(dominant - b) < 0.05
    assert recent.weights.max() > 0.9
