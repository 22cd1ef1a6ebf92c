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
from gyro.noise import FLICKER_FACTOR, MarkovTerm, RateNoise, noise_processes
from gyro.static import _term_output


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


def test_fast_path_term_has_the_exact_covariance_of_the_2khz_model():
    config = GyroConfig(output_rate=100.0)
    weights = delta_angle_weights(config)
    pole = math.exp(-1 / 2000 / 0.03)
    term = MarkovTerm(pole, math.sqrt(1 - pole**2), 1.0)
    lags = [0, 1, 2, 4]
    exact = _exact_output_autocovariance(term, weights, 20, lags)
    fast = _term_output(term, weights, 20, 200_000, np.random.default_rng(1))
    np.testing.assert_allclose(_sample_autocovariance(fast, lags), exact, atol=0.02 * exact[0])
    # the 2 kHz recursion itself, filtered and decimated, agrees too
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


def test_fast_path_and_full_measurement_agree_in_distribution():
    config = GyroConfig()
    full = Gyro(config, np.random.default_rng(4)).measure(np.zeros((60_001, 3)), 0.01)
    fast = simulate_static(config, 600.0, np.random.default_rng(5))
    assert full.delta_angle.shape == fast.delta_angle.shape
    lags = [0, 1, 5]
    a = _sample_autocovariance(full.delta_angle, lags)
    b = _sample_autocovariance(fast.delta_angle, lags)
    np.testing.assert_allclose(a, b, atol=0.05 * a[0])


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


def _allan_variance_of_interpolated_markov(pole, sd, hop, m, offset):
    """Exact AVAR at tau = m / 2 kHz of a Gauss-Markov process with node correlation ``pole``
    (variance sd^2), sampled every 1/hop of a node step by linear interpolation, for two
    adjacent blocks starting ``offset`` samples into a node step: w^T Sigma w from the nodes'
    covariance sd^2 pole^|i - j| (hop = 1 is the process itself)."""
    samples = offset + np.arange(2 * m)
    node, fraction = np.divmod(samples, hop)
    sign = np.where(np.arange(2 * m) < m, -1.0, 1.0) / m
    size = node[-1] + 2
    weights = (np.bincount(node, sign * (1 - fraction / hop), size)
               + np.bincount(node + 1, sign * fraction / hop, size))
    forward = signal.lfilter([1.0], [1.0, -pole], weights)
    backward = signal.lfilter([1.0], [1.0, -pole], weights[::-1])[::-1]
    return 0.5 * sd**2 * weights @ (forward + backward - weights)


def test_slow_bias_noise_on_a_coarse_grid_keeps_the_allan_variance_within_1e3():
    config = GyroConfig()
    terms = noise_processes(config)
    noise = RateNoise(config, np.random.default_rng(0))
    hop = noise.hop
    assert hop == 64
    arw = terms[0].drive**2 / 2000.0  # white: AVAR = q^2 / tau with q^2 = drive^2 dt
    for tau in (0.05, 1.0, 10.0, 100.0):
        m = round(tau * 2000)
        exact = coarse = 0.0
        for term in terms[1:-1]:
            exact += _allan_variance_of_interpolated_markov(term.pole, term.start_sd, 1, m, 0)
            coarse += np.mean([_allan_variance_of_interpolated_markov(
                term.pole**hop, term.start_sd, hop, m, offset) for offset in (0, hop // 2)])
        total = arw / tau + exact
        assert abs(coarse - exact) < 1e-3 * total, tau
