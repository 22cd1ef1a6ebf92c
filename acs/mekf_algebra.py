"""The MEKF's error-state algebra on numpy arrays: transition, process noise, propagation, update.

Written for reading: full 6 x 6 arrays, one line per equation (Markley & Crassidis,
*Fundamentals of Spacecraft Attitude Determination and Control*, ch. 6; the states are the
body-axis attitude error ``dtheta`` and the bias error ``db``):

* transition over ``dt`` at the constant rate ``phi / dt``: ``Phi = [[Phi11, Phi12], [0, I]]``
  with ``Phi11 = expm(-[phi x])`` and ``Phi12 = -int_0^dt expm(-[phi x] s / dt) ds``, in closed
  form by Rodrigues' formula (:func:`transition`);
* process noise of angle and rate random walk (Farrenkopf, :func:`process_noise`);
* ``Phi P Phi^T + Q`` (:func:`propagate_covariance`) and the Joseph-form update by an attitude
  fix (:func:`joseph_update`).

Every function takes one matrix or a stack.  This is the readable form of the filter
(:mod:`acs.filter_core` runs on it); the compiled filter (``acs/_mekf.c``) does the same algebra
on plain doubles and is tested against it within stated tolerances (``tests/test_acs_mekf.py``).
:func:`pack` and :func:`unpack` convert a covariance to and from the compiled filter's layout
(its 21 distinct entries).

Examples
--------
>>> Phi = transition((0.0, 0.0, 0.0), 1.0)
>>> float(propagate_covariance(np.eye(6), Phi, process_noise(0.0, 0.0, 1.0))[0, 0])
2.0
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

__all__ = ["SERIES_BELOW", "joseph_update", "noise_terms", "pack", "process_noise",
           "propagate_covariance", "skew", "transition", "transitions", "turn_coefficients",
           "unpack"]

SERIES_BELOW = 1e-10
"""rad^2: below this squared turn the transition's coefficients are their Taylor series."""

_EYE3 = np.eye(3)
_EYE3.flags.writeable = False
_UPPER = ([0, 0, 0, 1, 1, 2, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 5],
          [0, 1, 2, 1, 2, 2, 3, 4, 5, 3, 4, 5, 3, 4, 5, 3, 4, 5, 4, 5, 5])
"""(rows, columns) of the 21 packed entries: ``Paa``'s upper triangle, ``Pab`` row by row,
``Pbb``'s upper triangle."""


def skew(v: Sequence[float] | np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[v x]`` (3, 3) of a vector, or a stack (..., 3, 3).

    Examples
    --------
    >>> skew((1.0, 2.0, 3.0)) @ np.array([0.0, 0.0, 1.0])
    array([ 2., -1.,  0.])
    """
    v = np.asarray(v, dtype=float)
    if v.ndim == 1:
        x, y, z = v.tolist()
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    x, y, z = np.moveaxis(v, -1, 0)
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)


def turn_coefficients(a2: float) -> tuple[float, float, float]:
    """``sin(a) / a``, ``(1 - cos a) / a^2`` and ``(a - sin a) / a^3`` of the squared turn
    ``a2 = a^2`` [rad^2]; their Taylor series to ``a^4`` below :data:`SERIES_BELOW`.

    Examples
    --------
    >>> [round(c, 12) for c in turn_coefficients(0.0)]
    [1.0, 0.5, 0.166666666667]
    """
    if a2 < SERIES_BELOW:
        return (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0), 0.5 - a2 / 24.0 * (1.0 - a2 / 30.0),
                1.0 / 6.0 - a2 / 120.0 * (1.0 - a2 / 42.0))
    a = math.sqrt(a2)
    return math.sin(a) / a, (1.0 - math.cos(a)) / a2, (a - math.sin(a)) / (a2 * a)


_stacked_coefficients = np.vectorize(turn_coefficients, otypes=[float, float, float])


def transition(phi: Sequence[float] | np.ndarray, dt: float) -> np.ndarray:
    """Exact error-state transition (6, 6) over ``dt`` for the constant rate ``phi / dt``.

    With ``K = [phi x]`` and ``a = |phi|``: ``Phi11 = I - s1 K + c2 K^2`` and
    ``Phi12 = -dt (I - c2 K + s3 K^2)`` (:func:`turn_coefficients`).  A stack of turns (N, 3)
    gives (N, 6, 6).

    Examples
    --------
    >>> transition((0.0, 0.0, 0.0), 0.1)[0].round(12).tolist()
    [1.0, 0.0, 0.0, -0.1, -0.0, -0.0]
    >>> transition([[0.0, 0.0, 0.1], [0.2, 0.0, 0.0]], 0.5).shape
    (2, 6, 6)
    """
    phi = np.asarray(phi, dtype=float)
    a2 = np.sum(phi * phi, axis=-1)
    if phi.ndim == 1:
        s1, c2, s3 = turn_coefficients(float(a2))
    else:
        s1, c2, s3 = (c[..., None, None] for c in _stacked_coefficients(a2))
    K = skew(phi)
    K2 = K @ K
    Phi = np.zeros((*phi.shape[:-1], 6, 6))
    Phi[..., :3, :3] = _EYE3 - s1 * K + c2 * K2
    Phi[..., :3, 3:] = -dt * (_EYE3 - c2 * K + s3 * K2)
    Phi[..., 3:, 3:] = _EYE3
    return Phi


def transitions(phis: np.ndarray, dt: float) -> np.ndarray:
    """:func:`transition` for each of the turns ``phis`` (N, 3) over ``dt``: (N, 6, 6).

    Examples
    --------
    >>> many = transitions(np.array([[0.0, 0.0, 0.1], [0.2, 0.0, 0.0]]), 0.5)
    >>> bool(np.allclose(many[1], transition((0.2, 0.0, 0.0), 0.5))), many.shape
    (True, (2, 6, 6))
    """
    return transition(np.asarray(phis, dtype=float).reshape(-1, 3), dt)


def noise_terms(arw: float, rrw: float, dt: float) -> tuple[float, float, float]:
    """``Q``'s attitude, attitude-bias and bias diagonal entries over ``dt`` (Farrenkopf; each
    block of ``Q`` is that times I).

    Examples
    --------
    >>> noise_terms(1.0, 0.0, 0.5)
    (0.5, -0.0, 0.0)
    """
    v2, u2 = arw * arw, rrw * rrw
    return v2 * dt + u2 * dt**3 / 3.0, -u2 * dt**2 / 2.0, u2 * dt


@functools.lru_cache(maxsize=8)  # a filter asks for the same few periods again and again
def process_noise(arw: float, rrw: float, dt: float) -> np.ndarray:
    """Discrete process noise (6, 6) of angle and rate random walk over ``dt`` (Farrenkopf),
    read-only.

    Examples
    --------
    >>> float(process_noise(1.0, 0.0, 0.5)[0, 0]), float(process_noise(0.0, 1.0, 2.0)[0, 3])
    (0.5, -2.0)
    """
    attitude, cross, bias = noise_terms(arw, rrw, dt)
    Q = np.kron([[attitude, cross], [cross, bias]], _EYE3)
    Q.flags.writeable = False
    return Q


def propagate_covariance(P: np.ndarray, Phi: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``Phi P Phi^T + Q``, symmetrized; works on one (6, 6) matrix or a stack (..., 6, 6).

    Examples
    --------
    >>> Phi = transition((0.0, 0.0, 0.0), 1.0)
    >>> float(propagate_covariance(np.eye(6), Phi, np.zeros((6, 6)))[0, 0])
    2.0
    """
    P = Phi @ P @ Phi.swapaxes(-1, -2) + Q
    return (P + P.swapaxes(-1, -2)) * 0.5


