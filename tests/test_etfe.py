"""ETFE against an analytic lightly damped resonance, Monte Carlo scatter and Welch theory."""

import numpy as np
import pytest
from scipy import signal

from identification.data import Experiment
from identification.etfe import etfe

DT = 0.05
F0, ZETA = 2.0, 0.05


def resonance() -> tuple[np.ndarray, np.ndarray]:
    """Discrete 2nd-order system with poles of a 2 Hz, 5 %-damped mode (impulse invariant)."""
    w0 = 2 * np.pi * F0
    radius = np.exp(-ZETA * w0 * DT)
    angle = w0 * DT * np.sqrt(1 - ZETA**2)
    return np.array([0.0, 0.3, 0.2]), np.array([1.0, -2 * radius * np.cos(angle), radius**2])


def record(seed: int, n: int, noise: float) -> Experiment:
    rng = np.random.default_rng(seed)
    b, a = resonance()
    u = rng.standard_normal(n)
    y = signal.lfilter(b, a, u) + noise * rng.standard_normal(n)
    return Experiment(u, y, DT)


def truth(f_hz: np.ndarray) -> np.ndarray:
    b, a = resonance()
    return signal.freqz(b, a, worN=f_hz, fs=1 / DT)[1]


def test_noise_free_estimate_matches_analytic_response_with_unit_coherence():
    result = etfe(record(0, 16384, 0.0), nperseg=1024)
    error = np.abs(result.response - truth(result.f_hz)) / np.abs(truth(result.f_hz))
    away = np.abs(result.f_hz - F0) > 0.5
    assert result.coherence.min() > 0.97
    assert error[away].max() < 0.02
    # leakage bias at the peak (half-power bandwidth 0.2 Hz, bin width 0.02 Hz) stays small
    assert error.max() < 0.07
    assert result.f_hz[0] == pytest.approx(1 / (1024 * DT))
    assert result.f_hz[-1] == pytest.approx(0.5 / DT)


def test_magnitude_sd_covers_the_truth_at_the_normal_rates():
    inside_1, inside_99 = [], []
    for seed in range(10):
        result = etfe(record(seed, 8192, 0.5), nperseg=256)
        z = np.abs(np.abs(result.response) - np.abs(truth(result.f_hz))) / result.magnitude_sd
        inside_1.append(np.mean(z < 1.0))
        inside_99.append(np.mean(z < 2.576))
    assert 0.60 < np.mean(inside_1) < 0.78  # 0.683 for a correct standard deviation
    assert np.mean(inside_99) > 0.95


def test_magnitude_sd_matches_monte_carlo_scatter():
    runs = [etfe(record(100 + seed, 4096, 0.5), nperseg=256) for seed in range(60)]
    magnitudes = np.array([np.abs(r.response) for r in runs])
    predicted = np.mean([r.magnitude_sd for r in runs], axis=0)
    ratio = magnitudes.std(axis=0, ddof=1) / predicted
    assert 0.85 < np.median(ratio) < 1.15
    assert np.all((ratio > 0.5) & (ratio < 2.0))


def test_effective_averages_match_monte_carlo_variance_of_welch_psd():
    rng = np.random.default_rng(7)
    spectra = []
    for _ in range(300):
        u = rng.standard_normal(2048)
        spectra.append(etfe(Experiment(u, u, DT), nperseg=256).input_spectrum[4:-4])
    spectra = np.array(spectra)
    measured = 1.0 / np.mean(spectra.var(axis=0) / spectra.mean(axis=0) ** 2)
    result = etfe(Experiment(u, u, DT), nperseg=256)
    # 2048 / 64 + 3 segments (hop 256 / 4, zero-padded at both ends) cover the whole record
    assert result.n_averages == 35
    # Bound: 300 records give the measured equivalent count to ~1/sqrt(300 * 120 bins) and
    # a few % of window-spectrum correlation between neighbouring bins; 8 % covers both.
    assert measured == pytest.approx(result.n_effective, rel=0.08)


