"""The random streams of a simulated experiment: the second word of each seed sequence.

Every noise source of an experiment draws from ``numpy.random.default_rng([seed, WORD,
iteration, ...])`` (the wheels' torque noise appends its block number), with a word of its own
within any one run: the gyro 1, the star tracker 2 (closed loop only) and the wheels' torque
noise 3 in a closed-loop flight.  An open-loop experiment's torque noise keeps the word 2 it
always had, so older open-loop run folders replay bit for bit; an open-loop run has no star
tracker to share it with.

Examples
--------
>>> GYRO_STREAM, TRACKER_STREAM, FLIGHT_WHEEL_STREAM, OPEN_LOOP_WHEEL_STREAM
(1, 2, 3, 2)
"""

from __future__ import annotations

__all__ = ["FLIGHT_WHEEL_STREAM", "GYRO_STREAM", "OPEN_LOOP_WHEEL_STREAM", "TRACKER_STREAM"]

GYRO_STREAM = 1
"""The gyro's noise: ``(seed, GYRO_STREAM, iteration[, axis])``."""

TRACKER_STREAM = 2
"""The star tracker's noise and the filter's initial attitude error (closed loop)."""

FLIGHT_WHEEL_STREAM = 3
"""The wheels' torque noise of a closed-loop flight."""

OPEN_LOOP_WHEEL_STREAM = 2
"""The wheels' torque noise of an open-loop experiment."""
