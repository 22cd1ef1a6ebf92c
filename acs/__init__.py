"""Attitude determination and control: the flight software that runs on estimates.

Holds the attitude controllers (``attitude_hold``); sees measurements and identified models
only: it may import :mod:`identification`, never ``spacecraft``, ``gyro`` or ``runs``.
"""

from acs.attitude_hold import AttitudeHold

__all__ = ["AttitudeHold"]
