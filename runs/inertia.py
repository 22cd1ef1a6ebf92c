"""The spacecraft's inertia tensor from the gyro's three axes under rigid-axis excitation.

A wheel torque ``u`` turns a rigid spacecraft with wheel momentum ``h`` at

    omega' = -P (u + omega x (J omega + h)),      P = J^-1,

(the bus feels minus the motor torque; the wheels' and the body's momentum turn with the bus:
with the x wheel at its bias speed the gyroscopic term couples y and z at ``h_x / sqrt(J_yy
J_zz)``, about 0.009 Hz on the default spacecraft, a rotation of the rate by 3 rad over a
60 s record, as large as the excitation itself).  The gyro reads the rate through its known
error matrix ``E`` (scale factor, misalignment), filter and delta-angle sum, plus its turn-on
bias and noise:

    y[k] = E (T omega_0 + P s[k]) + T b + v[k],     s = S * t,

where ``t`` is the effective torque ``u + omega x (J omega + h)`` held over each period (its
``omega`` the model's rate at the period's middle, ``h`` the wheels' measured momentum there),
``S`` the gyro's delta-angle response of a unit-inverse-inertia body to a held torque
(:func:`runs.experimenters.truth.sampled_output`) and ``omega_0`` each record's initial rate.
The part ``omega x h_bar`` of the wheels' record-mean momentum is solved exactly with ``P``;
the rest, ``omega x (J omega + h - h_bar)``, is held at the previous search's model rate and
the search repeated until the entries move by less than 1e-5 of the largest (the first search
takes it from the measured rate).  It is not small: a campaign's slow dwell at the band's
lower edge swings a wheel's momentum by 0.016 N m s at 0.1 rad/s, a third of the drive, and
taken once from the measured rate it biased inertia_zz by +0.45 % (11 sd) on the default
spacecraft.
The fit is the prediction-error (maximum-likelihood) estimate of ``P``'s free entries and
every record's ``omega_0`` under the gyro's own noise law (:func:`noise_autocovariance`: the
white noise, the bias-instability bank of Gauss-Markov terms, the rate random walk and the
quantization of :mod:`gyro.noise`, through the filter, exactly): the residuals of each gyro
axis are whitened by the Cholesky factor of that covariance, the search is
``scipy.optimize.least_squares`` and the covariance the inverse Fisher information, scaled by
the whitened residuals' variance (1 when the gyro is as its configuration says).

Why the noise law and the model's rate, not a fitted noise model and the measured rate: the
rate of a rigid body is the integral of its torque, so nearly all the information about ``P``
lies below 0.1 Hz, where the gyro's bias instability (flicker, 2.2 deg/h) is several times its
white noise; a low-order AR model fitted to the residuals at 20 Hz is fitted to the white part
and leaves the flicker unweighted, and the measured rate in the gyroscopic term puts the
integral of the other axes' gyro noise (a random walk) into the regressors.  Both made the
intervals too narrow (inertia_yy's z-scores had sd 1.85).

Entries of ``P`` no experiment excites are held (``fixed``, at least ``P_xx``, whose axis
carries the panels and is not rigid): with an sd of 0 exactly, otherwise as a prior
(a pseudo-observation) whose uncertainty enters the other entries.  ``J = P^-1`` with its
covariance to first order (``dJ = -J dP J``).

Only experiments on rigid axes enter: on a flexible axis the response is not ``P / s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np
import scipy.linalg
import scipy.optimize

from gyro import GyroConfig
from gyro.config import INTERNAL_RATE
from gyro.noise import DEG, noise_processes
from gyro.response import delta_angle_weights
from gyro.sensor import error_matrix
from runs.experimenters.truth import sampled_output

__all__ = ["ENTRIES", "InertiaEstimate", "RigidRecord", "estimate_inertia",
           "noise_autocovariance", "rate_lag"]

ENTRIES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
"""Entries (row, column) of a symmetric 3 x 3 tensor in the order of its six parameters."""

_NAMES = ("xx", "yy", "zz", "xy", "xz", "yz")
_UNIT_BODY = control.ss([[0.0]], [[-1.0]], [[1.0]], [[0.0]])  # rate of J = 1 under a wheel torque
_STEP = 1e-6  # relative finite-difference step of the Jacobian
_PASSES = 12  # searches at most, each with the gyroscopic torque of the last one's rate
_SETTLED = 1e-5  # change of the entries, of the largest, below which the passes stop


@dataclass(frozen=True, eq=False)
class RigidRecord:
    """One experiment's three gyro axes and three wheels' applied torques.

    Attributes
    ----------
    delta_angle : ndarray, shape (N, 3)
        Gyro delta angles, sample ``k`` read at ``k T`` [rad].
    applied_torque : ndarray, shape (N, 3)
        Wheel motor torques held over ``[k T, (k+1) T)`` [N m].
    wheel_momentum : ndarray, shape (N, 3)
        Wheel momentum at ``k T`` (spin inertia times speed) [N m s].
    """

    delta_angle: np.ndarray
    applied_torque: np.ndarray
    wheel_momentum: np.ndarray

    def measured_rate(self, period: float, lag: float = 1.0) -> np.ndarray:
        """The gyro's rate at each period's middle: the delta angles over T read ``lag``
        samples later (interpolated; :func:`rate_lag`) [rad/s].

        Examples
        --------
        >>> delta = np.array([[0.0, 0.0, 0.0], [0.0, 0.05, 0.0]])
        >>> RigidRecord(delta, np.zeros((2, 3)), np.zeros((2, 3))).measured_rate(0.05)[0]
        array([0., 1., 0.])
        """
        index = np.arange(len(self.delta_angle), dtype=float)
        return np.column_stack([np.interp(index + lag, index, self.delta_angle[:, i])
                                for i in range(3)]) / period

    def mid_momentum(self, period: float) -> np.ndarray:
        """The wheels' momentum at each period's middle [N m s]."""
        return self.wheel_momentum + 0.5 * period * self.applied_torque


@dataclass(frozen=True, eq=False)
class InertiaEstimate:
    """The identified inertia tensor and its covariance.

    Attributes
    ----------
    inverse : ndarray, shape (3, 3)
        ``P = J^-1`` [1 / (kg m^2)], fixed entries included.
    inverse_covariance : ndarray, shape (6, 6)
        Covariance of P's six entries (:data:`ENTRIES` order); zero rows for entries held
        exactly.
    tensor : ndarray, shape (3, 3)
        ``J`` [kg m^2].
    covariance : ndarray, shape (6, 6)
        Covariance of J's six entries (:data:`ENTRIES` order) [(kg m^2)^2].
    identified : tuple of str
        The entries of P the data determined (``"yy"``, ``"xy"``, ...).
    noise_scale : float
        Variance of the whitened residuals: 1 when the gyro's noise is as configured (the
        covariance is scaled by it).
    converged : bool
        Whether the search met its tolerance.
    """

    inverse: np.ndarray
    inverse_covariance: np.ndarray
    tensor: np.ndarray
    covariance: np.ndarray
    identified: tuple[str, ...]
    noise_scale: float
    converged: bool

    @property
    def sd(self) -> np.ndarray:
        """Standard deviations of J's six entries (:data:`ENTRIES` order) [kg m^2]."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))


