"""Attitude determination and control: the flight software that runs on estimates.

Holds the star tracker model (``star_tracker``), the six-state MEKF (``mekf``) and its batch
use (``estimate``), rotation helpers (``rotations``) and the attitude controllers
(``attitude_hold``); sees measurements and identified models only: it may import
:mod:`identification`, never ``spacecraft``, ``gyro`` or ``runs``.
"""

from acs.attitude_hold import AttitudeHold
from acs.estimate import AttitudeEstimate, estimate_attitude
from acs.mekf import Innovation, Mekf
from acs.star_tracker import ARCSEC, StarTracker, StarTrackerConfig, StarTrackerSamples

__all__ = ["ARCSEC", "AttitudeEstimate", "AttitudeHold", "Innovation", "Mekf", "StarTracker",
           "StarTrackerConfig", "StarTrackerSamples", "estimate_attitude"]
