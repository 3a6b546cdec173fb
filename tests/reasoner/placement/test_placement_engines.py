"""The two engines agree, and either one finds the habits that generated the data."""
from __future__ import annotations

import numpy as np
import pytest
from sklearn.mixture import GaussianMixture

from reasoner.placement import fit_placements, n_parameters
from reasoner.placement.model import COVARIANCE_TYPES, candidate_grid


def test_parameter_counts_match_sklearn():
    x = np.random.default_rng(0).normal(size=(20, 3))
    for t in COVARIANCE_TYPES:
        for k in (1, 3):
            gm = GaussianMixture(k, covariance_type=t, random_state=0).fit(x)
            assert n_parameters(k, t) == gm._n_parameters()


def test_candidate_grid_is_bounded_by_the_data():
    assert max(k for k, _ in candidate_grid(3, 8)) == 3
    assert ("tied" not in {t for k, t in candidate_grid(5, 8) if k == 1})


def test_engines_select_the_same_model(fits, samples):
    fast, ref = fits["fast"], fits["sklearn"]
    assert fast.keys() == ref.keys() == samples.keys()
    agree = [(f.n_components, f.covariance_type) == (r.n_components, r.covariance_type)
             and abs(f.bic - r.bic) <= 1e-3 * abs(r.bic) for f, r in ((fast[c], ref[c]) for c in samples)]
    assert np.mean(agree) >= 0.95
    # Beyond the winners: every candidate of the sweep was fitted by both engines, to the same BIC.
    pairs = [(f, r) for c in samples for f, r in zip(fast[c].candidates, ref[c].candidates)]
    assert all((f.n_components, f.covariance_type) == (r.n_components, r.covariance_type) for f, r in pairs)
    assert all(np.isfinite(r.bic) and np.isfinite(f.bic) for f, r in pairs)
    assert np.mean([abs(f.bic - r.bic) <= 1e-6 * abs(r.bic) for f, r in pairs]) >= 0.95


def test_engines_agree_on_small_and_degenerate_classes():
    rng = np.random.default_rng(0)
    samples = {"two points": np.array([[0.0, 0, 0], [1, 1, 1]]),
               "duplicates": np.array([[0.0, 0, 0]] * 3 + [[1.0, 1, 1]] * 2),
               "on a line": np.c_[np.linspace(0, 1, 30), np.zeros(30), np.zeros(30)],
               "one spot": rng.normal(size=(200, 3)) * [0.02, 0.03, 0.003] + [2.0, 3.0, 0.75]}
    fast, ref = (fit_placements(samples, engine=e) for e in ("fast", "sklearn"))
    for c in samples:
        f, r = fast[c], ref[c]
        assert (f.n_components, f.covariance_type) == (r.n_components, r.covariance_type), c
        assert abs(f.bic - r.bic) <= 1e-6 * abs(r.bic), c
    assert fast["one spot"].n_components == 1


def test_fast_engine_is_deterministic(samples, fits):
    again = fit_placements(samples, engine="fast", seed=0)
    for c, m in fits["fast"].items():
        a = again[c]
        assert (a.covariance_type, a.bic, a.log_likelihood) == (m.covariance_type, m.bic, m.log_likelihood)
        for field in ("weights", "means", "covariances"):
            assert np.array_equal(getattr(a, field), getattr(m, field))


@pytest.mark.parametrize("engine", ["fast", "sklearn"])
def test_habits_are_recovered(fits, memory, engine):
    """Every spot holding >= 5% of a class's detections has a component mean within 10 cm of it."""
    for c, truth in memory.items():
        model = fits[engine][c]
        for s, centre in enumerate(truth.centres):
            if np.mean(truth.labels == s) >= 0.05:
                assert np.linalg.norm(model.means - centre, axis=1).min() < 0.10, (c, s)


@pytest.mark.parametrize("engine", ["fast", "sklearn"])
def test_stored_covariances_are_full_and_positive_definite(fits, engine):
    for m in fits[engine].values():
        k = m.n_components
        assert m.weights.shape == (k,) and m.means.shape == (k, 3) and m.covariances.shape == (k, 3, 3)
        assert np.isclose(m.weights.sum(), 1.0)
        assert np.all(np.linalg.eigvalsh(m.covariances) > 0)
        assert m.n_samples == m.weight_sum


def test_unknown_engine_and_weights_on_sklearn_are_refused(samples):
    one = {"a": samples["class_00"]}
    with pytest.raises(ValueError, match="unknown engine"):
        fit_placements(one, engine="gpu")
    with pytest.raises(ValueError, match="fast"):
        fit_placements(one, weights={"a": np.ones(len(one["a"]))}, engine="sklearn")


def test_too_small_classes_are_left_out():
    out = fit_placements({"one": np.zeros((1, 3)), "two": np.array([[0.0, 0, 0], [1.0, 1, 1]])})
    assert list(out) == ["two"] and out["two"].n_components <= 2


def test_sklearn_fits_a_component_per_point():
    # Every point its own tied component: the covariance is reg_covar * I up to rounding, and its inverse
    # used to come out asymmetric enough for sklearn to refuse it ("should be symmetric, positive-definite").
    x = np.random.default_rng(0).normal(size=(8, 3)) * [0.3, 0.3, 0.05] + [2.8, 3.4, 0.87]
    (model,) = fit_placements({"few": x}, engine="sklearn").values()
    assert np.isfinite(model.bic)
    assert any(c.n_components == 8 and c.covariance_type == "tied" and np.isfinite(c.bic) for c in model.candidates)