def joseph_update(P: np.ndarray, S: np.ndarray, cross: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Kalman gain and Joseph-form posterior of a state for an attitude fix (``H = [I 0]``).

    Parameters
    ----------
    P : ndarray, shape (..., 6, 6)
        Prior covariance of the state corrected (one or a stack).
    S : ndarray, shape (..., 3, 3)
        Innovation covariance ``H P_s H^T + Rm`` (``P_s`` the covariance at the fix's time
        tag, ``Rm`` the fix's) [rad^2].
    cross : ndarray, shape (..., 6, 3)
        ``A = cov(e, e_s) H^T``, the cross-covariance of this state's error with the attitude
        error at the tag: ``P[..., :, :3]`` for a fix at the state's own time.

    Returns
    -------
    gain : ndarray, shape (..., 6, 3)
        ``K = A S^-1``.
    posterior : ndarray, shape (..., 6, 6)
        ``P - K A^T - A K^T + K S K^T``, symmetrized: the Joseph form ``(I - K H) P (I - K H)^T
        + K Rm K^T`` (for a delayed fix, of the state augmented by a clone of the state at the
        tag, restricted to this state), positive semidefinite for any gain.

    Examples
    --------
    >>> P = np.eye(6)
    >>> gain, posterior = joseph_update(P, P[:3, :3] + np.eye(3), P[:, :3])
    >>> float(gain[0, 0]), float(posterior[0, 0]), float(posterior[3, 3])
    (0.5, 0.5, 1.0)
    """
    gain = cross @ np.linalg.inv(S)
    shared = gain @ cross.swapaxes(-1, -2)
    P = P - shared - shared.swapaxes(-1, -2) + gain @ S @ gain.swapaxes(-1, -2)
    return gain, 0.5 * (P + P.swapaxes(-1, -2))


def pack(P: np.ndarray) -> tuple[float, ...]:
    """The 21 distinct entries of a symmetric (6, 6) covariance, in the compiled filter's
    layout: ``Paa``'s upper triangle (00 01 02 11 12 22), ``Pab`` row by row, ``Pbb``'s upper
    triangle.

    Examples
    --------
    >>> pack(np.eye(6))[:6]
    (1.0, 0.0, 0.0, 1.0, 0.0, 1.0)
    """
    return tuple(np.asarray(P, dtype=float)[_UPPER].tolist())


def unpack(packed: Sequence[float] | np.ndarray) -> np.ndarray:
    """The symmetric (6, 6) matrix of :func:`pack`'s 21 floats; a stack (N, 21) gives (N, 6, 6).

    Examples
    --------
    >>> P = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]); P[0, 4] = P[4, 0] = 0.5
    >>> bool(np.array_equal(unpack(pack(P)), P)), unpack(np.zeros((4, 21))).shape
    (True, (4, 6, 6))
    """
    values = np.asarray(packed, dtype=float)
    P = np.zeros((*values.shape[:-1], 6, 6))
    rows, columns = _UPPER
    P[..., rows, columns] = values
    P[..., columns, rows] = values
    return P
