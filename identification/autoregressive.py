"""Autoregressive models of residual series, fitted to several series jointly.

The output-error and grey-box fits whiten their residuals with these: a Yule-Walker AR model
whose order the BIC chooses (:func:`ar_by_bic`), or one long least-squares AR model
(:func:`ar_polynomial`, :func:`ar_residuals`).
"""

from __future__ import annotations

import math

import numpy as np

from identification.pem import solve

__all__ = ["ar_by_bic", "ar_polynomial", "ar_residuals"]


def ar_by_bic(series: list[np.ndarray], highest: int) -> tuple[np.ndarray, float]:
    """Yule-Walker AR model of the series jointly, order 0..highest by BIC: ``A``, variance.

    Levinson-Durbin recursion on the pooled biased autocovariance (which keeps the model
    stable).  ``highest`` is capped at a twentieth of the samples.

    Examples
    --------
    An AR(1) series ``v_t = 0.8 v_(t-1) + e_t`` with unit innovations is found as order 1:

    >>> from scipy.signal import lfilter
    >>> v = lfilter([1.0], [1.0, -0.8], np.random.default_rng(0).standard_normal(20000))
    >>> a, variance = ar_by_bic([v], 10)
    >>> a.round(2).tolist(), round(variance, 2)
    ([1.0, -0.8], 0.99)
    """
    count = sum(v.size for v in series)
    highest = min(highest, count // 20)
    r = np.array([sum(float(v[lag:] @ v[: v.size - lag]) for v in series if v.size > lag)
                  for lag in range(highest + 1)]) / count
    a, variance = np.ones(1), r[0]
    best = (math.log(variance), a, variance)
    for order in range(1, highest + 1):
        reflection = -(r[order] + a[1:] @ r[order - 1:0:-1]) / variance
        a = np.concatenate((a, [0.0])) + reflection * np.concatenate((a, [0.0]))[::-1]
        variance *= 1.0 - reflection ** 2
        if variance <= 0:
            break
        bic = math.log(variance) + order * math.log(count) / count
        if bic < best[0]:
            best = (bic, a, variance)
    return best[1], float(best[2])


def ar_polynomial(series: list[np.ndarray], order: int) -> np.ndarray:
    """Monic ``A`` of one long AR(order) fitted to all series jointly by least squares.

    Examples
    --------
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(1)
    >>> series = [lfilter([1.0], [1.0, -0.5], rng.standard_normal(5000)) for _ in range(2)]
    >>> ar_polynomial(series, 2).round(2).tolist()
    [1.0, -0.49, 0.0]
    """
    x = np.hstack([np.vstack([-v[order - i: v.size - i] for i in range(1, order + 1)])
                   for v in series])
    target = np.concatenate([v[order:] for v in series])
    return np.concatenate(([1.0], solve(x @ x.T, x @ target, 0.0)))


def ar_residuals(series: list[np.ndarray], order: int) -> list[np.ndarray]:
    """Residuals of one long AR(order) fitted to all series jointly (zero for t < order).

    Examples
    --------
    An AR(1) series is whitened back to its innovations after the first sample, within the
    estimate's error (a_1 is off by about 1 / sqrt(5000)):

    >>> from scipy.signal import lfilter
    >>> e = np.random.default_rng(2).standard_normal(5000)
    >>> residual = ar_residuals([lfilter([1.0], [1.0, -0.5], e)], 1)[0]
    >>> float(residual[0]), bool(np.sqrt(np.mean((residual[1:] - e[1:]) ** 2)) < 0.03)
    (0.0, True)
    """
    a = ar_polynomial(series, order)
    out = []
    for v in series:
        r = np.convolve(v, a)[: v.size]
        r[:order] = 0.0
        out.append(r)
    return out
