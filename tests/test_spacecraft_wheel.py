"""Wheel imperfections (friction, torque noise, quantization, imbalance, bias speed) against
hand-computed cases."""

import dataclasses
import math

import numpy as np
import pytest

from spacecraft import Spacecraft, SpacecraftConfig
from spacecraft.disturbances import rigid_inertia
from spacecraft.wheel import TorqueNoise

DT = 0.05


def _with_wheel(config, index, **fields):
    wheels = list(config.wheels)
    wheels[index] = dataclasses.replace(wheels[index], **fields)
    return dataclasses.replace(config, wheels=tuple(wheels))


def _no_bias(config=None):
    config = SpacecraftConfig() if config is None else config
    return _with_wheel(config, 0, initial_speed=0.0)


def test_friction_curve_is_coulomb_viscous_plus_stribeck_peak():
    wheel = dict(viscous_friction=2e-8, coulomb_friction=1e-5, stribeck_friction=1.5e-5,
                 stribeck_speed=2.0)
    config = _no_bias()
    for index in range(3):
        config = _with_wheel(config, index, **wheel)
    plant = Spacecraft(config)
    speed = np.array([0.5, -3.0, 40.0])
    expected = -np.sign(speed) * (1e-5 + 1.5e-5 * np.exp(-(speed / 2.0) ** 2)) - 2e-8 * speed
    np.testing.assert_allclose(plant.friction_torque(speed), expected, rtol=1e-12)
    # near zero speed the dry part is capped at the torque that stops the wheel in one period
    tiny = np.array([1e-6, -1e-6, 0.0])
    torque = plant.friction_torque(tiny)
    assert np.all(np.abs(torque) < 2.5e-5) and torque[2] == 0.0
    assert np.all(np.sign(torque[:2]) == -np.sign(tiny[:2]))


@pytest.mark.parametrize("compensation", [0.0, 0.95])
def test_friction_decelerates_the_y_wheel_at_the_hand_computed_rate(compensation):
    # about y the panels are rigid, so the relative acceleration is T (1/J_w + 1/I_rest); the
    # drive's compensation takes back its share of the Coulomb part, not the Stribeck peak
    config = _with_wheel(_no_bias(), 1, coulomb_friction=1e-5, stribeck_friction=1.5e-5,
                         stribeck_speed=2.0, initial_speed=1.0,
                         friction_compensation=compensation)
    plant = Spacecraft(config)
    result = plant.simulate(np.zeros((1, 3)), DT)
    wheel = config.wheels[1]
    rest = rigid_inertia(plant.layout)[1, 1] - wheel.spin_inertia  # all but the rotor's spin
    gain = 1.0 / wheel.spin_inertia + 1.0 / rest
    friction = (1.0 - compensation) * 1e-5 + 1.5e-5 * math.exp(-(1.0 / 2.0) ** 2)
    change = result.wheel_speed[0, 1] - 1.0
    assert change == pytest.approx(-friction * gain * DT, rel=2e-3)


def test_quantization_error_is_uniform_with_sd_lsb_over_sqrt12():
    lsb = 2e-5
    config = _no_bias(_with_wheel(SpacecraftConfig(), 0, torque_lsb=lsb))
    command = np.random.default_rng(3).uniform(-3e-3, 3e-3, (2000, 3))
    result = Spacecraft(config).simulate(command, DT)
    error = result.applied_torque[:, 0] - command[:, 0]
    assert np.max(np.abs(error)) <= lsb / 2 * (1 + 1e-9)
    np.testing.assert_allclose(result.applied_torque[:, 0] / lsb,
                               np.round(result.applied_torque[:, 0] / lsb), atol=1e-9)
    # sd of a uniform error: relative standard error sqrt((kurtosis - 1) / (4 N)) = 1 % for
    # N = 2000 (kurtosis 1.8); 5 % is five standard errors.  The mean: sd / sqrt(N) each.
    assert np.std(error) == pytest.approx(lsb / math.sqrt(12), rel=0.05)
    assert abs(np.mean(error)) < 5 * lsb / math.sqrt(12 * 2000)
    np.testing.assert_array_equal(result.applied_torque[:, 1:], command[:, 1:])


