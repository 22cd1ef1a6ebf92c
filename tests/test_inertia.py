"""The rigid-axis inertia fit: its 95 % intervals cover the truth as often as they claim.

Independent reference: a rigid body with the x wheel's bias momentum, ``omega' = P (h x omega
- u)``, discretised exactly at five times the control rate and read by the gyro model itself
(:class:`gyro.Gyro`, G364 noise: white, bias instability, quantization) -- neither the
estimator's midpoint torques nor its noise covariance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.stats

from gyro import Gyro, GyroConfig
from runs.inertia import ENTRIES, RigidRecord, _jacobian, _Model, estimate_inertia

PERIOD = 0.05
SUB = 5  # rate samples per control period fed to the gyro
J_TRUE = np.array([[0.57, 0.004, -0.003], [0.004, 0.30, 0.002], [-0.003, 0.002, 0.70]])
MOMENTUM = np.array([0.025, 0.0, 0.0])  # the x wheel at its bias speed [N m s]
DRAWS = 20
SAMPLES = 1200  # 60 s records, as a campaign's rigid-axis experiment
NAMES = ("yy", "zz", "xy", "xz", "yz")


def _record(axis: int, count: int, rng: np.random.Generator) -> RigidRecord:
    """One experiment: white torque on ``axis``'s wheel, the body's rate read by the gyro."""
    inverse = np.linalg.inv(J_TRUE)
    cross = np.array([[0.0, -MOMENTUM[2], MOMENTUM[1]], [MOMENTUM[2], 0.0, -MOMENTUM[0]],
                      [-MOMENTUM[1], MOMENTUM[0], 0.0]])
    augmented = np.zeros((6, 6))
    augmented[:3, :3] = inverse @ cross
    augmented[:3, 3:] = -inverse
    step = scipy.linalg.expm(augmented * PERIOD / SUB)
    torque = np.zeros((count, 3))
    torque[:, axis] = 2e-4 * rng.standard_normal(count)  # the body's own term negligible
    rate = np.zeros((count * SUB + 1, 3))
    for n in range(count * SUB):
        rate[n + 1] = step[:3, :3] @ rate[n] + step[:3, 3:] @ torque[n // SUB]
    measured = Gyro(GyroConfig(), rng).measure(rate, PERIOD / SUB).delta_angle
    # sample k of a record is read at k T: the gyro's first output (at T) follows rest
    delta = np.vstack([np.zeros((1, 3)), measured[:-1]])
    return RigidRecord(delta, torque, np.tile(MOMENTUM, (count, 1)))


def _scores(seed: int) -> tuple[np.ndarray, float]:
    """z-scores of the five fitted entries and the joint ``e^T C^-1 e`` (chi2(5))."""
    rng = np.random.default_rng(seed)
    records = [_record(axis, SAMPLES, rng) for axis in (1, 2)]
    fixed = {"xx": (float(np.linalg.inv(J_TRUE)[0, 0]), 0.0)}
    fit = estimate_inertia(records, GyroConfig(), PERIOD, fixed)
    error = np.array([fit.tensor[i, j] - J_TRUE[i, j] for i, j in ENTRIES])[1:]
    joint = float(error @ np.linalg.solve(fit.covariance[1:, 1:], error))
    return error / fit.sd[1:], joint


@pytest.fixture(scope="module")
def scores() -> tuple[np.ndarray, np.ndarray]:
    drawn = [_scores(seed) for seed in range(DRAWS)]
    return np.array([z for z, _ in drawn]), np.array([d for _, d in drawn])


def test_95_percent_intervals_cover_the_truth_binomially(scores):
    """N = 20 draws per entry: covered ~ Binomial(20, 0.95) if the sd is right; fewer than 15
    covered has probability below 0.3 %."""
    floor = int(scipy.stats.binom.ppf(0.002, DRAWS, 0.95))
    assert floor == 15
    covered = (np.abs(scores[0]) < 1.96).sum(axis=0)
    assert np.all(covered >= floor), dict(zip(NAMES, covered.tolist(), strict=True))


def test_z_scores_have_unit_variance_chi_square(scores):
    """sum z^2 over N = 20 draws ~ chi2(20) per entry (0.1 % and 99.9 % bounds 5.9, 45.3),
    and the joint ``e^T C^-1 e`` summed ~ chi2(100) (61.9, 149.4).  The earlier AR-whitened
    fit gave per-entry sums 27-63 over 16 such draws (z sd 1.2-1.95)."""
    low, high = scipy.stats.chi2.ppf([0.001, 0.999], DRAWS)
    total = (scores[0] ** 2).sum(axis=0)
    found = dict(zip(NAMES, total.round(1).tolist(), strict=True))
    assert np.all((low < total) & (total < high)), found
    assert math.isclose(low, 5.9, abs_tol=0.1) and math.isclose(high, 45.3, abs_tol=0.1)
    joint_low, joint_high = scipy.stats.chi2.ppf([0.001, 0.999], 5 * DRAWS)
    assert joint_low < scores[1].sum() < joint_high, scores[1].sum()


def test_an_entry_without_excitation_is_refused():
    """A record with no wheel torque and no momentum excites nothing."""
    rng = np.random.default_rng(0)
    record = RigidRecord(1e-6 * rng.standard_normal((100, 3)), np.zeros((100, 3)),
                         np.zeros((100, 3)))
    with pytest.raises(ValueError, match="inertia entry yy has no excitation"):
        estimate_inertia([record], GyroConfig(), PERIOD, {"xx": (1.75, 0.0)})


def _swinging_record(axis: int, count: int) -> RigidRecord:
    """A slow sine torque on ``axis``'s wheel (0.1 Hz, 5 mN m): the wheel's momentum swings by
    +-8e-3 N m s and the body turns at up to 0.03 rad/s, so the gyroscopic torque of the
    varying momentum is a fifth of the drive.  The body ``omega' = -P (u + omega x (J omega +
    h))``, ``h' = u``, by RK4 at 40 steps a period, read by the ideal gyro."""
    inverse = np.linalg.inv(J_TRUE)
    steps = 40
    dt = PERIOD / steps
    torque = np.zeros((count, 3))
    torque[:, axis] = 5e-3 * np.sin(2 * math.pi * 0.1 * PERIOD * (np.arange(count) + 0.5))

    def slope(state: np.ndarray, u: np.ndarray) -> np.ndarray:
        omega, wheel = state[:3], state[3:]
        return np.concatenate([-inverse @ (u + np.cross(omega, J_TRUE @ omega + wheel)), u])

    state = np.concatenate([np.zeros(3), MOMENTUM])
    rate, momentum = [state[:3].copy()], np.empty((count, 3))
    for k in range(count):
        momentum[k] = state[3:]
        for _ in range(steps):
            a = slope(state, torque[k])
            b = slope(state + 0.5 * dt * a, torque[k])
            c = slope(state + 0.5 * dt * b, torque[k])
            state = state + dt / 6.0 * (a + 2 * b + 2 * c + slope(state + dt * c, torque[k]))
            rate.append(state[:3].copy())
    measured = Gyro(GyroConfig(preset="ideal"), np.random.default_rng(0)).measure(
        np.array(rate), dt).delta_angle
    return RigidRecord(np.vstack([np.zeros((1, 3)), measured[:-1]]), torque, momentum)


