"""The random streams of a simulated experiment: the second word of each seed sequence.

Every noise source draws from ``numpy.random.default_rng([seed, STREAM, iteration, ...])``,
so the gyro and the star tracker never share draws and each is reproducible on its own.  The
wheels' torque noise of an open-loop experiment has the word 2 as the star tracker has; a
closed-loop flight does not seed the wheels' torque noise from these (it is zero by default).

Examples
--------
>>> GYRO_STREAM, TRACKER_STREAM, WHEEL_STREAM
(1, 2, 2)
"""

from __future__ import annotations

__all__ = ["GYRO_STREAM", "TRACKER_STREAM", "WHEEL_STREAM"]

GYRO_STREAM = 1
"""The gyro's noise: ``(seed, GYRO_STREAM, iteration[, axis])``."""

TRACKER_STREAM = 2
"""The star tracker's noise and the filter's initial attitude error (closed loop)."""

WHEEL_STREAM = 2
"""The wheels' torque noise of an open-loop experiment."""
