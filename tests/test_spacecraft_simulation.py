"""The nonlinear Exudyn plant against linear theory, exact solutions and its own contracts."""

import concurrent.futures
import dataclasses
import os

import numpy as np
import pytest
import scipy.signal

from spacecraft import Spacecraft, SpacecraftConfig, linear_model
from spacecraft.cardan import body_rate, cardan_matrix
from spacecraft.exudyn_model import build_tree_system, exudyn_module, solver_settings
from spacecraft.tree import BUS_LINK, tree_layout

DT = 0.05


def _without_bias(config):
    wheels = tuple(dataclasses.replace(w, initial_speed=0.0) for w in config.wheels)
    return dataclasses.replace(config, wheels=wheels)


def _relative_rms(value, reference):
    return np.sqrt(np.mean((value - reference) ** 2) / np.mean(reference**2))


def test_small_torque_matches_zoh_simulation_of_the_linear_model():
    periods = 4000
    torque = np.zeros((periods, 3))
    torque[:, 0] = np.random.default_rng(7).normal(0.0, 2e-4, periods)
    result = Spacecraft().simulate(torque, DT)
    model = linear_model()
    discrete = scipy.signal.cont2discrete((model.A, model.B, model.C, model.D), DT, "zoh")
    # dlsim's output k is at k dt, before input k acts; the plant samples at (k + 1) dt
    _, expected, _ = scipy.signal.dlsim((*discrete[:4], DT), np.append(torque[:, 0], 0.0))
    error = _relative_rms(result.bus_rate[:, 0], expected[1:, 0])
    assert error < 0.01
    assert np.max(np.abs(result.bus_rate[:, 1:])) < 1e-3 * np.max(np.abs(result.bus_rate[:, 0]))


def test_default_substeps_are_within_1e3_of_a_4x_finer_step():
    torque = np.random.default_rng(8).normal(0.0, 1e-3, (1200, 3))
    default = SpacecraftConfig()
    finer = dataclasses.replace(default, substeps=4 * default.substeps)
    coarse = Spacecraft(default).simulate(torque, DT).bus_rate
    reference = Spacecraft(finer).simulate(torque, DT).bus_rate
    assert _relative_rms(coarse, reference) < 1e-3


def test_steady_spin_through_ninety_degrees_follows_the_exact_rotation():
    # a spin about body y (the panel plane holds y) is an exact steady motion: R(t) = Ry(w t)
    # when no wheel stores momentum (a biased x wheel would make the spin precess)
    rate = 0.2
    plant = Spacecraft(_without_bias(SpacecraftConfig()))
    result = plant.simulate(np.zeros((400, 3)), DT, plant.rest_state((0.0, rate, 0.0)))
    angle = rate * result.t
    c, s = np.cos(angle), np.sin(angle)
    exact = np.zeros((len(angle), 3, 3))
    exact[:, 0, 0], exact[:, 0, 2], exact[:, 1, 1] = c, s, 1.0
    exact[:, 2, 0], exact[:, 2, 2] = -s, c
    assert angle[-1] > 3.0  # well past 90 and 180 degrees
    np.testing.assert_allclose(result.attitude, exact, atol=1e-9)
    np.testing.assert_allclose(result.bus_rate, np.tile([0.0, rate, 0.0], (400, 1)), atol=1e-9)
    np.testing.assert_allclose(result.fine_bus_rate[:, 1], rate, rtol=1e-9)


def _tumbling_plant():
    config = dataclasses.replace(SpacecraftConfig(), substeps=3)
    plant = Spacecraft(config)
    return plant, plant.rest_state((0.4, -0.3, 0.5))


