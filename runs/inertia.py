"""The spacecraft's inertia tensor from the gyro's three axes under rigid-axis excitation.

A wheel torque ``u_j`` about body axis ``j`` turns a rigid spacecraft with wheel momentum
``h`` at ``J omega' = -(u + omega x h)`` (the bus feels minus the motor torque, and the
wheels' momentum turns with the bus: with the x wheel at its bias speed this gyroscopic term
couples y and z at ``h_x / sqrt(J_yy J_zz)``, about 0.009 Hz on the default spacecraft, as
much as the excitation itself), so the bus rate about every axis ``i`` answers the effective
torque ``t = u + omega x h`` with the gain ``P_ij = (J^-1)_ij``: the excited axis's gyro gives
the diagonal entry, the two off-axis gyros the products' entries of that column.  Each gyro
axis ``i`` reads

    y_i[k] = sum_j P_ij r_j[k] + a_i + b_i k + v_i[k],

where ``r_j`` is the gyro's delta angle of a unit-inverse-inertia body driven by ``t_j``
(held over each period and integrated exactly through the gyro's filter,
:func:`runs.experimenters.truth.sampled_output`; ``omega`` is the measured rate of the
period, ``h`` the wheels' momentum at its middle), ``a_i + b_i k`` the gyro's bias over the
record and ``v_i`` its noise.  ``P`` is symmetric, so its six entries are shared by the
channels; the entries no experiment excites are held at given values (``fixed``: at least
``P_xx``, whose axis carries the panels and is not rigid).  The fit is feasible generalised
least squares: ordinary least squares, an AR(``order``) model of each channel's residuals,
then least squares again on the records filtered by it, whose covariance is the parameters'
(the noise of a gyro axis is coloured by its filter and its bias drift; the prewhitened
residuals are white).  ``J = P^-1`` with its covariance to first order
(``dJ = -J dP J``).

Only experiments on rigid axes enter: on a flexible axis the response is not ``P / s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np
import scipy.signal

from gyro import GyroConfig
from gyro.config import INTERNAL_RATE
from gyro.response import delta_angle_weights
from runs.experimenters.truth import sampled_output

__all__ = ["ENTRIES", "InertiaEstimate", "RigidRecord", "estimate_inertia", "rate_lag"]

ENTRIES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
"""Entries (row, column) of a symmetric 3 x 3 tensor in the order of its six parameters."""

_NAMES = ("xx", "yy", "zz", "xy", "xz", "yz")
_PASSES = 3  # fits: without the body's gyroscopic torque, then twice with the last J
_UNIT_BODY = control.ss([[0.0]], [[-1.0]], [[1.0]], [[0.0]])  # rate of J = 1 under a wheel torque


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

    def effective_torque(self, period: float, inertia: np.ndarray | None = None,
                         lag: float = 1.0) -> np.ndarray:
        """``u + omega x (J omega + h)`` over each period [N m]: the motor torques and the
        gyroscopic torque of the wheels' and (given ``inertia``) the body's momentum.

        ``omega`` is the measured rate at the period's middle: the delta angles over T read
        ``lag`` samples later (interpolated; 1 for a gyro without delay, more for a filtered
        one, :func:`rate_lag`); ``h`` is the wheels' momentum at the period's middle.

        Examples
        --------
        >>> delta = np.array([[0.0, 0.0, 0.0], [0.0, 0.05, 0.0]])  # 1 rad/s about y
        >>> h = np.array([[0.02, 0.0, 0.0], [0.02, 0.0, 0.0]])      # 0.02 N m s about x
        >>> RigidRecord(delta, np.zeros((2, 3)), h).effective_torque(0.05)[0].tolist()
        [0.0, 0.0, -0.02]
        """
        index = np.arange(len(self.delta_angle), dtype=float)
        rate = np.column_stack([np.interp(index + lag, index, self.delta_angle[:, i])
                                for i in range(3)]) / period
        momentum = self.wheel_momentum + 0.5 * period * self.applied_torque
        if inertia is not None:
            momentum = momentum + rate @ inertia.T
        return self.applied_torque + np.cross(rate, momentum)


@dataclass(frozen=True, eq=False)
class InertiaEstimate:
    """The identified inertia tensor and its covariance.

    Attributes
    ----------
    inverse : ndarray, shape (3, 3)
        ``P = J^-1`` [1 / (kg m^2)], fixed entries included.
    inverse_covariance : ndarray, shape (6, 6)
        Covariance of P's six entries (:data:`ENTRIES` order); zero rows for fixed entries
        held without a given sd.
    tensor : ndarray, shape (3, 3)
        ``J`` [kg m^2].
    covariance : ndarray, shape (6, 6)
        Covariance of J's six entries (:data:`ENTRIES` order) [(kg m^2)^2].
    identified : tuple of str
        The entries of P the data determined (``"yy"``, ``"xy"``, ...).
    whiteness : tuple of float
        Lag-1 autocorrelation of each gyro axis's prewhitened residuals (near 0).
    """

    inverse: np.ndarray
    inverse_covariance: np.ndarray
    tensor: np.ndarray
    covariance: np.ndarray
    identified: tuple[str, ...]
    whiteness: tuple[float, ...]

    @property
    def sd(self) -> np.ndarray:
        """Standard deviations of J's six entries (:data:`ENTRIES` order) [kg m^2]."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))


