"""fit_arx, fit_oe, fit_bj and the noise integrator against independent references.

References: a second solver (scipy's MINPACK Levenberg-Marquardt) on the same prediction
errors; the true parameters of simulated systems within their predicted standard deviations;
a small Monte Carlo for the calibration of sigma_G; a joint fit of records cut mid-response
(their unknown initial states) against the fit of the whole record.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from scipy.optimize import least_squares

from identification import (
    Experiment,
    fit_armax,
    fit_arx,
    fit_bj,
    fit_oe,
    residual_tests,
)
from identification.bj_criterion import BjCriterion

DT = 0.1
R = 0.95 * np.exp(0.4j)
F = np.real(np.poly([R, np.conj(R)]))
B = np.array([0.0, 0.4, 0.2])
C = np.array([1.0, 0.3])
D = np.array([1.0, -0.8])
FREQUENCIES = np.array([0.05, 0.3, 0.64, 1.5, 3.0])


def _data(seed: int, n: int, noise: tuple[np.ndarray, np.ndarray], integrator=False,
          sd: float = 0.2) -> Experiment:
    rng = np.random.default_rng(seed)
    u, e = rng.standard_normal(n), sd * rng.standard_normal(n)
    num, den = noise
    if integrator:
        den = np.convolve(den, [1.0, -1.0])
    return Experiment(u, signal.lfilter(B, F, u) + signal.lfilter(num, den, e), DT)


def test_bj_reaches_the_optimum_of_a_second_solver():
    data = [_data(0, 1500, (C, D)), _data(1, 1500, (C, D))]
    model = fit_bj(data, 2, 1, 1, 2)
    assert model.converged
    criterion = BjCriterion(data, model.polynomials)
    start = fit_bj(data, 2, 1, 1, 2, max_iterations=0).parameters
    reference = least_squares(lambda t: np.concatenate(criterion.errors(t)), start,
                              method="lm", x_scale="jac")
    ours = sum(float(e @ e) for e in criterion.errors(model.parameters))
    assert ours == pytest.approx(2.0 * reference.cost, rel=1e-6)
    np.testing.assert_allclose(model.parameters, reference.x, atol=1e-3)


@pytest.mark.parametrize(("fit", "noise", "truth"), [
    (lambda d: fit_bj(d, 2, 1, 1, 2), (C, D), np.r_[B[1:], C[1:], D[1:], F[1:]]),
    (lambda d: fit_oe(d, 2, 2), (np.ones(1), np.ones(1)), np.r_[B[1:], F[1:]]),
    (lambda d: fit_arx(d, 2, 2), (np.ones(1), F), np.r_[F[1:], B[1:]]),
], ids=["bj", "oe", "arx"])
def test_true_parameters_within_four_predicted_sd(fit, noise, truth):
    model = fit(_data(7, 6000, noise))
    assert np.all(np.abs(model.parameters - truth) < 4 * model.parameter_std)


def test_records_cut_mid_response_fit_like_the_whole_record():
    """Each experiment's own initial state of B/F: three cuts of one record, fitted jointly."""
    whole = _data(3, 6000, (C, D))
    cuts = [whole.segment(0, 2000), whole.segment(2000, 4000), whole.segment(4000, 6000)]
    joint = fit_bj(cuts, 2, 1, 1, 2)
    single = fit_bj(whole, 2, 1, 1, 2)
    assert np.all(np.abs(joint.parameters - single.parameters) < 0.5 * single.parameter_std)
    zero_state = np.abs(joint.parameters - np.r_[B[1:], C[1:], D[1:], F[1:]])
    assert np.all(zero_state < 4 * joint.parameter_std)


CALIBRATION = {
    "armax_integrator": (lambda d: fit_armax(d, 2, 2, 1, integrator=True), (C, F), True),
    "arx": (lambda d: fit_arx(d, 2, 2), (np.ones(1), F), False),
    "oe": (lambda d: fit_oe(d, 2, 2), (np.ones(1), np.ones(1)), False),
    "bj": (lambda d: fit_bj(d, 2, 1, 1, 2), (C, D), False),
    "bj_integrator": (lambda d: fit_bj(d, 2, 1, 1, 2, integrator=True), (C, D), True),
}