def estimate_inertia(records: Sequence[RigidRecord], gyro: GyroConfig, period: float,
                     fixed: Mapping[str, tuple[float, float]]) -> InertiaEstimate:
    """Fit ``P = J^-1`` to rigid-axis experiments and invert it.

    Parameters
    ----------
    records : sequence of RigidRecord
        Experiments on rigid axes (open or closed loop: every wheel's applied torque and
        momentum enter).
    gyro : GyroConfig
        The gyro that read them: its filter, error terms and noise law.
    period : float
        Control period [s].
    fixed : mapping of str to (value, sd)
        Entries of P held at a value with its sd (``{"xx": (1 / J_xx, sd)}``; sd 0: exactly);
        every entry not fixed is fitted and must be excited by some record.

    Returns
    -------
    InertiaEstimate

    Raises
    ------
    ValueError
        If an entry that is not fixed has no excitation in the records.

    Examples
    --------
    A body of ``J = diag(0.5, 0.3, 0.7)`` with a small ``J_yz`` read by a noiseless gyro,
    its y and z wheels driven in turn (the x entry is held):

    >>> quiet = GyroConfig(preset="ideal")
    >>> J = np.array([[0.5, 0.0, 0.0], [0.0, 0.3, 0.01], [0.0, 0.01, 0.7]])
    >>> P = np.linalg.inv(J)
    >>> rng = np.random.default_rng(0)
    >>> records = []
    >>> for axis in (1, 2):
    ...     u = np.zeros((600, 3))
    ...     u[:, axis] = 2e-5 * rng.standard_normal(600)
    ...     y = np.column_stack([sum(P[i, j] * sampled_output(_UNIT_BODY, quiet, 0.05, u[:, j])
    ...                              for j in range(3)) for i in range(3)])
    ...     noise = 1e-11 * rng.standard_normal((600, 3))
    ...     records.append(RigidRecord(y + noise, u, np.zeros((600, 3))))
    >>> fit = estimate_inertia(records, quiet, 0.05, {"xx": (P[0, 0], 0.0)})
    >>> (fit.tensor.round(4) + 0.0).tolist()
    [[0.5, 0.0, 0.0], [0.0, 0.3, 0.01], [0.0, 0.01, 0.7]]
    >>> fit.identified, fit.converged
    (('yy', 'zz', 'xy', 'xz', 'yz'), True)
    """
    free = [k for k, name in enumerate(_NAMES) if name not in fixed]
    prior = [k for k, name in enumerate(_NAMES) if name in fixed and fixed[name][1] > 0]
    searched = free + prior
    values = np.zeros(6)
    prior_sd = np.zeros(6)
    for k, name in enumerate(_NAMES):
        if name in fixed:
            values[k], prior_sd[k] = fixed[name]
    model = _Model(records, gyro, period)
    start = _linear_start(model, values, free)
    for k in free:
        if not start.excited[free.index(k)]:
            raise ValueError(f"inertia entry {_NAMES[k]} has no excitation: drive its "
                             "axes or fix it")
    values[free] = start.theta[:len(free)]
    model.small = [model.small_torque(record, _symmetric(values),
                                      record.measured_rate(period, model.lag))
                   for record in records]
    x = np.concatenate([values[searched], start.theta[len(free):]])

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        full = values.copy()
        full[searched] = x[:len(searched)]
        return full, x[len(searched):].reshape(len(records), 3)

    def residuals(x: np.ndarray) -> np.ndarray:
        full, rates = split(x)
        data = model.whitened_residuals(full[None], rates[None])[0]
        prior_rows = (x[len(free):len(searched)] - values[prior]) / prior_sd[prior]
        return np.concatenate([data, prior_rows])

    def jacobian(x: np.ndarray) -> np.ndarray:
        return _jacobian(model, split, x, len(searched), free, prior, prior_sd)

    settled = False
    for _ in range(_PASSES):
        search = scipy.optimize.least_squares(residuals, x, jac=jacobian, method="lm",
                                              x_scale="jac", xtol=1e-12, ftol=1e-12,
                                              gtol=1e-12, max_nfev=None if settled else 3)
        moved = (np.max(np.abs(search.x - x)[:len(searched)])
                 / np.max(np.abs(search.x[:len(searched)])))
        x = search.x
        full, rates = split(x)
        inverse = _symmetric(full)
        model.small = [model.small_torque(record, inverse,
                                          model.middle_rate(number, inverse[None],
                                                            rates[number][None])[0])
                       for number, record in enumerate(records)]
        if settled:
            break
        settled = moved < _SETTLED
    data_count = model.count
    scale = float(search.fun[:data_count] @ search.fun[:data_count]
                  / max(data_count - len(search.x), 1))
    rows = _jacobian(model, split, search.x, len(searched), free, prior, prior_sd)
    rows[:data_count] /= math.sqrt(scale)
    covariance = np.linalg.pinv(rows.T @ rows)[:len(searched), :len(searched)]
    inverse_covariance = np.zeros((6, 6))
    inverse_covariance[np.ix_(searched, searched)] = covariance
    tensor = np.linalg.inv(inverse)
    jacobian_j = np.empty((6, 6))
    for k, (i, j) in enumerate(ENTRIES):
        unit = np.zeros((3, 3))
        unit[i, j] = unit[j, i] = 1.0
        change = -tensor @ unit @ tensor
        jacobian_j[:, k] = [change[a, b] for a, b in ENTRIES]
    return InertiaEstimate(inverse=inverse, inverse_covariance=inverse_covariance,
                           tensor=tensor,
                           covariance=jacobian_j @ inverse_covariance @ jacobian_j.T,
                           identified=tuple(_NAMES[k] for k in free), noise_scale=scale,
                           converged=bool(search.success and moved < _SETTLED))


