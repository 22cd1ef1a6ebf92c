"""Carrying the filter's estimate over the gyro's delay, with the covariance of the carry.

The gyro's output lags the true motion by its filter's group delay ``delay`` (31.5 ms for the
G364's paired moving average at 20 Sps), so an MEKF run on the gyro's clock knows the attitude
at ``t - delay``; the controller needs it at ``t``.

Rate model: the bias-corrected mean rates ``w_k`` and ``w_(k-1)`` of the last two gyro periods
(``T``), the latest centred ``delay + T / 2`` before ``t``, extrapolated linearly to the middle
of the carry interval, ``t - delay / 2``: ``w = w_k + alpha (w_k - w_(k-1))`` with
``alpha = (delay + T) / (2 T)``; the carried attitude is ``q exp(w delay)``.  For a rate linear
in time this is exact; the period mean alone lags a changing rate by ``alpha T``.

Covariance: the filter's ``Phi P Phi^T + Q`` over the carry (its transition and process noise
for ``delay``), plus on the attitude block, per axis, the two errors of the extrapolated rate
times ``delay``: the gyro's white noise in ``w_k`` and ``w_(k-1)``, variance
``delay^2 ((1 + alpha)^2 + alpha^2) arw^2 / T``, and the remainder of linear extrapolation,
``delay alpha (1 + alpha) / 2 * d2w`` for a rate of constant second difference
``d2w = w_k - 2 w_(k-1) + w_(k-2)`` (``w'' T^2``), with ``d2w`` at its RMS over the last
``window`` periods (in a lightly damped mode the angular acceleration changes sign every half
period, so the latest value alone understates it half the time).

Examples
--------
A rate growing linearly about z (constant angular acceleration): the carry is exact.

>>> T, delay, accel = 0.05, 0.0315, 0.2
>>> mean_rate = lambda end: accel * (end - T / 2)           # period [end - T, end]
>>> w = carry_rate([0, 0, mean_rate(1.0)], [0, 0, mean_rate(1.0 - T)], T, delay)
>>> exact = accel * (1.0 + delay / 2)                       # mean rate over [1, 1 + delay]
>>> round(w[2] / exact, 12)
1.0
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from acs.mekf import process_noise, propagate_covariance, transitions

__all__ = ["carried_covariance", "carry_rate"]


def carry_rate(rate: Sequence[float], previous: Sequence[float], period: float,
               delay: float) -> tuple[float, float, float]:
    """Rate [rad/s] to carry the estimate over ``delay`` at, from the last two period means.

    Parameters
    ----------
    rate, previous : sequence of 3 floats
        Bias-corrected mean rates of the last and the one before last gyro period [rad/s].
    period : float
        Gyro period ``T`` [s].
    delay : float
        The carry interval [s] (the gyro's delay).

    Returns
    -------
    tuple of 3 floats
        ``w_k + alpha (w_k - w_(k-1))``, ``alpha = (delay + T) / (2 T)``.

    Examples
    --------
    >>> carry_rate([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.05, 0.05)
    (2.0, 0.0, 0.0)
    """
    alpha = (delay + period) / (2.0 * period)
    return (rate[0] + alpha * (rate[0] - previous[0]), rate[1] + alpha * (rate[1] - previous[1]),
            rate[2] + alpha * (rate[2] - previous[2]))


def carried_covariance(covariance: np.ndarray, carried: np.ndarray, mean_rate: np.ndarray,
                       period: float, delay: float, arw: float, rrw: float,
                       window: int = 10) -> np.ndarray:
    """Covariance (N, 6, 6) of estimates carried over ``delay`` (see the module docstring).

    Parameters
    ----------
    covariance : ndarray, shape (N, 6, 6)
        The filter's covariance at ``t_k - delay``.
    carried : ndarray, shape (N, 3)
        The rates the estimates were carried at (:func:`carry_rate`) [rad/s].
    mean_rate : ndarray, shape (N, 3)
        The bias-corrected mean rate of gyro period ``k`` [rad/s] (for the second differences).
    period, delay : float
        Gyro period and carry interval [s].
    arw, rrw : float
        The filter's gyro noise [rad/sqrt(s)], [rad/s^1.5].
    window : int
        Periods over which the second difference's RMS is taken (causal).

    Returns
    -------
    ndarray, shape (N, 6, 6)

    Examples
    --------
    Still, no noise: only the filter's own covariance grows over the carry.

    >>> P = np.eye(6)[None] * 1e-10
    >>> out = carried_covariance(P, np.zeros((1, 3)), np.zeros((1, 3)), 0.05, 0.0315, 0.0, 0.0)
    >>> bool(np.isclose(out[0, 0, 0], 1e-10 * (1 + 0.0315**2)))
    True
    """
    covariance = np.asarray(covariance, dtype=float)
    count = len(covariance)
    Phi = transitions(np.asarray(carried) * delay, delay)
    P = propagate_covariance(covariance, Phi, process_noise(arw, rrw, delay))
    w = np.asarray(mean_rate, dtype=float)
    second = np.zeros_like(w)
    second[2:] = w[2:] - 2.0 * w[1:-1] + w[:-2]
    sums = np.vstack([np.zeros((1, 3)), np.cumsum(second**2, axis=0)])
    end = np.arange(1, count + 1)
    start = np.maximum(0, end - window)
    mean_square = (sums[end] - sums[start]) / (end - start)[:, None]
    alpha = (delay + period) / (2.0 * period)
    extra = (delay**2 * ((1.0 + alpha) ** 2 + alpha**2) * arw**2 / period
             + (delay * alpha * (1.0 + alpha) / 2.0) ** 2 * mean_square)
    axes = np.arange(3)
    P[:, axes, axes] += extra
    return P
