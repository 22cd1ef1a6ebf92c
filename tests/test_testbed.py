"""The testbed plant: linear modes against a hand derivation, simulation against the linear loop."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import spacecraft.testbed as tb
from gyro import GyroConfig
from runs.experimenters import testbed as tx
from spacecraft.config import WheelConfig
from spacecraft.linear import modes
from tomlconfig import ConfigError

CONFIG = tb.TestbedConfig()
QUIET = GyroConfig(arw=0.0, bias_instability=0.0, rate_random_walk=0.0, quantize=False)


def _hand_model(config: tb.TestbedConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll-sway (y, theta) M, D, K about the static equilibrium, derived from the geometry.

    Block of density rho, box inertia; wheel a point mass plus its transverse inertia about its
    own centre (the spin inertia about x is not carried by a free wheel).  Springs along z with
    tension W/4 and length L: vertical rate k, lateral rate T/L; the pre-load T acting at the
    height h above the centre of mass adds W h to the roll stiffness.  Axial dampers c.
    """
    a, b, c = config.block_size
    block = config.density * a * b * c
    wheel = config.wheel
    z_wheel = c / 2 + config.wheel_height
    mass = block + wheel.mass
    z_com = wheel.mass * z_wheel / mass
    roll = block * (b * b + c * c) / 12 + block * z_com**2 + wheel.mass * (z_wheel - z_com) ** 2
    h = c / 2 + config.attachment_height - z_com
    weight = mass * config.gravity
    lateral = weight / config.spring_length  # four springs of T / L each
    spacing = config.spring_spacing[1]
    stiffness = np.array([[lateral, -lateral * h],
                          [-lateral * h, 4 * config.spring_stiffness * spacing**2
                           + lateral * h * h + weight * h]])
    damping = np.array([[0.0, 0.0], [0.0, 4 * config.spring_damping * spacing**2]])
    return np.diag([mass, roll]), damping, stiffness


def _hand_poles(config: tb.TestbedConfig) -> np.ndarray:
    m, d, k = _hand_model(config)
    a = np.block([[np.zeros((2, 2)), np.eye(2)],
                  [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    poles = np.linalg.eigvals(a)
    poles = poles[poles.imag > 0]
    return poles[np.argsort(np.abs(poles))]


def test_linear_model_modes_match_the_hand_derivation_within_one_percent():
    found = modes(tb.testbed_linear_model(CONFIG))
    poles = [m for m in found if m.kind == "pole"]
    zeros = [m for m in found if m.kind == "zero"]
    expected = _hand_poles(CONFIG)
    assert len(poles) == 2 and len(zeros) == 1
    for mode, pole in zip(poles, expected, strict=True):
        assert mode.frequency_hz == pytest.approx(abs(pole) / (2 * math.pi), rel=0.01)
        assert mode.damping == pytest.approx(-pole.real / abs(pole), rel=0.01)
    # The zero: the sway alone on its lateral spring, sqrt(g / L).
    sway = math.sqrt(CONFIG.gravity / CONFIG.spring_length) / (2 * math.pi)
    assert zeros[0].frequency_hz == pytest.approx(sway, rel=0.01)


def test_default_geometry_gives_the_design_frequencies():
    undamped = tb.TestbedConfig(spring_damping=0.0)
    frequencies = [m.frequency_hz for m in modes(tb.testbed_linear_model(undamped))
                   if m.kind == "pole"]
    assert frequencies == pytest.approx([2.0, 6.0], rel=1e-6)


def test_other_geometry_still_matches_the_hand_derivation():
    config = tb.TestbedConfig(attachment_height=0.01, spring_spacing=(0.07, 0.06),
                              spring_stiffness=900.0, spring_length=0.08)
    found = [m for m in modes(tb.testbed_linear_model(config)) if m.kind == "pole"]
    expected = np.abs(_hand_poles(config)) / (2 * math.pi)
    assert [m.frequency_hz for m in found] == pytest.approx(expected, rel=0.01)


def test_simulation_matches_the_linear_closed_loop_sample_by_sample():
    rng = np.random.default_rng(3)
    n = 300
    command = np.convolve(rng.standard_normal(n), np.ones(8) / 8, mode="same") * 3.0
    command[:5] = command[-5:] = 0.0
    result = tb.Testbed(CONFIG).simulate(command, CONFIG.control_period)
    assert np.max(np.abs(result.torque)) < CONFIG.wheel.torque_limit
    loop = tb.speed_loop_model(CONFIG)
    torque = np.asarray(control.forced_response(loop, U=command).outputs)
    plant = control.c2d(tb.linearized_plant(CONFIG), CONFIG.control_period, method="zoh")
    outputs = np.asarray(control.forced_response(plant, U=torque).outputs)
    # The discrete plant gives the state at k T from inputs up to k - 1; samples are at (k+1) T.
    assert np.max(np.abs(result.torque - torque)) < 1e-4 * np.max(np.abs(torque))
    rate, wheel = outputs[0, 1:], outputs[1, 1:]
    assert np.max(np.abs(result.body_rate[:-1, 0] - rate)) < 1e-3 * np.max(np.abs(rate))
    assert np.max(np.abs(result.wheel_speed[:-1] - wheel)) < 1e-3 * np.max(np.abs(wheel))
    assert np.max(np.abs(result.body_rate[:, 1:])) < 1e-9 * np.max(np.abs(rate))


def test_rest_stays_at_rest():
    result = tb.Testbed().simulate(np.zeros(40), 0.05)
    assert np.max(np.abs(result.fine_body_rate)) < 1e-12
    assert np.max(np.abs(result.wheel_speed)) < 1e-12


def test_torque_limit_holds_and_integrator_does_not_wind_up():
    result = tb.Testbed().simulate(np.full(120, 200.0), 0.05)
    limit = CONFIG.wheel.torque_limit
    assert np.max(np.abs(result.torque)) <= limit
    assert np.all(result.torque[:10] == limit)
    # 200 rad/s at 0.007 N m takes J_w * 200 / 0.007 ~ 2.3 s; then it settles without wind-up.
    assert result.wheel_speed[-1] == pytest.approx(200.0, rel=0.01)
    assert np.max(result.wheel_speed) < 200.0 * 1.05


def test_truth_response_matches_a_simulated_sine_through_the_gyro():
    config = tb.TestbedConfig(spring_damping=10 * CONFIG.spring_damping)  # short transients
    f, duration = 3.0, 30.0
    t = np.arange(round(duration / config.control_period)) * config.control_period
    command = 2.0 * np.sin(2 * np.pi * f * t)
    angle = tx.SimulatedTestbed(config, QUIET, seed=0).measure(command, iteration=1).angle
    keep = t > 15.0
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t),
                             np.ones_like(t), t])[keep]
    sin, cos, _, _ = np.linalg.lstsq(basis, angle[keep], rcond=None)[0]
    measured = (sin + 1j * cos) / 2.0  # y = Im(G 2 e^{j w t}) = 2 (Re G sin + Im G cos)
    expected = tx.testbed_truth_response(config, QUIET, [f])[0]
    assert abs(measured / expected - 1) < 0.01


