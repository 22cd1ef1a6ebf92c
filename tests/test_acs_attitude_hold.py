"""The PD attitude hold on its own: the control law, every axis, and its validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from acs import AttitudeHold


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_torque_is_the_pd_law_on_the_small_angle_about_its_axis(axis):
    hold = AttitudeHold(inertia=0.5, bandwidth_hz=0.02, damping=0.8, axis=axis)
    vector = np.zeros(3)
    vector[axis] = 0.03
    attitude = Rotation.from_rotvec(vector).as_matrix()
    rate = np.array([1e-3, -2e-3, 3e-3])
    torque = hold(0, attitude, rate)
    wc = 2 * math.pi * 0.02
    expected = 0.5 * (wc**2 * 0.03 + 2 * 0.8 * wc * rate[axis])
    assert torque[axis] == pytest.approx(expected, rel=1e-12)
    assert [t for i, t in enumerate(torque) if i != axis] == [0.0, 0.0]


def test_the_angle_is_the_rotation_about_the_axis_not_a_small_angle_guess():
    """At 150 deg about x the law uses atan2, so the sign and size are right past 90 deg."""
    hold = AttitudeHold(inertia=1.0, bandwidth_hz=1.0 / (2 * math.pi), damping=0.7)
    attitude = Rotation.from_rotvec([math.radians(150.0), 0.0, 0.0]).as_matrix()
    assert hold(0, attitude, np.zeros(3))[0] == pytest.approx(math.radians(150.0), rel=1e-12)


@pytest.mark.parametrize(("field", "value"), [
    ("inertia", 0.0), ("inertia", -1.0), ("bandwidth_hz", math.nan), ("damping", math.inf),
])
def test_bad_parameters_name_the_field(field, value):
    arguments = {"inertia": 0.5, "bandwidth_hz": 0.02, "damping": 0.7, field: value}
    with pytest.raises(ValueError, match=field):
        AttitudeHold(**arguments)


def test_bad_axis_is_refused():
    with pytest.raises(ValueError, match="axis"):
        AttitudeHold(inertia=0.5, bandwidth_hz=0.02, axis=3)
