"""The validation gate's checks: false-alarm rates (Monte Carlo, binomial bounds) and power."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import signal, stats

from identification import ArmaxModel, Experiment, fit_armax
from identification.residuals import residual_tests
from identification.validity import ALPHA, dwell_check, etfe_check, fresh_check, validate

DT = 0.1
A = [1.0, -1.8 * np.cos(0.3), 0.81]  # a resonance at 0.48 Hz, damping 0.07
B = [0.0, 0.1, 0.05]
RUNS = 200
# One-sided binomial bound: P(X > 6 | N = 200, p = alpha = 0.01) = 0.0045, so a correct
# model failing more than 6 of 200 independent draws refutes a false-alarm rate <= alpha.
ALLOWED = int(stats.binom.ppf(0.995, RUNS, ALPHA))


def _record(rng: np.random.Generator, n: int, noise: float = 0.01,
            denominator: list[float] = A) -> Experiment:
    """White input; ARX noise (``e / A``), or white output noise with ``denominator=[1]``."""
    u = rng.standard_normal(n)
    y = signal.lfilter(B, A, u) + signal.lfilter([1.0], denominator,
                                                 noise * rng.standard_normal(n))
    return Experiment(u, y, DT)


def test_the_etfe_check_rarely_rejects_the_true_model():
    truth = ArmaxModel.from_polynomials(A, B, [1.0], dt=DT)
    rng = np.random.default_rng(11)
    failures = sum(not etfe_check(truth, [_record(rng, 3000)], (0.1, 2.0)).passed
                   for _ in range(RUNS))
    assert ALLOWED == 6 and failures <= ALLOWED


def test_the_etfe_check_finds_a_resonance_one_percent_off():
    wrong = ArmaxModel.from_polynomials([1.0, -1.8 * np.cos(0.303), 0.81], B, [1.0], dt=DT)
    rng = np.random.default_rng(12)
    checks = [etfe_check(wrong, [_record(rng, 8000, denominator=[1.0])], (0.1, 2.0))
              for _ in range(20)]
    assert not any(c.passed for c in checks)
    assert all(0.3 < c.frequency_hz < 0.7 for c in checks)  # the bias is near the resonance


def _zeros(w: float, r: float = 0.99) -> list[float]:
    """B of an anti-resonance pair at ``w`` rad/sample, radius ``r``, one sample delay."""
    return [0.0, *np.real(np.poly([r * np.exp(1j * w), r * np.exp(-1j * w)]))]


def _dwell_data(rng: np.random.Generator, b: list[float], centre_hz: float, noise: float
                ) -> list[Experiment]:
    """A white record and one that dwells (a linear sweep up and down) over ``centre_hz``
    +- 10 %, as the campaign's confirmation does; white output noise."""
    t = np.arange(3000) * DT
    sweep = signal.sawtooth(2 * np.pi * t / t[-1], 0.5)  # -1 .. 1 .. -1: up, then down
    dwell = np.cos(2 * np.pi * np.cumsum(centre_hz * (1.0 + 0.1 * sweep)) * DT)
    u = rng.standard_normal(3000)
    return [Experiment(x, signal.lfilter(b, A, x) + noise * rng.standard_normal(3000), DT)
            for x in (u, dwell)]


ZERO_HZ = 0.2 / (2 * np.pi * DT)  # 0.318 Hz, below the 0.48 Hz resonance
ZERO_BAND = [(ZERO_HZ / 1.1, ZERO_HZ * 1.1)]


def test_the_dwell_check_rarely_rejects_the_true_model():
    """N = 200 seeded draws of the true model's data (an anti-resonance and a resonance,
    the dwell over the anti-resonance): every bin of the dwell band judged, at any
    coherence, Sidak over those bins alone; at most 6 failures (the bound above)."""
    truth = ArmaxModel.from_polynomials(A, _zeros(0.2), [1.0], dt=DT)
    rng = np.random.default_rng(16)
    checks = [dwell_check(truth, _dwell_data(rng, _zeros(0.2), ZERO_HZ, 0.05), ZERO_BAND)
              for _ in range(RUNS)]
    assert all(c.passed is not None for c in checks)
    assert sum(not c.passed for c in checks) <= ALLOWED


def test_the_dwell_check_sees_a_zero_the_whole_band_check_misses():
    """The model's anti-resonance 0.5 % off, where the output (so the coherence) is low:
    the whole-band ETFE check (coherence >= 0.5, Sidak over some 200 bins) fails 3 of 20
    seeded draws, the dwell check over the zero 12 of 20, at the zero."""
    b = _zeros(0.2)
    wrong = ArmaxModel.from_polynomials(A, _zeros(0.2 * 1.005), [1.0], dt=DT)
    rng = np.random.default_rng(18)
    data = [_dwell_data(rng, b, ZERO_HZ, 0.05) for _ in range(20)]
    dwell = [dwell_check(wrong, d, ZERO_BAND) for d in data]
    whole = [etfe_check(wrong, d, (0.1, 2.0)) for d in data]
    assert sum(not c.passed for c in whole) <= 4
    assert sum(not c.passed for c in dwell) >= 10
    assert all(ZERO_BAND[0][0] <= c.frequency_hz <= ZERO_BAND[0][1]
               for c in dwell if not c.passed)


