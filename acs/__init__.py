"""Attitude determination and control: the flight software that runs on estimates.

Holds the star tracker model (``star_tracker``), the six-state MEKF (``mekf``) and its batch
use (``estimate``), rotation helpers (``rotations``), the attitude controllers
(``attitude_hold``, the synthesised ``controller``) and their automated synthesis from an
identified model and its uncertainty (``synthesis``, on ``margins``, ``structure`` and
``requirements``); sees measurements and identified models only: it may import
:mod:`identification`, never ``spacecraft``, ``gyro`` or ``runs``.
"""

from acs.attitude_hold import AttitudeHold
from acs.controller import DiscreteController, attitude_error
from acs.estimate import AttitudeEstimate, estimate_attitude
from acs.margins import LoopMargins, loop_margins
from acs.mekf import Innovation, Mekf
from acs.requirements import Requirements
from acs.star_tracker import ARCSEC, StarTracker, StarTrackerConfig, StarTrackerSamples
from acs.structure import FlexibleMode, Structure
from acs.synthesis import (
    StepResponse,
    SynthesisCertifier,
    SynthesisResult,
    certifier,
    flexible_mode,
    synthesize,
)

__all__ = [
    "ARCSEC",
    "AttitudeEstimate",
    "AttitudeHold",
    "DiscreteController",
    "FlexibleMode",
    "Innovation",
    "LoopMargins",
    "Mekf",
    "Requirements",
    "StarTracker",
    "StarTrackerConfig",
    "StarTrackerSamples",
    "StepResponse",
    "Structure",
    "SynthesisCertifier",
    "SynthesisResult",
    "attitude_error",
    "certifier",
    "estimate_attitude",
    "flexible_mode",
    "loop_margins",
    "synthesize",
]
