"""A low-bandwidth attitude hold for closed-loop experiments: PD on one body axis.

On orbit an identification experiment runs with the attitude controller on, so that the
spacecraft does not drift; the excitation is added to the controller's wheel command.  This
controller holds the excitation axis with a PD law tuned as a second-order loop of natural
frequency ``bandwidth_hz`` and damping ``damping`` on the rigid-body inertia ``J``:

    bus torque  = -J (w_c^2 theta + 2 zeta w_c omega),
    wheel motor =  J (w_c^2 theta + 2 zeta w_c omega)    (the bus feels minus the motor torque),

with ``theta`` the rotation about the axis and ``omega`` the body rate, both taken from the
plant's state (ideal attitude determination: at these bandwidths a star tracker with the gyro
is assumed exact).  ``J`` is given by the caller; the simulation glue takes it from the truth
model (:func:`runs.experimenters.truth.rigid_inertia`).  With ``bandwidth_hz`` below the band
of interest the loop barely touches the flexible dynamics the campaign identifies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["AttitudeHold"]


@dataclass(frozen=True)
class AttitudeHold:
    """PD attitude hold about one body axis, as a :data:`spacecraft.simulation.Feedback`.

    Parameters
    ----------
    inertia : float
        Rigid-body inertia about the axis [kg m^2], > 0.
    bandwidth_hz : float
        Natural frequency of the closed loop [Hz], > 0.
    damping : float
        Damping ratio of the closed loop, > 0.
    axis : int
        Body axis and wheel it acts on (0 = x).

    Examples
    --------
    A 0.1 rad roll error at rest asks the x wheel for ``J w_c^2 0.1``:

    >>> hold = AttitudeHold(inertia=0.4, bandwidth_hz=0.01, damping=0.7)
    >>> c, s = np.cos(0.1), np.sin(0.1)
    >>> roll = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    >>> [round(t, 8) for t in hold(0, roll, np.zeros(3))]
    [0.00015791, 0.0, 0.0]
    """

    inertia: float
    bandwidth_hz: float
    damping: float = 0.7
    axis: int = 0

    def __post_init__(self) -> None:
        for name in ("inertia", "bandwidth_hz", "damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {self.axis!r}")

    def __call__(self, period: int, attitude: np.ndarray, rate: np.ndarray) -> list[float]:
        """Wheel torques [N m] for the period starting now."""
        j, k = (self.axis + 1) % 3, (self.axis + 2) % 3
        angle = math.atan2(attitude[k, j], attitude[j, j])
        omega = 2.0 * math.pi * self.bandwidth_hz
        torque = [0.0, 0.0, 0.0]
        torque[self.axis] = self.inertia * (omega**2 * angle
                                            + 2.0 * self.damping * omega * float(rate[self.axis]))
        return torque
