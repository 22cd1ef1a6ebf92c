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
from runs.inertia import ENTRIES, RigidRecord, estimate_inertia

PERIOD = 0.05
SUB = 5  # rate samples per control period fed to the gyro
J_TRUE = np.array([[0.57, 0.004, -0.003], [0.004, 0.30, 0.002], [-0.003, 0.002, 0.70]])
MOMENTUM = np.array([0.025, 0.0, 0.0])  # the x wheel at its bias speed [N m s]
DRAWS = 40
SAMPLES = 300  # 15 s records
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


def _z_scores(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    records = [_record(axis, SAMPLES, rng) for axis in (1, 2)]
    fixed = {"xx": (float(np.linalg.inv(J_TRUE)[0, 0]), 0.0)}
    fit = estimate_inertia(records, GyroConfig(), PERIOD, fixed)
    return np.array([(fit.tensor[i, j] - J_TRUE[i, j]) / fit.sd[k]
                     for k, (i, j) in enumerate(ENTRIES) if k > 0])


@pytest.fixture(scope="module")
def scores() -> np.ndarray:
    return np.array([_z_scores(seed) for seed in range(DRAWS)])


def test_95_percent_intervals_cover_the_truth_binomially(scores):
    """N = 40 draws per entry: covered ~ Binomial(40, 0.95) if the sd is right; fewer than 33
    covered has probability below 0.2 % (a z-score sd of 1.85, the earlier AR-whitened fit's,
    covers about 70 %: 28 of 40)."""
    floor = int(scipy.stats.binom.ppf(0.002, DRAWS, 0.95))
    assert floor == 33
    covered = (np.abs(scores) < 1.96).sum(axis=0)
    assert np.all(covered >= floor), dict(zip(NAMES, covered.tolist(), strict=True))


def test_z_scores_have_unit_variance_chi_square(scores):
    """sum z^2 over N = 40 draws ~ chi2(40) per entry; the 0.1 % and 99.9 % bounds are 17.9
    and 73.4 (a z-score sd of 1.85 gives about 137)."""
    low, high = scipy.stats.chi2.ppf([0.001, 0.999], DRAWS)
    total = (scores**2).sum(axis=0)
    found = dict(zip(NAMES, total.round(1).tolist(), strict=True))
    assert np.all((low < total) & (total < high)), found
    assert math.isclose(low, 17.9, abs_tol=0.1) and math.isclose(high, 73.4, abs_tol=0.1)


def test_an_entry_without_excitation_is_refused():
    """A record with no wheel torque and no momentum excites nothing."""
    rng = np.random.default_rng(0)
    record = RigidRecord(1e-6 * rng.standard_normal((100, 3)), np.zeros((100, 3)),
                         np.zeros((100, 3)))
    with pytest.raises(ValueError, match="inertia entry yy has no excitation"):
        estimate_inertia([record], GyroConfig(), PERIOD, {"xx": (1.75, 0.0)})
