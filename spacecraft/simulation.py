"""Nonlinear simulation of the flexible spacecraft with Exudyn (minimal coordinates, RK44).

One Exudyn ``ObjectKinematicTree`` (11 minimal coordinates) integrated by explicit fixed-step
RK44 with ``config.substeps`` steps per control period; ``dt`` passed to
:meth:`Spacecraft.simulate` must equal ``config.control_period``.  Torque, wheel limits and
friction are decided once per period from the state at its start and held over it; the Cardan
base angles are re-zeroed past 0.75 rad; simulating a record in chunks equals one call bit for
bit.

Notes
-----
Why this formulation and integrator (measured, ``benchmarks/plant_speed.py``), the torque
limits and the re-zeroing: docs/plant.md#simulation.

Examples
--------
>>> import numpy as np
>>> plant = Spacecraft()
>>> result = plant.simulate(np.zeros((4, 3)), 0.05, plant.rest_state(bus_rate=(0.01, 0, 0)))
>>> result.t.tolist(), result.fine_bus_rate.shape
([0.05, 0.1, 0.15000000000000002, 0.2], (9, 3))
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from spacecraft.cardan import (
    body_rate,
    body_rate_list,
    cardan_matrix,
    cardan_matrix_of,
    rotate,
)
from spacecraft.cardan import to_body as cardan_to_body
from spacecraft.config import SpacecraftConfig
from spacecraft.disturbances import DisturbanceConfig, EnvironmentTorque, rigid_inertia
from spacecraft.exudyn_model import (
    PeriodStart,
    TreeSystem,
    build_tree_system,
    exudyn_module,
    recorded_steps,
    solve_periods,
)
from spacecraft.tree import axis_frame, box_inertia, tree_layout
from spacecraft.wheel import TorqueNoise, friction_torque, quantize

__all__ = ["Feedback", "PlantState", "SimulationResult", "Spacecraft", "StepMonitor"]

REZERO_ANGLE = 0.75
ENVIRONMENT_HOLD = 0.5
"""Environmental torques are evaluated every this many seconds (whole periods) and held."""
SPEED_MARGIN = 1e-4
_ANGLES = slice(3, 6)


@dataclass(frozen=True, eq=False)
class PlantState:
    """The full mechanical state of the plant between two control periods.

    Attributes
    ----------
    coordinates, velocities : ndarray, shape (n,)
        Joint coordinates of the kinematic tree and their rates (base position [m], Cardan
        angles [rad], panel hinge angles [rad], wheel angles relative to the bus [rad]).
    base_rotation : ndarray, shape (3, 3)
        Reference rotation of the Cardan base; attitude = ``base_rotation @ Rx Ry Rz``.
    period : int
        Number of control periods simulated since the rest state (time = period * dt).

    Examples
    --------
    >>> state = Spacecraft().rest_state(bus_rate=(0.0, 0.02, 0.0))
    >>> state.bus_rate.tolist(), state.period
    ([0.0, 0.02, 0.0], 0)
    """

    coordinates: np.ndarray
    velocities: np.ndarray
    base_rotation: np.ndarray
    period: int

    @property
    def bus_rate(self) -> np.ndarray:
        """Bus angular velocity in body axes [rad/s]."""
        return body_rate(self.coordinates[_ANGLES], self.velocities[_ANGLES])

    @property
    def attitude(self) -> np.ndarray:
        """Body-to-inertial rotation matrix of the bus."""
        return self.base_rotation @ cardan_matrix(self.coordinates[_ANGLES])


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Sampled output of :meth:`Spacecraft.simulate` (SI units, body axes).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times; sample k is taken at the end of control period k, ``(k + 1) dt`` after
        the rest state.
    bus_rate : ndarray, shape (N, 3)
        Bus angular velocity in body axes [rad/s].
    wheel_speed : ndarray, shape (N, 3)
        Wheel speeds relative to the bus [rad/s].
    commanded_torque : ndarray, shape (N, 3)
        Torque commanded for each period: the given torque plus the feedback's, before the
        limits [N m] (equal to the given torque without feedback).
    applied_torque : ndarray, shape (N, 3)
        Motor torque actually applied over each period, after the limits [N m].
    attitude : ndarray, shape (N, 3, 3)
        Body-to-inertial rotation matrix of the bus at each sample.
    fine_dt : float
        Integration step [s].
    fine_t, fine_bus_rate : ndarray, shapes (N substeps + 1,), (N substeps + 1, 3)
        Time and bus rate at every integration step, including the initial state.
    final_state : PlantState
        State at the last sample; pass it as ``initial_state`` to continue.

    Examples
    --------
    >>> import numpy as np
    >>> result = Spacecraft().simulate(np.zeros((3, 3)), 0.05)
    >>> result.bus_rate.shape, result.attitude.shape, result.final_state.period
    ((3, 3), (3, 3, 3), 3)
    """

    t: np.ndarray
    bus_rate: np.ndarray
    wheel_speed: np.ndarray
    commanded_torque: np.ndarray
    applied_torque: np.ndarray
    attitude: np.ndarray
    fine_dt: float
    fine_t: np.ndarray
    fine_bus_rate: np.ndarray
    final_state: PlantState


