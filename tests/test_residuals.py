"""Residual tests: verdicts on right and wrong models, bounds against Monte Carlo and by hand."""

import numpy as np
import pytest
from scipy import signal, stats

from identification.armax import fit_armax
from identification.data import Experiment
from identification.model import ArmaxModel
from identification.residuals import residual_tests

DT = 0.05
A = np.array([1.0, -1.5, 0.8])  # poles of radius 0.89 at 1.85 Hz
B = np.array([0.0, 0.5, 0.3])
C = np.array([1.0, 0.5])


def armax_data(seed: int, n: int = 4000, noise: float = 0.3) -> Experiment:
    """ARMAX data ``A y = B u + C e`` driven by a coloured input."""
    rng = np.random.default_rng(seed)
    u = signal.lfilter([1.0], [1.0, -0.7], rng.standard_normal(n))
    y = signal.lfilter(B, A, u) + signal.lfilter(C, A, noise * rng.standard_normal(n))
    return Experiment(u, y, DT)


TRUE = ArmaxModel.from_polynomials(A, B, C, dt=DT)


def test_true_model_passes_every_test():
    result = residual_tests(TRUE, armax_data(0))
    assert result.passed
    assert result.whiteness_passed and result.autocorrelation_passed
    assert result.independence_passed
    assert result.autocorrelation[0] == pytest.approx(1.0)
    assert result.n_samples == 4000 - 2  # the two conditioning samples are dropped
    assert result.ljung_box_dof == 25 - 1  # M - n_c


def test_under_ordered_model_fails():
    # a first-order model cannot follow the resonance: residuals coloured and input-correlated
    wrong = ArmaxModel.from_polynomials([1.0, -0.8], [0.0, 0.9], [1.0], dt=DT)
    result = residual_tests(wrong, armax_data(0))
    assert not result.passed
    assert not result.whiteness_passed and not result.autocorrelation_passed
    assert not result.independence_passed
    assert result.ljung_box_p_value < 1e-10


def test_fitted_model_passes_at_the_true_order_and_fails_below_it():
    estimation, validation = armax_data(7), armax_data(8)
    right = fit_armax(estimation, 2, 2, 1)
    for data in (estimation, validation):
        assert residual_tests(right, data).passed
    for low in ((1, 1, 1), (2, 1, 1)):  # too few poles; too few zeros
        result = residual_tests(fit_armax(estimation, *low), validation)
        assert not (result.whiteness_passed or result.autocorrelation_passed)
        assert not (result.independence_passed or result.passed)
    # the right plant with too simple a noise model fails whiteness only
    result = residual_tests(fit_armax(estimation, 2, 2, 0), validation)
    assert result.independence_passed and not result.whiteness_passed


def test_wrong_noise_model_fails_whiteness_but_not_independence():
    # the right plant with an output-error noise model (C = A): residual = coloured v only
    oe = ArmaxModel.from_polynomials(A, B, A, dt=DT)
    result = residual_tests(oe, armax_data(1), max_lag=10)
    assert not result.whiteness_passed and not result.autocorrelation_passed
    assert result.independence_passed


def test_cross_correlation_bound_accounts_for_coloured_residual_and_input():
    """With coloured residuals independent of a coloured input, sd(r_eu) > 1/sqrt(N)."""
    oe = ArmaxModel.from_polynomials(A, B, A, dt=DT)
    correlations, bounds = [], []
    for seed in range(80):
        result = residual_tests(oe, armax_data(10 + seed, n=2000), max_lag=6)
        correlations.append(result.cross_correlation)
        bounds.append(result.cross_correlation_bound)
        n = result.n_samples
    z = stats.norm.ppf(0.995)
    measured_sd = np.std(correlations, axis=0, ddof=1).mean()
    predicted_sd = np.mean(bounds) / z
    assert predicted_sd > 1.3 / np.sqrt(n)  # the naive 1/sqrt(N) would be too narrow
    assert measured_sd > 1.3 / np.sqrt(n)
    assert measured_sd == pytest.approx(predicted_sd, rel=0.12)


def test_autocorrelation_bound_and_family_false_alarm_rate():
    """For white residuals, sd(r_e(k)) ~ 1/sqrt(N) and the verdict rejects at about alpha."""
    rng = np.random.default_rng(5)
    white = ArmaxModel.from_polynomials([1.0], [0.0, 0.0], [1.0], dt=DT)
    correlations, rejected = [], 0
    for _ in range(400):
        data = Experiment(rng.standard_normal(500), rng.standard_normal(500), DT)
        result = residual_tests(white, data, max_lag=10, alpha=0.1)
        correlations.append(result.autocorrelation[1:])
        rejected += not result.autocorrelation_passed
    assert np.std(correlations) == pytest.approx(1 / np.sqrt(499), rel=0.1)
    assert 0.05 < rejected / 400 < 0.15


def test_ljung_box_matches_textbook_formula_for_one_record():
    rng = np.random.default_rng(2)
    e = signal.lfilter([1.0], [1.0, -0.2], rng.standard_normal(800))
    white = ArmaxModel.from_polynomials([1.0], [0.0, 0.0], [1.0], dt=DT)
    result = residual_tests(white, Experiment(rng.standard_normal(800), e, DT), max_lag=12)
    x = e[1:] - e[1:].mean()  # k0 = 1 for b = [0, 0]
    n = x.size
    r = np.array([np.dot(x[k:], x[: n - k]) for k in range(1, 13)]) / np.dot(x, x)
    q = n * (n + 2) * np.sum(r**2 / (n - np.arange(1, 13)))
    assert result.ljung_box == pytest.approx(q, rel=1e-12)
    assert result.ljung_box_p_value == pytest.approx(stats.chi2.sf(q, 12), rel=1e-9)
    assert not result.whiteness_passed


def test_experiments_are_pooled_without_crossing_boundaries():
    first, second = armax_data(3, n=900), armax_data(4, n=600)
    pooled = residual_tests(TRUE, [first, second], max_lag=5)
    parts = []
    for data in (first, second):
        e = TRUE.residuals(data)[2:]
        u = data.u[2:]
        parts.append((e - e.mean(), u - u.mean()))
    n = sum(e.size for e, _ in parts)

    def cov(pairs, lag):
        return sum(np.dot(x[lag:], w[: w.size - lag]) for x, w in pairs) / n

    re0 = cov([(e, e) for e, _ in parts], 0)
    ru0 = cov([(u, u) for _, u in parts], 0)
    r3 = cov([(e, e) for e, _ in parts], 3) / re0
    eu2 = cov(parts, 2) / np.sqrt(re0 * ru0)
    assert pooled.n_samples == n == 898 + 598
    assert pooled.autocorrelation[3] == pytest.approx(r3, rel=1e-12)
    assert pooled.cross_correlation[5 + 2] == pytest.approx(eu2, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_lag": 1}, "max_lag must exceed n_c \\+ n_d = 1"),
        ({"max_lag": 0}, "max_lag must be between 1 and"),
        ({"max_lag": 5000}, "max_lag must be between 1 and 3997"),
        ({"max_lag": 2.5}, "max_lag must be an integer"),
        ({"alpha": 0.0}, "alpha must be a significance level in \\(0, 1\\)"),
        ({"alpha": 1.5}, "alpha"),
    ],
)
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        residual_tests(TRUE, armax_data(0), **kwargs)