def rate_lag(gyro: GyroConfig, period: float) -> float:
    """Samples after period ``k``'s start at which the gyro's delta angle is the rate at the
    period's middle: ``0.5`` plus the centroid of its delta-angle weights, in periods.

    Examples
    --------
    >>> plain = GyroConfig(output_rate=20.0, filter="moving_average", filter_taps=0)
    >>> round(rate_lag(plain, 0.05), 3)
    1.0
    >>> round(rate_lag(GyroConfig(), 0.05), 3)  # the G364's filter delays it about 32 ms more
    1.635
    """
    weights = delta_angle_weights(gyro)
    centroid = float(np.arange(len(weights)) @ weights / weights.sum()) / INTERNAL_RATE
    return 0.5 + (centroid + 0.5 / INTERNAL_RATE) / period


def noise_autocovariance(gyro: GyroConfig, count: int) -> np.ndarray:
    """Autocovariance of one axis's delta-angle noise at lags ``0 .. count-1`` [rad^2].

    The stationary terms of :func:`gyro.noise.noise_processes` (white noise and the
    bias-instability Gauss-Markov bank, ``r[n] = q^2 a^|n|`` at 2 kHz) through the
    delta-angle weights ``w``: ``c[L] = sum_d (w * w)[d] r[L D + d]``; plus the delta-angle
    quantization with its residual carried forward (``e[k] - e[k-1]``, ``e`` uniform over
    one LSB).  The rate random walk is not stationary: :func:`_noise_covariance` adds it.

    Examples
    --------
    White noise through a plain accumulator: ``arw^2 T`` per output, uncorrelated.

    >>> plain = GyroConfig(filter="moving_average", filter_taps=0, bias_instability=0.0,
    ...                    quantize=False)
    >>> c = noise_autocovariance(plain, 3)
    >>> arw = 0.09 * DEG / 60.0
    >>> (c / (arw**2 * 0.05)).round(12).tolist()
    [1.0, 0.0, 0.0]
    """
    full = gyro.resolved()
    weights = delta_angle_weights(full)
    spread = np.correlate(weights, weights, mode="full")
    offsets = np.arange(-(len(weights) - 1), len(weights))
    lags = np.abs(np.arange(count)[:, None] * full.decimation + offsets[None, :])
    covariance = np.zeros(count)
    for term in noise_processes(full):
        if term.pole >= 1.0 or term.drive == 0.0:
            continue
        variance = term.drive**2 / (1.0 - term.pole**2)
        covariance += variance * (np.where(lags == 0, 1.0, term.pole ** lags) @ spread)
    if full.quantize:
        quantum = (full.rate_lsb * DEG / INTERNAL_RATE) ** 2 / 12.0
        covariance[0] += 2.0 * quantum
        if count > 1:
            covariance[1] -= quantum
    return covariance