Feedback = Callable[[int, np.ndarray, np.ndarray], Sequence[float]]
"""A controller in the loop: ``(period, attitude (3, 3), bus_rate (3,)) -> torque (3,)``."""

StepMonitor = Callable[[int, list[float]], None]
"""A sensor on the fine-rate bus: ``(step, bus_rate)`` at every integration step, the rate
[rad/s] as a list of three plain floats (a fresh list each call)."""


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.flags.writeable = False
    return array


class _PeriodController(PeriodStart):
    """Pre-step logic: held torque with limits and friction, and re-zeroing of the base angles."""

    def __init__(self, plant: Spacecraft, system: TreeSystem, torque: np.ndarray,
                 state: PlantState, feedback: Feedback | None,
                 monitor: StepMonitor | None, noise: list | None):
        super().__init__(plant.config.substeps)
        self.first_period = state.period
        self.noise = noise
        self.next_environment = 0
        self.feedback = feedback
        self.monitor = monitor
        self.plant = plant
        self.system = system
        self.torque = torque
        self.commands = torque.tolist()
        self.applied: list[list[float]] = []
        self.rotation = np.array(state.base_rotation, dtype=float)
        self.rezeros: list[tuple[int, np.ndarray]] = []
        self.force = np.zeros(plant.layout.size)
        self.current = exudyn_module().ConfigurationType.Current
        self.data = system.mbs.systemData
        self.wheel_slice = plant.wheel_slice

    def start_period(self, mbs, step: int) -> None:
        data = self.data
        q = data.GetODE2Coordinates()  # the current configuration
        v = data.GetODE2Coordinates_t()
        a, b, c = q[_ANGLES].tolist()
        rezeroed = abs(a) > REZERO_ANGLE or abs(b) > REZERO_ANGLE or abs(c) > REZERO_ANGLE
        if rezeroed:
            self._rezero(mbs, step, q, v)
        period = step // self.substeps
        speed = v[self.wheel_slice].tolist()
        if self.monitor is not None or self.feedback is not None:
            rate = body_rate_list(q[_ANGLES], v[_ANGLES])
            if self.monitor is not None:
                self.monitor(step, rate)
        if self.feedback is not None:
            attitude = self.rotation @ cardan_matrix_of(q[_ANGLES])
            extra = self.feedback(period, attitude, np.array(rate))
            self.commands[period] = [c + float(e) for c, e in
                                     zip(self.commands[period], extra, strict=True)]
        plant = self.plant
        command = self.commands[period]
        if plant.quantized:
            command = quantize(command, plant.torque_lsb)
        motor = plant._held_torque(command, speed)
        self.applied.append(motor)
        wheel = motor
        if self.noise is not None:
            wheel = [m + e for m, e in zip(wheel, self.noise[period], strict=True)]
        if plant.has_friction:
            wheel = [m + f for m, f in zip(wheel, plant._friction(speed), strict=True)]
        self.force[plant.wheel_slice] = wheel
        if plant.environment is not None and (rezeroed or period >= self.next_environment):
            self._environment(q, period)
        mbs.SetObjectParameter(self.system.tree, "jointForceVector", self.force)

    def within_period(self, mbs, step: int) -> None:
        if self.monitor is not None:
            data = self.data
            self.monitor(step, body_rate_list(data.GetODE2Coordinates()[_ANGLES],
                                              data.GetODE2Coordinates_t()[_ANGLES]))

    def _environment(self, q: np.ndarray, period: int) -> None:
        """Generalized forces on the Cardan angles of the environment's body torque."""
        self.next_environment = period + self.plant.environment_hold
        t = (self.first_period + period) * self.plant.config.control_period
        angles = q[_ANGLES].tolist()
        base = self.rotation.T.tolist()  # inertial -> base frame

        tx, ty, tz = self.plant.environment.torque(
            t, lambda vector: cardan_to_body(angles, rotate(base, vector)))
        cb, sb = math.cos(angles[1]), math.sin(angles[1])
        cc, sc = math.cos(angles[2]), math.sin(angles[2])
        # body rate = E q', so the generalized force is E^T torque
        self.force[_ANGLES] = (cc * cb * tx - sc * cb * ty + sb * tz, sc * tx + cc * ty, tz)

    def _rezero(self, mbs, step: int, q: np.ndarray, v: np.ndarray) -> None:
        exu = exudyn_module()
        rate = body_rate(q[_ANGLES], v[_ANGLES])
        self.rotation = self.rotation @ cardan_matrix(q[_ANGLES])
        self.rezeros.append((step, self.rotation))
        q[_ANGLES] = 0.0
        v[_ANGLES] = rate
        frames = np.array(self.plant.layout.transformations)
        frames[3] = self.rotation
        mbs.SetObjectParameter(self.system.tree, "jointTransformations",
                               exu.Matrix3DList(list(frames)))
        mbs.systemData.SetODE2Coordinates(q, configuration=self.current)
        mbs.systemData.SetODE2Coordinates_t(v, configuration=self.current)


