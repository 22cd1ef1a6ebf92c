"""Noise model: Gauss-Markov Allan variance, the flat bias-instability bank, and the
output-rate fast path against the exact covariance of the 2 kHz model."""

import math

import numpy as np
import pytest
from scipy import integrate, signal

from gyro import (
    Gyro,
    GyroConfig,
    allan_deviation,
    delta_angle_weights,
    flicker_bank,
    gauss_markov_allan_variance,
    noise_coefficients,
    simulate_static,
)
from gyro.noise import FLICKER_FACTOR, MarkovTerm, noise_processes


def _allan_variance_by_quadrature(tau, time_constant, variance):
    """AVAR = (1/tau^2) int_0^{2 tau} g(s) R(s) ds, g the second-difference kernel."""
    def kernel(s):
        return 2 * tau - 3 * s if s <= tau else s - 2 * tau

    value, _ = integrate.quad(lambda s: kernel(s) * variance * math.exp(-s / time_constant),
                              0, 2 * tau, points=[tau], epsabs=0, epsrel=1e-12, limit=200)
    return value / tau**2


@pytest.mark.parametrize("tau", [0.05, 1.0, 7.0, 300.0])
def test_gauss_markov_allan_variance_matches_quadrature_of_its_autocovariance(tau):
    expected = _allan_variance_by_quadrature(tau, 2.0, 3.0)
    assert gauss_markov_allan_variance(tau, 2.0, 3.0) == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize(("tau_min", "tau_max"), [(10.0, 1e4), (1.0, 100.0)])
def test_bias_instability_bank_is_flat_at_0664_b(tau_min, tau_max):
    time_constants, variances = flicker_bank(2.0, tau_min, tau_max)
    taus = np.logspace(math.log10(tau_min), math.log10(tau_max), 200)
    avar = sum(gauss_markov_allan_variance(taus, t, v)
               for t, v in zip(time_constants, variances, strict=True))
    np.testing.assert_allclose(np.sqrt(avar), FLICKER_FACTOR * 2.0, rtol=0.01)
    far = sum(gauss_markov_allan_variance(1000 * tau_max, t, v)
              for t, v in zip(time_constants, variances, strict=True))
    assert math.sqrt(far) < 0.3 * FLICKER_FACTOR * 2.0      # white beyond the largest T


def _exact_output_autocovariance(term, weights, decimation, lags):
    """Covariance of sum_j w_j x[(m+1)D - j] for x[n] = a x[n-1] + d e[n], stationary."""
    a, variance = term.pole, term.drive**2 / (1 - term.pole**2)
    i = np.arange(len(weights))
    result = []
    for lag in lags:
        separation = np.abs(lag * decimation + i[:, None] - i[None, :])
        result.append(weights @ (variance * a**separation) @ weights)
    return np.array(result)


def _sample_autocovariance(x, lags):
    x = x - x.mean(axis=0)
    return np.array([np.mean(x[lag:] * x[:len(x) - lag]) for lag in lags])


def test_the_exact_output_covariance_is_that_of_the_2khz_recursion_filtered_and_decimated():
    """The reference the noise tests use (w^T Sigma w): a fast Gauss-Markov term run at 2 kHz,
    filtered with the weights and decimated; 50 000 outputs, bound 4 % of lag 0."""
    config = GyroConfig(output_rate=100.0)
    weights = delta_angle_weights(config)
    pole = math.exp(-1 / 2000 / 0.03)
    term = MarkovTerm(pole, math.sqrt(1 - pole**2), 1.0)
    lags = [0, 1, 2, 4]
    exact = _exact_output_autocovariance(term, weights, 20, lags)
    rng = np.random.default_rng(2)
    start = rng.standard_normal((1, 3)) * pole
    internal = signal.lfilter([term.drive], [1, -pole], rng.standard_normal((1_000_000, 3)),
                              axis=0, zi=start)[0]
    slow = np.stack([np.convolve(internal[:, k], weights, "valid")[::20] for k in range(3)], 1)
    np.testing.assert_allclose(_sample_autocovariance(slow, lags), exact, atol=0.04 * exact[0])


def test_fast_path_white_noise_variance_is_exact():
    config = GyroConfig(arw=0.2, bias_instability=0.0, quantize=False, output_rate=50.0)
    record = simulate_static(config, 4000.0, np.random.default_rng(3))
    term = noise_processes(config)[0]
    assert term.pole == 0.0 and term.drive == pytest.approx(0.2 * math.pi / 180 / 60 * 2000**0.5)
    lags = [0, 1, 2, 3]
    exact = _exact_output_autocovariance(term, delta_angle_weights(config), 40, lags)
    np.testing.assert_allclose(_sample_autocovariance(record.delta_angle, lags), exact,
                               atol=0.02 * exact[0])
    assert exact[1] > 0.1 * exact[0] and exact[3] == 0.0   # 64 taps + 40 span three outputs