def test_effective_averages_reduce_to_welch_formula_for_equal_energy_segments():
    """Reference: Welch (1967), K / (1 + 2 sum_l rho_l^2) for K >> 1 whole segments.

    A long record makes the partial segments at its ends negligible: the count per segment
    must approach Welch's for Hann at 75 % overlap (rho = 0.6592, 1/6, 0.0075).
    """
    taper = signal.get_window("hann", 256)
    rho = [float(np.dot(taper[64 * k:], taper[:256 - 64 * k]) / np.dot(taper, taper))
           for k in (1, 2, 3)]
    result = etfe(Experiment(np.ones(64 * 400), np.ones(64 * 400), DT), nperseg=256)
    welch = 400 / (1 + 2 * sum(r**2 for r in rho))
    assert result.n_averages == 403
    assert result.n_effective == pytest.approx(welch, rel=0.01)


def test_experiments_are_pooled_by_segments_never_across_boundaries():
    first, second = record(1, 3000, 0.3), record(2, 1700, 0.3)
    pooled = etfe([first, second], nperseg=256)
    one, two = etfe(first, nperseg=256), etfe(second, nperseg=256)
    assert pooled.n_averages == one.n_averages + two.n_averages == 50 + 30
    weights = np.array([3000, 1700]) / 4700  # every sample weighs the same
    for name in ("input_spectrum", "output_spectrum", "cross_spectrum"):
        expected = weights[0] * getattr(one, name) + weights[1] * getattr(two, name)
        np.testing.assert_allclose(getattr(pooled, name), expected, rtol=1e-12)
    # independent records: equivalent counts add (to the ratio of end effects, < 1 %)
    assert pooled.n_effective == pytest.approx(one.n_effective + two.n_effective, rel=0.01)
    swapped = etfe([second, first], nperseg=256)
    np.testing.assert_allclose(swapped.response, pooled.response, rtol=1e-12)


def test_same_input_gives_bit_identical_result():
    a, b = etfe(record(4, 2000, 0.1)), etfe(record(4, 2000, 0.1))
    assert np.array_equal(a.response, b.response) and np.array_equal(a.coherence, b.coherence)


def test_unexcited_input_gives_nan_response_without_warnings():
    experiment = Experiment(np.ones(512), np.arange(512.0), DT)
    result = etfe(experiment, nperseg=64)
    assert np.all(np.isnan(result.response)) and np.all(np.isnan(result.coherence))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"nperseg": 5000}, "nperseg must be between 4 and the shortest experiment length 4096"),
        ({"nperseg": 2}, "nperseg"),
        ({"nperseg": 64.0}, "nperseg must be an integer"),
        ({"overlap": 1.0}, "overlap must be a fraction in"),
        ({"overlap": -0.1}, "overlap"),
        ({"window": "no-such-window"}, "window 'no-such-window'"),
    ],
)
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        etfe(record(0, 4096, 0.1), **kwargs)


def test_the_end_of_a_record_is_estimated_like_its_start():
    """A 4800-sample log chirp 0.05-5 Hz puts its top (2.9-4.5 Hz) in the last ~700 samples.

    scipy's Welch with 2048-sample segments at 50 % overlap stops at sample 4096: the old
    estimate there rests on leakage alone and, with 1 % output noise, has coherence near 0
    and errors far above 100 % (measured: 1e5 in magnitude, 3.1 rad).  Reference: the
    system's exact response (scipy.signal.freqz).  Bound: within 10 % in magnitude and
    0.1 rad in phase over 2.9-4.5 Hz (measured 5.4 %, 0.053 rad: the 1 % noise and the
    chirp's brief stay in each 0.01 Hz bin), coherence > 0.95 (measured 0.993).
    """
    n = 4800
    t = np.arange(n) * DT
    f0, f1, duration = 0.05, 5.0, n * DT
    u = np.sin(2 * np.pi * f0 * duration / np.log(f1 / f0)
               * (np.exp(t / duration * np.log(f1 / f0)) - 1.0))
    b, a = resonance()
    y = signal.lfilter(b, a, u) + 0.01 * np.random.default_rng(3).standard_normal(n)
    result = etfe(Experiment(u, y, DT), nperseg=2048)
    band = (result.f_hz >= 2.9) & (result.f_hz <= 4.5)
    expected = truth(result.f_hz[band])
    ratio = result.response[band] / expected
    assert np.max(np.abs(np.abs(ratio) - 1.0)) < 0.10
    assert np.max(np.abs(np.angle(ratio))) < 0.10
    assert result.coherence[band].min() > 0.95
