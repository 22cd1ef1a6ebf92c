"""Environmental torques: hand-computed cases, their effect on the plant, and bad input."""

import dataclasses
import math

import numpy as np
import pytest

from runs.study import StudyConfig
from spacecraft import DisturbanceConfig, Spacecraft, SpacecraftConfig
from spacecraft.disturbances import EQUATOR_FIELD, EnvironmentTorque, rigid_inertia
from tomlconfig import ConfigError

DT = 0.05


def _rz(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_gravity_gradient_on_a_rotated_body_is_3n2_dj_sin_cos():
    config = DisturbanceConfig(gravity_gradient=True, inclination=0.0, altitude=700e3)
    inertia = np.diag([2.0, 5.0, 6.0])
    angle = math.radians(30.0)  # body turned 30 deg about z: the orbit direction is at -30 deg
    torque = EnvironmentTorque(config, inertia)(0.0, _rz(angle))
    n2 = config.orbital_rate**2
    expected = 3.0 * n2 * (5.0 - 2.0) * math.sin(-angle) * math.cos(-angle)
    np.testing.assert_allclose(torque, [0.0, 0.0, expected], atol=1e-15 * n2)
    assert config.orbital_rate == pytest.approx(2 * math.pi / 5926.0, rel=2e-3)  # 98.8 min


def test_dipole_torque_at_the_equator_and_over_the_pole():
    config = DisturbanceConfig(residual_dipole=(0.1, 0.0, 0.0), inclination=math.pi / 2)
    field = EQUATOR_FIELD * (6378137.0 / (6378137.0 + 500e3)) ** 3
    environment = EnvironmentTorque(config, np.eye(3))
    # equator: B = B_eq (0, 0, 1) (northwards), m x B = (0, -0.1 B, 0)
    np.testing.assert_allclose(environment(0.0, np.eye(3)), [0.0, -0.1 * field, 0.0],
                               atol=1e-20)
    # over the north pole (a quarter orbit later): B = -2 B_eq z, still along z
    quarter = math.pi / 2 / config.orbital_rate
    np.testing.assert_allclose(environment(quarter, np.eye(3)), [0.0, 0.2 * field, 0.0],
                               atol=1e-12 * field)


def test_aero_and_solar_are_constant_plus_orbital_rate():
    config = DisturbanceConfig(aero_torque=(1e-7, 0.0, 0.0), aero_orbital_torque=(0.0, 2e-7, 0),
                               solar_torque=(0.0, 0.0, 3e-8))
    environment = EnvironmentTorque(config, np.eye(3))
    half = math.pi / config.orbital_rate
    np.testing.assert_allclose(environment(0.0, np.eye(3)), [1e-7, 2e-7, 3e-8], rtol=1e-12)
    np.testing.assert_allclose(environment(half, np.eye(3)), [1e-7, -2e-7, 3e-8], rtol=1e-9)


def test_a_constant_torque_spins_the_bus_up_at_torque_over_inertia():
    # about y the panels are rigid; the free y rotor keeps its inertial rate, so the bus and the
    # rest turn with inertia I_yy - J_spin
    config = SpacecraftConfig()
    wheels = tuple(dataclasses.replace(w, initial_speed=0.0) for w in config.wheels)
    config = dataclasses.replace(config, wheels=wheels)
    disturbances = DisturbanceConfig(solar_torque=(0.0, 1e-5, 0.0))
    plant = Spacecraft(config, disturbances)
    result = plant.simulate(np.zeros((200, 3)), DT)
    inertia = rigid_inertia(plant.layout)[1, 1] - config.wheels[1].spin_inertia
    np.testing.assert_allclose(result.bus_rate[:, 1], 1e-5 * result.t / inertia, rtol=1e-6)
    assert np.abs(result.bus_rate[:, [0, 2]]).max() < 1e-12
    assert not np.any(Spacecraft(config).simulate(np.zeros((5, 3)), DT).bus_rate)


def test_bad_disturbance_input_names_the_field():
    with pytest.raises(ConfigError, match=r"disturbances\.altitude must be >= 150000"):
        StudyConfig.from_dict({"disturbances": {"altitude": 120e3}})
    with pytest.raises(ConfigError, match=r"disturbances\.residual_dipole"):
        StudyConfig.from_dict({"disturbances": {"residual_dipole": [0.1, 0.0]}})
    with pytest.raises(TypeError, match="DisturbanceConfig"):
        Spacecraft(SpacecraftConfig(), {"altitude": 5e5})