def test_static_record_equals_the_measured_constant_rate_with_the_same_generator():
    config = GyroConfig(quantize=False, bias=(0.1, 0.0, -0.2), misalignment=(1e-3,) + (0.0,) * 5)
    rate = (0.02, -0.01, 0.005)
    static = simulate_static(config, 300.0, np.random.default_rng(5), rate=rate)
    measured = Gyro(config, np.random.default_rng(5)).measure(np.tile(rate, (12_001, 1)), 0.025)
    assert static.delta_angle.shape == measured.delta_angle.shape == (6000, 3)
    np.testing.assert_allclose(static.t, measured.t, rtol=1e-15)
    np.testing.assert_allclose(static.delta_angle, measured.delta_angle, rtol=0, atol=1e-15)
    other = simulate_static(config, 300.0, np.random.default_rng(6), rate=rate)
    assert np.max(np.abs(other.delta_angle - static.delta_angle)) > 1e-7  # the noise itself


def test_rate_random_walk_shows_on_the_plus_half_slope():
    config = GyroConfig(arw=0.05, bias_instability=0.0, rate_random_walk=60.0)
    record = simulate_static(config, 7200.0, np.random.default_rng(6))
    taus, adev = allan_deviation(record.rate(), record.dt)
    pooled = np.sqrt(np.mean(adev**2, axis=1))
    result = noise_coefficients(taus, pooled, record_length=7200.0)
    assert not result.rate_random_walk.upper_bound
    assert result.rate_random_walk.value == pytest.approx(60.0, rel=0.25)


def test_static_simulation_checks_its_arguments():
    with pytest.raises(ValueError, match="duration must be a positive"):
        simulate_static(GyroConfig(), 0.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rate range"):
        simulate_static(GyroConfig(), 10.0, np.random.default_rng(0), rate=(8.0, 0.0, 0.0))


def test_gyro_noise_has_the_exact_output_covariance_of_the_2khz_white_and_markov_terms():
    """Gyro.measure of a still input: the noise of every output is drawn at the output rate
    (gyro.noise.OutputNoise); its autocovariance must be that of the 2 kHz terms filtered and
    decimated (w^T Sigma w per term, summed).  A fast bias-instability bank (time constants
    0.03-3 s) makes the Markov part large; 200 000 outputs: sample-covariance sd about 0.3 %
    of lag 0 (correlation over tens of outputs), bound 3 %."""
    config = GyroConfig(arw=0.2, bias_instability=2000.0, flicker_tau_min=0.1,
                        flicker_tau_max=1.0, quantize=False, output_rate=50.0)
    out = Gyro(config, np.random.default_rng(7)).measure(np.zeros((200_001, 3)), 0.02)
    terms = noise_processes(config)
    weights = delta_angle_weights(config)
    lags = [0, 1, 2, 5, 20]
    exact = sum(_exact_output_autocovariance(term, weights, 40, lags) for term in terms[:-1])
    markov = exact - _exact_output_autocovariance(terms[0], weights, 40, lags)
    assert markov[0] > 0.3 * exact[0]  # the Markov bank is a large part of the variance
    np.testing.assert_allclose(_sample_autocovariance(out.delta_angle, lags), exact,
                               atol=0.03 * exact[0])


def test_gyro_rate_random_walk_increments_have_the_exact_covariance():
    """For the random walk x = cumsum(d e) at 2 kHz, the output increment is the white e
    through w * box_D, a stationary moving average: autocovariance d^2 sum_k v_k v_(k + l D).
    100 000 increments: sd of the sample variance about 0.5 %, bound 3 %."""
    config = GyroConfig(arw=0.0, bias_instability=0.0, rate_random_walk=100.0, quantize=False,
                        output_rate=100.0)
    out = Gyro(config, np.random.default_rng(8)).measure(np.zeros((200_001, 3)), 0.005)
    drive = noise_processes(config)[-1].drive
    v = np.convolve(delta_angle_weights(config), np.ones(20))
    lags = [0, 1, 2]
    exact = np.array([drive**2 * v[:len(v) - 20 * lag] @ v[20 * lag:] for lag in lags])
    increments = np.diff(out.delta_angle, axis=0)
    np.testing.assert_allclose(_sample_autocovariance(increments, lags), exact,
                               atol=0.03 * exact[0])
