"""The input's interpolation to the 2 kHz internal rate, and the input-rate response it implies.

The gyro is given the true rate at ``K`` samples per output period and models the sensor at
``D`` internal samples per output period (module text of :mod:`gyro.sensor`).  Internal sample
``n`` (at ``t = n Ts``) lies in output period ``p = (n - 1) // D`` and is the Lagrange
interpolant of degree ``min(3, K)`` through input samples of that period only (indices
``p K .. (p+1) K``; the four nearest ones when ``K >= 3``, centred where possible), so a kink
at an output-period boundary is not smeared into the neighbouring periods.

Interpolation, filter and delta-angle sum are linear and repeat from one output period to the
next, so one output is a short sum over the input samples, ``sum_s c_s x[(m + 1) K - s]``
(:func:`input_weights`): the gyro evaluates its signal path at the input rate this way instead
of materialising 2 kHz arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["input_weights", "interpolation_stencil", "lebesgue_constant"]


def interpolation_stencil(n: np.ndarray, per_output: int,
                          decimation: int) -> tuple[np.ndarray, np.ndarray]:
    """First input index and Lagrange weights of each internal sample.

    Parameters
    ----------
    n : numpy.ndarray of int
        Internal sample indices (``t = n / 2000 s``).
    per_output : int
        Input samples per output period ``K``.
    decimation : int
        Internal samples per output period ``D``.

    Returns
    -------
    start : numpy.ndarray of int
        (len(n),) index of the first input sample of each stencil.
    weights : numpy.ndarray
        (len(n), min(3, K) + 1) weight of input sample ``start + i``; each row sums to 1.

    Examples
    --------
    >>> start, weights = interpolation_stencil(np.array([1, 3]), 2, 4)
    >>> start.tolist(), weights.round(4).tolist()
    ([0, 0], [[0.375, 0.75, -0.125], [-0.125, 0.75, 0.375]])
    """
    K, D = per_output, decimation
    degree = min(3, K)
    period = (n - 1) // D
    scaled = n * K
    whole = scaled // D
    start = np.clip(whole - 1, period * K, (period + 1) * K - degree)
    position = (whole - start) + (scaled % D) / D  # from the first stencil node [samples]
    weights = np.ones((len(n), degree + 1))
    for node in range(degree + 1):
        for other in range(degree + 1):
            if other != node:
                weights[:, node] *= (position - other) / (node - other)
    return start, weights


def lebesgue_constant(per_output: int, decimation: int) -> float:
    """Largest sum of absolute interpolation weights: ``|interpolant| <= it * max |input|``.

    The stencil positions repeat every output period, so one period gives the exact maximum.

    Examples
    --------
    >>> lebesgue_constant(1, 100), round(lebesgue_constant(2, 100), 4)
    (1.0, 1.25)
    """
    _, weights = interpolation_stencil(np.arange(1, decimation + 1), per_output, decimation)
    return float(np.max(np.sum(np.abs(weights), axis=1)))


def input_weights(delta_weights: np.ndarray, per_output: int, decimation: int) -> np.ndarray:
    """Weights ``c_s`` of input sample ``(m + 1) K - s`` in output ``m`` (interpolation, filter
    and delta-angle sum together).

    Parameters
    ----------
    delta_weights : numpy.ndarray
        :func:`gyro.response.delta_angle_weights` ``w`` [s] (internal sample ``j`` periods
        before the output time stamp).
    per_output, decimation : int
        ``K`` and ``D``.

    Returns
    -------
    numpy.ndarray
        ``c_0 .. c_(S-1)`` [s]; ``S - 1`` is the oldest input sample any stencil of the
        output's window reaches; they sum to ``sum(w)``, the output period.

    Examples
    --------
    >>> from gyro.config import GyroConfig
    >>> from gyro.response import delta_angle_weights
    >>> c = input_weights(delta_angle_weights(GyroConfig()), 2, 100)
    >>> len(c), round(float(c.sum()), 12)
    (7, 0.05)
    """
    K, D = per_output, decimation
    probed = len(delta_weights) // D + 2  # an output whose window starts after t = 0
    n = (probed + 1) * D - np.arange(len(delta_weights))
    start, weights = interpolation_stencil(n, K, D)
    lags = (probed + 1) * K - (start[:, None] + np.arange(weights.shape[1]))
    c = np.zeros(int(lags.max()) + 1)
    np.add.at(c, lags.ravel(), (delta_weights[:, None] * weights).ravel())
    return c
