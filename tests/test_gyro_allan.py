"""Allan deviation against a textbook loop, and noise-coefficient extraction."""

import math

import numpy as np
import pytest

from gyro import GyroConfig, allan_deviation, noise_coefficients, simulate_static
from gyro.noise import DEG, FLICKER_FACTOR


def textbook_overlapping_adev(y, dt, m):
    """Overlapping Allan deviation straight from its definition (cluster averages)."""
    n = len(y)
    averages = [sum(y[k:k + m]) / m for k in range(n - m + 1)]
    total = 0.0
    for k in range(n - 2 * m + 1):
        total += (averages[k + m] - averages[k]) ** 2
    return math.sqrt(total / (2 * (n - 2 * m + 1)))


def test_matches_the_textbook_loop_to_1e12_on_random_data():
    rng = np.random.default_rng(11)
    y = 3.0 + rng.standard_normal(1500) * 0.7 + np.cumsum(rng.standard_normal(1500)) * 0.01
    taus, adev = allan_deviation(y, dt=0.1)
    assert taus[0] == pytest.approx(0.1) and taus[-1] == pytest.approx(74.9)
    reference = [textbook_overlapping_adev(y.tolist(), 0.1, round(tau / 0.1)) for tau in taus]
    np.testing.assert_allclose(adev, reference, rtol=1e-12, atol=0)


def test_two_dimensional_input_and_given_taus():
    rng = np.random.default_rng(2)
    y = rng.standard_normal((400, 3))
    _, adev = allan_deviation(y, dt=0.5, taus=[0.5, 2.0, 99.5])
    assert adev.shape == (3, 3)
    for axis in range(3):
        column = y[:, axis].tolist()
        reference = [textbook_overlapping_adev(column, 0.5, m) for m in (1, 4, 199)]
        np.testing.assert_allclose(adev[:, axis], reference, rtol=1e-12)


def test_white_noise_gives_sigma_over_sqrt_m():
    rng = np.random.default_rng(4)
    taus, adev = allan_deviation(rng.standard_normal(400_000), dt=1.0, taus=[1.0, 10.0, 100.0])
    np.testing.assert_allclose(adev, 1 / np.sqrt(taus), rtol=0.03)


@pytest.mark.parametrize(("taus", "message"), [
    ([0.15], "whole multiples"), ([0.0], "whole multiples"), ([60.0], "between 0.1 and 49.9")])
def test_bad_taus_are_rejected(taus, message):
    with pytest.raises(ValueError, match=message):
        allan_deviation(np.zeros(1000), dt=0.1, taus=taus)


def test_bad_rate_and_dt_are_rejected():
    with pytest.raises(ValueError, match="N >= 3"):
        allan_deviation(np.zeros(2), dt=1.0)
    with pytest.raises(ValueError, match="finite"):
        allan_deviation(np.array([1.0, np.inf, 0.0, 1.0]), dt=1.0)
    with pytest.raises(ValueError, match="dt must be a positive"):
        allan_deviation(np.zeros(10), dt=0.0)


def _analytic_curve(taus, arw, bias, rrw):
    """Allan deviation [rad/s] of ARW [deg/sqrt(h)], flat plateau and RRW [deg/h/sqrt(h)]."""
    n = arw * DEG / 60
    k = rrw * DEG / 3600 / 60
    plateau = FLICKER_FACTOR * bias * DEG / 3600
    return np.sqrt(n**2 / taus + plateau**2 + k**2 * taus / 3)


def test_coefficients_of_an_analytic_curve():
    taus = np.logspace(-1, 4, 101)
    curve = _analytic_curve(taus, arw=0.09, bias=2.2, rrw=0.0)
    result = noise_coefficients(taus, curve, record_length=1e6)
    assert result.arw.value == pytest.approx(math.hypot(0.09, FLICKER_FACTOR * 2.2 / 60),
                                             rel=1e-9)   # sigma(1 s) includes the plateau
    assert result.bias_instability.value == pytest.approx(2.2, rel=1e-3)
    assert result.rate_random_walk.upper_bound and result.quantization.upper_bound
    assert result.arw.low < result.arw.value < result.arw.high


def test_rate_random_walk_is_found_where_it_shows():
    taus = np.logspace(-1, 5, 121)
    curve = _analytic_curve(taus, arw=0.09, bias=0.0, rrw=2.0)
    result = noise_coefficients(taus, curve, record_length=1e7)
    assert not result.rate_random_walk.upper_bound
    # The tangent line from below touches near the crossing; there it reads K within 30 %
    assert 2.0 < result.rate_random_walk.value < 2.6
    assert result.bias_instability.upper_bound


def test_coefficient_arguments_are_checked():
    taus = np.logspace(0.5, 3, 10)
    with pytest.raises(ValueError, match="span 1 s"):
        noise_coefficients(taus, np.ones(10), 1e4)
    with pytest.raises(ValueError, match="one per tau"):
        noise_coefficients(np.logspace(-1, 3, 10), np.ones(9), 1e4)
    with pytest.raises(ValueError, match="record_length"):
        noise_coefficients(np.logspace(-1, 3, 10), np.ones(10), 10.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_hour_static_record_recovers_the_preset(seed):
    config = GyroConfig(output_rate=100.0)
    record = simulate_static(config, 7200.0, np.random.default_rng(seed))
    taus, adev = allan_deviation(record.rate(), record.dt)
    for axis in range(3):
        result = noise_coefficients(taus, adev[:, axis], record_length=7200.0)
        assert result.arw.value == pytest.approx(0.09, rel=0.05)
        assert result.bias_instability.value == pytest.approx(2.2, rel=0.20)
        assert result.bias_instability.tau <= 720.0


def _resolved_walks(config, hours, seeds):
    """How many of the 3 x len(seeds) axis curves resolve a rate random walk."""
    from gyro import simulate_static

    count = 0
    for seed in seeds:
        record = simulate_static(config, hours * 3600.0, np.random.default_rng(seed))
        taus, adev = allan_deviation(record.rate(), record.dt)
        count += sum(not noise_coefficients(taus, adev[:, axis], hours * 3600.0)
                     .rate_random_walk.upper_bound for axis in range(3))
    return count


def test_a_short_record_of_a_gyro_without_rate_random_walk_does_not_resolve_one():
    # 12 curves of 0.5 h (the rising, noisy tail once read as 13 deg/h/sqrt(h)): a 2-sigma
    # one-sided criterion resolves a term that is not there with probability ~2.3 % per
    # curve, so P(>= 2 of 12) < 3.2 % if the curves were independent; none is expected.
    from gyro import GyroConfig

    assert _resolved_walks(GyroConfig(), 0.5, range(4)) <= 1


def test_a_rate_random_walk_that_lifts_the_curve_is_resolved():
    # 60 deg/h/sqrt(h) over 2 h lifts the long-tau curve well above white noise + plateau;
    # 12 curves, every one resolves it (0 misses seen in 24 trials while calibrating).
    from gyro import GyroConfig

    config = GyroConfig(arw=0.05, bias_instability=0.0, rate_random_walk=60.0)
    assert _resolved_walks(config, 2.0, range(4)) >= 11
