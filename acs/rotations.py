"""Rotations for the flight software: unit quaternions (scalar last), matrices, rotation vectors.

Convention (docs/conventions.md#attitude): an attitude is the body-to-inertial rotation ``R``
(``v_inertial = R v_body``); its quaternion ``q = (x, y, z, w)`` is Hamilton's, so ``R(p * q) =
R(p) R(q)`` and a body-axis rotation increment ``phi`` moves ``q`` to ``q * exp(phi)``.  Scalar
functions work on plain floats (the filter's hot path); the ``*_vectors`` ones on stacks of
arrays.

Examples
--------
>>> q = quaternion_from_vector((0.0, 0.0, math.pi / 2))
>>> matrix_from_quaternion(q).round(12).tolist()[0]
[0.0, -1.0, 0.0]
>>> [round(v, 12) for v in rotation_vector(quaternion_from_matrix(matrix_from_quaternion(q)))]
[0.0, 0.0, 1.570796326795]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["SMALL_ANGLE", "Quaternion", "check_rotation", "matrices_from_quaternions",
           "matrix_from_quaternion", "multiply", "quaternion_from_matrix", "quaternion_from_rows",
           "quaternion_from_vector", "quaternions_from_matrices", "rotated_by", "rotation_rows",
           "rotation_vector", "rotation_vectors"]

Quaternion = tuple[float, float, float, float]
"""A unit quaternion ``(x, y, z, w)``, scalar last."""

SMALL_ANGLE = 1e-8
"""rad: below this angle (or the sine of half of it) the quaternion and rotation-vector
conversions use their series."""


def multiply(p: Quaternion, q: Quaternion) -> Quaternion:
    """Hamilton product ``p * q`` (first ``p``, then ``q`` in body axes).

    Examples
    --------
    >>> multiply((0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))
    (1.0, 0.0, 0.0, 0.0)
    """
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (pw * qx + qw * px + py * qz - pz * qy,
            pw * qy + qw * py + pz * qx - px * qz,
            pw * qz + qw * pz + px * qy - py * qx,
            pw * qw - px * qx - py * qy - pz * qz)


def quaternion_from_vector(phi: Sequence[float]) -> Quaternion:
    """Quaternion of the rotation by the rotation vector ``phi`` [rad].

    Examples
    --------
    >>> [round(v, 12) for v in quaternion_from_vector((math.pi, 0.0, 0.0))]
    [1.0, 0.0, 0.0, 0.0]
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < SMALL_ANGLE:  # sin(a/2)/a to second order
        half = 0.5 - angle * angle / 48.0
        return (half * x, half * y, half * z, 1.0 - angle * angle / 8.0)
    half = math.sin(0.5 * angle) / angle
    return (half * x, half * y, half * z, math.cos(0.5 * angle))


def rotated_by(q: Quaternion, phi: Sequence[float]) -> Quaternion:
    """``q * exp(phi)``, renormalized: ``q`` rotated by the body-axis rotation vector ``phi``.

    (:func:`acs.kernels.rotated_by` is this, compiled where it was built.)

    Examples
    --------
    >>> [round(v, 12) for v in rotated_by((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, math.pi))]
    [0.0, 0.0, 1.0, 0.0]
    """
    x, y, z, w = multiply(q, quaternion_from_vector(phi))
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    return (x / norm, y / norm, z / norm, w / norm)


def rotation_vector(q: Quaternion) -> tuple[float, float, float]:
    """Rotation vector [rad] of a unit quaternion, angle in [0, pi].

    Examples
    --------
    >>> [round(v, 9) + 0.0 for v in rotation_vector((0.0, 0.0, 0.6, -0.8))]  # = (0, 0, -0.6, 0.8)
    [0.0, 0.0, -1.287002218]
    """
    x, y, z, w = q
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    sine = math.sqrt(x * x + y * y + z * z)
    if sine < SMALL_ANGLE:
        scale = 2.0 / w * (1.0 + sine * sine / (3.0 * w * w))
    else:
        scale = 2.0 * math.atan2(sine, w) / sine
    return (scale * x, scale * y, scale * z)