def _calibration(fit, seeds: int, n: int, noise: tuple[np.ndarray, np.ndarray],
                 integrator: bool) -> np.ndarray:
    """Empirical sd of G over ``seeds`` fits / their mean predicted sigma_G at FREQUENCIES."""
    responses, sigmas = [], []
    for seed in range(seeds):
        model = fit(_data(100 + seed, n, noise, integrator))
        G, sigma = model.frequency_response_uncertainty(FREQUENCIES)
        responses.append(G)
        sigmas.append(sigma)
    responses = np.array(responses)
    spread = np.sum(np.abs(responses - responses.mean(axis=0)) ** 2, axis=0) / (seeds - 1)
    return np.sqrt(spread) / np.mean(sigmas, axis=0)


@pytest.mark.parametrize("name", list(CALIBRATION))
def test_sigma_g_is_calibrated_by_monte_carlo(name):
    """30 seeds, N = 4000: empirical / predicted sigma_G within [0.67, 1.4] at 5 frequencies.

    With 30 seeds the ratio of a sample standard deviation to the true one has a relative
    standard error of 1 / sqrt(2 * 29) = 0.13, so the bound is about 3 standard errors wide
    (the benchmark benchmarks/structure_calibration.py runs 50 seeds against 0.8-1.25).
    """
    fit, noise, integrator = CALIBRATION[name]
    ratio = _calibration(fit, 30, 4000, noise, integrator)
    assert np.all((ratio > 0.67) & (ratio < 1.4)), ratio


def test_integrator_makes_the_residuals_of_an_integrated_disturbance_white():
    """ARMAX fails Ljung-Box on a random-walk disturbance; with the integrator it passes."""
    data = _data(5, 4000, (C, F), integrator=True, sd=0.02)
    plain = fit_armax(data, 2, 2, 1)
    arimax = fit_armax(data, 2, 2, 1, integrator=True)
    assert not residual_tests(plain, data).passed
    tests = residual_tests(arimax, data)
    assert tests.passed and tests.ljung_box_p_value > 0.05
    truth = np.r_[F[1:], B[1:], C[1:]]
    assert np.all(np.abs(arimax.parameters - truth) < 4 * arimax.parameter_std)


@pytest.mark.parametrize(("call", "message"), [
    (lambda d: fit_bj(d, 2, 1, 1, 0), "nf = 0 is not allowed: need nf >= 1"),
    (lambda d: fit_oe(d, 0, 2), "nb = 0 is not allowed: need nb >= 1"),
    (lambda d: fit_bj(d, 2, 1, -1, 2), "nd = -1 is not allowed"),
    (lambda d: fit_oe(d, 2, 2.5), "nf must be an integer"),
    (lambda d: fit_bj(d.segment(0, 60), 8, 8, 8, 8), "need at least"),
])
def test_bad_orders_are_named(call, message):
    with pytest.raises(ValueError, match=message):
        call(_data(0, 500, (C, D)))


def test_oe_sigma_g_is_calibrated_under_coloured_noise():
    """OE on coloured (ARMA(1, 1), C/D) output noise, 150 seeds, N = 2000: empirical /
    predicted sigma_G in [0.8, 1.25] at 5 frequencies.

    With 150 seeds the ratio has a relative standard error of 1 / sqrt(2 * 149) = 0.058, so
    the bound is about 3.8 standard errors wide each way. The white-noise covariance
    ``lambda (Psi^T Psi)^-1`` gave ratios of 1.1-1.9 here (sigma_G too small).
    """
    ratio = _calibration(lambda d: fit_oe(d, 2, 2), 150, 2000, (C, D), False)
    assert np.all((ratio > 0.8) & (ratio < 1.25)), ratio
