"""ARMAX predictors and their gradients, one experiment at a time.

Every record is treated *conditionally on its first samples*: with
``k0 = start_index(na, nb, nk)`` the equation error

    w(t) = A(q) y(t) - B(q) u(t - nk),      t >= k0,

uses measured samples only, so each experiment carries its own initial state of
the plant (no assumption that the past was zero and no joining of records). The
noise filter 1/C starts at rest at ``t = k0`` (w = 0 before), so the one-step
prediction errors are ``e = w / C`` and ``e(t) = 0`` for ``t < k0``; the
transient this leaves decays with the roots of C (kept inside the unit circle).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import signal

from identification.polynomials import Polynomials

__all__ = [
    "Conditioned",
    "condition",
    "equation_error",
    "gradient_rows",
    "predict_output",
    "prediction_errors",
    "start_index",
]


def start_index(na: int, nb: int, nk: int) -> int:
    """Return the first sample whose regressors are all measured, ``max(na, nb + nk - 1)``.

    Examples
    --------
    >>> start_index(2, 2, 1), start_index(2, 4, 3), start_index(0, 1, 0)
    (2, 6, 0)
    """
    return max(na, nb + nk - 1, 0)


def equation_error(
    a: np.ndarray, b: np.ndarray, y: np.ndarray, u: np.ndarray, k0: int
) -> np.ndarray:
    """Return ``w = A y - B u`` for ``t >= k0`` and zero before (``b`` with its nk leading zeros).

    Examples
    --------
    >>> equation_error(np.array([1.0, -0.5]), np.array([0.0, 2.0]),
    ...                np.array([1.0, 2.0, 3.0]), np.array([1.0, 0.0, 0.0]), 1)
    array([ 0. , -0.5,  2. ])
    """
    n = y.size
    w = np.convolve(y, a)[:n] - np.convolve(u, b)[:n]
    w[:k0] = 0.0
    return w


def prediction_errors(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, y: np.ndarray, u: np.ndarray, k0: int
) -> np.ndarray:
    """Return the one-step prediction errors ``e = (A y - B u) / C`` (zero for ``t < k0``).

    Examples
    --------
    >>> prediction_errors(np.array([1.0]), np.array([0.0, 1.0]), np.array([1.0, 0.5]),
    ...                   np.array([0.0, 1.0, 1.0]), np.array([1.0, 0.0, 0.0]), 1)
    array([0., 0., 1.])
    """
    return signal.lfilter([1.0], c, equation_error(a, b, y, u, k0))


class Conditioned(NamedTuple):
    """One experiment seen through a model: simulated plant output, noise-model input, errors.

    ``x = B/F u`` (plus the estimated free response of ``1/F``), ``w = A y - x`` and
    ``v = D (1 - q^-1)^i w`` (zero for ``t < start``); the one-step errors are ``e = v / C``.
    ``basis`` (None when F = 1) holds orthonormal columns spanning the errors ``(1/C) D
    (1 - q^-1)^i`` of the free responses of ``1/F`` from ``start`` on: the directions the
    initial state was estimated along, over the first ``basis.shape[0]`` samples from
    ``start`` only (the responses are zero to working precision after).
    """

    x: np.ndarray
    w: np.ndarray
    v: np.ndarray
    e: np.ndarray
    basis: np.ndarray | None


def condition(p: Polynomials, y: np.ndarray, u: np.ndarray) -> Conditioned:
    """Return the one-step prediction errors of one experiment under the general model.

    With F = 1 the record is conditioned on its first ``max(na, nb + nk - 1)`` samples as for
    ARMAX (module docstring). With F != 1 the filter ``B/F`` runs from the first sample and
    its unknown initial state (``p.transient_states`` coefficients of the free response of
    ``1/F``) is estimated by least squares on the errors from ``p.start`` on, so every
    experiment carries its own initial state here too. The noise filter ``1/C`` starts at rest
    at ``p.start``.

    Examples
    --------
    An OE model ``y = 1 / (1 - 0.5 q^-1) u(t - 1)`` on a record that starts with the plant
    at rest except for an initial output of 2: the free response is found, errors vanish.

    >>> p = Polynomials(np.ones(1), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
    ...                 np.array([1.0, -0.5]), 1, False)
    >>> u = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    >>> y = 2.0 * 0.5 ** np.arange(5) + np.array([0.0, 1.0, 0.5, 0.25, 0.125])
    >>> bool(np.abs(condition(p, y, u).e).max() < 1e-12)
    True
    """
    n = y.size
    k0 = p.start
    if p.transient_states == 0:
        x = np.convolve(u, p.b)[:n]
        w = equation_error(p.a, p.b, y, u, k0 - p.noise_denominator.size + 1)
        return _finish(p, w, x, None, k0)
    x = signal.lfilter(p.b, p.f, u)
    w = np.convolve(y, p.a)[:n] - x
    first = _finish(p, w, x, None, k0)
    shifts, basis, solver = _transient(p, n)
    if not (np.all(np.isfinite(basis)) and np.all(np.isfinite(first.e))):
        return first  # a diverging (unstable) B/F: the errors are not finite either
    length = basis.shape[1]
    left, singular, right = solver
    state = right.T @ ((left.T @ first.e[k0:length]) / singular)
    transient = np.zeros(n)
    transient[:length] = state @ shifts
    return _finish(p, w - transient, x + transient, left, k0)


_TRANSIENTS: dict[tuple, tuple] = {}
"""The last few :func:`_transient` results by key: the experiments of one criterion
evaluation share their polynomials, and those of one length their whole transient part."""


def _transient(p: Polynomials, n: int) -> tuple[np.ndarray, np.ndarray, tuple | None]:
    """:func:`_transient_basis` and its least-squares solver, remembered for the last few.

    The solver is the rank-truncated SVD of ``basis[:, start:].T`` (left vectors, singular
    values, right vectors; the gradient's projection reuses the left ones), None when the
    basis is not finite.  It depends on F, C, ``D (1 - q^-1)^i``, the start, the number of
    initial-state coefficients and the record length only, so the experiments of one length
    share it: the same arithmetic on the same arrays, the same bits.  The arrays are
    read-only.
    """
    key = (p.f.tobytes(), p.c.tobytes(), p.noise_denominator.tobytes(), p.start,
           p.transient_states, n)
    if key in _TRANSIENTS:
        return _TRANSIENTS[key]
    shifts, basis = _transient_basis(p, n)
    solver = None
    if np.all(np.isfinite(basis)):
        # Least squares by the SVD, whose left singular vectors the gradient's projection reuses.
        left, singular, right = np.linalg.svd(basis[:, p.start:].T, full_matrices=False)
        rank = int(np.sum(singular > singular[0] * max(basis.shape) * np.finfo(float).eps))
        solver = (left[:, :rank], singular[:rank], right[:rank])
    for array in (shifts, basis, *(solver or ())):
        array.flags.writeable = False
    if len(_TRANSIENTS) >= 4:
        _TRANSIENTS.clear()
    _TRANSIENTS[key] = (shifts, basis, solver)
    return shifts, basis, solver


_TRANSIENT_FLOOR = 1e-17
"""Relative size below which a decaying initial-state response counts as ended."""


def _transient_basis(p: Polynomials, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Free responses of ``1/F`` (shifted) and the errors they cause, cut where both end.

    Returns ``shifts`` (``p.transient_states`` x L) and ``basis`` = ``(1/C) D (1 - q^-1)^i``
    of them (zero before ``p.start``), with ``L <= n`` a length after whose last quarter every
    row is below ``_TRANSIENT_FLOOR`` times its peak (first guessed from the largest root
    radius of F and C, doubled until true): beyond it the responses are zero to working
    precision, so the least squares of the initial state and its projection only need the
    first L samples (and no arithmetic on a decayed, denormal tail).
    """
    states = p.transient_states
    radius = max(np.abs(np.roots(p.f)).max(), np.abs(np.roots(p.c)).max(initial=0.0))
    decay = math.log(_TRANSIENT_FLOOR) / math.log(radius) if radius < 1.0 else n
    length = min(n, int(1.5 * decay) + 4 * (p.f.size + p.c.size) + states + p.start)
    shifted = np.zeros((states, n))
    while True:
        impulse = np.zeros(length)
        impulse[0] = 1.0
        free = signal.lfilter([1.0], p.f, impulse)
        noise_input = _noise_input(p, free, 0)
        shifts, rows = shifted[:, :length], np.zeros((states, length))
        for j in range(states):
            shifts[j, j:] = free[: length - j]
            rows[j, j:] = noise_input[: length - j]  # D (1 - q^-1)^i commutes with the shift
        rows[:, : p.start] = 0.0
        basis = signal.lfilter([1.0], p.c, rows, axis=1) if p.c.size > 1 else rows
        if length == n or not np.all(np.isfinite(basis)):
            return shifts, basis
        tail = slice(length - length // 4, length)
        if _ended(shifts, tail) and _ended(basis, tail):
            return shifts, basis
        length = min(n, 2 * length)


def _ended(rows: np.ndarray, tail: slice) -> bool:
    peak = np.abs(rows).max(axis=1)
    return bool(np.all(np.abs(rows[:, tail]).max(axis=1) <= _TRANSIENT_FLOOR * peak))


def _noise_input(p: Polynomials, w: np.ndarray, k0: int, axis: int = -1) -> np.ndarray:
    """``D (1 - q^-1)^i w`` along ``axis`` (from rest), zero before ``k0``."""
    denominator = p.noise_denominator
    v = w.copy() if denominator.size == 1 else signal.lfilter(denominator, [1.0], w, axis=axis)
    index = [slice(None)] * v.ndim
    index[axis] = slice(0, k0)
    v[tuple(index)] = 0.0
    return v


def _finish(p: Polynomials, w: np.ndarray, x: np.ndarray, basis: np.ndarray | None, k0: int
            ) -> Conditioned:
    v = _noise_input(p, w, k0)
    return Conditioned(x, w, v, signal.lfilter([1.0], p.c, v), basis)


def predict_output(p: Polynomials, y: np.ndarray, u: np.ndarray, horizon: float) -> np.ndarray:
    """Return the ``horizon``-step-ahead prediction of ``y`` (``math.inf``: simulation).

    With ``H = C / (A D (1 - q^-1)^i) = F_k + q^-k (...)`` (``F_k`` the first ``k``
    impulse-response coefficients of H) the k-step predictor is ``y_hat = y - F_k e`` with
    ``e`` the one-step errors of :func:`condition`; ``k = 1`` gives ``F_1 = 1`` and
    ``k = inf`` the simulation ``A y_hat = x`` (``x = B/F u`` with its estimated initial
    state) started from the measured outputs of the first ``p.start`` samples. For
    ``t < p.start`` the prediction is the measured output.

    Examples
    --------
    >>> p = Polynomials(np.array([1.0, -0.5]), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
    ...                 np.ones(1), 1, False)
    >>> predict_output(p, np.array([2.0, 1.0, 0.5]), np.zeros(3), math.inf)
    array([2. , 1. , 0.5])
    """
    k0 = p.start
    seen = condition(p, y, u)
    if math.isinf(horizon):
        w = seen.w.copy()
        w[:k0] = 0.0
        return y - signal.lfilter([1.0], p.a, w)
    impulse = np.zeros(min(int(horizon), y.size + 1))  # longer horizons predict the same
    impulse[0] = 1.0
    f = signal.lfilter(p.c, np.convolve(p.a, p.noise_denominator), impulse)
    return y - signal.lfilter(f, p.c, seen.v)


def gradient_rows(
    y: np.ndarray, u: np.ndarray, e: np.ndarray, c: np.ndarray, orders: tuple[int, int, int, int]
) -> np.ndarray:
    """Return ``Psi^T`` (parameters x samples ``t >= k0``): the gradient of the one-step prediction.

    Rows are, filtered through 1/C from rest at ``t = k0``: ``-y(t-i)`` (i = 1..na),
    ``u(t-nk-j)`` (j = 0..nb-1) and ``e(t-i)`` (i = 1..nc), i.e. ``Psi = -de/dtheta``.

    Examples
    --------
    >>> y = np.array([1.0, 2.0, 3.0, 4.0]); u = np.array([1.0, 0.0, 0.0, 0.0])
    >>> gradient_rows(y, u, np.zeros(4), np.array([1.0]), (1, 1, 0, 1))
    array([[-1., -2., -3.],
           [ 1.,  0.,  0.]])
    """
    na, nb, nc, nk = orders
    n = y.size
    k0 = start_index(na, nb, nk)
    rows = np.empty((na + nb + nc, n - k0))
    for i in range(1, na + 1):
        rows[i - 1] = -y[k0 - i : n - i]
    for j in range(nb):
        rows[na + j] = u[k0 - nk - j : n - nk - j]
    filtered = c.size > 1
    if filtered:
        rows[: na + nb] = signal.lfilter([1.0], c, rows[: na + nb], axis=1)
    if nc:
        # e is zero before k0, so filtering commutes with the shift: one filter for all lags.
        padded = np.concatenate((np.zeros(nc), signal.lfilter([1.0], c, e) if filtered else e))
        for i in range(1, nc + 1):
            rows[na + nb + i - 1] = padded[nc + k0 - i : nc + n - i]
    return rows
