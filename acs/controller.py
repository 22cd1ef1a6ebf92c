"""The synthesised controller in the loop: a discrete SISO ``C(z)`` on the x-axis attitude error.

It is a controller of the flight loop (``controller(period, attitude, rate) -> 3 torques``, the
signature of :class:`acs.AttitudeHold`): ``attitude`` is the body-to-target rotation ``R_ref^T
R`` the loop hands over, whose inverse's rotation vector is the error ``dtheta`` (``R_target = R
expm([dtheta x])``, docs/conventions.md#attitude).  The x component of ``dtheta`` goes through
``C(z)`` (direct form II transposed, state kept between calls); the result is the x-wheel torque
command, which the loop holds over the next period.  Period 0 starts from rest (the state is
cleared), so one controller can fly several runs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from acs.rotations import rotation_vectors

__all__ = ["DiscreteController", "attitude_error"]


def attitude_error(attitude: np.ndarray) -> np.ndarray:
    """``dtheta`` [rad]: the rotation vector of ``attitude^T`` for a body-to-target ``attitude``.

    Examples
    --------
    A body rolled by +0.1 rad from its target must roll back by 0.1 rad:

    >>> c, s = np.cos(0.1), np.sin(0.1)
    >>> body_to_target = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    >>> attitude_error(body_to_target).round(12).tolist()
    [-0.1, 0.0, 0.0]
    """
    return rotation_vectors(np.asarray(attitude, dtype=float).T[None])[0]


class DiscreteController:
    """``C(z) = num(z^-1) / den(z^-1)`` from the x-axis attitude error to the x-wheel torque.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in powers of ``z^-1``; ``den[0]`` != 0.
    dt : float
        Control period [s] (the rate the loop calls the controller at).
    axis : int
        Body axis and wheel it acts on (0 = x).

    Examples
    --------
    A proportional-derivative law ``C = -2 + 1.5 z^-1`` on a constant 0.01 rad error:

    >>> controller = DiscreteController([-2.0, 1.5], [1.0], 0.05)
    >>> c, s = np.cos(0.01), np.sin(0.01)
    >>> behind = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])  # rolled -0.01 rad
    >>> [round(controller(k, behind, np.zeros(3))[0], 9) for k in range(3)]
    [-0.02, -0.005, -0.005]
    """

    def __init__(self, num: Sequence[float], den: Sequence[float], dt: float, axis: int = 0):
        self.num = np.asarray(num, dtype=float)
        self.den = np.asarray(den, dtype=float)
        if self.num.ndim != 1 or self.den.ndim != 1 or self.den.size == 0 or self.den[0] == 0:
            raise ValueError("num and den must be 1-D coefficient arrays with den[0] != 0")
        if not (np.all(np.isfinite(self.num)) and np.all(np.isfinite(self.den))):
            raise ValueError("num and den must be finite")
        if axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
        self.num, self.den = self.num / self.den[0], self.den / self.den[0]
        self.dt = float(dt)
        self.axis = axis
        self.state = np.zeros(max(self.num.size, self.den.size) - 1)

    def reset(self) -> None:
        """Clear the internal state (the controller at rest)."""
        self.state[:] = 0.0

    def step(self, error: float) -> float:
        """One period: the torque command [N m] for the attitude error ``error`` [rad]."""
        order = self.state.size
        b = np.concatenate([self.num, np.zeros(order + 1 - self.num.size)])
        a = np.concatenate([self.den, np.zeros(order + 1 - self.den.size)])
        out = b[0] * error + (self.state[0] if order else 0.0)
        for i in range(order - 1):
            self.state[i] = self.state[i + 1] + b[i + 1] * error - a[i + 1] * out
        if order:
            self.state[order - 1] = b[order] * error - a[order] * out
        return float(out)

    def __call__(self, period: int, attitude: np.ndarray, rate: np.ndarray) -> list[float]:
        """Wheel torques [N m] for the period starting now (``rate`` is not used)."""
        if period == 0:
            self.reset()
        torque = [0.0, 0.0, 0.0]
        torque[self.axis] = self.step(float(attitude_error(attitude)[self.axis]))
        return torque