def estimate_inertia(records: Sequence[RigidRecord], gyro: GyroConfig, period: float,
                     fixed: Mapping[str, tuple[float, float]], order: int = 8
                     ) -> InertiaEstimate:
    """Fit ``P = J^-1`` to rigid-axis experiments and invert it.

    Parameters
    ----------
    records : sequence of RigidRecord
        Experiments on rigid axes (open or closed loop: every wheel's applied torque and
        momentum enter).
    gyro : GyroConfig
        The gyro that read them (its filter; noise terms do not enter).
    period : float
        Control period [s].
    fixed : mapping of str to (value, sd)
        Entries of P held at a value with its sd (``{"xx": (1 / J_xx, sd)}``); every entry
        not fixed is fitted and must be excited by some record.
    order : int
        Order of each channel's AR noise model.

    Returns
    -------
    InertiaEstimate

    Raises
    ------
    ValueError
        If an entry that is not fixed has no excitation in the records.

    Examples
    --------
    A noiseless body of ``J = diag(0.5, 0.3, 0.7)`` with a small ``J_yz``, its y and z
    wheels driven in turn (the x entry is held):

    >>> quiet = GyroConfig(arw=0.0, bias_instability=0.0, rate_random_walk=0.0)
    >>> J = np.array([[0.5, 0.0, 0.0], [0.0, 0.3, 0.01], [0.0, 0.01, 0.7]])
    >>> P = np.linalg.inv(J)
    >>> rng = np.random.default_rng(0)
    >>> records = []
    >>> for axis in (1, 2):
    ...     u = np.zeros((600, 3))
    ...     u[:, axis] = 1e-3 * rng.standard_normal(600)
    ...     y = np.column_stack([sum(P[i, j] * sampled_output(_UNIT_BODY, quiet, 0.05, u[:, j])
    ...                              for j in range(3)) for i in range(3)])
    ...     noise = 1e-9 * rng.standard_normal((600, 3))
    ...     records.append(RigidRecord(y + noise, u, np.zeros((600, 3))))
    >>> fit = estimate_inertia(records, quiet, 0.05, {"xx": (P[0, 0], 0.0)}, order=2)
    >>> (fit.tensor.round(4) + 0.0).tolist()
    [[0.5, 0.0, 0.0], [0.0, 0.3, 0.01], [0.0, 0.01, 0.7]]
    >>> fit.identified
    ('yy', 'zz', 'xy', 'xz', 'yz')
    """
    free = [k for k, name in enumerate(_NAMES) if name not in fixed]
    known = np.zeros(6)
    known_sd = np.zeros(6)
    for k, name in enumerate(_NAMES):
        if name in fixed:
            known[k], known_sd[k] = fixed[name]
    values, tensor = known.copy(), None
    lag = rate_lag(gyro, period)
    for _ in range(_PASSES):  # the body's own gyroscopic torque needs J: refit with the last
        rows = []
        for record in records:
            torque = record.effective_torque(period, tensor, lag)
            response = np.column_stack([sampled_output(_UNIT_BODY, gyro, period, torque[:, j])
                                        for j in range(3)])
            rows.append(_channel_rows(response, record.delta_angle, known, free))
        for k in free:
            column = free.index(k)
            if not any(np.any(block[1][:, column]) for per in rows for block in per):
                raise ValueError(f"inertia entry {_NAMES[k]} has no excitation: drive its "
                                 "axes or fix it")
        theta, covariance, whiteness = _gls(rows, len(free), order)
        values[free] = theta
        tensor = np.linalg.inv(_symmetric(values))
    inverse_covariance = np.diag(known_sd**2)
    inverse_covariance[np.ix_(free, free)] = covariance
    inverse = _symmetric(values)
    jacobian = np.empty((6, 6))
    for k, (i, j) in enumerate(ENTRIES):
        unit = np.zeros((3, 3))
        unit[i, j] = unit[j, i] = 1.0
        change = -tensor @ unit @ tensor
        jacobian[:, k] = [change[a, b] for a, b in ENTRIES]
    return InertiaEstimate(inverse=inverse, inverse_covariance=inverse_covariance,
                           tensor=tensor, covariance=jacobian @ inverse_covariance @ jacobian.T,
                           identified=tuple(_NAMES[k] for k in free),
                           whiteness=tuple(whiteness))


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