def _noise_covariance(gyro: GyroConfig, count: int, period: float) -> np.ndarray:
    """Covariance of ``count`` delta-angle noise samples of one axis: the stationary part
    (:func:`noise_autocovariance`) and the rate random walk started at the record's start
    (``T^2 q^2 min(t_k, t_l)``); the identity for a noiseless gyro (least squares)."""
    matrix = scipy.linalg.toeplitz(noise_autocovariance(gyro, count))
    walk = [t for t in noise_processes(gyro.resolved()) if t.pole >= 1.0 and t.drive > 0]
    if walk:
        times = period * np.arange(1, count + 1)
        intensity = walk[0].drive**2 * INTERNAL_RATE
        matrix += period**2 * intensity * np.minimum.outer(times, times)
    return matrix if matrix[0, 0] > 0 else np.eye(count)


@lru_cache(maxsize=8)
def _whitening(gyro: GyroConfig, count: int, period: float) -> np.ndarray:
    """``L^-1`` of the noise covariance ``L L^T`` of ``count`` samples of one gyro axis."""
    factor = np.linalg.cholesky(_noise_covariance(gyro, count, period))
    return scipy.linalg.solve_triangular(factor, np.eye(count), lower=True)


class _Model:
    """The records' whitened prediction errors for a batch of parameter sets."""

    def __init__(self, records: Sequence[RigidRecord], gyro: GyroConfig, period: float):
        self.records = records
        self.period = period
        self.sensed = error_matrix(gyro.resolved())
        self.bias = period * DEG * np.asarray(gyro.bias, dtype=float)
        self.lag = rate_lag(gyro, period)
        self.count = 3 * sum(len(r.delta_angle) for r in records)
        self._gyro = gyro
        self._responses: dict[int, np.ndarray] = {}
        self.small = [np.zeros_like(r.applied_torque) for r in records]

    def factor(self, count: int) -> np.ndarray:
        """Inverse of the lower Cholesky factor of a record's noise covariance (one axis)."""
        return _whitening(self._gyro, count, self.period)

    def integrate(self, torque: np.ndarray) -> np.ndarray:
        """``S * t``: the gyro's delta angles of a unit-inverse-inertia body, along axis -2."""
        count = torque.shape[-2]
        if count not in self._responses:
            impulse = np.zeros(count)
            impulse[0] = 1.0
            self._responses[count] = sampled_output(_UNIT_BODY, self._gyro, self.period,
                                                    impulse)
        response = self._responses[count]
        spectrum = np.fft.rfft(response, 2 * count)
        moved = np.fft.irfft(np.fft.rfft(torque, 2 * count, axis=-2) * spectrum[:, None],
                             2 * count, axis=-2)
        return moved[..., :count, :]

    def small_torque(self, record: RigidRecord, inverse: np.ndarray,
                     rate: np.ndarray) -> np.ndarray:
        """``omega x (J omega + h - h_bar)`` at each period's middle for a rate ``omega``
        (N, 3): the gyroscopic torque of the body's own momentum and of the wheels' momentum
        less its record mean ``h_bar``, held fixed while the search runs."""
        momentum = record.mid_momentum(self.period)
        spin = rate @ np.linalg.inv(inverse).T + momentum - momentum.mean(axis=0)
        return np.cross(rate, spin)

    def torque(self, number: int, inverse: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """Effective torques ``u + n + omega x h_bar`` (B, N, 3) of record ``number`` for a
        batch of inverses (B, 3, 3) and initial rates (B, 3) (:meth:`middle_rate`)."""
        held = self.records[number].applied_torque + self.small[number]
        mean = self.records[number].mid_momentum(self.period).mean(axis=0)
        return held + np.cross(self.middle_rate(number, inverse, rate), mean)

    def middle_rate(self, number: int, inverse: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """The model's rate ``omega`` (B, N, 3) at each period's middle of record ``number``,
        exactly from the linear body ``omega' = P (h_bar x omega - u - n)`` under the held
        ``u + n`` (``n``: :meth:`small_torque`)."""
        record = self.records[number]
        held = record.applied_torque + self.small[number]
        mean = record.mid_momentum(self.period).mean(axis=0)
        cross = np.array([[0.0, -mean[2], mean[1]], [mean[2], 0.0, -mean[0]],
                          [-mean[1], mean[0], 0.0]])
        system = inverse @ cross
        count = len(held)
        values, vectors = np.linalg.eig(system)  # e^(A t) for every t at once
        _, whole_input = _hold(values, vectors, -inverse, self.period)
        half, half_input = _hold(values, vectors, -inverse, 0.5 * self.period)
        times = self.period * np.arange(count)
        modal = np.exp(values[:, None, None, :] * times[None, :, None, None])
        powers = np.real((vectors[:, None] * modal) @ np.linalg.inv(vectors)[:, None])
        kernel = powers @ whole_input[:, None]                     # (B, N, 3, 3)
        size = 2 * count
        spectrum = np.fft.rfft(kernel, size, axis=1) @ np.fft.rfft(held, size, axis=0)[..., None]
        forced = np.fft.irfft(spectrum[..., 0], size, axis=1)
        start = (powers @ rate[:, None, :, None])[..., 0]
        omega = start.copy()
        omega[:, 1:] += forced[:, :count - 1]
        return omega @ half.transpose(0, 2, 1) + held @ half_input.transpose(0, 2, 1)

    def predicted(self, record: RigidRecord, inverse: np.ndarray, rate: np.ndarray,
                  torque: np.ndarray) -> np.ndarray:
        """The gyro's delta angles ``E (T omega_0 + P s) + T b`` of a batch, (B, N, 3)."""
        angles = (self.period * rate[:, None, :]
                  + self.integrate(torque) @ inverse.transpose(0, 2, 1))
        return angles @ self.sensed.T + self.bias

    def whitened_residuals(self, values: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """Whitened prediction errors (B, count) for entries (B, 6) and rates (B, R, 3)."""
        inverse = np.array([_symmetric(v) for v in values])
        return np.concatenate([self.record_residuals(number, inverse, rates[:, number])
                               for number in range(len(self.records))], axis=1)

    def record_residuals(self, number: int, inverse: np.ndarray, rate: np.ndarray
                         ) -> np.ndarray:
        """Whitened prediction errors (B, 3 N) of record ``number`` (axis by axis) for
        inverses (B, 3, 3) and its initial rates (B, 3)."""
        record = self.records[number]
        count = len(record.delta_angle)
        torque = self.torque(number, inverse, rate)
        error = record.delta_angle[None] - self.predicted(record, inverse, rate, torque)
        white = self.factor(count) @ error.transpose(1, 0, 2).reshape(count, -1)
        return white.reshape(count, len(rate), 3).transpose(1, 2, 0).reshape(len(rate), -1)


@dataclass(frozen=True)
class _Start:
    theta: np.ndarray
    excited: np.ndarray


def _linear_start(model: _Model, values: np.ndarray, free: list[int]) -> _Start:
    """Least squares of the free entries and initial rates with the gyroscopic term taken
    from the measured rate (linear in them): the search's starting point."""
    outputs, designs = [], []
    rates = len(model.records)
    for number, record in enumerate(model.records):
        rate = record.measured_rate(model.period, model.lag)
        torque = record.applied_torque + np.cross(rate, record.mid_momentum(model.period))
        response = model.integrate(torque[None])[0]
        count = len(response)
        for channel in range(3):
            output = record.delta_angle[:, channel] - model.bias[channel]
            columns = np.zeros((count, len(free) + 3 * rates))
            for k, (i, j) in enumerate(ENTRIES):
                if channel not in (i, j):
                    continue
                other = j if channel == i else i
                if k in free:
                    columns[:, free.index(k)] = response[:, other]
                else:
                    output = output - values[k] * response[:, other]
            columns[:, len(free) + 3 * number + channel] = model.period
            outputs.append(output)
            designs.append(columns)
    x, y = np.vstack(designs), np.concatenate(outputs)
    scale = np.linalg.norm(x, axis=0)
    scale[scale == 0] = 1.0
    theta, *_ = np.linalg.lstsq(x / scale, y, rcond=None)
    return _Start(theta / scale, np.any(x[:, :len(free)] != 0.0, axis=0))


def _jacobian(model: _Model, split, x: np.ndarray, searched: int, free: list[int],
              prior: list[int], prior_sd: np.ndarray) -> np.ndarray:
    """Forward-difference Jacobian of the whitened errors (one batch), prior rows below.

    A record's errors depend on the searched entries and on its own initial rate only, so
    each record is evaluated at the entries' steps and at its three rate steps: the other
    records' rate columns are zero."""
    steps = _STEP * np.maximum(np.abs(x), np.max(np.abs(x[:searched])))
    steps[searched:] = _STEP * max(float(np.max(np.abs(x[searched:]))), 1e-9)
    moved = np.vstack([x, x[None] + np.diag(steps)[:searched]])
    parts = [split(row) for row in moved]
    inverse = np.array([_symmetric(p[0]) for p in parts])
    rates = np.array([p[1] for p in parts])
    data = np.zeros((model.count, len(x)))
    row = 0
    for number in range(len(model.records)):
        errors = model.record_residuals(number, inverse, rates[:, number])
        rows = slice(row, row + errors.shape[1])
        data[rows, :searched] = ((errors[1:] - errors[0]) / steps[:searched, None]).T
        columns = searched + 3 * number + np.arange(3)
        stepped = model.record_residuals(number, inverse[:1].repeat(3, axis=0),
                                         rates[0, number] + np.diag(steps[columns]))
        data[rows, columns] = ((stepped - errors[0]) / steps[columns, None]).T
        row = rows.stop
    prior_rows = np.zeros((len(prior), len(x)))
    for row, k in enumerate(prior):
        prior_rows[row, len(free) + row] = 1.0 / prior_sd[k]
    return np.vstack([data, prior_rows])


def _hold(values: np.ndarray, vectors: np.ndarray, gain: np.ndarray, time: float
          ) -> tuple[np.ndarray, np.ndarray]:
    """``e^(A t)`` and ``int_0^t e^(A s) ds B`` of a batch of 3 x 3 systems ``A = V L V^-1``
    (eigenvalues ``values``, eigenvectors ``vectors``)."""
    scaled = values * time
    small = np.abs(scaled) < 1e-8
    ratio = np.where(small, time * (1.0 + 0.5 * scaled),
                     np.expm1(scaled) / np.where(small, 1.0, values))
    inverse = np.linalg.inv(vectors)
    transition = np.einsum("bij,bj,bjl->bil", vectors, np.exp(scaled), inverse)
    integral = np.einsum("bij,bj,bjl->bil", vectors, ratio, inverse)
    return np.real(transition), np.real(integral) @ gain


def _symmetric(values: np.ndarray) -> np.ndarray:
    tensor = np.zeros((3, 3))
    for value, (i, j) in zip(values, ENTRIES, strict=True):
        tensor[i, j] = tensor[j, i] = value
    return tensor
