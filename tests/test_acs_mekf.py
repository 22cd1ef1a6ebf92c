"""The six-state MEKF against exact rotations, closed-form covariances, Riccati and Monte Carlo.

Synthetic data, no plant: the truth turns at a constant body rate ``w`` (``R(t) = R0 expm([w x]
t)`` exactly), the gyro is the exact discretisation of angle plus rate random walk
(``dA = w dt + (b_k + b_k+1) dt / 2 + sqrt(sv^2 dt + su^2 dt^3 / 12) n``, ``b`` a random walk
of ``su sqrt(dt)`` per step; Markley & Crassidis eq. 6.xx), the star tracker is
:class:`acs.StarTracker`.  The Monte Carlo runs at a 5 Hz gyro and a 1 Hz tracker (the same
algebra as 20 Hz / 5 Hz, a quarter of the steps) so that 30 runs of 600 s take seconds.
"""

from __future__ import annotations

import base64
import copy
import io
import math
import os
import pathlib
import pickle
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from scipy import linalg, stats
from scipy.spatial.transform import Rotation

from acs import (
    ARCSEC,
    Mekf,
    StarTracker,
    StarTrackerConfig,
    estimate_attitude,
    filter_core,
    kernels,
)
from acs.mekf import joseph_update, process_noise, propagate_covariance, transition
from acs.mekf_algebra import pack, skew
from acs.rotations import rotation_vectors

ROOT = pathlib.Path(__file__).resolve().parents[1]
ARW = 2.6e-5   # rad/sqrt(s): 0.09 deg/sqrt(h), the G364's
RRW = 2e-7     # rad/s^1.5
DEG = math.pi / 180.0
DT = 0.2       # s: the Monte Carlo's gyro period (5 steps per 1 Hz fix)


def _truth(rate: np.ndarray, count: int, dt: float, start: np.ndarray) -> np.ndarray:
    """Attitudes at t_k = k dt, k = 0 .. count, for a constant body rate."""
    steps = Rotation.from_rotvec(np.outer(np.arange(count + 1) * dt, rate))
    return (Rotation.from_matrix(start) * steps).as_matrix()


def _gyro(rng: np.random.Generator, rate: np.ndarray, count: int, dt: float, bias0: np.ndarray,
          arw: float = ARW, rrw: float = RRW) -> tuple[np.ndarray, np.ndarray]:
    """Delta angles over [t_(k-1), t_k] (k = 1 .. count), true bias at t_k (k = 0 .. count)."""
    walk = rrw * math.sqrt(dt) * rng.standard_normal((count, 3))
    bias = np.vstack([bias0, bias0 + np.cumsum(walk, axis=0)])
    white = math.sqrt(arw**2 * dt + rrw**2 * dt**3 / 12.0) * rng.standard_normal((count, 3))
    delta = rate * dt + 0.5 * (bias[:-1] + bias[1:]) * dt + white
    return delta, bias


