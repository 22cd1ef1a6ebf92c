"""The validation gate's checks: false-alarm rates (Monte Carlo, binomial bounds) and power."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import signal, stats

from identification import ArmaxModel, Experiment, fit_armax
from identification.validity import ALPHA, etfe_check, fresh_check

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


def test_the_fresh_check_rarely_rejects_a_fitted_correct_structure():
    """ARX(2, 2) fitted to 2000 samples predicts 2000 fresh ones no worse than its
    covariance predicts, against the refit on all 4000: rejections at most alpha."""
    rng = np.random.default_rng(13)
    failures = 0
    for _ in range(RUNS):
        old, new = _record(rng, 2000), _record(rng, 2000)
        previous, current = fit_armax(old, 2, 2, 0), fit_armax([old, new], 2, 2, 0)
        failures += not fresh_check(previous, current, new).passed
    assert failures <= ALLOWED


def test_the_fresh_check_finds_a_wrong_resonance():
    """The previous model's resonance 1 % off, its covariance that of a 2000-sample fit:
    the fresh record's errors exceed what that covariance predicts."""
    rng = np.random.default_rng(14)
    old, new = _record(rng, 2000), _record(rng, 2000)
    fitted = fit_armax(old, 2, 2, 0)
    wrong = replace(fitted, a=np.array([1.0, -1.8 * np.cos(0.303), 0.81]))
    assert not fresh_check(wrong, fit_armax([old, new], 2, 2, 0), new).passed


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
