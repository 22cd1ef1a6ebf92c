"""Plant speed and accuracy: 600 s of white-noise wheel torque at the 0.05 s control period.

For 1, 2 and 4 integration substeps per control period this prints the real-time factor of the
Exudyn simulation (from wall time, and from CPU time because other work shares the machine),
its wall time as a ratio to ``scipy.signal.dlsim`` of the ZOH-discretised linear model over the
same record (both in this process, best of three), and the relative RMS error of the sampled
bus rate against a run at a 4x finer step.  Then the cost of realism: the default plant with
the wheel imperfections (friction with Stribeck peak and the drive's compensation, torque
noise, quantization; imbalance costs nothing per step but needs a finer step) and every
environmental torque on, as a ratio to the ideal default plant (target <= 1.3).
Last, the figure the issue's experiment target names: a whole 600 s simulated experiment
(plant + gyro, as :class:`runs.experimenters.simulated.SimulatedSpacecraft` runs it: the
default plant at the default substeps, the default G364PDC0 gyro fed the plant's fine bus
rate), real-time factor from CPU time with the plant and gyro parts separately (target >=
800x), next to Exudyn's bare solve of the same model (RK44, the same steps, no pre-step user
function, no sensors): the floor no Python-side work can go below.
Run: ``.venv/bin/python benchmarks/plant_speed.py``.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.signal

from gyro import Gyro, GyroConfig
from spacecraft.config import SpacecraftConfig
from spacecraft.disturbances import DisturbanceConfig
from spacecraft.exudyn_model import build_tree_system, exudyn_module, solver_settings
from spacecraft.linear import linear_model
from spacecraft.simulation import Spacecraft

DURATION = 600.0
TORQUE_RMS = 1e-3
REPEATS = 3


def _timed(function, *args):
    """Value, best wall time and best CPU time of REPEATS calls (the machine is shared)."""
    walls, cpus = [], []
    for _ in range(REPEATS):
        start, start_cpu = time.perf_counter(), time.process_time()
        value = function(*args)
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - start_cpu)
    return value, min(walls), min(cpus)


def _relative_rms(value: np.ndarray, reference: np.ndarray) -> float:
    return float(np.sqrt(np.mean((value - reference) ** 2) / np.mean(reference**2)))


def _realistic(base: SpacecraftConfig) -> tuple[SpacecraftConfig, DisturbanceConfig]:
    """The default plant with the wheel and environment terms of studies/realistic.toml on.

    Not the imbalance: it is the rotor's mass properties (no cost per step), but resolving its
    harmonic needs 8 steps per revolution at the speed limit (substeps >= 40), a cost of the
    step size, not of the model.
    """
    wheel = dict(viscous_friction=1e-8, coulomb_friction=1e-5, stribeck_friction=1e-5,
                 friction_compensation=0.95, torque_noise=1e-5, torque_lsb=2.1e-7)
    wheels = tuple(dataclasses.replace(w, **wheel) for w in base.wheels)
    disturbances = DisturbanceConfig(gravity_gradient=True, aero_torque=(1e-7, 0.0, 0.0),
                                     aero_orbital_torque=(0.0, 5e-8, 0.0),
                                     solar_torque=(0.0, 0.0, 5e-8),
                                     residual_dipole=(0.01, 0.01, 0.01))
    return dataclasses.replace(base, wheels=wheels), disturbances


def _experiment_cpu(plant: Spacecraft, torque: np.ndarray) -> tuple[float, float]:
    """CPU time [s] of the plant and of the gyro in one simulated experiment."""
    dt = plant.config.control_period
    start = time.process_time()
    result = plant.simulate(torque, dt, noise_seed=(0, 1, 0))
    middle = time.process_time()
    substeps = plant.config.substeps
    rest = np.repeat(result.fine_bus_rate[:1], substeps, axis=0)
    Gyro(GyroConfig(), np.random.default_rng([0, 2, 0])).measure(
        np.vstack([rest, result.fine_bus_rate]), result.fine_dt)
    return middle - start, time.process_time() - middle


def _bare_solve_cpu(config: SpacecraftConfig, steps: int) -> float:
    """CPU time [s] of Exudyn alone: the same tree and RK44 steps, no user function, no sensor."""
    plant = Spacecraft(config)
    state = plant.rest_state()
    system = build_tree_system(plant.layout, state.base_rotation, state.coordinates,
                               state.velocities, record=False)
    settings = solver_settings(steps, config.integration_step)
    start = time.process_time()
    system.mbs.SolveDynamic(settings, solverType=exudyn_module().DynamicSolverType.RK44,
                            showHints=False, showCausingItems=False)
    return time.process_time() - start


def _experiment(base: SpacecraftConfig, torque: np.ndarray) -> None:
    """Print the whole-experiment real-time factor against Exudyn's own floor."""
    plant = Spacecraft(base)
    steps = len(torque) * base.substeps
    plant_cpu = gyro_cpu = bare_cpu = math.inf
    for _ in range(REPEATS):  # interleaved, best of REPEATS: the machine is shared
        plant_part, gyro_part = _experiment_cpu(plant, torque)
        plant_cpu, gyro_cpu = min(plant_cpu, plant_part), min(gyro_cpu, gyro_part)
        bare_cpu = min(bare_cpu, _bare_solve_cpu(base, steps))
    total = plant_cpu + gyro_cpu
    print(f"whole {DURATION:g} s simulated experiment (plant + gyro), default substeps "
          f"{base.substeps}, CPU time:")
    print(f"  plant {plant_cpu:.3f} s (x{DURATION / plant_cpu:.0f}), gyro {gyro_cpu:.3f} s "
          f"(x{DURATION / gyro_cpu:.0f}), total {total:.3f} s: real time x{DURATION / total:.0f} "
          f"(target >= 800)")
    print(f"  Exudyn's bare solve of the same model ({steps} RK44 steps, no user function, no "
          f"sensors): {bare_cpu:.3f} s, x{DURATION / bare_cpu:.0f} real time; 800x needs the "
          f"whole experiment in {DURATION / 800:.3f} s")