@pytest.mark.parametrize("band_hz", [None, (0.1, 2.0)])
def test_the_fresh_check_rarely_rejects_a_fitted_correct_structure(band_hz):
    """ARX(2, 2) fitted to 2000 samples predicts 2000 fresh ones no worse than its
    covariance predicts, against the refit on all 4000: rejections at most alpha, over the
    whole spectrum and in band (as the campaign judges)."""
    rng = np.random.default_rng(13)
    failures = 0
    for _ in range(RUNS):
        old, new = _record(rng, 2000), _record(rng, 2000)
        previous, current = fit_armax(old, 2, 2, 0), fit_armax([old, new], 2, 2, 0)
        failures += not fresh_check(previous, current, new, band_hz=band_hz).passed
    assert failures <= ALLOWED


def test_the_fresh_check_keeps_its_rate_on_a_short_fresh_record():
    """N = 200: ARX(2, 2) fitted to 40000 samples, the fresh record 100 samples, judged in
    1-2 Hz.  The new record adds little, so the excess is mostly the cross term ``2 mean(e
    psi^T delta)``, about normal; a chi-square matched to the sum's mean and variance has
    almost no degrees of freedom there, and its quantile fell to nothing (159 of 200 correct
    structures rejected in the review of this check).  At most 6 (the bound above)."""
    rng = np.random.default_rng(17)
    failures = 0
    for _ in range(RUNS):
        old, new = _record(rng, 40000), _record(rng, 100)
        previous, current = fit_armax(old, 2, 2, 0), fit_armax([old, new], 2, 2, 0)
        failures += not fresh_check(previous, current, new, band_hz=(1.0, 2.0)).passed
    assert failures <= ALLOWED


def test_the_fresh_check_keeps_its_rate_where_the_new_record_excites_one_direction():
    """N = 200 seeded draws: a two-resonance ARMAX(4, 4, 1) fitted to 4000 samples of
    low-passed input (corner 0.5 Hz), the fresh record a 100 s dwell at the upper resonance
    (1.43 Hz), where the old data say little: the error increase is then one or two
    parameter directions' chi2(1), not (s / d) chi2(d).  The chi2(d) bound of 0c77103
    rejected 10 of these 200 correct structures (which refutes alpha = 1 %: P(X >= 10) =
    4e-5); the matched-moment bound keeps to at most 6, over the whole spectrum and in
    band."""
    lowpass = signal.butter(4, 0.1, output="sos")
    slow = np.poly([0.985 * np.exp(1j * 0.30), 0.985 * np.exp(-1j * 0.30)])
    fast = np.poly([0.99 * np.exp(1j * 0.9), 0.99 * np.exp(-1j * 0.9)])
    a = np.real(np.convolve(slow, fast))
    b, c = [0.0, 0.1, 0.05, 0.02, 0.01], [1.0, -0.5]
    t = np.arange(1000) * DT
    sweep = signal.sawtooth(2 * np.pi * t / t[-1], 0.5)
    dwell = np.cos(2 * np.pi * np.cumsum(0.9 / (2 * np.pi * DT) * (1.0 + 0.05 * sweep)) * DT)
    rng = np.random.default_rng(7)

    def record(u: np.ndarray) -> Experiment:
        noise = signal.lfilter(c, a, 0.02 * rng.standard_normal(u.size))
        return Experiment(u, signal.lfilter(b, a, u) + noise, DT)

    failures = {None: 0, (0.1, 2.0): 0}
    for _ in range(RUNS):
        old = record(3.0 * signal.sosfilt(lowpass, rng.standard_normal(4000)))
        new = record(dwell)
        previous, current = fit_armax(old, 4, 4, 1), fit_armax([old, new], 4, 4, 1)
        for band in failures:
            failures[band] += not fresh_check(previous, current, new, band_hz=band).passed
    assert max(failures.values()) <= ALLOWED, failures


def test_the_fresh_check_finds_a_wrong_resonance():
    """The previous model's resonance 1 % off, its covariance that of a 2000-sample fit:
    the fresh record's errors exceed what that covariance predicts."""
    rng = np.random.default_rng(14)
    old, new = _record(rng, 2000), _record(rng, 2000)
    fitted = fit_armax(old, 2, 2, 0)
    wrong = replace(fitted, a=np.array([1.0, -1.8 * np.cos(0.303), 0.81]))
    current = fit_armax([old, new], 2, 2, 0)
    assert not fresh_check(wrong, current, new).passed
    assert not fresh_check(wrong, current, new, band_hz=(0.1, 2.0)).passed  # in band: seen
    assert fresh_check(fitted, current, new, band_hz=(0.1, 2.0)).passed


