"""Cardan x-y-z angles of the free base: attitude matrix and body angular velocity (vectorised).

The base joints rotate about x, then the new y, then the new z, so the bus attitude relative to
the base reference frame is ``Rx(a) Ry(b) Rz(c)``; it is singular at ``b = +-90 deg``.

Examples
--------
>>> import numpy as np
>>> bool(np.allclose(cardan_matrix(np.array([0.0, 0.0, np.pi / 2])) @ [1, 0, 0], [0, 1, 0]))
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["body_rate", "body_rate_list", "cardan_matrix", "cardan_matrix_of", "rotate",
           "to_body"]


def cardan_matrix(angles: np.ndarray) -> np.ndarray:
    """Return ``Rx(a) Ry(b) Rz(c)`` for angles ``[..., (a, b, c)]`` [rad].

    Parameters
    ----------
    angles : ndarray, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.array_equal(cardan_matrix(np.zeros((4, 3))), np.tile(np.eye(3), (4, 1, 1))))
    True
    """
    angles = np.asarray(angles, dtype=float)
    ca, cb, cc = np.cos(angles[..., 0]), np.cos(angles[..., 1]), np.cos(angles[..., 2])
    sa, sb, sc = np.sin(angles[..., 0]), np.sin(angles[..., 1]), np.sin(angles[..., 2])
    rows = [
        [cb * cc, -cb * sc, sb],
        [ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb],
        [sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def cardan_matrix_of(angles: np.ndarray) -> np.ndarray:
    """:func:`cardan_matrix` of one set of angles in plain floats (a loop's every period).

    Equal to :func:`cardan_matrix` to rounding (libm against numpy's vector sine and cosine),
    at a fraction of the cost of its nine stacked arrays.

    Examples
    --------
    >>> import numpy as np
    >>> angles = np.array([0.3, -0.2, 1.1])
    >>> bool(np.allclose(cardan_matrix_of(angles), cardan_matrix(angles), rtol=0, atol=1e-15))
    True
    """
    a, b, c = angles.tolist()
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    cc, sc = math.cos(c), math.sin(c)
    return np.array([[cb * cc, -cb * sc, sb],
                     [ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb],
                     [sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb]])


def body_rate(angles: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Angular velocity in body axes from Cardan angles and their time derivatives [rad/s].

    Parameters
    ----------
    angles, rates : ndarray, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> body_rate(np.array([0.3, 0.0, np.pi / 2]), np.array([1.0, 0.0, 0.0])).round(12).tolist()
    [0.0, -1.0, 0.0]
    """
    angles = np.asarray(angles, dtype=float)
    rates = np.asarray(rates, dtype=float)
    cb, sb = np.cos(angles[..., 1]), np.sin(angles[..., 1])
    cc, sc = np.cos(angles[..., 2]), np.sin(angles[..., 2])
    da, db, dc = rates[..., 0], rates[..., 1], rates[..., 2]
    return np.stack([cc * cb * da + sc * db, -sc * cb * da + cc * db, sb * da + dc], axis=-1)


def body_rate_list(angles: np.ndarray, rates: np.ndarray) -> list[float]:
    """:func:`body_rate` of one state as three plain floats (a sensor sampling every step).

    Equal to :func:`body_rate` to rounding (libm against numpy's vector sine and cosine).

    Examples
    --------
    >>> import numpy as np
    >>> body_rate_list(np.zeros(3), np.array([0.0, 2.0, 0.0]))
    [0.0, 2.0, 0.0]
    """
    _, b, c = angles.tolist()
    da, db, dc = rates.tolist()
    cb, sb, cc, sc = math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    return [cc * cb * da + sc * db, -sc * cb * da + cc * db, sb * da + dc]


def to_body(angles: Sequence[float], vector: Sequence[float]) -> list[float]:
    """Components in body axes of a vector given in the base frame, ``Rz^T Ry^T Rx^T v``.

    Plain floats (three elementary rotations undone in turn), for per-period use.

    Examples
    --------
    >>> import numpy as np
    >>> angles, v = [0.3, -0.2, 1.1], [0.5, -1.0, 2.0]
    >>> bool(np.allclose(to_body(angles, v), cardan_matrix(np.array(angles)).T @ v))
    True
    """
    a, b, c = angles
    x, y, z = vector
    ca, sa = math.cos(a), math.sin(a)
    y, z = ca * y + sa * z, ca * z - sa * y
    cb, sb = math.cos(b), math.sin(b)
    x, z = cb * x - sb * z, cb * z + sb * x
    cc, sc = math.cos(c), math.sin(c)
    return [cc * x + sc * y, cc * y - sc * x, z]


def rotate(rows: Sequence[Sequence[float]], vector: Sequence[float]) -> list[float]:
    """A 3 x 3 matrix (as rows of plain floats) times a 3-vector, in plain floats.

    Examples
    --------
    >>> rotate([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [1.0, 2.0, 3.0])
    [-2.0, 1.0, 3.0]
    """
    return [row[0] * vector[0] + row[1] * vector[1] + row[2] * vector[2] for row in rows]