def test_truth_has_a_zero_at_dc():
    g = tx.testbed_truth_response(CONFIG, QUIET, [1e-3, 1e-2])
    assert abs(g[1] / g[0]) == pytest.approx(10.0, rel=0.01)


def test_loop_torque_ratio_is_the_peak_of_the_loop_response():
    loop = tb.speed_loop_model(CONFIG)
    f = np.linspace(0.01, 9.9, 5000)
    z = np.exp(2j * np.pi * f * CONFIG.control_period)
    gain = np.abs(np.array([loop(x) for x in z[::50]]))
    brute = np.max(gain / (CONFIG.wheel.spin_inertia * 2 * np.pi * f[::50]))
    assert tb.loop_torque_ratio(CONFIG) >= brute
    assert tb.loop_torque_ratio(CONFIG) == pytest.approx(brute, rel=0.01)


def test_same_seed_same_bits():
    command = np.sin(np.arange(60) * 0.4)
    a = tx.SimulatedTestbed(CONFIG, GyroConfig(), seed=5).measure(command, iteration=2)
    b = tx.SimulatedTestbed(CONFIG, GyroConfig(), seed=5).measure(command, iteration=2)
    assert np.array_equal(a.angle, b.angle) and np.array_equal(a.wheel_speed, b.wheel_speed)


@pytest.mark.parametrize(("values", "message"), [
    ({"spring_length": 0.01}, "spring_length must exceed the static stretch"),
    ({"wheel": WheelConfig(axis=(0.0, 0.0, 1.0))}, "wheel.axis must be along body x"),
    ({"density": -1.0}, "density must be > 0"),
    ({"spring_spacing": (0.1,)}, "spring_spacing"),
])
def test_bad_config_names_the_field(values, message):
    with pytest.raises(ConfigError, match=message):
        tb.TestbedConfig(**values)


def test_config_errors_from_toml_name_the_nested_field():
    with pytest.raises(ConfigError, match=r"wheel.torque_limit must be > 0"):
        tb.TestbedConfig.from_dict({"wheel": {"torque_limit": 0.0}})


def test_spring_design_rejects_impossible_targets():
    with pytest.raises(ValueError, match="coupling is too strong"):
        tb.design_springs(5.64, 0.0198, 0.2, 0.09, 2.0, 6.0)


def test_simulate_rejects_bad_input():
    with pytest.raises(ValueError, match="speed_command must be"):
        tb.Testbed().simulate(np.array([0.0, np.nan]), 0.05)
    with pytest.raises(ValueError, match=r"dt must equal config\.control_period"):
        tb.Testbed().simulate(np.zeros(3), 0.1)