def test_torque_noise_statistics_and_split_invariance():
    noise = TorqueNoise([1e-5, 2e-5, 0.0], DT, (4, 2, 0))
    held = noise.periods(0, 20000)
    # sd of a normal sample: relative standard error 1 / sqrt(2 N) = 0.5 %; bound 3 %
    np.testing.assert_allclose(held[:, :2].std(axis=0),
                               np.array([1e-5, 2e-5]) / math.sqrt(2 * DT), rtol=0.03)
    assert not held[:, 2].any()
    # one-sided density of the held sequence at low frequency: 2 T var = density^2
    assert 2 * DT * held[:, 0].var() == pytest.approx(1e-10, rel=0.03)
    np.testing.assert_array_equal(held[1500:2500], noise.periods(1500, 2500))


def test_torque_noise_acts_as_an_unknown_torque_between_wheel_and_bus():
    config = _with_wheel(SpacecraftConfig(), 0, torque_noise=1e-5)
    plant = Spacecraft(config)
    torque = np.zeros((400, 3))
    noisy = plant.simulate(torque, DT, noise_seed=(9,))
    assert not noisy.applied_torque.any()  # the flight software never sees it
    equivalent = torque.copy()
    equivalent[:, 0] = TorqueNoise([1e-5, 0, 0], DT, (9,)).periods(0, 400)[:, 0]
    reference = Spacecraft(_with_wheel(config, 0, torque_noise=0.0)).simulate(equivalent, DT)
    np.testing.assert_allclose(noisy.bus_rate, reference.bus_rate, rtol=1e-12, atol=1e-18)
    first = plant.simulate(torque[:150], DT, noise_seed=(9,))
    second = plant.simulate(torque[150:], DT, first.final_state, noise_seed=(9,))
    np.testing.assert_array_equal(np.vstack([first.bus_rate, second.bus_rate]), noisy.bus_rate)


def _harmonic_amplitude(t, signal, omega):
    """Least-squares amplitude of the harmonic at omega over a mean plus a linear drift."""
    basis = np.column_stack([np.ones_like(t), t, np.cos(omega * t), np.sin(omega * t)])
    coef = np.linalg.lstsq(basis, signal, rcond=None)[0]
    return math.hypot(coef[2], coef[3])


def _spinning(speed, **imbalance):
    """The default plant, its x wheel at ``speed`` (limit 1.2 ``speed``) with an imbalance,
    8 steps per period (the 8 steps per revolution it needs at its limit, and more)."""
    config = dataclasses.replace(SpacecraftConfig(), substeps=8)
    return Spacecraft(_with_wheel(config, 0, initial_speed=speed, speed_limit=1.2 * speed,
                                  **imbalance))


def test_imbalance_needs_8_steps_per_revolution_at_the_speed_limit():
    from tomlconfig import ConfigError

    # default speed limit 628.3 rad/s at 0.05 s: 8 steps per revolution need 40 substeps
    with pytest.raises(ConfigError, match=r"substeps = 20 gives 4 integration steps per "
                       r"revolution of wheels\[0\] .* substeps >= 40"):
        _with_wheel(dataclasses.replace(SpacecraftConfig(), substeps=20), 0,
                    static_imbalance=1e-7)
    config = _with_wheel(dataclasses.replace(SpacecraftConfig(), substeps=40), 0,
                         dynamic_imbalance=1e-9)
    assert config.wheels[0].dynamic_imbalance == 1e-9