def test_chunked_simulation_equals_one_call_bit_for_bit():
    plant, start = _tumbling_plant()
    torque = np.random.default_rng(3).normal(0.0, 3e-3, (90, 3))
    whole = plant.simulate(torque, DT, start)
    first = plant.simulate(torque[:37], DT, start)
    second = plant.simulate(torque[37:], DT, first.final_state)
    for name in ("t", "bus_rate", "wheel_speed", "applied_torque", "attitude"):
        joined = np.concatenate([getattr(first, name), getattr(second, name)])
        assert np.array_equal(joined, getattr(whole, name)), name
    for name in ("fine_t", "fine_bus_rate"):
        joined = np.concatenate([getattr(first, name), getattr(second, name)[1:]])
        assert np.array_equal(joined, getattr(whole, name)), name
    assert np.array_equal(second.final_state.coordinates, whole.final_state.coordinates)
    # the base angles were re-zeroed on the way (more than once: the bus turned ~3 rad)
    assert not np.allclose(whole.final_state.base_rotation, np.eye(3), atol=0.1)
    assert np.max(np.abs(whole.final_state.coordinates[3:6])) <= 0.75 + 0.05
    assert second.final_state.period == whole.final_state.period == 90


def test_same_input_same_result_bit_for_bit():
    plant, start = _tumbling_plant()
    torque = np.random.default_rng(4).normal(0.0, 1e-3, (30, 3))
    one, two = plant.simulate(torque, DT, start), plant.simulate(torque, DT, start)
    assert np.array_equal(one.fine_bus_rate, two.fine_bus_rate)
    assert np.array_equal(one.attitude, two.attitude)


def test_output_timing_and_fine_rate_layout():
    plant, start = _tumbling_plant()
    result = plant.simulate(np.zeros((10, 3)), DT, start)
    np.testing.assert_allclose(result.t, DT * np.arange(1, 11), rtol=1e-15)
    assert result.fine_dt == pytest.approx(DT / 3)
    assert result.fine_bus_rate.shape == (31, 3)
    np.testing.assert_allclose(result.fine_t, np.arange(31) * DT / 3, rtol=1e-15)
    assert np.array_equal(result.fine_bus_rate[3::3], result.bus_rate)
    np.testing.assert_allclose(result.fine_bus_rate[0], start.bus_rate, rtol=1e-15)


def test_cardan_kinematics_agree_with_exudyn_sensors():
    exu = exudyn_module()
    from exudyn.itemInterface import SensorKinematicTree

    layout = tree_layout(SpacecraftConfig())
    q = np.zeros(layout.size)
    v = np.zeros(layout.size)
    q[3:6] = [0.4, -0.7, 1.1]
    v[3:6] = [0.3, -0.2, 0.5]
    reference = cardan_matrix(np.array([0.2, 0.3, -0.4]))
    system = build_tree_system(layout, reference, q, v, record=False)
    kinds = exu.OutputVariableType
    sensors = [system.mbs.AddSensor(SensorKinematicTree(
        objectNumber=system.tree, linkNumber=BUS_LINK, storeInternal=True, writeToFile=False,
        outputVariableType=kind)) for kind in (kinds.AngularVelocityLocal, kinds.RotationMatrix)]
    system.mbs.Assemble()
    system.mbs.SolveDynamic(solver_settings(1, 1e-9), solverType=exu.DynamicSolverType.RK44)
    rate = system.mbs.GetSensorStoredData(sensors[0])[0, 1:]
    rotation = system.mbs.GetSensorStoredData(sensors[1])[0, 1:].reshape(3, 3)
    np.testing.assert_allclose(body_rate(q[3:6], v[3:6]), rate, atol=1e-12)
    np.testing.assert_allclose(reference @ cardan_matrix(q[3:6]), rotation, atol=1e-12)


