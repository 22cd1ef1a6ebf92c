"""A low-bandwidth attitude hold for closed-loop experiments: a PD law per body axis.

On orbit an identification experiment runs with the attitude controller on, so that the
spacecraft does not drift; the excitation is added to the controller's wheel command.  This
controller holds the attitude with a PD law per axis, each tuned as a second-order loop of
natural frequency ``bandwidth_hz`` and damping ``damping`` on that axis's rigid-body inertia
``J_i``, each on its own wheel (wheel ``i`` along body axis ``i``):

    bus torque_i  = -J_i (w_c^2 theta_i + 2 zeta w_c omega_i),
    wheel motor_i =  J_i (w_c^2 theta_i + 2 zeta w_c omega_i)   (the bus feels minus the motor),

with ``omega`` the body rate and ``theta`` the attitude error: for the three-axis hold (three
inertias) the rotation vector of the body-to-target rotation, for a one-axis hold (one
inertia) the rotation about that axis (``atan2``, right past 90 deg).  The caller gives the
attitude and rate (the flight loop: the MEKF's estimate or the truth,
:mod:`runs.experimenters.closed_loop`) and ``J`` (the simulation glue takes it from the truth
model, :func:`spacecraft.linear.inertia_tensor`).  With ``bandwidth_hz`` below the band of
interest the loop barely touches the flexible dynamics the campaign identifies; the axes
decouple to first order when the products of inertia are small against the diagonal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acs.rotations import quaternion_from_matrix, rotation_vector

__all__ = ["AttitudeHold"]


@dataclass(frozen=True)
class AttitudeHold:
    """PD attitude hold on one body axis or all three, as a :data:`spacecraft.simulation.Feedback`.

    Parameters
    ----------
    inertia : float or sequence of 3 float
        Rigid-body inertia about the held axis [kg m^2], > 0; three values (x, y, z) make the
        three-axis hold, each axis on its own wheel.
    bandwidth_hz : float
        Natural frequency of each axis's closed loop [Hz], > 0.
    damping : float
        Damping ratio of each axis's closed loop, > 0.
    axis : int
        Body axis and wheel a one-axis hold acts on (0 = x); unused by the three-axis hold.

    Examples
    --------
    A 0.1 rad roll error at rest asks the x wheel for ``J w_c^2 0.1``:

    >>> hold = AttitudeHold(inertia=0.4, bandwidth_hz=0.01, damping=0.7)
    >>> c, s = np.cos(0.1), np.sin(0.1)
    >>> roll = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    >>> [round(t, 8) for t in hold(0, roll, np.zeros(3))]
    [0.00015791, 0.0, 0.0]

    The three-axis hold also answers a pitch rate on the y wheel, with the y inertia:

    >>> three = AttitudeHold(inertia=(0.4, 0.3, 0.7), bandwidth_hz=0.01, damping=0.7)
    >>> [round(t, 8) for t in three(0, roll, np.array([0.0, 1e-3, 0.0]))]
    [0.00015791, 2.639e-05, 0.0]
    """

    inertia: float | tuple[float, float, float]
    bandwidth_hz: float
    damping: float = 0.7
    axis: int = 0

    def __post_init__(self) -> None:
        inertia = self.inertia
        if isinstance(inertia, Sequence | np.ndarray) and not isinstance(inertia, str):
            values = tuple(float(v) for v in inertia)
            if len(values) != 3:
                raise ValueError(f"inertia must be one number or three (x, y, z), got "
                                 f"{len(values)}")
            object.__setattr__(self, "inertia", values)
        else:
            values = (inertia,)
        for name, checked in (("inertia", values), ("bandwidth_hz", (self.bandwidth_hz,)),
                              ("damping", (self.damping,))):
            for value in checked:
                if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                    raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {self.axis!r}")

    @property
    def three_axis(self) -> bool:
        """Whether the hold acts on all three axes (three inertias given)."""
        return isinstance(self.inertia, tuple)

    def __call__(self, period: int, attitude: np.ndarray, rate: np.ndarray) -> list[float]:
        """Wheel torques [N m] for the period starting now."""
        omega = 2.0 * math.pi * self.bandwidth_hz
        stiffness, damping = omega**2, 2.0 * self.damping * omega
        if self.three_axis:
            angles = rotation_vector(quaternion_from_matrix(attitude))
            return [j * (stiffness * a + damping * float(w))
                    for j, a, w in zip(self.inertia, angles, rate, strict=True)]
        j, k = (self.axis + 1) % 3, (self.axis + 2) % 3
        angle = math.atan2(attitude[k, j], attitude[j, j])
        torque = [0.0, 0.0, 0.0]
        torque[self.axis] = self.inertia * (stiffness * angle
                                            + damping * float(rate[self.axis]))
        return torque