def test_the_wheels_swinging_momentum_leaves_no_bias():
    """Noise-free records whose wheel momentum swings: the fit recovers J to 5e-6 kg m^2.
    The gyroscopic torque of the varying momentum taken once from the measured rate (the
    earlier fit) left inertia_yy 1.0e-3 (+0.34 %), inertia_zz 3.6e-3 (+0.51 %) and inertia_yz
    1.5e-4 kg m^2 off on these records."""
    records = [_swinging_record(axis, 600) for axis in (1, 2)]
    fixed = {"xx": (float(np.linalg.inv(J_TRUE)[0, 0]), 0.0)}
    fit = estimate_inertia(records, GyroConfig(preset="ideal"), PERIOD, fixed)
    np.testing.assert_allclose(fit.tensor[1:, 1:], J_TRUE[1:, 1:], rtol=0, atol=5e-6)
    assert fit.converged


def test_the_per_record_jacobian_equals_the_dense_central_difference():
    """The fit's Jacobian steps each record only at the entries and its own three initial
    rates (the other records' rate columns left zero); against central differences of the
    whole residual vector in every parameter (the x entry searched under a prior, two records
    with different rates and the gyroscopic torque of a measured rate held) it agrees to 1e-5
    of each column's norm (7e-7 found: the forward step's own error), where a record's rate
    columns put in the other record's rows are off by the whole column (the mutation fails
    by 1e6 of it)."""
    rng = np.random.default_rng(5)
    records = [_record(axis, 300, rng) for axis in (1, 2)]
    model = _Model(records, GyroConfig(), PERIOD)
    truth = np.linalg.inv(J_TRUE)
    values = np.array([truth[i, j] for i, j in ENTRIES]) * (1.0 + 0.01 * rng.standard_normal(6))
    model.small = [model.small_torque(r, truth, r.measured_rate(PERIOD, model.lag))
                   for r in records]
    free, prior = [1, 2, 3, 4, 5], [0]
    searched = free + prior
    prior_sd = np.zeros(6)
    prior_sd[0] = 0.01 * values[0]
    x = np.concatenate([values[searched], 1e-3 * rng.standard_normal(6)])

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        full = values.copy()
        full[searched] = x[:6]
        return full, x[6:].reshape(2, 3)

    def residuals(x: np.ndarray) -> np.ndarray:
        full, rates = split(x)
        return np.concatenate([model.whitened_residuals(full[None], rates[None])[0],
                               (x[5:6] - values[prior]) / prior_sd[prior]])

    sparse = _jacobian(model, split, x, len(searched), free, prior, prior_sd)
    dense = np.empty_like(sparse)
    for column in range(len(x)):
        step = np.zeros(len(x))
        step[column] = 1e-4 * max(abs(x[column]), 1e-3 * np.max(np.abs(x[:6])))
        dense[:, column] = (residuals(x + step) - residuals(x - step)) / (2 * step[column])
    assert sparse.shape == dense.shape == (model.count + 1, 12)
    norms = np.linalg.norm(dense, axis=0)
    assert np.all(norms > 0)
    np.testing.assert_array_less(np.linalg.norm(sparse - dense, axis=0), 1e-5 * norms)