def _symmetric(values: np.ndarray) -> np.ndarray:
    tensor = np.zeros((3, 3))
    for value, (i, j) in zip(values, ENTRIES, strict=True):
        tensor[i, j] = tensor[j, i] = value
    return tensor


def _channel_rows(response: np.ndarray, delta: np.ndarray, known: np.ndarray, free: list[int]
                  ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per gyro axis: the output less the fixed entries' part, and the free entries' columns
    followed by the bias's offset and trend."""
    count = len(delta)
    trend = np.linspace(-1.0, 1.0, count)
    blocks = []
    for channel in range(3):
        output = delta[:, channel].astype(float).copy()
        columns = np.zeros((count, len(free) + 2))
        for k, (i, j) in enumerate(ENTRIES):
            if channel not in (i, j):
                continue
            other = j if channel == i else i
            if k in free:
                columns[:, free.index(k)] = response[:, other]
            else:
                output -= known[k] * response[:, other]
        columns[:, -2] = 1.0
        columns[:, -1] = trend
        blocks.append((output, columns))
    return blocks


def _gls(rows: list[list[tuple[np.ndarray, np.ndarray]]], free: int, order: int
         ) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Two-step feasible GLS with each record's own bias terms and each channel's AR noise."""
    def stacked(filters: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        outputs, designs = [], []
        nuisance = 2 * 3 * len(rows)
        for number, per in enumerate(rows):
            for channel, (output, columns) in enumerate(per):
                a = filters[channel]
                skip = len(a) - 1
                y = scipy.signal.lfilter(a, [1.0], output)[skip:]
                x = scipy.signal.lfilter(a, [1.0], columns, axis=0)[skip:]
                design = np.zeros((len(y), free + nuisance))
                design[:, :free] = x[:, :free]
                start = free + 2 * (3 * number + channel)
                design[:, start:start + 2] = x[:, free:]
                outputs.append(y)
                designs.append(design)
        return np.concatenate(outputs), np.vstack(designs)

    def solve(filters):
        y, x = stacked(filters)
        scale = np.linalg.norm(x, axis=0)
        scale[scale == 0] = 1.0
        theta, *_ = np.linalg.lstsq(x / scale, y, rcond=None)
        return theta / scale, y - x @ (theta / scale), x

    _, residual, _ = solve([np.array([1.0])] * 3)
    filters = [_ar_filter(_pieces(residual, rows, c), order) for c in range(3)]
    theta, residual, x = solve(filters)
    sd = math.sqrt(residual @ residual / max(len(residual) - x.shape[1], 1))
    normal = x.T @ x
    covariance = sd**2 * np.linalg.pinv(normal)[:free, :free]
    whiteness = [_lag_one(np.concatenate(_pieces(residual, rows, c, skip=order)))
                 for c in range(3)]
    return theta[:free], covariance, whiteness


def _pieces(residual: np.ndarray, rows, channel: int, skip: int = 0) -> list[np.ndarray]:
    """The residuals of one channel, record by record (stacked record-major, channel-minor)."""
    pieces, offset = [], 0
    for per in rows:
        for number, (output, _) in enumerate(per):
            length = len(output) - skip
            if number == channel:
                pieces.append(residual[offset:offset + length])
            offset += length
    return pieces


def _ar_filter(pieces: list[np.ndarray], order: int) -> np.ndarray:
    """Least-squares AR(order) whitening filter ``[1, a_1, ..., a_p]`` of residual pieces."""
    lagged, target = [], []
    for piece in pieces:
        if len(piece) <= order:
            continue
        lagged.append(np.column_stack([piece[order - k - 1:len(piece) - k - 1]
                                       for k in range(order)]))
        target.append(piece[order:])
    if not lagged:
        return np.array([1.0])
    coefficients, *_ = np.linalg.lstsq(np.vstack(lagged), np.concatenate(target), rcond=None)
    return np.concatenate([[1.0], -coefficients])


def _lag_one(values: np.ndarray) -> float:
    values = values - values.mean()
    power = float(values @ values)
    return float(values[1:] @ values[:-1] / power) if power > 0 else 0.0