def main() -> None:
    """Print the speed and accuracy table."""
    base = SpacecraftConfig()
    dt = base.control_period
    periods = round(DURATION / dt)
    torque = np.random.default_rng(0).normal(0.0, TORQUE_RMS, (periods, 3))

    model = linear_model(base)
    discrete = scipy.signal.cont2discrete((model.A, model.B, model.C, model.D), dt, "zoh")
    _, linear_time, _ = _timed(lambda: scipy.signal.dlsim((*discrete[:4], dt), torque[:, 0]))

    print(f"600 s white torque ({TORQUE_RMS:g} N m rms per wheel), control period {dt} s; "
          f"default substeps = {base.substeps}")
    print(f"scipy.signal.dlsim of the linear model: {linear_time * 1e3:.1f} ms")
    print(f"{'substeps':>8} {'step [s]':>9} {'wall [s]':>9} {'x real time':>12} "
          f"{'(CPU time)':>11} {'/ dlsim':>8} {'rel. error vs 4x finer':>23}")
    for substeps in (1, 2, 4):
        config = dataclasses.replace(base, substeps=substeps)
        fine = dataclasses.replace(base, substeps=4 * substeps)
        result, wall, cpu = _timed(Spacecraft(config).simulate, torque, dt)
        reference = Spacecraft(fine).simulate(torque, dt)
        error = _relative_rms(result.bus_rate, reference.bus_rate)
        print(f"{substeps:>8d} {config.integration_step:>9.4f} {wall:>9.3f} "
              f"{DURATION / wall:>12.0f} {DURATION / cpu:>11.0f} {wall / linear_time:>8.0f} "
              f"{error:>23.2e}")
    ideal = Spacecraft(base)
    realistic = Spacecraft(*_realistic(base))
    # interleaved, best of 2 REPEATS each: the machine is shared and its load drifts
    ideal_cpu = real_cpu = math.inf
    for _ in range(2 * REPEATS):
        for plant in (ideal, realistic):
            start = time.process_time()
            plant.simulate(torque, dt)
            cpu = time.process_time() - start
            if plant is ideal:
                ideal_cpu = min(ideal_cpu, cpu)
            else:
                real_cpu = min(real_cpu, cpu)
    print(f"wheel (but imbalance) and environment terms on, default substeps: CPU {real_cpu:.3f} s "
          f"against {ideal_cpu:.3f} s ideal, ratio {real_cpu / ideal_cpu:.2f} "
          f"(target <= 1.3)")
    _experiment(base, torque)


if __name__ == "__main__":
    main()