@pytest.mark.parametrize("band_hz", [(0.0, 2.0), (2.0, 1.0), (5.0, 6.0), (1.0,), "1-2"])
@pytest.mark.parametrize("iteration", [1, 2])
def test_the_fresh_check_refuses_a_band_with_no_pass_band(band_hz, iteration):
    """The record's Nyquist frequency is 5 Hz: a band starting at 0 or at Nyquist, or
    reversed, is refused naming ``band_hz``, in iteration 1 (no previous model) too, not
    with scipy's normalised-frequency message; a band reaching Nyquist is a high pass."""
    rng = np.random.default_rng(15)
    new = _record(rng, 500)
    current = fit_armax(new, 2, 2, 0)
    previous = None if iteration == 1 else current
    with pytest.raises(ValueError, match=r"band_hz .* 0 < low < high and low below "
                                         r"the Nyquist frequency 5 Hz"):
        fresh_check(previous, current, new, band_hz=band_hz)
    assert fresh_check(previous, current, new, band_hz=(0.1, 6.0)).status in ("n/a", "pass")
    with pytest.raises(ValueError, match=r"band_hz .* 0 < low < high"):
        validate(current, [new], residual_tests(current, [new]), band_hz, previous)


def test_an_integrated_output_is_judged_on_increments():
    """Random-walk output noise (an integrated angle) and a model with its noise integrator:
    the check differences the record and the simulation, so the true plant passes and a
    resonance 1 % off is still seen."""
    rng = np.random.default_rng(15)
    n = 8000
    u = rng.standard_normal(n)
    walk = np.cumsum(0.003 * rng.standard_normal(n))
    data = [Experiment(u, signal.lfilter(B, A, u) + walk, DT)]
    truth = ArmaxModel.from_polynomials(A, B, [1.0], dt=DT, integrator=True)
    assert etfe_check(truth, data, (0.1, 2.0)).passed
    wrong = ArmaxModel.from_polynomials([1.0, -1.8 * np.cos(0.303), 0.81], B, [1.0], dt=DT,
                                        integrator=True)
    assert not etfe_check(wrong, data, (0.1, 2.0)).passed


def test_an_uninformative_etfe_does_not_hold_the_stop_but_missing_fresh_data_does():
    from identification.validity import Check, Validation

    judged = [Check("whiteness", True, 0.3, 0.01), Check("independence", True, 0.01, 0.02)]
    no_bin = Check("etfe", None, float("nan"), float("nan"))
    assert Validation((*judged, no_bin, Check("fresh", True, 0.1, 0.2))).valid
    assert not Validation((*judged, no_bin, Check("fresh", None, 0.0, 0.0))).valid
    assert not Validation((*judged, Check("etfe", False, 5.0, 3.0),
                           Check("fresh", True, 0.1, 0.2))).valid


def test_an_unstable_model_fails_the_etfe_check_without_simulating_to_overflow():
    import warnings

    from identification.data import Experiment
    from identification.model import ArmaxModel
    from identification.validity import etfe_check

    rng = np.random.default_rng(0)
    u = rng.standard_normal(4000)
    data = [Experiment(u, signal.lfilter([0.0, 0.1], [1.0, -0.9], u), 0.1)]
    unstable = ArmaxModel.from_polynomials([1.0, -1.2], [0.0, 0.1], [1.0], dt=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow would be a RuntimeWarning
        check = etfe_check(unstable, data, (0.1, 1.0))
    assert check.passed is False and "unstable" in check.detail


def test_the_etfe_check_fails_on_a_nan_score_at_either_resolution(monkeypatch):
    """The worst resolution is chosen by its ratio alone: equal ratios pick one (no array
    comparison), and a NaN score fails the check at the second resolution as at the first."""
    import identification.validity as validity

    truth = ArmaxModel.from_polynomials(A, B, [1.0], dt=DT)
    data = [_record(np.random.default_rng(13), 3000)]  # 512- and 1024-sample segments
    f = np.array([0.5, 1.0])

    def stub(first: list[float], second: list[float]):
        def scores(model, measured, errors, nperseg, band_hz, coherence_min):
            return f, np.array(first if nperseg == 512 else second), 8.0, nperseg
        return scores

    for first, second, passed in (([1.0, 1.0], [1.0, 1.0], True),
                                  ([1.0, 1.0], [1.0, np.nan], False),
                                  ([np.nan, 1.0], [1.0, 1.0], False)):
        monkeypatch.setattr(validity, "_etfe_scores", stub(first, second))
        assert etfe_check(truth, data, (0.1, 2.0)).passed is passed
