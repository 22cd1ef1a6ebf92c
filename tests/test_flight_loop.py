"""The on-board loop on the simulated plant (runs.experimenters.closed_loop), truth attitude."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acs import AttitudeHold, StarTrackerConfig
from gyro import Gyro, GyroConfig, delta_angle_weights
from runs.experimenters.closed_loop import fly, rotation_vectors, simulate_closed_loop, true_bias
from runs.study import StudyConfig
from spacecraft import Spacecraft, SpacecraftConfig
from spacecraft.linear import inertia_tensor
from tomlconfig import from_dict


def _roll(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_step_monitor_sees_every_fine_rate_sample_while_the_loop_runs():
    plant = Spacecraft()
    seen: list[tuple[int, list[float]]] = []
    torque = np.zeros((30, 3))
    torque[:, 0] = 1e-3
    result = plant.simulate(torque, 0.05, plant.rest_state(bus_rate=(0.0, 0.01, 0.0)),
                            monitor=lambda step, rate: seen.append((step, rate.copy())))
    assert [s for s, _ in seen] == list(range(60))
    np.testing.assert_allclose(np.array([r for _, r in seen]), result.fine_bus_rate[:-1],
                               rtol=1e-13, atol=1e-18)


def test_truth_loop_holds_the_command_one_period_and_tracks_a_step_like_the_design():
    """A 1 deg roll step under the PD hold follows the designed 2nd-order loop, one period late."""
    # the x wheel without its bias speed, so that its momentum is the bus's, exchanged
    study = StudyConfig.from_dict({"run": {"attitude_determination": "truth"}, "spacecraft": {
        "wheels": [{"initial_speed": 0.0}, {}, {}]}})
    inertia = inertia_tensor(study.spacecraft)[0, 0]
    hold = AttitudeHold(inertia, bandwidth_hz=0.05, damping=0.7)
    target = _roll(math.radians(1.0))
    run = simulate_closed_loop(study, hold, 60.0, reference=target)
    # the command of period k is the controller's answer to the state at t_(k-1)
    for k in (1, 7, 400):
        expected = hold(k - 1, target.T @ run.attitude[k - 1], run.rate[k - 1])
        np.testing.assert_allclose(run.commanded_torque[k], expected, rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(run.commanded_torque[0], 0.0)
    angle = np.arctan2(run.attitude[:, 2, 1], run.attitude[:, 1, 1])
    wn, zeta, t = 2 * math.pi * 0.05, 0.7, run.t
    wd = wn * math.sqrt(1 - zeta**2)
    step = math.radians(1.0)
    expected = step * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t)
                                                     + zeta * wn / wd * np.sin(wd * t)))
    assert np.max(np.abs(angle - expected)) < 0.05 * step
    # the pointing error is the rotation from the true to the target attitude
    np.testing.assert_allclose(run.pointing_error[:, 0], step - angle, atol=1e-9)
    np.testing.assert_array_equal(run.knowledge_error, 0.0)
    assert run.wheel_momentum[0].tolist() == [0.0, 0.0, 0.0]
    # rest to rest: the x wheel holds the bus's momentum (J w), and gives it back
    peak = np.max(np.abs(run.wheel_momentum[:, 0]))
    assert peak == pytest.approx(inertia * np.max(np.abs(run.rate[:, 0])), rel=0.05)
    assert abs(run.wheel_momentum[-1, 0]) < 1e-3 * peak


def test_true_bias_is_the_gyro_error_without_its_white_noise():
    """Gyro output minus the true bias on a still gyro leaves white noise of sd ARW/sqrt(T)."""
    config = GyroConfig(bias=(0.05, -0.02, 0.0), quantize=False, bias_instability=50.0)
    seed = [4, 1, 0]
    count = 2000
    gyro = Gyro(config, np.random.default_rng(seed))
    measured = gyro.measure(np.zeros((count * 2 + 1, 3)), 0.025).delta_angle / gyro.dt
    residual = measured - true_bias(config, seed, count)
    arw = config.resolved().arw * math.pi / 180 / 60
    # white rate noise of density arw at 2 kHz through the delta-angle weights, per second
    sd = arw * math.sqrt(2000.0 * np.sum(delta_angle_weights(config.resolved()) ** 2)) / gyro.dt
    # 2000 samples per axis: the sample sd is within 6 % (about 3.5 sigma) of the white noise's,
    # the mean within 4 sigma / sqrt(6000) of zero; bias instability alone would be far larger.
    assert np.all(np.abs(residual.std(axis=0) / sd - 1) < 0.06)
    assert np.all(np.abs(residual.mean(axis=0)) < 4 * sd / math.sqrt(count))
    bias = true_bias(config, seed, count)
    assert np.all(bias.std(axis=0) > 5 * sd / math.sqrt(count))


def test_rotation_vectors_invert_the_exponential():
    rng = np.random.default_rng(2)
    vectors = rng.normal(size=(50, 3))
    vectors *= (rng.uniform(0, 3.1, 50) / np.linalg.norm(vectors, axis=1))[:, None]
    from scipy.spatial.transform import Rotation
    matrices = Rotation.from_rotvec(vectors).as_matrix()
    np.testing.assert_allclose(rotation_vectors(matrices), vectors, atol=1e-9)


def test_bad_loop_input_is_refused():
    study = StudyConfig()
    hold = AttitudeHold(0.57, 0.01)
    with pytest.raises(ValueError, match="duration_s must be"):
        simulate_closed_loop(study, hold, 0.0)
    with pytest.raises(ValueError, match="reference must be a rotation"):
        simulate_closed_loop(study, hold, 1.0, reference=2 * np.eye(3))
    with pytest.raises(ValueError, match="excitation must be"):
        simulate_closed_loop(study, hold, 1.0, excitation=np.zeros((30, 3)))


def test_mekf_loop_estimates_consistently_and_the_controller_acts_on_the_estimate():
    """300 s of hold on the MEKF: knowledge error inside 3 sigma (>= 98 % of samples per axis
    after the first fix, 99.7 % expected), arcsec-level across the boresight, the bias estimate
    near the simulated bias, and every command is the controller's answer to the estimate one
    period earlier; the in-loop gyro is the batch gyro on the same fine-rate record."""
    study = StudyConfig()
    hold = AttitudeHold(inertia_tensor(study.spacecraft)[0, 0], bandwidth_hz=0.02)
    rng = np.random.default_rng(0)
    excitation = 5e-4 * rng.standard_normal(6000)
    run = simulate_closed_loop(study, hold, 300.0, excitation=excitation, seed=2)
    assert run.attitude_determination == "mekf"
    error = run.knowledge_error
    sigma = np.sqrt(np.diagonal(run.covariance, axis1=1, axis2=2)[:, :3])
    settled = slice(100, None)
    assert np.all(np.mean(np.abs(error[settled]) <= 3 * sigma[settled], axis=0) >= 0.98)
    arcsec = math.pi / 180 / 3600
    assert np.all(np.sqrt(np.mean(error[settled, :2] ** 2, axis=0)) < 10 * arcsec)
    bias_sigma = np.sqrt(np.diagonal(run.covariance, axis1=1, axis2=2)[:, 3:])
    late = slice(3000, None)
    assert np.mean(np.abs(run.bias_estimate[late] - run.true_bias[late])
                   <= 3 * bias_sigma[late]) >= 0.95
    for k in (1, 50, 4321):
        target = run.reference[k - 1]
        expected = hold(k - 1, target.T @ run.estimated_attitude[k - 1], run.estimated_rate[k - 1])
        np.testing.assert_allclose(run.commanded_torque[k], np.array(expected)
                                   + excitation[k] * np.eye(3)[0], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(run.estimated_rate[5:], run.delta_angle[5:] / 0.05
                               - run.bias_estimate[5:], rtol=1e-12, atol=1e-15)


def test_the_wheels_torque_noise_is_drawn_per_seed_and_iteration_in_closed_loop():
    """With an ideal gyro the wheels' torque noise is the only random input of a truth flight:
    each (seed, iteration) must get its own draw, and the same one again (it was seed (0,),
    the same noise in every experiment of every seed).  The MEKF flight passes the same seed
    to the plant; its star tracker's noise would hide the wheel's here."""
    config = from_dict(SpacecraftConfig, {"wheels": [{"torque_noise": 1e-4}] * 3})
    plant, gyro = Spacecraft(config), GyroConfig(preset="ideal")
    hold = AttitudeHold(inertia_tensor(config)[0, 0], bandwidth_hz=0.05)
    torque = np.zeros((200, 3))

    def rate(seed):
        return fly(plant, gyro, StarTrackerConfig(), "truth", hold, torque, seed).rate

    first = rate([4, 1])
    assert np.array_equal(first, rate([4, 1]))
    for other in ([4, 2], [5, 1]):
        assert not np.allclose(first, rate(other), rtol=0.0, atol=1e-9 * np.max(np.abs(first)))
