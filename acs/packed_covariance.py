"""The MEKF's 6 x 6 error covariance in plain floats: the filter's per-step algebra.

A closed-loop flight calls the filter once per 50 ms control period between two Exudyn
integrations; there each numpy call on a 6 x 6 array costs 15-30 us (the interpreter's and
numpy's caches are cold after the solver ran), several times what it costs in a tight loop.
So the filter keeps its covariance as 21 floats and does its propagation and fix updates
with the arithmetic written out, using the structure of the problem:

* the covariance is symmetric: only the upper triangle is kept, in three blocks
  ``Paa`` (attitude, 6 floats ``00 01 02 11 12 22``), ``Pab`` (attitude-bias cross,
  9 floats row by row) and ``Pbb`` (bias, 6 floats), 21 in all (:func:`pack`, :func:`unpack`);
* the error transition over a gyro step is ``Phi = [[A, B], [0, I]]`` (:func:`acs.mekf.
  transition_rows` gives ``A`` and ``B``), so ``Phi P Phi^T + Q`` is
  ``Pbb + Qbb``, ``A Pab + B Pbb + Qab`` and ``(A Paa + B Pba) A^T + (A Pab + B Pbb) B^T + Qaa``;
* a star tracker fix observes the attitude (``H = [I 0]``): its cross-covariance with a
  state is a 6 x 3 block ``C`` (rows ``top`` for attitude, ``bottom`` for bias), and the
  Joseph update of that state is ``P - K C^T - C K^T + K S K^T`` with ``K = C S^-1``.

The numpy forms (:func:`acs.mekf.propagate_covariance`, :func:`acs.mekf.joseph_update`) are
the reference these are tested against (equal to rounding, ``tests/test_acs_mekf.py``).

:data:`kernels` is what the filter calls: its per-step functions (:func:`transition_rows`,
:func:`propagate`, :func:`carry_cross`, :func:`joseph`, :func:`symmetric_inverse`, and the
quaternion's step :func:`acs.rotations.turned`) compiled
from ``acs/_packed.c`` where ``pip install`` found a C compiler (five to fifteen times cheaper in a
flight loop), else these Python forms.  The C code does the same operations in the same order
without floating-point contraction, so both give the same bits (tested).

Examples
--------
>>> import numpy as np
>>> P = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]); P[0, 4] = P[4, 0] = 0.5
>>> packed = pack(P)
>>> len(packed), bool(np.array_equal(unpack(packed), P))
(21, True)
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np

from acs.rotations import turned  # the quaternion's step, one of the kernels

__all__ = ["Packed", "attitude_block", "carry_cross", "cross_columns", "joseph", "kernels",
           "pack", "propagate", "symmetric_inverse", "transition_rows", "turned", "unpack"]

Packed = tuple[float, ...]
"""21 floats: ``Paa`` (00 01 02 11 12 22), ``Pab`` (3 x 3 row by row), ``Pbb`` (as ``Paa``)."""

_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2),
          *((i, 3 + j) for i in range(3) for j in range(3)),
          (3, 3), (3, 4), (3, 5), (4, 4), (4, 5), (5, 5))
_FULL = np.zeros((6, 6), dtype=int)
for _index, (_i, _j) in enumerate(_PAIRS):
    _FULL[_i, _j] = _FULL[_j, _i] = _index
_FULL = _FULL.ravel()
_UPPER_I = np.array([i for i, _ in _PAIRS])
_UPPER_J = np.array([j for _, j in _PAIRS])


def pack(P: np.ndarray) -> Packed:
    """The 21 packed floats of a symmetric (6, 6) covariance (its upper triangle).

    Examples
    --------
    >>> pack(np.eye(6))[:6]
    (1.0, 0.0, 0.0, 1.0, 0.0, 1.0)
    """
    return tuple(np.asarray(P, dtype=float)[_UPPER_I, _UPPER_J].tolist())


def unpack(packed: Sequence[float] | np.ndarray) -> np.ndarray:
    """The symmetric (6, 6) matrix of packed floats; a stack (N, 21) gives (N, 6, 6).

    Examples
    --------
    >>> unpack(pack(np.eye(6)) * 1).shape, unpack(np.zeros((4, 21))).shape
    ((6, 6), (4, 6, 6))
    """
    values = np.asarray(packed, dtype=float)
    return values[..., _FULL].reshape(*values.shape[:-1], 6, 6)


def attitude_block(packed: Packed) -> tuple[float, float, float, float, float, float]:
    """``Paa``'s six floats (``00 01 02 11 12 22``).

    Examples
    --------
    >>> attitude_block(pack(np.diag([1.0, 2, 3, 4, 5, 6])))
    (1.0, 0.0, 0.0, 2.0, 0.0, 3.0)
    """
    return packed[0], packed[1], packed[2], packed[3], packed[4], packed[5]


def propagate(packed: Packed, rows: Sequence[float], noise: tuple[float, float, float]
              ) -> Packed:
    """``Phi P Phi^T + Q`` for ``Phi = [[A, B], [0, I]]``.

    Parameters
    ----------
    packed : Packed
        ``P``.
    rows : sequence of 18 floats
        The top three rows of ``Phi``, row by row: ``A[0], B[0], A[1], B[1], A[2], B[2]``
        (:func:`acs.mekf.transition_rows`).
    noise : (float, float, float)
        ``Q``'s diagonal attitude, attitude-bias and bias entries (``Q = [[qa I, qx I],
        [qx I, qb I]]``, :func:`acs.mekf.process_noise`).

    Examples
    --------
    A unit bias error over one second of ``A = I, B = -I``: the attitude error grows by one.

    >>> rows = [1.0, 0, 0, -1.0, 0, 0, 0, 1.0, 0, 0, -1.0, 0, 0, 0, 1.0, 0, 0, -1.0]
    >>> unpack(propagate(pack(np.eye(6)), rows, (0.0, 0.0, 0.0)))[0].tolist()
    [2.0, 0.0, 0.0, -1.0, 0.0, 0.0]
    """
    (a00, a01, a02, a11, a12, a22, x00, x01, x02, x10, x11, x12, x20, x21, x22,
     b00, b01, b02, b11, b12, b22) = packed
    (A00, A01, A02, B00, B01, B02, A10, A11, A12, B10, B11, B12,
     A20, A21, A22, B20, B21, B22) = rows
    qa, qx, qb = noise
    # N = A Pab + B Pbb: the new cross block before its noise
    n00 = A00 * x00 + A01 * x10 + A02 * x20 + B00 * b00 + B01 * b01 + B02 * b02
    n01 = A00 * x01 + A01 * x11 + A02 * x21 + B00 * b01 + B01 * b11 + B02 * b12
    n02 = A00 * x02 + A01 * x12 + A02 * x22 + B00 * b02 + B01 * b12 + B02 * b22
    n10 = A10 * x00 + A11 * x10 + A12 * x20 + B10 * b00 + B11 * b01 + B12 * b02
    n11 = A10 * x01 + A11 * x11 + A12 * x21 + B10 * b01 + B11 * b11 + B12 * b12
    n12 = A10 * x02 + A11 * x12 + A12 * x22 + B10 * b02 + B11 * b12 + B12 * b22
    n20 = A20 * x00 + A21 * x10 + A22 * x20 + B20 * b00 + B21 * b01 + B22 * b02
    n21 = A20 * x01 + A21 * x11 + A22 * x21 + B20 * b01 + B21 * b11 + B22 * b12
    n22 = A20 * x02 + A21 * x12 + A22 * x22 + B20 * b02 + B21 * b12 + B22 * b22
    # M = A Paa + B Pab^T
    m00 = A00 * a00 + A01 * a01 + A02 * a02 + B00 * x00 + B01 * x01 + B02 * x02
    m01 = A00 * a01 + A01 * a11 + A02 * a12 + B00 * x10 + B01 * x11 + B02 * x12
    m02 = A00 * a02 + A01 * a12 + A02 * a22 + B00 * x20 + B01 * x21 + B02 * x22
    m10 = A10 * a00 + A11 * a01 + A12 * a02 + B10 * x00 + B11 * x01 + B12 * x02
    m11 = A10 * a01 + A11 * a11 + A12 * a12 + B10 * x10 + B11 * x11 + B12 * x12
    m12 = A10 * a02 + A11 * a12 + A12 * a22 + B10 * x20 + B11 * x21 + B12 * x22
    m20 = A20 * a00 + A21 * a01 + A22 * a02 + B20 * x00 + B21 * x01 + B22 * x02
    m21 = A20 * a01 + A21 * a11 + A22 * a12 + B20 * x10 + B21 * x11 + B22 * x12
    m22 = A20 * a02 + A21 * a12 + A22 * a22 + B20 * x20 + B21 * x21 + B22 * x22
    # Paa' = M A^T + N B^T + Qaa (upper triangle)
    return (m00 * A00 + m01 * A01 + m02 * A02 + n00 * B00 + n01 * B01 + n02 * B02 + qa,
            m00 * A10 + m01 * A11 + m02 * A12 + n00 * B10 + n01 * B11 + n02 * B12,
            m00 * A20 + m01 * A21 + m02 * A22 + n00 * B20 + n01 * B21 + n02 * B22,
            m10 * A10 + m11 * A11 + m12 * A12 + n10 * B10 + n11 * B11 + n12 * B12 + qa,
            m10 * A20 + m11 * A21 + m12 * A22 + n10 * B20 + n11 * B21 + n12 * B22,
            m20 * A20 + m21 * A21 + m22 * A22 + n20 * B20 + n21 * B21 + n22 * B22 + qa,
            n00 + qx, n01, n02, n10, n11 + qx, n12, n20, n21, n22 + qx,
            b00 + qb, b01, b02, b11 + qb, b12, b22 + qb)


def cross_columns(packed: Packed) -> tuple[Packed, Packed]:
    """``P H^T = P[:, :3]`` as its attitude rows (``Paa``) and bias rows (``Pab^T``), each
    3 x 3 row by row: the cross-covariance of a state with its own attitude error.

    Examples
    --------
    >>> P = np.arange(36.0).reshape(6, 6); P = P + P.T
    >>> top, bottom = cross_columns(pack(P))
    >>> bool(np.array_equal(np.reshape(top + bottom, (6, 3)), P[:, :3]))
    True
    """
    a00, a01, a02, a11, a12, a22, x00, x01, x02, x10, x11, x12, x20, x21, x22 = packed[:15]
    return ((a00, a01, a02, a01, a11, a12, a02, a12, a22),
            (x00, x10, x20, x01, x11, x21, x02, x12, x22))


def carry_cross(top: Packed, bottom: Packed, rows: Sequence[float]) -> Packed:
    """The attitude rows of ``Phi C`` (the bias rows of ``C`` are unchanged by ``[0 I]``):
    a cross-covariance carried one gyro step on.

    Examples
    --------
    >>> rows = [1.0, 0, 0, -2.0, 0, 0, 0, 1.0, 0, 0, -2.0, 0, 0, 0, 1.0, 0, 0, -2.0]
    >>> carry_cross((1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0), (0.5,) * 9, rows)[:3]
    (0.0, -1.0, -1.0)
    """
    (A00, A01, A02, B00, B01, B02, A10, A11, A12, B10, B11, B12,
     A20, A21, A22, B20, B21, B22) = rows
    t00, t01, t02, t10, t11, t12, t20, t21, t22 = top
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = bottom
    return (A00 * t00 + A01 * t10 + A02 * t20 + B00 * c00 + B01 * c10 + B02 * c20,
            A00 * t01 + A01 * t11 + A02 * t21 + B00 * c01 + B01 * c11 + B02 * c21,
            A00 * t02 + A01 * t12 + A02 * t22 + B00 * c02 + B01 * c12 + B02 * c22,
            A10 * t00 + A11 * t10 + A12 * t20 + B10 * c00 + B11 * c10 + B12 * c20,
            A10 * t01 + A11 * t11 + A12 * t21 + B10 * c01 + B11 * c11 + B12 * c21,
            A10 * t02 + A11 * t12 + A12 * t22 + B10 * c02 + B11 * c12 + B12 * c22,
            A20 * t00 + A21 * t10 + A22 * t20 + B20 * c00 + B21 * c10 + B22 * c20,
            A20 * t01 + A21 * t11 + A22 * t21 + B20 * c01 + B21 * c11 + B22 * c21,
            A20 * t02 + A21 * t12 + A22 * t22 + B20 * c02 + B21 * c12 + B22 * c22)


def joseph(packed: Packed, top: Packed, bottom: Packed, S: Sequence[float],
           S_inverse: Sequence[float], residual: Sequence[float]
           ) -> tuple[Packed, tuple[float, ...]]:
    """Joseph-form update of a state by an attitude fix, and the state's correction.

    Parameters
    ----------
    packed : Packed
        The state's prior covariance.
    top, bottom : Packed
        Its cross-covariance ``C`` with the attitude error at the fix's tag, attitude and
        bias rows, 3 x 3 each row by row (:func:`cross_columns` for a fix at the state's own
        time, carried on by :func:`carry_cross`).
    S, S_inverse : sequence of 6 floats
        The innovation covariance and its inverse, upper triangles (``00 01 02 11 12 22``).
    residual : sequence of 3 floats
        The fix's residual ``z`` [rad].

    Returns
    -------
    posterior : Packed
        ``P - K C^T - C K^T + K S K^T``, ``K = C S^-1`` (positive semidefinite for any gain).
    correction : tuple of 6 floats
        ``K z``: attitude error [rad], then bias error [rad/s].

    Examples
    --------
    Unit prior, unit fix noise: half the residual is taken, half the variance remains.

    >>> top, bottom = cross_columns(pack(np.eye(6)))
    >>> S, Si = (2.0, 0.0, 0.0, 2.0, 0.0, 2.0), (0.5, 0.0, 0.0, 0.5, 0.0, 0.5)
    >>> posterior, correction = joseph(pack(np.eye(6)), top, bottom, S, Si, (1.0, 0.0, 0.0))
    >>> posterior[0], posterior[15], correction
    (0.5, 1.0, (0.5, 0.0, 0.0, 0.0, 0.0, 0.0))
    """
    i00, i01, i02, i11, i12, i22 = S_inverse
    s00, s01, s02, s11, s12, s22 = S
    c = (top[0:3], top[3:6], top[6:9], bottom[0:3], bottom[3:6], bottom[6:9])
    k = [(r0 * i00 + r1 * i01 + r2 * i02, r0 * i01 + r1 * i11 + r2 * i12,
          r0 * i02 + r1 * i12 + r2 * i22) for r0, r1, r2 in c]
    # E = K S / 2 - C, so that P + E K^T + K E^T = P - K C^T - C K^T + K S K^T
    e = [(0.5 * (g0 * s00 + g1 * s01 + g2 * s02) - r0,
          0.5 * (g0 * s01 + g1 * s11 + g2 * s12) - r1,
          0.5 * (g0 * s02 + g1 * s12 + g2 * s22) - r2)
         for (g0, g1, g2), (r0, r1, r2) in zip(k, c, strict=True)]
    (k00, k01, k02), (k10, k11, k12), (k20, k21, k22), \
        (k30, k31, k32), (k40, k41, k42), (k50, k51, k52) = k
    (e00, e01, e02), (e10, e11, e12), (e20, e21, e22), \
        (e30, e31, e32), (e40, e41, e42), (e50, e51, e52) = e
    p = packed
    posterior = (
        p[0] + e00 * k00 + e01 * k01 + e02 * k02
        + k00 * e00 + k01 * e01 + k02 * e02,
        p[1] + e00 * k10 + e01 * k11 + e02 * k12
        + k00 * e10 + k01 * e11 + k02 * e12,
        p[2] + e00 * k20 + e01 * k21 + e02 * k22
        + k00 * e20 + k01 * e21 + k02 * e22,
        p[3] + e10 * k10 + e11 * k11 + e12 * k12
        + k10 * e10 + k11 * e11 + k12 * e12,
        p[4] + e10 * k20 + e11 * k21 + e12 * k22
        + k10 * e20 + k11 * e21 + k12 * e22,
        p[5] + e20 * k20 + e21 * k21 + e22 * k22
        + k20 * e20 + k21 * e21 + k22 * e22,
        p[6] + e00 * k30 + e01 * k31 + e02 * k32
        + k00 * e30 + k01 * e31 + k02 * e32,
        p[7] + e00 * k40 + e01 * k41 + e02 * k42
        + k00 * e40 + k01 * e41 + k02 * e42,
        p[8] + e00 * k50 + e01 * k51 + e02 * k52
        + k00 * e50 + k01 * e51 + k02 * e52,
        p[9] + e10 * k30 + e11 * k31 + e12 * k32
        + k10 * e30 + k11 * e31 + k12 * e32,
        p[10] + e10 * k40 + e11 * k41 + e12 * k42
        + k10 * e40 + k11 * e41 + k12 * e42,
        p[11] + e10 * k50 + e11 * k51 + e12 * k52
        + k10 * e50 + k11 * e51 + k12 * e52,
        p[12] + e20 * k30 + e21 * k31 + e22 * k32
        + k20 * e30 + k21 * e31 + k22 * e32,
        p[13] + e20 * k40 + e21 * k41 + e22 * k42
        + k20 * e40 + k21 * e41 + k22 * e42,
        p[14] + e20 * k50 + e21 * k51 + e22 * k52
        + k20 * e50 + k21 * e51 + k22 * e52,
        p[15] + e30 * k30 + e31 * k31 + e32 * k32
        + k30 * e30 + k31 * e31 + k32 * e32,
        p[16] + e30 * k40 + e31 * k41 + e32 * k42
        + k30 * e40 + k31 * e41 + k32 * e42,
        p[17] + e30 * k50 + e31 * k51 + e32 * k52
        + k30 * e50 + k31 * e51 + k32 * e52,
        p[18] + e40 * k40 + e41 * k41 + e42 * k42
        + k40 * e40 + k41 * e41 + k42 * e42,
        p[19] + e40 * k50 + e41 * k51 + e42 * k52
        + k40 * e50 + k41 * e51 + k42 * e52,
        p[20] + e50 * k50 + e51 * k51 + e52 * k52
        + k50 * e50 + k51 * e51 + k52 * e52,
    )
    z0, z1, z2 = residual
    return posterior, tuple(g0 * z0 + g1 * z1 + g2 * z2 for g0, g1, g2 in k)


def symmetric_inverse(S: Sequence[float]) -> tuple[float, float, float, float, float, float]:
    """Inverse of a symmetric positive definite 3 x 3 by its cofactors, upper triangles
    (``00 01 02 11 12 22``) in and out.

    Examples
    --------
    >>> symmetric_inverse((2.0, 0.0, 0.0, 4.0, 0.0, 0.5))
    (0.5, 0.0, 0.0, 0.25, 0.0, 2.0)
    """
    a, b, c, e, f, i = S
    m00, m01, m02 = e * i - f * f, c * f - b * i, b * f - c * e
    m11, m12, m22 = a * i - c * c, b * c - a * f, a * e - b * b
    det = a * m00 + b * m01 + c * m02
    return m00 / det, m01 / det, m02 / det, m11 / det, m12 / det, m22 / det


def transition_rows(phi: Sequence[float], dt: float) -> tuple[float, ...]:
    """The top three rows of the exact error transition over ``dt`` for the turn ``phi``
    (:func:`acs.mekf.transition`: ``Phi11``, ``Phi12`` side by side), 18 floats row by row;
    the bottom three rows are ``[0 I]``.

    Examples
    --------
    >>> transition_rows((0.0, 0.0, 0.0), 0.1)[:6]
    (1.0, 0.0, 0.0, -0.1, -0.0, -0.0)
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    a2 = x * x + y * y + z * z
    if a2 < 1e-10:  # series of sin(a)/a, (1 - cos a)/a^2, (a - sin a)/a^3 to a^4
        s1 = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0)
        c2 = 0.5 - a2 / 24.0 * (1.0 - a2 / 30.0)
        s3 = 1.0 / 6.0 - a2 / 120.0 * (1.0 - a2 / 42.0)
    else:
        a = math.sqrt(a2)
        s1 = math.sin(a) / a
        c2 = (1.0 - math.cos(a)) / a2
        s3 = (a - math.sin(a)) / (a2 * a)
    # K = [phi x], K^2 = phi phi^T - a2 I
    xx, yy, zz, xy, xz, yz = x * x - a2, y * y - a2, z * z - a2, x * y, x * z, y * z
    # Phi11 = expm(-K) = I - s1 K + c2 K^2;  Phi12 = -dt (I - c2 K + s3 K^2)
    d = -dt
    return (
        1.0 + c2 * xx, s1 * z + c2 * xy, -s1 * y + c2 * xz,
        d * (1.0 + s3 * xx), d * (c2 * z + s3 * xy), d * (-c2 * y + s3 * xz),
        -s1 * z + c2 * xy, 1.0 + c2 * yy, s1 * x + c2 * yz,
        d * (-c2 * z + s3 * xy), d * (1.0 + s3 * yy), d * (c2 * x + s3 * yz),
        s1 * y + c2 * xz, -s1 * x + c2 * yz, 1.0 + c2 * zz,
        d * (c2 * y + s3 * xz), d * (-c2 * x + s3 * yz), d * (1.0 + s3 * zz))


try:  # the same functions compiled (acs/_packed.c), built by pip where there is a C compiler
    from acs import _packed as kernels
except ImportError:
    kernels = sys.modules[__name__]
"""What the filter calls: :mod:`acs._packed` if it was built, else this module (same bits)."""