def test_wheel_limits_cap_torque_and_speed():
    plant = Spacecraft()
    wheel = plant.config.wheels[0]
    torque = np.tile([0.02, -0.02, 0.004], (240, 1))  # 12 s: long enough to reach the limit
    result = plant.simulate(torque, DT)
    applied = result.applied_torque
    assert np.all(np.abs(applied) <= wheel.torque_limit)
    assert applied[0, 0] == wheel.torque_limit and applied[0, 1] == -wheel.torque_limit
    assert applied[0, 2] == 0.004
    assert np.all(np.abs(result.wheel_speed) <= wheel.speed_limit)
    assert result.wheel_speed[-1, 0] > 0.999 * wheel.speed_limit
    assert result.wheel_speed[-1, 1] < -0.999 * wheel.speed_limit
    assert np.max(np.abs(applied[-20:, :2])) < 1e-4  # the torque has fallen (nearly) to zero
    # the applied torque is what acted: wheel speed gain per period matches it
    spin = wheel.spin_inertia
    gain = np.diff(result.wheel_speed[:40, 2]) * spin / DT
    np.testing.assert_allclose(gain, applied[1:40, 2], rtol=1e-2)


def test_friction_slows_a_free_wheel_and_stops_it_without_reversal():
    wheel = dataclasses.replace(SpacecraftConfig().wheels[0], initial_speed=50.0,
                                viscous_friction=1e-6, coulomb_friction=2e-4)
    base = SpacecraftConfig()
    plant = Spacecraft(dataclasses.replace(base, wheels=(wheel, *base.wheels[1:])))
    result = plant.simulate(np.zeros((600, 3)), DT)
    speed = result.wheel_speed[:, 0]
    moving = speed > 1e-3
    assert moving[0] and not moving[-1]
    assert np.all(np.diff(speed)[moving[1:]] < 0.0)
    # once stopped, the relative speed only follows the bus's residual panel oscillation
    assert np.max(np.abs(speed[~moving])) < 1e-3
    assert np.max(np.abs(speed[-100:])) < 1e-4
    # early deceleration: (b w + c) / J relative to the bus (bus reaction is 1e-4 smaller)
    expected = (1e-6 * 50.0 + 2e-4) / wheel.spin_inertia
    assert (50.0 - speed[0]) / DT == pytest.approx(expected, rel=2e-2)


def test_bad_inputs_raise_clear_errors():
    plant = Spacecraft()
    with pytest.raises(ValueError, match=r"torque must have shape \(N, 3\)"):
        plant.simulate(np.zeros((5, 2)), DT)
    with pytest.raises(ValueError, match="torque must be finite"):
        plant.simulate(np.full((5, 3), np.nan), DT)
    with pytest.raises(ValueError, match=r"dt must equal config\.control_period 0\.05"):
        plant.simulate(np.zeros((5, 3)), 0.025)
    with pytest.raises(ValueError, match="initial_state must be a PlantState"):
        plant.simulate(np.zeros((5, 3)), DT, initial_state=np.zeros(11))
    with pytest.raises(ValueError, match="bus_rate must be 3 finite numbers"):
        plant.rest_state((0.0, np.inf, 0.0))


def test_a_failure_inside_the_solve_raises_instead_of_returning_partial_data(monkeypatch,
                                                                           capfd):
    plant = Spacecraft()
    calls = []

    def failing(command, speed):
        calls.append(1)
        if len(calls) > 5:
            raise FloatingPointError("torque limiter failed")
        return command

    monkeypatch.setattr(plant, "_held_torque", failing)
    with pytest.raises(FloatingPointError, match="torque limiter failed"):
        plant.simulate(np.zeros((50, 3)), DT)
    assert len(calls) == 6  # the solve stopped at the failure
    assert capfd.readouterr().out == ""


def test_silent_and_writes_no_files(capfd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Spacecraft().simulate(np.full((10, 3), 1e-3), DT)
    output = capfd.readouterr()
    assert output.out == "" and output.err == ""
    assert os.listdir(tmp_path) == []


def _simulate_in_worker(periods):
    return Spacecraft().simulate(np.full((periods, 3), 1e-3), DT)


def test_runs_inside_a_worker_process_and_the_result_travels_back():
    with concurrent.futures.ProcessPoolExecutor(max_workers=1) as pool:
        remote = pool.submit(_simulate_in_worker, 20).result(timeout=120)
    local = _simulate_in_worker(20)
    assert np.array_equal(remote.fine_bus_rate, local.fine_bus_rate)
    assert np.array_equal(remote.final_state.velocities, local.final_state.velocities)