class Spacecraft:
    """The flexible spacecraft plant: an Exudyn kinematic tree driven by three reaction wheels.

    Parameters
    ----------
    config : SpacecraftConfig, optional
        Defaults to ``SpacecraftConfig()``.
    disturbances : DisturbanceConfig, optional
        Environmental torques on the bus (:mod:`spacecraft.disturbances`); none by default.

    The wheel imperfections of :mod:`spacecraft.wheel` (friction, torque noise, command
    quantization, imbalance) are those of the config's wheels.

    Examples
    --------
    >>> import numpy as np
    >>> plant = Spacecraft()
    >>> result = plant.simulate(np.full((20, 3), 1.0), 0.05)
    >>> float(result.applied_torque.max())
    0.007
    """

    def __init__(self, config: SpacecraftConfig | None = None,
                 disturbances: DisturbanceConfig | None = None):
        self.config = SpacecraftConfig() if config is None else config
        if not isinstance(self.config, SpacecraftConfig):
            raise TypeError(f"config must be a SpacecraftConfig, got {type(config).__name__}")
        if disturbances is not None and not isinstance(disturbances, DisturbanceConfig):
            raise TypeError("disturbances must be a DisturbanceConfig, got "
                            f"{type(disturbances).__name__}")
        self.layout = tree_layout(self.config)
        start = self.layout.wheel_index
        self.wheel_slice = slice(start, start + 3)
        wheels = self.config.wheels
        self._spin = np.array([w.spin_inertia for w in wheels])
        self._torque_limit = [w.torque_limit for w in wheels]
        self._speed_limit = [w.speed_limit for w in wheels]
        self.has_friction = any(w.viscous_friction or w.coulomb_friction or w.stribeck_friction
                                for w in wheels)
        self.torque_lsb = [w.torque_lsb for w in wheels]
        self.quantized = any(self.torque_lsb)
        self._noise_density = [w.torque_noise for w in wheels]
        self.environment = (EnvironmentTorque(disturbances, rigid_inertia(self.layout))
                            if disturbances is not None and disturbances.enabled else None)
        self.environment_hold = max(1, round(ENVIRONMENT_HOLD / self.config.control_period))
        self._gain = self._speed_gain().tolist()
        self._friction_terms = [
            (w.viscous_friction, w.coulomb_friction, w.stribeck_friction, w.stribeck_speed,
             1.0 / (self.config.control_period * gain), w.friction_compensation)
            for w, gain in zip(wheels, self._gain, strict=True)]
        # below these speeds no torque within the limit can pass the speed target in one period
        period = self.config.control_period
        self._free_speed = [lim * (1.0 - SPEED_MARGIN) - tau * period * gain for lim, tau, gain
                            in zip(self._speed_limit, self._torque_limit, self._gain, strict=True)]

    def _speed_gain(self) -> np.ndarray:
        """Relative wheel acceleration per unit motor torque with a rigid bus core [1/(kg m^2)]."""
        frames = [axis_frame(w.axis) for w in self.config.wheels]
        inertias = [f @ np.diag([w.spin_inertia, w.transverse_inertia, w.transverse_inertia])
                    @ f.T for f, w in zip(frames, self.config.wheels, strict=True)]
        bus = box_inertia(self.config.bus.mass, self.config.bus.size)
        gains = []
        for index, frame in enumerate(frames):
            core = bus + sum(inertias[j] for j in range(3) if j != index)
            axis = frame[:, 0]
            gains.append(1.0 / self._spin[index] + 1.0 / float(axis @ core @ axis))
        return np.array(gains)

    def limit_torque(self, command: Sequence[float], speed: Sequence[float]) -> np.ndarray:
        """Motor torque applied over one period for a commanded torque and wheel speeds.

        Parameters
        ----------
        command : sequence of 3 floats
            Commanded torques [N m].
        speed : sequence of 3 floats
            Wheel speeds relative to the bus at the start of the period [rad/s].

        Returns
        -------
        ndarray, shape (3,)
            Torque clipped to the torque limit and to the speed headroom [N m].

        Examples
        --------
        >>> import numpy as np
        >>> plant = Spacecraft()
        >>> limit = plant.config.wheels[0].speed_limit
        >>> plant.limit_torque([0.01, -0.01, 0.01], [0.0, 0.0, 0.9999 * limit]).round(12)
        array([ 0.007, -0.007,  0.   ])
        >>> plant.limit_torque([0.0, 0.0, 0.0], [0.0, 0.0, limit]).round(6)  # over: brake
        array([ 0.    ,  0.    , -0.0001])
        """
        return np.array(self._held_torque(list(command), list(speed)))

    def _held_torque(self, command: list[float], speed: list[float]) -> list[float]:
        """:meth:`limit_torque` on plain lists (the per-period hot path of the simulator)."""
        c0, c1, c2 = command
        w0, w1, w2 = speed
        l0, l1, l2 = self._torque_limit
        f0, f1, f2 = self._free_speed
        if (-l0 <= c0 <= l0 and -l1 <= c1 <= l1 and -l2 <= c2 <= l2
                and -f0 <= w0 <= f0 and -f1 <= w1 <= f1 and -f2 <= w2 <= f2):
            return command  # within every limit (unrolled: this runs once per period)
        period = self.config.control_period
        applied = []
        for i in range(3):
            room = period * self._gain[i]
            target = self._speed_limit[i] * (1.0 - SPEED_MARGIN)
            held = min(max(command[i], (-target - speed[i]) / room), (target - speed[i]) / room)
            applied.append(min(max(held, -self._torque_limit[i]), self._torque_limit[i]))
        return applied

    def friction_torque(self, speed: np.ndarray) -> np.ndarray:
        """Friction torque on each wheel (reaction on the bus) for wheel speeds [N m].

        The model of :func:`spacecraft.wheel.friction_torque`, its dry part capped at the torque
        that would stop the wheel (against a rigid bus core) within one control period, less
        the drive's friction compensation (``friction_compensation`` times the same model
        without the Stribeck peak, added to the motor torque).

        Examples
        --------
        >>> import numpy as np
        >>> from spacecraft.config import WheelConfig
        >>> wheel = WheelConfig(viscous_friction=1e-6, coulomb_friction=1e-4)
        >>> plant = Spacecraft(SpacecraftConfig(wheels=(wheel, wheel, wheel)))
        >>> plant.friction_torque(np.array([10.0, -10.0, 0.01])).round(9).tolist()
        [-0.00011, 0.00011, -1.5923e-05]
        """
        return np.array(self._friction(np.asarray(speed, dtype=float).tolist()))

    def _friction(self, speed: list[float]) -> list[float]:
        """:meth:`friction_torque` on plain lists (the per-period hot path)."""
        torques = []
        for w, (b, c, s, ws, reach, share) in zip(speed, self._friction_terms, strict=True):
            torque = friction_torque(w, b, c, s, ws, abs(w) * reach)
            if share:  # the drive's estimate: the same model without the Stribeck peak
                torque -= share * friction_torque(w, b, c, 0.0, ws, abs(w) * reach)
            torques.append(torque)
        return torques

    def rest_state(self, bus_rate: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> PlantState:
        """State at t = 0: zero attitude, panels undeflected, wheels at their initial speeds.

        Parameters
        ----------
        bus_rate : sequence of 3 floats
            Initial bus angular velocity in body axes [rad/s] (panels move with the bus).

        Examples
        --------
        >>> plant = Spacecraft()
        >>> plant.rest_state().velocities[plant.wheel_slice].round(4).tolist()  # x wheel bias
        [314.1593, 0.0, 0.0]
        """
        rate = np.asarray(bus_rate, dtype=float)
        if rate.shape != (3,) or not np.all(np.isfinite(rate)):
            raise ValueError(f"bus_rate must be 3 finite numbers [rad/s], got {bus_rate!r}")
        velocities = np.zeros(self.layout.size)
        velocities[_ANGLES] = rate
        velocities[self.wheel_slice] = [w.initial_speed for w in self.config.wheels]
        return PlantState(_readonly(np.zeros(self.layout.size)), _readonly(velocities),
                          _readonly(np.eye(3)), 0)

    def simulate(self, torque: np.ndarray, dt: float,
                 initial_state: PlantState | None = None,
                 feedback: Feedback | None = None,
                 monitor: StepMonitor | None = None,
                 noise_seed: Sequence[int] = (0,)) -> SimulationResult:
        """Simulate commanded wheel torques held over consecutive control periods.

        Parameters
        ----------
        torque : array_like, shape (N, 3)
            Commanded torque of wheels 0, 1, 2, held over period k = [k dt, (k+1) dt) [N m].
        dt : float
            Control period [s]; must equal ``config.control_period``.
        initial_state : PlantState, optional
            Start state (default :meth:`rest_state`), e.g. a previous result's ``final_state``.
        feedback : callable, optional
            A controller in the loop: called at the start of every period ``k`` as
            ``feedback(k, attitude, bus_rate)`` with the bus's body-to-inertial rotation
            (3, 3) and body rate (3,) [rad/s] at ``t = k dt``; the three torques it returns
            [N m] are added to ``torque[k]`` before the limits.
        monitor : callable, optional
            A sensor on the fine-rate bus: called before every integration step ``n`` (at
            ``t = n dt / substeps``, counted from ``initial_state``) as ``monitor(n, bus_rate)``
            (three plain floats [rad/s]),
            before the feedback of a period starting there, so an on-board gyro can be fed the
            same fine-rate samples as ``fine_bus_rate`` (all but the last) while the loop runs.
        noise_seed : sequence of int
            Seed of the wheels' motor torque noise (:class:`spacecraft.wheel.TorqueNoise`,
            indexed by the period count of the state, so pieces equal one call).

        Returns
        -------
        SimulationResult

        Raises
        ------
        ValueError
            For a torque array of the wrong shape or with non-finite entries, or a wrong dt.
        RuntimeError
            If the Exudyn solver fails or returns fewer steps than asked for.

        Examples
        --------
        >>> import numpy as np
        >>> plant = Spacecraft()
        >>> torque = np.zeros((40, 3)); torque[:, 0] = 1e-3
        >>> result = plant.simulate(torque, 0.05)
        >>> bool(result.bus_rate[-1, 0] < 0 < result.wheel_speed[-1, 0])  # reaction on the bus
        True
        """
        torque = self._check_torque(torque)
        period = self.config.control_period
        if not isinstance(dt, int | float | np.floating) or abs(dt - period) > 1e-12 * period:
            raise ValueError(f"dt must equal config.control_period {period!r} s, got {dt!r}")
        state = self.rest_state() if initial_state is None else self._check_state(initial_state)
        substeps = self.config.substeps
        steps = len(torque) * substeps
        system = build_tree_system(self.layout, state.base_rotation, state.coordinates,
                                   state.velocities)
        noise = None
        if any(self._noise_density):
            noise = TorqueNoise(self._noise_density, period, noise_seed).periods(
                state.period, state.period + len(torque)).tolist()
        controller = _PeriodController(self, system, torque, state, feedback, monitor, noise)
        solve_periods(system.mbs, controller, steps, self.config.integration_step)
        return self._result(system, controller, state)

    def _check_torque(self, torque: np.ndarray) -> np.ndarray:
        array = np.asarray(torque, dtype=float)
        if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] < 1:
            raise ValueError(f"torque must have shape (N, 3) with N >= 1, got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError("torque must be finite everywhere")
        return array

    def _check_state(self, state: PlantState) -> PlantState:
        if not isinstance(state, PlantState):
            raise ValueError(f"initial_state must be a PlantState, got {type(state).__name__}")
        n = self.layout.size
        parts = [np.asarray(part, dtype=float) for part in
                 (state.coordinates, state.velocities, state.base_rotation)]
        if parts[0].shape != (n,) or parts[1].shape != (n,) or parts[2].shape != (3, 3):
            raise ValueError(f"initial_state must hold {n} coordinates and velocities and a "
                             "3 x 3 base_rotation for this configuration")
        if not all(np.all(np.isfinite(part)) for part in parts):
            raise ValueError("initial_state must be finite everywhere")
        return PlantState(*(_readonly(part) for part in parts), int(state.period))

    def _result(self, system: TreeSystem, controller: _PeriodController,
                state: PlantState) -> SimulationResult:
        substeps = self.config.substeps
        periods = len(controller.torque)
        steps = periods * substeps
        step = self.config.integration_step
        q = recorded_steps(system.mbs, system.coordinate_sensor, steps, step)
        v = recorded_steps(system.mbs, system.velocity_sensor, steps, step)
        fine_rate = body_rate(q[:, _ANGLES], v[:, _ANGLES])
        rotations = np.repeat(state.base_rotation[None], steps + 1, axis=0)
        for step, rotation in controller.rezeros:
            rotations[step + 1:] = rotation
        rows = np.arange(1, periods + 1) * substeps
        attitude = np.einsum("kij,kjl->kil", rotations[rows], cardan_matrix(q[rows, _ANGLES]))
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise RuntimeError("Exudyn returned non-finite coordinates")
        final = PlantState(_readonly(system.mbs.systemData.GetODE2Coordinates()),
                           _readonly(system.mbs.systemData.GetODE2Coordinates_t()),
                           _readonly(controller.rotation), state.period + periods)
        dt = self.config.control_period
        fine = state.period * substeps + np.arange(steps + 1)
        return SimulationResult(
            t=(state.period + np.arange(1, periods + 1)) * dt,
            bus_rate=fine_rate[rows],
            wheel_speed=v[rows, self.wheel_slice],
            commanded_torque=np.array(controller.commands, dtype=float).reshape(periods, 3),
            applied_torque=np.array(controller.applied, dtype=float).reshape(periods, 3),
            attitude=attitude,
            fine_dt=self.config.integration_step,
            fine_t=fine * self.config.integration_step,
            fine_bus_rate=fine_rate,
            final_state=final,
        )
