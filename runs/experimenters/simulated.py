"""The simulated experimenter: the Exudyn spacecraft driven by one wheel, read by the gyro.

Every experiment starts from the spacecraft at rest (on orbit, the attitude controller brings the
bus back between experiments) and is measured by a gyro whose noise comes from a generator seeded
with ``(seed, iteration)`` (``(seed, iteration, axis)`` for the y and z wheels, so each axis
has its own noise), so any experiment can be run again alone and gives the same bits; that is
what lets a killed campaign resume exactly.

Pairing of samples: ``u[k]`` is the torque commanded for ``[k T, (k+1) T)``; ``y[k]`` is the gyro
delta angle about the excited axis the flight software reads at ``t = k T`` before it commands
``u[k]``, i.e. the angle turned over ``[(k-1) T, k T]`` (see :mod:`runs.experimenters.truth`).
The other two gyro axes and wheels are kept too (:attr:`SimulatedSpacecraft.last_axes`): their
responses to the excited axis's torque carry the products of inertia (:mod:`runs.inertia`).
"""

from __future__ import annotations

import numpy as np

from acs import StarTrackerConfig
from gyro import Gyro, GyroConfig
from identification import Excitation, Experiment
from runs.experimenters.closed_loop import ClosedLoopResult, fly
from runs.experimenters.streams import GYRO_STREAM, OPEN_LOOP_WHEEL_STREAM
from spacecraft import DisturbanceConfig, Spacecraft, SpacecraftConfig
from spacecraft.simulation import Feedback

__all__ = ["SimulatedSpacecraft"]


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
        An attitude controller in the loop (:class:`acs.attitude_hold.AttitudeHold`), flown
        by :func:`runs.experimenters.closed_loop.fly`: its command is held over the next
        period, on the ``attitude_determination`` (``"mekf"`` from the gyro and the star
        tracker, or ``"truth"``); the run's record is kept as :attr:`last_flight`.
    star_tracker : acs.StarTrackerConfig, optional
        The star tracker of the closed loop (default ``StarTrackerConfig()``).
    attitude_determination : {"mekf", "truth"}
    disturbances : DisturbanceConfig, optional
        Environmental torques on the bus (none by default).

    The experiment's input ``u`` is the torque the axis' wheel applied: the excitation, plus
    the controller's command in closed loop (what the identification must see, the direct
    closed-loop method), after the wheel's limits (equal to the command unless a limit bound,
    which ``metadata["torque_limited"]`` reports).  Every run also keeps
    :attr:`last_axes`: the gyro's delta angles, the torques the wheels applied and their
    momentum at each period's start on all three axes, (N, 3) each.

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
     'max_wheel_speed', 'min_wheel_speed', 'open_loop', 'torque_limited',
     'wheel_zero_crossings']
    """

    def __init__(self, spacecraft: SpacecraftConfig, gyro: GyroConfig, seed: int, axis: int = 0,
                 controller: Feedback | None = None,
                 star_tracker: StarTrackerConfig | None = None,
                 attitude_determination: str = "mekf",
                 disturbances: DisturbanceConfig | None = None):
        self.plant = Spacecraft(spacecraft, disturbances)
        self.gyro = gyro
        self.seed = seed
        self.axis = axis
        self.controller = controller
        self.star_tracker = StarTrackerConfig() if star_tracker is None else star_tracker
        self.attitude_determination = attitude_determination
        self.last_flight: ClosedLoopResult | None = None
        self.last_axes: dict[str, np.ndarray] | None = None
        self._stream = (axis,) if axis else ()
        self._spin = np.array([w.spin_inertia for w in spacecraft.wheels])  # rotors [kg m^2]

    def run(self, excitation: Excitation) -> Experiment:
        """Apply the excitation's torque on the chosen wheel and return the gyro record."""
        period = self.plant.config.control_period
        if abs(excitation.dt - period) > 1e-12 * period:
            raise ValueError(f"excitation dt {excitation.dt} s must equal the control period "
                             f"{period} s")
        torque = np.zeros((len(excitation), 3))
        torque[:, self.axis] = excitation.u
        iteration = int(excitation.metadata.get("iteration", 0))
        if self.controller is None:
            wheel_seed = (self.seed, OPEN_LOOP_WHEEL_STREAM, iteration, *self._stream)
            result = self.plant.simulate(torque, period, noise_seed=wheel_seed)
            gyro = Gyro(self.gyro, np.random.default_rng([self.seed, GYRO_STREAM, iteration,
                                                          *self._stream]))
            substeps = self.plant.config.substeps
            # One control period of rest before t = 0 gives the sample read at t = 0.
            rest = np.repeat(result.fine_bus_rate[:1], substeps, axis=0)
            measured = gyro.measure(np.vstack([rest, result.fine_bus_rate]), result.fine_dt)
            delta, wheel = measured.delta_angle[: len(excitation)], result.wheel_speed
            applied, commanded = result.applied_torque, result.commanded_torque
            rate, attitude = result.bus_rate, result.attitude
            start = self.plant.rest_state().velocities[self.plant.wheel_slice]
            momentum = np.vstack([start[None], wheel[:-1]]) * self._spin
        else:
            flight = fly(self.plant, self.gyro, self.star_tracker, self.attitude_determination,
                         self.controller, torque, [self.seed, iteration, *self._stream])
            self.last_flight = flight
            delta, applied, commanded = (flight.delta_angle, flight.applied_torque,
                                         flight.commanded_torque)
            momentum = flight.wheel_momentum
            wheel = momentum / self._spin
            rate, attitude = flight.rate, flight.attitude
        self.last_axes = {"delta_angle": delta, "applied_torque": applied,
                          "wheel_momentum": momentum}
        y = delta[:, self.axis]
        applied, commanded = applied[:, self.axis], commanded[:, self.axis]
        limited = bool(np.any(np.abs(applied - commanded) > 1e-12))
        metadata = {
            "iteration": iteration,
            # identification.validity.whiteness_binds: a wheel limit reached makes the
            # recorded torque depend on the wheel's past, and so on its noise
            "open_loop": self.controller is None and not limited,
            "max_wheel_speed": float(np.max(np.abs(wheel[:, self.axis]))),
            "min_wheel_speed": float(np.min(np.abs(wheel[:, self.axis]))),
            "wheel_zero_crossings": int(np.count_nonzero(np.diff(np.signbit(wheel[:, self.axis])))),
            "max_applied_torque": float(np.max(np.abs(applied))),
            "torque_limited": limited,
            "max_bus_rate": float(np.max(np.abs(rate))),
            "max_attitude_angle": float(np.max(np.arccos(np.clip(
                (np.trace(attitude, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)))),
        }
        return Experiment(applied, y, period, name=f"{iteration:02d} {excitation.kind}",
                          metadata=metadata)