def matrix_from_quaternion(q: Quaternion) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion.

    Examples
    --------
    >>> matrix_from_quaternion((0.0, 0.0, 0.0, 1.0)).tolist()[1]
    [0.0, 1.0, 0.0]
    """
    x, y, z, w = q
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]])


def matrices_from_quaternions(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4): :func:`matrix_from_quaternion`
    of each, as arrays (the same operations, so the same numbers).

    Examples
    --------
    >>> q = quaternion_from_vector((0.1, -0.2, 0.3))
    >>> bool(np.array_equal(matrices_from_quaternions(np.array([q]))[0],
    ...                     matrix_from_quaternion(q)))
    True
    """
    x, y, z, w = np.asarray(quaternions, dtype=float).reshape(-1, 4).T
    return np.stack([
        1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w),
        2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w),
        2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
        axis=-1).reshape(-1, 3, 3)


def quaternion_from_matrix(matrix: np.ndarray) -> Quaternion:
    """Unit quaternion (w >= 0) of a rotation matrix, by Shepperd's method.

    Examples
    --------
    >>> quaternion_from_matrix(np.eye(3))
    (0.0, 0.0, 0.0, 1.0)
    """
    return quaternion_from_rows(np.asarray(matrix, float).tolist())


def quaternion_from_rows(rows: Sequence[Sequence[float]]) -> Quaternion:
    """:func:`quaternion_from_matrix` of a matrix given as three rows of plain floats.

    Examples
    --------
    >>> quaternion_from_rows([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    (0.0, 0.0, 0.0, 1.0)
    """
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rows
    trace = m00 + m11 + m22
    if trace >= max(m00, m11, m22):
        w = 0.5 * math.sqrt(1.0 + trace)
        f = 0.25 / w
        q = ((m21 - m12) * f, (m02 - m20) * f, (m10 - m01) * f, w)
    elif m00 >= m11 and m00 >= m22:
        x = 0.5 * math.sqrt(1.0 + m00 - m11 - m22)
        f = 0.25 / x
        q = (x, (m01 + m10) * f, (m02 + m20) * f, (m21 - m12) * f)
    elif m11 >= m22:
        y = 0.5 * math.sqrt(1.0 - m00 + m11 - m22)
        f = 0.25 / y
        q = ((m01 + m10) * f, y, (m12 + m21) * f, (m02 - m20) * f)
    else:
        z = 0.5 * math.sqrt(1.0 - m00 - m11 + m22)
        f = 0.25 / z
        q = ((m02 + m20) * f, (m12 + m21) * f, z, (m10 - m01) * f)
    if q[3] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    norm = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)


def quaternions_from_matrices(rotations: np.ndarray) -> np.ndarray:
    """:func:`quaternion_from_matrix` of each of a stack of rotation matrices (N, 3, 3), as
    arrays (N, 4): the same branches and operations, equal to rounding (the norm's squares are
    products here, libm's ``pow`` there: rarely one unit in the last place apart).

    Examples
    --------
    >>> R = np.array([np.eye(3), np.diag([1.0, -1.0, -1.0])])
    >>> quaternions_from_matrices(R).tolist()
    [[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0]]
    """
    m = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    trace = m00 + m11 + m22
    by_trace = trace >= np.maximum(np.maximum(m00, m11), m22)
    by_x = ~by_trace & (m00 >= m11) & (m00 >= m22)
    by_y = ~by_trace & ~by_x & (m11 >= m22)
    q = np.empty((len(m), 4))
    with np.errstate(invalid="ignore", divide="ignore"):  # each row keeps its own branch
        branches = []
        w = 0.5 * np.sqrt(1.0 + trace)
        f = 0.25 / w
        branches.append((by_trace, ((m21 - m12) * f, (m02 - m20) * f, (m10 - m01) * f, w)))
        x = 0.5 * np.sqrt(1.0 + m00 - m11 - m22)
        f = 0.25 / x
        branches.append((by_x, (x, (m01 + m10) * f, (m02 + m20) * f, (m21 - m12) * f)))
        y = 0.5 * np.sqrt(1.0 - m00 + m11 - m22)
        f = 0.25 / y
        branches.append((by_y, ((m01 + m10) * f, y, (m12 + m21) * f, (m02 - m20) * f)))
        z = 0.5 * np.sqrt(1.0 - m00 - m11 + m22)
        f = 0.25 / z
        branches.append((~by_trace & ~by_x & ~by_y,
                         ((m02 + m20) * f, (m12 + m21) * f, z, (m10 - m01) * f)))
        for rows, values in branches:
            for i, value in enumerate(values):
                q[rows, i] = value[rows]
    q[q[:, 3] < 0.0] *= -1.0
    norm = np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2 + q[:, 2] ** 2 + q[:, 3] ** 2)
    return q / norm[:, None]