def _errors(estimate_attitude_k: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return rotation_vectors(np.einsum("kji,kjl->kil", estimate_attitude_k, truth))


def test_noise_free_propagation_follows_an_exact_rotation():
    """A perfect gyro at a constant rate: < 1e-9 rad from the exact rotation after 100 s."""
    for rate in (np.array([1.0, 2.0, -3.0]) / math.sqrt(14) * DEG, np.array([0.0, 0.0, 5 * DEG])):
        start = Rotation.from_rotvec([0.3, -0.2, 0.1]).as_matrix()
        filt = Mekf(start, ARW, RRW)
        for _ in range(2000):
            filt.propagate(rate * 0.05, 0.05)
        truth = _truth(rate, 2000, 0.05, start)[-1]
        assert np.linalg.norm(_errors(filt.attitude[None], truth[None])) < 1e-9
        assert filt.t == pytest.approx(100.0, abs=1e-9)


def test_propagated_covariance_is_the_random_walk_closed_form():
    """At rest, no fixes: P_att(t) = s_a0^2 + s_b0^2 t^2 + s_v^2 t + s_u^2 t^3 / 3 per axis."""
    sa, sb = 1e-4, 1e-5
    filt = Mekf(np.eye(3), ARW, RRW, initial_attitude_sigma=sa, initial_bias_sigma=sb)
    dt = 0.05
    for _ in range(6000):
        filt.propagate((0.0, 0.0, 0.0), dt)
    t = filt.t
    P = filt.covariance
    expected_att = sa**2 + sb**2 * t**2 + ARW**2 * t + RRW**2 * t**3 / 3.0
    np.testing.assert_allclose(np.diag(P)[:3], expected_att, rtol=1e-9)
    np.testing.assert_allclose(np.diag(P)[3:], sb**2 + RRW**2 * t, rtol=1e-9)
    np.testing.assert_allclose(np.diag(P[:3, 3:]), -(sb**2 * t + RRW**2 * t**2 / 2), rtol=1e-9)


def _monte_carlo(runs: int, duration: float, dt: float, tracker: StarTrackerConfig,
                 rate: np.ndarray, sigma_a0: float, sigma_b0: float):
    count = round(duration / dt)
    out = []
    for run in range(runs):
        rng = np.random.default_rng([11, run])
        start = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        truth = _truth(rate, count, dt, start)
        delta, bias = _gyro(rng, rate, count, dt, sigma_b0 * rng.standard_normal(3))
        fixes = StarTracker(tracker, rng).measure(dt * np.arange(count + 1), truth)
        initial = truth[0] @ Rotation.from_rotvec(sigma_a0 * rng.standard_normal(3)).as_matrix()
        est = estimate_attitude(delta, dt, fixes, ARW, RRW, initial, sigma_a0, sigma_b0)
        error = np.hstack([_errors(est.attitude, truth[1:]), bias[1:] - est.bias])
        nees = np.einsum("ki,kij,kj->k", error, np.linalg.inv(est.covariance), error)
        normalized = np.array([i.normalized() for i in est.innovations])
        out.append((est, error, nees, normalized))
    return out


@pytest.fixture(scope="module")
def monte_carlo():
    tracker = StarTrackerConfig(update_rate_hz=1.0, latency_s=0.0)
    rate = np.array([0.0, 0.0, 0.1 * DEG])  # about the boresight
    return tracker, rate, _monte_carlo(30, 600.0, DT, tracker, rate, 1e-3, 1e-4)


def test_monte_carlo_nees_is_chi_square_with_six_degrees_of_freedom(monte_carlo):
    """30 runs x 600 s: at 60 instants (every 10 s) the run-average NEES lies in the two-sided
    95 % chi-square(6 x 30) / 30 interval; expected 57 of 60, at least 51 required (binomial
    tail 1e-3); the mean over runs of each run's time-averaged NEES is within 3 standard
    errors (from the 30 run means, which carry the errors' correlation in time) of 6."""
    _, _, runs = monte_carlo
    nees = np.array([r[2] for r in runs])           # (30, 3000)
    per_10_s = round(10.0 / DT)
    checkpoints = nees[:, per_10_s - 1::per_10_s]   # t = 10, 20, ..., 600 s
    low, high = stats.chi2.ppf([0.025, 0.975], 6 * 30) / 30
    inside = np.mean((checkpoints.mean(axis=0) > low) & (checkpoints.mean(axis=0) < high))
    assert inside >= 51 / 60
    run_means = nees.mean(axis=1)
    assert abs(run_means.mean() - 6.0) < 3.0 * run_means.std(ddof=1) / math.sqrt(len(runs))


def test_normalized_innovations_are_white_with_unit_variance(monte_carlo):
    """30 x 600 fixes: lag 1-5 autocorrelation per axis within 3 / sqrt(N), variance
    1 +- 3 sqrt(2 / N)."""
    _, _, runs = monte_carlo
    innovations = [r[3] for r in runs]
    total = sum(len(v) for v in innovations)
    variance = sum(np.sum(v**2, axis=0) for v in innovations) / total
    assert np.all(np.abs(variance - 1.0) < 3 * math.sqrt(2.0 / total))
    for lag in range(1, 6):
        products = sum(np.sum(v[lag:] * v[:-lag], axis=0) for v in innovations)
        correlation = products / (variance * (total - lag * len(innovations)))
        assert np.all(np.abs(correlation) < 3.0 / math.sqrt(total)), (lag, correlation)


def test_steady_state_attitude_sigma_is_the_riccati_solution(monte_carlo):
    """The filter's covariance after a fix and the Monte Carlo error sd (last 300 s) match the
    posterior of the discrete algebraic Riccati equation of one fix interval (10 gyro steps)."""
    tracker, rate, runs = monte_carlo
    dt, steps = DT, round(1.0 / DT)
    Phi = transition(rate * dt, dt)
    Q = process_noise(ARW, RRW, dt)
    A, Qm = np.eye(6), np.zeros((6, 6))
    for _ in range(steps):
        A, Qm = Phi @ A, Phi @ Qm @ Phi.T + Q
    H = np.hstack([np.eye(3), np.zeros((3, 3))])
    R = tracker.noise_covariance
    prior = linalg.solve_discrete_are(A.T, H.T, Qm, R)
    posterior = prior - prior @ H.T @ np.linalg.solve(H @ prior @ H.T + R, H @ prior)
    riccati = np.sqrt(np.diag(posterior)[:3])
    est = runs[0][0]
    after_fix = est.covariance[steps - 1::steps]       # t = 1, 2, ... s, just after each fix
    np.testing.assert_allclose(np.sqrt(np.diagonal(after_fix[-1])[:3]), riccati, rtol=0.01)
    errors = np.concatenate([r[1][steps - 1::steps][300:, :3] for r in runs])
    np.testing.assert_allclose(errors.std(axis=0), riccati, rtol=0.10)
    assert riccati[2] > 3 * riccati[0]  # about the boresight, the tracker is 7x worse


def test_bias_converges_within_three_sigma_in_under_300_s(monte_carlo):
    """From 1e-4 rad/s (20 deg/h) initial sigma: by 300 s every run's bias error is inside its
    3 sigma and stays there (99.7 % expected per sample, 99 % of 30 x 3 x 300 s required),
    and sigma has fallen below 5 % of the initial one."""
    _, _, runs = monte_carlo
    at_300 = round(300.0 / DT) - 1
    sigma = np.sqrt(np.diagonal(runs[0][0].covariance, axis1=1, axis2=2)[:, 3:])
    assert np.all(sigma[at_300] < 0.05 * 1e-4)
    inside = np.array([np.abs(r[1][at_300:, 3:]) <= 3 * sigma[at_300:] for r in runs])
    assert np.mean(inside[:, 0]) >= 0.97   # at 300 s itself
    assert np.mean(inside) >= 0.99


def test_covariance_stays_symmetric_positive_definite_over_a_million_steps():
    """200 chains x 5000 steps of the filter's own covariance recursion (random rates, a fix
    every 4 steps): symmetric to rounding and positive definite at every checked step."""
    rng = np.random.default_rng(5)
    chains, steps, dt = 200, 5000, 0.05
    Phi = np.array([transition(rng.normal(scale=0.05, size=3) * dt, dt) for _ in range(chains)])
    Q = process_noise(ARW, RRW, dt)
    noise = StarTrackerConfig().noise_covariance
    P = np.broadcast_to(np.diag([1e-4] * 3 + [1e-8] * 3), (chains, 6, 6)).copy()
    smallest = np.inf
    for step in range(steps):
        P = propagate_covariance(P, Phi, Q)
        if step % 4 == 3:
            _, P = joseph_update(P, P[:, :3, :3] + noise, P[:, :, :3])
        if step % 50 == 0 or step == steps - 1:
            assert np.array_equal(P, np.swapaxes(P, 1, 2))
            smallest = min(smallest, float(np.linalg.eigvalsh(P)[:, 0].min()))
            assert smallest > 0
    assert np.all(np.isfinite(P))


def test_latency_compensation_by_time_tag_during_a_slew():
    """0.5 deg/s about x, fixes 0.2 s late: used as current they pull the estimate ~360 arcsec
    behind; used at their time tag the error stays at the noise level."""
    dt, duration = 0.05, 120.0
    count = round(duration / dt)
    rate = np.array([0.5 * DEG, 0.0, 0.0])
    rng = np.random.default_rng(8)
    truth = _truth(rate, count, dt, np.eye(3))
    delta, _ = _gyro(rng, rate, count, dt, np.zeros(3))
    fixes = StarTracker(StarTrackerConfig(latency_s=0.2), rng).measure(
        dt * np.arange(count + 1), truth)
    late = {}
    for compensate in (True, False):
        est = estimate_attitude(delta, dt, fixes, ARW, RRW, truth[0], 1e-4, 1e-5,
                                compensate_latency=compensate)
        late[compensate] = _errors(est.attitude, truth[1:])[count // 2:] / ARCSEC
    assert np.mean(late[False][:, 0]) == pytest.approx(360.0, rel=0.05)  # R_true = R_est e^+
    assert abs(np.mean(late[True][:, 0])) < 3.0
    assert np.sqrt(np.mean(late[True][:, 0] ** 2)) < 10.0


def _late_and_on_time(tags: list[float], lag: float, bias_sigma: float, rrw: float):
    """The same gyro periods and fixes (time tags in gyro periods) to two filters: one has each
    fix at its tag (splitting the period it falls in), the other gets it ``lag`` periods
    later, at the first period end at or after ``tag + lag``, with its time tag.  Returns
    both and the on-time filter's corrections (|dtheta|, |db|) of every fix."""
    rng = np.random.default_rng(3)
    dt, count = 0.05, 30
    delta = rng.normal(scale=1e-3, size=(count, 3))
    fixes = {tag: Rotation.from_rotvec(rng.normal(scale=2e-3, size=3)).as_matrix()
             for tag in tags}
    noise = np.diag([1e-8, 2e-8, 3e-8])
    filters = [Mekf(np.eye(3), ARW, rrw, initial_bias_sigma=bias_sigma) for _ in range(2)]
    on_time, late = filters
    corrections = []
    for k in range(count):
        done = 0.0
        for tag in sorted({tag for tag in tags if k < tag <= k + 1} | {k + 1.0}):
            if tag > k + done:
                on_time.propagate(delta[k] * (tag - k - done), (tag - k - done) * dt)
                done = tag - k
            if tag in fixes:
                before = on_time.bias, on_time.attitude
                on_time.update(fixes[tag], noise)
                corrections.append((np.linalg.norm(rotation_vectors(
                    (before[1].T @ on_time.attitude)[None])), np.linalg.norm(
                        on_time.bias - before[0])))
        late.propagate(delta[k], dt)
        for tag in tags:
            if math.ceil(tag + lag - 1e-9) == k + 1:
                late.update(fixes[tag], noise, t_meas=tag * dt)
    rate = np.max(np.linalg.norm(delta, axis=1)) / dt
    return on_time, late, np.array(corrections), lag * dt, rate


@pytest.mark.parametrize("tags, lag", [([4.0], 3), ([4.4], 3),
                                       ([4.4, 6.4, 8.4, 10.4, 12.4], 5),  # latency > interval
                                       ([2.0, 4.0, 6.0, 8.0, 10.0], 3)])
def test_delayed_state_update_equals_having_the_fix_on_time(tags, lag):
    """The delayed-state update is exact for the linearised filter: with the bias known (no
    bias correction, so nothing to re-linearise) the late filter is the on-time one to
    rounding, for a fix on a gyro sample, one between samples, and fixes whose latency is
    longer than their interval.  With a free bias, the steps after each tag are linearised
    about the uncorrected bias, which changes each transition by |db| dt: relative covariance
    difference <= sum |db| tau, attitude <= sum |db| tau (|dtheta| + |w| tau), bias <=
    sum |db| tau sum |db| (the gains' difference), tau the latency."""
    on_time, late, _, _, _ = _late_and_on_time(tags, lag, 1e-12, 1e-15)
    assert np.linalg.norm(rotation_vectors((on_time.attitude.T @ late.attitude)[None])) < 1e-14
    P = on_time.covariance
    assert np.max(np.abs(late.covariance - P)) < 1e-10 * np.max(np.abs(P))
    on_time, late, corrections, tau, rate = _late_and_on_time(tags, lag, 1e-4, RRW)
    dtheta, db = corrections.T
    relinearised = np.sum(db) * tau
    assert relinearised > 1e-9  # the bias is corrected: the second check is not the first
    attitude = np.linalg.norm(rotation_vectors((on_time.attitude.T @ late.attitude)[None]))
    assert attitude <= np.sum(db * tau * (dtheta + rate * tau)) + 1e-14
    P = on_time.covariance
    assert np.max(np.abs(late.covariance - P)) <= relinearised * np.max(np.abs(P))
    assert np.max(np.abs(late.bias - on_time.bias)) <= relinearised * np.sum(db) + 1e-18


def test_bad_filter_input_raises_clear_value_errors():
    filt = Mekf(np.eye(3), ARW, RRW)
    for delta, dt in (((math.nan, 0.0, 0.0), 0.05), ((1e200, 0.0, 0.0), 0.05),
                      ((0.0, 0.0, 0.0), 1e103), ((0.0, 0.0, 0.0), -0.05)):
        with pytest.raises(ValueError, match="delta_angle must be 3 finite numbers"):
            filt.propagate(delta, dt)  # never a silent NaN estimate
    filt.propagate((0.0, 0.0, 0.0), 0.05)
    with pytest.raises(ValueError, match="measured_attitude must be a rotation matrix"):
        filt.update(np.diag([1.0, 1.0, -1.0]), np.eye(3) * 1e-8)
    with pytest.raises(ValueError, match="measured_attitude must be a finite"):
        filt.update(np.full((3, 3), math.nan), np.eye(3) * 1e-8)
    with pytest.raises(ValueError, match="covariance must be symmetric positive definite"):
        filt.update(np.eye(3), -np.eye(3))
    with pytest.raises(ValueError, match="older than the filter's history"):
        filt.update(np.eye(3), np.eye(3) * 1e-8, t_meas=-5.0)
    with pytest.raises(ValueError, match="after the filter's time"):
        filt.update(np.eye(3), np.eye(3) * 1e-8, t_meas=1.0)
    with pytest.raises(ValueError, match="arw must be a finite number >= 0"):
        Mekf(np.eye(3), -1.0, RRW)
    with pytest.raises(ValueError, match="initial_attitude must be a rotation"):
        Mekf(np.ones((3, 3)), ARW, RRW)
    assert np.all(np.isfinite(filt.covariance)) and np.all(np.isfinite(filt.attitude))
    with pytest.raises(TypeError):  # both forms take their arguments by name only
        kernels.DelayedStateFilter(0.0, (0.0, 0.0, 0.0, 1.0), (0.0,) * 3, (1.0,) * 21, 0.0,
                                   0.0, 1.0, False)


compiled_only = pytest.mark.skipif(not kernels.COMPILED,
                                   reason="acs/_mekf.c not built or SATID_PURE_PYTHON=1")


def test_transition_is_the_matrix_exponential_of_the_error_dynamics():
    """The closed form against scipy's expm of the continuous error dynamics at the constant
    rate w = phi / dt, d/dt [dtheta, db] = [[-[w x], -I], [0, 0]] [dtheta, db], for turns on
    both sides of the series' cut-off and a stack."""
    rng = np.random.default_rng(2)
    turns = [rng.normal(scale=scale, size=3) for scale in (1e-7, 1e-4, 0.3, 2.0)]
    dt = 0.05
    for phi in turns:
        F = np.zeros((6, 6))
        F[:3, :3] = -skew(phi / dt)
        F[:3, 3:] = -np.eye(3)
        np.testing.assert_allclose(transition(phi, dt), linalg.expm(F * dt), rtol=0,
                                   atol=1e-14)
    np.testing.assert_array_equal(transition(np.array(turns), dt),
                                  [transition(phi, dt) for phi in turns])


def _random_history(core, rng: np.random.Generator, periods: int) -> list:
    """Gyro periods and fixes late by less and by more than their interval (stored-state
    corrections), tagged on and between periods; what the core said at each step."""
    noise = (1e-9, 1e-12, 0.0, 2e-9, 0.0, 5e-9)
    seen = []
    for k in range(periods):
        core.propagate(*rng.normal(scale=1e-3, size=3).tolist(), 0.05)
        if k % 5 == 4:
            tag = core.t - (0.05 * rng.integers(0, 6) + rng.choice([0.0, 0.0137]))
            axis = rng.normal(size=3)
            fix = (*(0.01 * axis / np.linalg.norm(axis)).tolist(), 0.0)
            fix = (*fix[:3], float(np.sqrt(1.0 - sum(v * v for v in fix[:3]))))
            seen.append(core.update(fix, noise, float(tag)))
        seen.append((core.t, core.q, core.bias))
    return seen


def _delayed_filter(form, **changes):
    settings = dict(t0=0.0, q=(0.1, -0.2, 0.3, 0.927361849549570), bias=(1e-5, 0.0, -2e-5),
                    P=pack(np.diag([1e-6] * 3 + [1e-9] * 3)), arw=ARW, rrw=RRW,
                    max_latency=0.6, record=True)
    return form(**{**settings, **changes})


@compiled_only
def test_compiled_filter_agrees_with_the_numpy_filter():
    """acs/_mekf.c against acs.filter_core on one random history of 400 gyro periods and 80
    fixes (``_random_history``): times equal, attitudes and residuals within 1e-12 rad, bias
    within 1e-14 rad/s, S, covariances and records within 1e-9 of their largest entry (the
    algebra is the same, its rounding is not: the numpy form symmetrizes, associates sums
    differently and inverts S by LAPACK)."""
    from acs import _mekf
    compiled = _delayed_filter(kernels.DelayedStateFilter)
    assert isinstance(compiled, _mekf.DelayedStateFilter)
    readable = _delayed_filter(filter_core.DelayedStateFilter)
    seen = [_random_history(core, np.random.default_rng(21), 400) for core in (compiled, readable)]
    for got, expected in zip(*seen, strict=True):
        if len(got) == 3:  # (t, q, bias)
            assert got[0] == expected[0]
            np.testing.assert_allclose(got[1], expected[1], rtol=0, atol=1e-12)
            np.testing.assert_allclose(got[2], expected[2], rtol=0, atol=1e-14)
        else:  # (residual, S)
            np.testing.assert_allclose(got[0], expected[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(got[1], expected[1], rtol=0,
                                       atol=1e-9 * np.abs(expected[1]).max())
    P = np.array(readable.covariance())
    np.testing.assert_allclose(compiled.covariance(), P, rtol=0, atol=1e-9 * np.abs(P).max())
    records = np.array(readable.record())
    np.testing.assert_allclose(compiled.record(), records, rtol=0,
                               atol=1e-9 * np.abs(records).max())
    assert compiled.oldest() == readable.oldest()


def test_the_compiled_filter_is_built_unless_the_python_form_is_asked_for():
    """CI builds the extension: a failed build must not pass silently as the slower form."""
    assert kernels.COMPILED != kernels.PURE_PYTHON


def test_the_python_switch_loads_no_compiled_extension():
    """With SATID_PURE_PYTHON=1 every module of satid's packages imports, and a closed-loop
    MEKF flight and a campaign fit run, without any compiled module of the repository loaded
    (whatever its package or name: every loaded module's file under the repository is .py)."""
    code = ("import importlib, pathlib, pkgutil, sys, numpy as np\n"
            "root = pathlib.Path.cwd().resolve()\n"
            "for package in ('acs', 'gyro', 'identification', 'runs', 'spacecraft', "
            "'tomlconfig'):\n"
            "    top = importlib.import_module(package)\n"
            "    for info in pkgutil.walk_packages(top.__path__, package + '.'):\n"
            "        spec = info.module_finder.find_spec(info.name)\n"
            "        if spec.origin.endswith('.py'):  # what the product imports, not the .so\n"
            "            importlib.import_module(info.name)\n"
            "from acs import AttitudeHold\n"
            "from runs.experimenters.closed_loop import simulate_closed_loop\n"
            "from runs.study import StudyConfig\n"
            "simulate_closed_loop(StudyConfig(), AttitudeHold(0.57, 0.03), 1.0)\n"
            "loaded = [m.__file__ for m in list(sys.modules.values())\n"
            "          if getattr(m, '__file__', None) and not m.__file__.endswith('.py')\n"
            "          and pathlib.Path(m.__file__).resolve().is_relative_to(root)\n"
            "          and '.venv' not in pathlib.Path(m.__file__).parts]\n"
            "print(loaded, sorted(m for m in sys.modules if m.startswith(('acs.', 'gyro.'))"
            " and m.rsplit('.', 1)[-1].startswith('_')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env={**os.environ, "SATID_PURE_PYTHON": "1"})
    assert out.stdout.strip() == "[] []"
    # the extensions the build declares (not whatever .so an older checkout left behind)
    build = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert {module["name"] for module in build["ext-modules"]} == {"acs._mekf", "gyro._stream"}


@pytest.mark.parametrize("form", ["installed", "numpy"])
def test_a_zero_quaternion_raises_and_leaves_the_filter_unchanged(form):
    """Both forms refuse to normalise a zero quaternion (the compiled one used to copy
    uninitialised memory into its state)."""
    kind = kernels.DelayedStateFilter if form == "installed" else filter_core.DelayedStateFilter
    core = _delayed_filter(kind, q=(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ZeroDivisionError):
        core.propagate(1e-3, 0.0, 0.0, 0.05)
    assert core.t == 0.0 and core.oldest() is None


def test_a_filter_copies_and_pickles_to_the_same_bits_and_moves_between_forms():
    """Mekf mid-flight (deferred covariance steps, stored periods, a waiting correction):
    copy.deepcopy and a pickle round trip continue to the bits of the original; its state
    taken by the other form continues within the forms' tolerance."""
    rng = np.random.default_rng(4)
    original = Mekf(np.eye(3), ARW, RRW, max_latency_s=0.6, record_covariance=True)
    _random_history(original._filter, rng, 37)
    assert original._filter.state()[4] > 0 and original._filter.state()[6]  # deferred, waiting
    copies = [copy.deepcopy(original), pickle.loads(pickle.dumps(original))]
    seen = [_random_history(f._filter, np.random.default_rng(5), 60)
            for f in (original, *copies)]
    assert seen[0] == seen[1] == seen[2]
    for f in copies:
        assert np.array_equal(f.covariance_record, original.covariance_record)
    other = filter_core.DelayedStateFilter if kernels.COMPILED else None
    if other is not None:
        moved = _delayed_filter(other)
        moved.restore(copies[0]._filter.state())
        ahead = [_random_history(core, np.random.default_rng(6), 60)
                 for core in (copies[0]._filter, moved)]
        np.testing.assert_allclose(ahead[0][-1][1], ahead[1][-1][1], rtol=0, atol=1e-12)

# A Mekf pickled by acs/mekf.py as it was before its filter holder was renamed (commit
# 4f3dea5's parent, Python form): its state under the old key "_core_state".  Made by: Mekf(eye,
# 2.6e-5, 3.9e-6, initial_attitude_sigma=1e-3, initial_bias_sigma=5e-5, max_latency_s=0.12),
# three propagations by (1e-4 (k + 1), -2e-5, 3e-5) over 0.05 s, a fix 2e-4 rad about x tagged
# 0.07 s back (covariance 1e-8 I), one more propagation by (1e-4, 0, 0); pickle protocol 4.
OLD_LAYOUT_PICKLE = base64.b64decode(
    "gASVcAgAAAAAAACMCGFjcy5tZWtmlIwETWVrZpSTlCmBlH2UKIwDYXJ3lEc++0NSZSeiBYwDcnJ3lEc+0FuX1kr6"
    "0IwNbWF4X2xhdGVuY3lfc5RHP764UeuFHriMCl9yZWNvcmRpbmeUiYwJX2xhc3RfZml4lEc/tHrhR64UfIwLX2Nv"
    "cmVfc3RhdGWUKEc/yZmZmZmZmihHPzZJ6QvUhstHvu2xZvjUPnlHPvZEpmqA/T5HP+///+DGpQR0lEc+MQNCTfGc"
    "30e+OzhqDM3bh0c+RGpPkllED4eUKEc+RWQJQecqAEe7zfvqUblx0Ec71n0y9tgIAEc+RWQJQeWSAEe7mtig1rN2"
    "oEc+RWQJQeWVAEe96Fco3/S89ke88SV/mWhmmke85t5cdqiPVEc88SZQF/4kvUe96Fco1GPrpEe9JLQS/aUDQEc8"
    "5tvq+DP0DEc9JLQVvorYq0e96Fco1HZHNEc+JX588xOxvUc7OudIC2wLoEe7RC2QVhCFF0c+JX588xOzIkc7GIYj"
    "xZ0cskc+JX588xOzF3SUSwEoRz+0euFHrhR8Rz8c1fmbLEoFR77wxtizmkk/Rz75KogNyQ+jRz/v///8h1HaRwAA"
    "AAAAAAAARwAAAAAAAAAARwAAAAAAAAAARz6wx0SvNSr0R7vFO+s74xQtRzvP2mmbeClmRz6wx0SvNSnbR7ujXcQz"
    "M7SHRz6wx0SvNSnjR73rfpY/k++OR7z1nmU8q8BhR7zs1FEER8j+Rzz1nwAAR7BGR73rfpY69MCJR70c/vg0tI3m"
    "Rzzs0oC2A+A4Rz0c/v/DEqCMR73rfpY7DfDuRz4lfDvhjOzwRwAAAAAAAAAARwAAAAAAAAAARz4lfDvhjOzwRwAA"
    "AAAAAAAARz4lfDvhjOzwRz8U+LWI42juR77gxvegte2LRz7pKnNxEORQRz+UeuFHrhR4Rz/v////8bTTRz7pKkd1"
    "mh+2Rz7gxzmY5ilkR7+UeuFHqwfYR76AGxhivJvuR751eccpnshnR77pKp9rmZTeRz/v///+Pky8Rz8U+LS1ZQQD"
    "Rz6AGz3qanEVR7+UeuFHTiTXR76q1/Hhe67aR77gxrWn5vmqR78U+LZbm2fPRz/v///+Q8wcRz51eVaSlUj0Rz6q"
    "1/NJxWbXR7+UeuFHT1EURz8U+LWI42juR77gxvegte2LRz7pKnNxEORQRz/wAAAAAAAARz+5mZmZmZmaRz8jqSov"
    "Bj3YR770+IH9NOGYRz7/dTKnHLNERz/v///5nHn5RwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARz6wx11yuHeU"
    "R7vdhz7xyIp2RzvmJdiHSn4zRz6wx11yuHQWR7u3oJkug3LYRz6wx11yuHQpR73xL2JnlRKDR70A49Mvfi0mR7z2"
    "hlldYlL7Rz0A5Hk4oo1OR73xL2JiIk/4R70ooh76dK+HRzz2hGc93XYtRz0ooiZbjq7GR73xL2JiOumHRz4lfOch"
    "ZAUeRwAAAAAAAAAARwAAAAAAAAAARz4lfOchZAUeRwAAAAAAAAAARz4lfOchZAUeRz8zqSowVTJiR770+LWI42jx"
    "Rz7/dRBNVR1pRz+pmZmZmZmaRz/v////pqopRz7/dEIcvm/8Rz70+erAXv2lR7+pmZmZgcb6R76pKgV6gm3IR76g"
    "x5yL6vjoR77/dd5t3AGCRz/v///nmWZNRz8zqSjhdcVqRz6pKuFhgTdeR7+pmZmTF9cDR77fdQ7pqkkoR77094BG"
    "sqNbR78zqSt1KsGGRz/v///nu8JlRz6gxlKxbMqHRz7fdRGpWkVIR7+pmZmTIQCjRz8zqSowVTJiR770+LWI42jx"
    "Rz7/dRBNVR1pRz/wAAAAAAAARz/DMzMzMzM0Rz8zAw0eE19ER77tsg6xfNWfRz72RIYYBklORz/v///pO/tZRz4x"
    "A0JN8ZzfR747OGoMzduHRz5Eak+SWUQPRwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAA"
    "AAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAA"
    "RwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAA"
    "AAAAAAAARwAAAAAAAAAARz8aNuLrHEMtRwAAAAAAAAAARwAAAAAAAAAARz+pmZmZmZmaRwAAAAAAAAAARwAAAAAA"
    "AAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAA"
    "RwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAAAAAAAAAARwAA"
    "AAAAAAAARwAAAAAAAAAARz8aNt+EDwBjRz31xrs9cXxsR74AVQx1FDZzRwAAAAAAAAAAdJQoRz+0euFHrhR8Rz/D"
    "MzMzMzM0Rz6wx0SvNSr0R7vFO+s74xQtRzvP2mmbeClmR7vFO+s74xQtRz6wx0SvNSnbR7ujXcQzM7SHRzvP2mmb"
    "eClmR7ujXcQzM7SHRz6wx0SvNSnjR73rfpY/k++ORzz1nwAAR7BGRzzs0oC2A+A4R7z1nmU8q8BhR73rfpY69MCJ"
    "Rz0c/v/DEqCMR7zs1FEER8j+R70c/vg0tI3mR73rfpY7DfDuRz6w8jfM+YwMR7vFO+s74xQtRzvP2mmbeClmRz6w"
    "8jfM+YrzR7ujXcQzM7SHRz6w8jfM+Yr7R770+LWJ0YAPRz8AxjPEdwcOR78JKvX+ciCBdJROdJR1Yi4=")


def test_a_filter_pickled_in_the_old_layout_loads_and_continues():
    """The pickle of a Mekf written before the rename restores exactly the state it holds and
    continues as a filter given the same data now (within the two forms' tolerance)."""
    class Holder:  # reads the pickled state without the Mekf class
        def __setstate__(self, state):
            self.state = state

    class Reader(pickle.Unpickler):
        def find_class(self, module, name):
            return Holder if (module, name) == ("acs.mekf", "Mekf") else super().find_class(
                module, name)

    held = Reader(io.BytesIO(OLD_LAYOUT_PICKLE)).load().state
    assert "_core_state" in held and "_filter_state" not in held
    restored = pickle.loads(OLD_LAYOUT_PICKLE)
    assert restored._filter.state() == held["_core_state"]
    assert restored.t == 0.2 and restored.max_latency_s == 0.12
    fresh = Mekf(np.eye(3), 2.6e-5, 3.9e-6, initial_attitude_sigma=1e-3,
                 initial_bias_sigma=5e-5, max_latency_s=0.12)
    for k in range(3):
        fresh.propagate((1e-4 * (k + 1), -2e-5, 3e-5), 0.05)
    c, s = math.cos(2e-4), math.sin(2e-4)
    fix = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    fresh.update(fix, np.eye(3) * 1e-8, fresh.t - 0.07)
    fresh.propagate((1e-4, 0.0, 0.0), 0.05)
    for f in (restored, fresh):  # both go on: a delayed fix and two more gyro periods
        f.update(fix, np.eye(3) * 1e-8, f.t - 0.06)
        f.propagate((2e-4, 1e-5, 0.0), 0.05)
        f.propagate((2e-4, 1e-5, 0.0), 0.05)
    np.testing.assert_allclose(restored.quaternion, fresh.quaternion, rtol=0, atol=1e-15)
    np.testing.assert_allclose(restored.covariance, fresh.covariance, rtol=0,
                               atol=1e-12 * np.abs(fresh.covariance).max())
    np.testing.assert_allclose(restored.bias, fresh.bias, rtol=0, atol=1e-18)