def test_dynamic_imbalance_gives_the_hand_computed_bus_wobble():
    # D rotating at w: radial momentum D w, so bus rate amplitudes D w / I_y and D w / I_z
    speed, imbalance = 50.0, 2e-7
    plant = _spinning(speed, dynamic_imbalance=imbalance)
    result = plant.simulate(np.zeros((100, 3)), DT)
    inertia = rigid_inertia(plant.layout)
    t = result.fine_t
    for axis in (1, 2):
        amplitude = _harmonic_amplitude(t, result.fine_bus_rate[:, axis], speed)
        assert amplitude == pytest.approx(imbalance * speed / inertia[axis, axis], rel=0.03)


def test_static_imbalance_force_has_amplitude_u_w_squared():
    # the rotor's centre of mass circles at U / m; the system centre of mass moves uniformly,
    # so along y (where the panels follow the bus rigidly) the rest of the spacecraft circles
    # at U / M, pushed by a force of amplitude (M - m) w^2 U / M.  Along z the bus circles
    # wider: z translation drives the symmetric panel flap, which lags at the 8 Hz harmonic.
    speed, imbalance = 50.0, 1e-6
    plant = _spinning(speed, static_imbalance=imbalance)
    state, times, positions = plant.rest_state(), [], []
    for _ in range(60):
        state = plant.simulate(np.zeros((1, 3)), DT, state).final_state
        times.append(state.period * DT)
        positions.append(state.coordinates[:3].copy())
    times, positions = np.array(times), np.array(positions)
    total = float(plant.layout.masses.sum())
    rotor = plant.config.wheels[0].mass
    y, z = (_harmonic_amplitude(times, positions[:, axis], speed) for axis in (1, 2))
    force = (total - rotor) * speed**2 * y
    assert force == pytest.approx((total - rotor) / total * imbalance * speed**2, rel=2e-3)
    assert 1.01 * y < z < 1.2 * y


def test_bias_speed_is_the_default_and_leaves_the_x_axis_response_unchanged():
    assert SpacecraftConfig().wheels[0].initial_speed == pytest.approx(0.5 * 200 * math.pi)
    assert [w.initial_speed for w in SpacecraftConfig().wheels[1:]] == [0.0, 0.0]
    torque = np.zeros((1200, 3))
    torque[:, 0] = np.random.default_rng(5).normal(0.0, 1e-3, 1200)
    spinning = Spacecraft().simulate(torque, DT)
    still = Spacecraft(_no_bias()).simulate(torque, DT)
    # gyroscopic coupling needs a y or z rate, which an x torque on the symmetric bus never makes
    np.testing.assert_allclose(spinning.bus_rate[:, 0], still.bus_rate[:, 0], rtol=1e-9,
                               atol=1e-12 * np.abs(still.bus_rate[:, 0]).max())
    assert np.abs(spinning.bus_rate[:, 1:]).max() < 1e-9
    np.testing.assert_allclose(spinning.wheel_speed[:, 0] - still.wheel_speed[:, 0],
                               SpacecraftConfig().wheels[0].initial_speed, rtol=1e-12)


@pytest.mark.parametrize(("fields", "message"), [
    ({"coulomb_friction": -1e-5}, "coulomb_friction must be >= 0"),
    ({"stribeck_friction": -1e-5}, "stribeck_friction must be >= 0"),
    ({"stribeck_speed": 0.0}, "stribeck_speed must be > 0"),
    ({"torque_noise": -1.0}, "torque_noise must be >= 0"),
    ({"friction_compensation": 1.5}, "friction_compensation must be <= 1"),
    ({"torque_lsb": -1.0}, "torque_lsb must be >= 0"),
    ({"static_imbalance": 1.0}, "static_imbalance must be below"),
    ({"dynamic_imbalance": -1e-9}, "dynamic_imbalance must be >= 0"),
])
def test_bad_wheel_fields_are_refused_by_name(fields, message):
    from tomlconfig import ConfigError

    with pytest.raises(ConfigError, match=message):
        SpacecraftConfig.from_dict({"wheels": [fields, {}, {}]})