def check_rotation(matrix: np.ndarray, name: str, tolerance: float = 1e-6) -> np.ndarray:
    """Return ``matrix`` as a float (3, 3) array, or raise ValueError naming it.

    Raises
    ------
    ValueError
        If it is not finite, not 3 x 3, or not orthonormal with determinant +1 (within
        ``tolerance``).

    Examples
    --------
    >>> check_rotation(2 * np.eye(3), "attitude")
    Traceback (most recent call last):
    ...
    ValueError: attitude must be a rotation matrix (orthonormal, det +1)
    """
    array = np.asarray(matrix, dtype=float)
    _checked_rows(array, name, tolerance)
    return array


def rotation_rows(matrix: np.ndarray, name: str, tolerance: float = 1e-6
                  ) -> list[list[float]]:
    """:func:`check_rotation`, returning the matrix as three rows of plain floats.

    Examples
    --------
    >>> rotation_rows(np.eye(3), "fix")[2]
    [0.0, 0.0, 1.0]
    """
    return _checked_rows(np.asarray(matrix, dtype=float), name, tolerance)


def _checked_rows(array: np.ndarray, name: str, tolerance: float) -> list[list[float]]:
    if array.shape != (3, 3):
        raise ValueError(f"{name} must be a finite 3 x 3 rotation matrix, got shape "
                         f"{array.shape}")
    rows = array.tolist()
    a, b, c = rows
    if not math.isfinite(sum(a) + sum(b) + sum(c)):
        raise ValueError(f"{name} must be a finite 3 x 3 rotation matrix, got non-finite "
                         "entries")
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = a, b, c
    gram = max(abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0), abs(b0 * b0 + b1 * b1 + b2 * b2 - 1.0),
               abs(c0 * c0 + c1 * c1 + c2 * c2 - 1.0), abs(a0 * b0 + a1 * b1 + a2 * b2),
               abs(a0 * c0 + a1 * c1 + a2 * c2), abs(b0 * c0 + b1 * c1 + b2 * c2))
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    if gram > tolerance or det < 0:
        raise ValueError(f"{name} must be a rotation matrix (orthonormal, det +1)")
    return rows


def rotation_vectors(rotations: np.ndarray) -> np.ndarray:
    """Rotation vectors [rad] of a stack of rotation matrices (N, 3, 3), angles up to pi.

    Examples
    --------
    >>> c, s = math.cos(0.3), math.sin(0.3)
    >>> rotation_vectors(np.array([[[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]])).round(12)
    array([[0. , 0. , 0.3]])
    """
    quaternions = quaternions_from_matrices(rotations)
    if len(quaternions) == 0:
        return np.zeros((0, 3))
    sine = np.linalg.norm(quaternions[:, :3], axis=1)
    w = quaternions[:, 3]
    safe = np.where(sine > SMALL_ANGLE, sine, 1.0)
    scale = np.where(sine > SMALL_ANGLE, 2.0 * np.arctan2(sine, w) / safe,
                     2.0 / w * (1.0 + sine**2 / (3.0 * w**2)))
    return quaternions[:, :3] * scale[:, None]
