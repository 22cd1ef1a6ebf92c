"""The three-axis attitude hold: each axis's loop is the designed second-order one, and in a
closed-loop experiment y and z are held (non-zero, bounded pointing), not left free."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from acs import AttitudeHold
from runs.campaign import simulated_experimenter
from runs.experimenters.closed_loop import fly, simulate_closed_loop
from runs.study import StudyConfig
from spacecraft.linear import inertia_tensor

BANDWIDTH = 0.05  # Hz: fast enough that 20 s shows the loop's shape


def _hold() -> AttitudeHold:
    return AttitudeHold(tuple(np.diag(inertia_tensor())), BANDWIDTH, 0.7)


@pytest.mark.parametrize("axis", [1, 2])
def test_an_offset_about_y_or_z_settles_as_the_designed_second_order_loop(axis):
    """Reference turned 0.01 rad about the axis: the angle follows the PD loop on the rigid
    axis (analytic, one period of delay ignored: under 1 % at this bandwidth)."""
    study = StudyConfig.from_dict({"run": {"attitude_determination": "truth"}})
    vector = np.zeros(3)
    vector[axis] = 0.01
    target = Rotation.from_rotvec(vector).as_matrix()
    run = simulate_closed_loop(study, _hold(), 20.0, reference=target)
    angle = -run.pointing_error[:, axis] + 0.01  # the rotation reached towards the target
    w, zeta = 2 * math.pi * BANDWIDTH, 0.7
    wd = w * math.sqrt(1 - zeta**2)
    t = run.t
    expected = 0.01 * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t)
                                                   + zeta * w / wd * np.sin(wd * t)))
    assert np.max(np.abs(angle - expected)) < 0.03 * 0.01
    assert np.max(np.abs(run.applied_torque[:, axis])) > 0.0


def test_closed_loop_experiment_holds_y_and_z():
    """The x excitation's experiment under the MEKF hold: y and z wheels act, and the y/z
    pointing error is non-zero and within a few times the knowledge error (bounded)."""
    study = StudyConfig.from_dict({"run": {"closed_loop": True,
                                           "controller_bandwidth_hz": 0.03}})
    plant = simulated_experimenter(study)
    assert plant.controller.three_axis
    rng = np.random.default_rng(3)
    t = np.arange(1200) * 0.05
    u = 3e-3 * np.sin(2 * math.pi * 0.8 * t) * np.clip(t / 5, 0, 1)
    torque = np.zeros((1200, 3))
    torque[:, 0] = u + 1e-4 * rng.standard_normal(1200)
    run = fly(plant.plant, study.gyro, study.star_tracker, "mekf", plant.controller, torque, [0, 1])
    pointing = np.abs(run.pointing_error[200:, 1:])
    knowledge = np.abs(run.knowledge_error[200:, 1:])
    assert np.all(pointing.max(axis=0) > 0.0)
    assert np.all(pointing.max(axis=0) < 10 * knowledge.max(axis=0) + 1e-5)
    assert np.all(np.abs(run.applied_torque[:, 1:]).max(axis=0) > 1e-7)
