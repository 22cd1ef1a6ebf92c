"""The simulated experimenter: the Exudyn spacecraft driven by the x wheel, read by the gyro.

Every experiment starts from the spacecraft at rest (on orbit, the attitude controller brings the
bus back between experiments) and is measured by a gyro whose noise comes from a generator seeded
with ``(seed, iteration)``, so any experiment can be run again alone and gives the same bits;
that is what lets a killed campaign resume exactly.

Pairing of samples: ``u[k]`` is the torque commanded for ``[k T, (k+1) T)``; ``y[k]`` is the gyro x
delta angle the flight software reads at ``t = k T`` before it commands ``u[k]``, i.e. the angle
turned over ``[(k-1) T, k T]`` (see :mod:`runs.experimenters.truth`).
"""

from __future__ import annotations

import numpy as np

from gyro import Gyro, GyroConfig
from identification import Excitation, Experiment
from spacecraft import Spacecraft, SpacecraftConfig
from spacecraft.simulation import Feedback

__all__ = ["SimulatedSpacecraft"]

_GYRO_STREAM = 1  # second word of the gyro's seed sequence: (seed, _GYRO_STREAM, iteration)


class SimulatedSpacecraft:
    """Experimenter that runs each excitation on the simulated spacecraft and gyro.

    Parameters
    ----------
    spacecraft : SpacecraftConfig
    gyro : GyroConfig
    seed : int
        Seed of the gyro noise of every experiment.
    axis : int
        Wheel (and gyro axis) that carries the excitation: 0 = x.
    controller : Feedback, optional
        An attitude controller in the loop (:class:`acs.attitude_hold.AttitudeHold`).

    The experiment's input ``u`` is the torque the axis' wheel applied: the excitation, plus
    the controller's command in closed loop (what the identification must see, the direct
    closed-loop method), after the wheel's limits (equal to the command unless a limit bound,
    which ``metadata["torque_limited"]`` reports).

    Examples
    --------
    A 2 s chirp on the x wheel, read by a noiseless gyro (nothing has turned at ``t = 0``):

    >>> from identification.excitation import ActuatorLimits, dwell_chirp
    >>> quiet = GyroConfig(arw=0.0, bias_instability=0.0, rate_random_walk=0.0)
    >>> plant = SimulatedSpacecraft(SpacecraftConfig(), quiet, seed=0)
    >>> e = dwell_chirp((2.0, 2.5), 2.0, 0.05, ActuatorLimits(0.007, 0.05))
    >>> experiment = plant.run(e)
    >>> len(experiment), experiment.dt, float(experiment.y[0])
    (40, 0.05, 0.0)
    >>> sorted(experiment.metadata)  # doctest: +NORMALIZE_WHITESPACE
    ['iteration', 'max_applied_torque', 'max_attitude_angle', 'max_bus_rate',
     'max_wheel_speed', 'torque_limited']
    """

    def __init__(self, spacecraft: SpacecraftConfig, gyro: GyroConfig, seed: int, axis: int = 0,
                 controller: Feedback | None = None):
        self.plant = Spacecraft(spacecraft)
        self.gyro = gyro
        self.seed = seed
        self.axis = axis
        self.controller = controller

    def run(self, excitation: Excitation) -> Experiment:
        """Apply the excitation's torque on the chosen wheel and return the gyro record."""
        period = self.plant.config.control_period
        if abs(excitation.dt - period) > 1e-12 * period:
            raise ValueError(f"excitation dt {excitation.dt} s must equal the control period "
                             f"{period} s")
        torque = np.zeros((len(excitation), 3))
        torque[:, self.axis] = excitation.u
        result = self.plant.simulate(torque, period, feedback=self.controller)
        iteration = int(excitation.metadata.get("iteration", 0))
        gyro = Gyro(self.gyro, np.random.default_rng([self.seed, _GYRO_STREAM, iteration]))
        substeps = self.plant.config.substeps
        # One control period of rest before t = 0 gives the sample read at t = 0.
        rest = np.repeat(result.fine_bus_rate[:1], substeps, axis=0)
        measured = gyro.measure(np.vstack([rest, result.fine_bus_rate]), result.fine_dt)
        y = measured.delta_angle[: len(excitation), self.axis]
        wheel = result.wheel_speed[:, self.axis]
        applied = result.applied_torque[:, self.axis]
        commanded = result.commanded_torque[:, self.axis]
        metadata = {
            "iteration": iteration,
            "max_wheel_speed": float(np.max(np.abs(wheel))),
            "max_applied_torque": float(np.max(np.abs(applied))),
            "torque_limited": bool(np.any(np.abs(applied - commanded) > 1e-12)),
            "max_bus_rate": float(np.max(np.abs(result.bus_rate))),
            "max_attitude_angle": float(np.max(np.arccos(np.clip(
                (np.trace(result.attitude, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)))),
        }
        return Experiment(applied, y, period, name=f"{iteration:02d} {excitation.kind}",
                          metadata=metadata)
