"""The on-board attitude loop on the simulated plant: sensors, attitude determination, controller.

Every control period ``k`` (``t_k = k T``) the flight software, like the one on board,

1. reads the attitude it knows at ``t_k`` (``attitude_determination = "truth"``: the plant's
   state; ``"mekf"``: the filter's estimate, see :mod:`acs.mekf`),
2. asks the controller for a wheel command from the attitude relative to the reference
   (``R_ref(t_k)^T R``, whose rotation vector is minus the ``dtheta`` from ``R`` to the
   target, docs/conventions.md#attitude) and the body rate,
3. holds that command over the NEXT period (one period of computational delay: the loop is
   ``L(z) = z^-1 C(z) P(z)``); the excitation of period ``k`` is added to the command decided
   at ``t_(k-1)``.

The gyro that the identification reads is the same gyro (its delta angle ``k`` is the angle
turned over ``[t_(k-1), t_k]``, read at ``t_k``), and the record's identification input is the
torque the wheel applied.

Examples
--------
A 2 s hold from rest with the truth attitude: nothing moves, nothing is commanded.

>>> from acs import AttitudeHold
>>> from runs.study import StudyConfig
>>> hold = AttitudeHold(inertia=0.57, bandwidth_hz=0.01)
>>> truth = StudyConfig.from_dict({"run": {"attitude_determination": "truth"}})
>>> result = simulate_closed_loop(truth, hold, 2.0)
>>> result.t[:3].tolist(), result.attitude.shape, float(abs(result.commanded_torque).max())
([0.0, 0.05, 0.1], (40, 3, 3), 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from acs import Mekf, StarTracker, StarTrackerConfig
from acs.kernels import rotated_by
from acs.rotations import (
    check_rotation,
    matrices_from_quaternions,
    matrix_from_quaternion,
    multiply,
    quaternion_from_matrix,
    quaternion_from_vector,
    rotation_vectors,
)
from acs.sensor_delay import carried_covariance, carry_rate
from acs.star_tracker import Fix
from gyro import Gyro, GyroConfig, noise_densities
from gyro.stream import GyroStream, drift_angles
from identification import Excitation
from runs.experimenters.streams import FLIGHT_WHEEL_STREAM, GYRO_STREAM, TRACKER_STREAM
from spacecraft import Spacecraft

__all__ = ["ClosedLoopResult", "Controller", "Reference", "filter_noise", "flight_arrays", "fly",
           "simulate_closed_loop", "true_bias"]

Controller = Callable[[int, np.ndarray, np.ndarray], Sequence[float]]
"""``controller(period, attitude (3, 3) body->target, rate (3,) [rad/s]) -> 3 torques [N m]``."""

Reference = np.ndarray | Callable[[float], np.ndarray]
"""A body-to-inertial target attitude (3, 3), or a function of time [s] returning one."""

INITIAL_ATTITUDE_SIGMA = 1e-3  # rad: the filter's initial attitude error (one rough fix)
INITIAL_BIAS_SIGMA = 5e-5      # rad/s (10 deg/h): the filter's initial bias uncertainty


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """One closed-loop run, sampled at the start of every control period (``t_k = k T``).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Period start times [s].
    attitude, estimated_attitude, reference : ndarray, shape (N, 3, 3)
        True, estimated (what the controller used) and target body-to-inertial attitude.
    covariance : ndarray, shape (N, 6, 6)
        Covariance of the estimate's errors (attitude ``dtheta`` [rad^2], gyro bias
        [(rad/s)^2]): the filter's, carried with the estimate over the gyro's delay
        (:func:`acs.sensor_delay.carried_covariance`); zero with
        ``attitude_determination = "truth"``.
    rate, estimated_rate : ndarray, shape (N, 3)
        True bus rate at ``t_k`` and the rate given to the controller [rad/s].
    bias_estimate, true_bias : ndarray, shape (N, 3)
        Estimated gyro bias and the simulated one (constant bias plus bias instability and
        rate random walk, averaged over the gyro period ending at ``t_k``) [rad/s].
    delta_angle : ndarray, shape (N, 3)
        Gyro output read at ``t_k``: the angle turned over ``[t_(k-1), t_k]`` [rad].
    commanded_torque, applied_torque : ndarray, shape (N, 3)
        Wheel torque commanded for period ``k`` (excitation plus the controller's command
        decided at ``t_(k-1)``) and the torque the wheels applied over it [N m].
    wheel_momentum : ndarray, shape (N, 3)
        Wheel spin inertia times wheel speed relative to the bus at ``t_k`` [N m s].
    attitude_determination : str
        ``"truth"`` or ``"mekf"``.

    Examples
    --------
    >>> from acs import AttitudeHold
    >>> from runs.study import StudyConfig
    >>> run = simulate_closed_loop(StudyConfig(), AttitudeHold(0.57, 0.01), 0.5)  # MEKF
    >>> run.knowledge_error.shape, bool(np.abs(run.knowledge_error).max() < 3e-3)
    ((10, 3), True)
    """

    t: np.ndarray
    attitude: np.ndarray
    estimated_attitude: np.ndarray
    reference: np.ndarray
    covariance: np.ndarray
    rate: np.ndarray
    estimated_rate: np.ndarray
    bias_estimate: np.ndarray
    true_bias: np.ndarray
    delta_angle: np.ndarray
    commanded_torque: np.ndarray
    applied_torque: np.ndarray
    wheel_momentum: np.ndarray
    attitude_determination: str

    @property
    def knowledge_error(self) -> np.ndarray:
        """Body-axis rotation vector ``dtheta`` with ``R_true = R_est expm([dtheta x])`` [rad]."""
        return rotation_vectors(np.einsum("kji,kjl->kil", self.estimated_attitude,
                                          self.attitude))

    @property
    def pointing_error(self) -> np.ndarray:
        """Body-axis rotation vector from the true attitude to the target [rad]."""
        return rotation_vectors(np.einsum("kji,kjl->kil", self.attitude, self.reference))


def flight_arrays(flight: ClosedLoopResult) -> dict[str, np.ndarray]:
    """What a run folder keeps of a closed-loop experiment (``attitude/NN.npz``).

    The estimate and its error against truth, the filter's sigmas, bias estimate and true
    bias, pointing error, torques and wheel momentum, all at the period starts ``t``.

    Examples
    --------
    >>> from acs import AttitudeHold
    >>> from runs.study import StudyConfig
    >>> run = simulate_closed_loop(StudyConfig(), AttitudeHold(0.57, 0.01), 0.5)
    >>> sorted(flight_arrays(run))  # doctest: +NORMALIZE_WHITESPACE
    ['applied_torque', 'attitude_sigma', 'bias_estimate', 'bias_sigma', 'commanded_torque',
     'estimated_attitude', 'knowledge_error', 'pointing_error', 't', 'true_bias',
     'wheel_momentum']
    """
    sigma = np.sqrt(np.diagonal(flight.covariance, axis1=1, axis2=2))
    return {"t": flight.t, "estimated_attitude": flight.estimated_attitude,
            "knowledge_error": flight.knowledge_error, "pointing_error": flight.pointing_error,
            "attitude_sigma": sigma[:, :3], "bias_sigma": sigma[:, 3:],
            "bias_estimate": flight.bias_estimate, "true_bias": flight.true_bias,
            "commanded_torque": flight.commanded_torque,
            "applied_torque": flight.applied_torque, "wheel_momentum": flight.wheel_momentum}


def true_bias(config: GyroConfig, rng_seed: Sequence[int], count: int) -> np.ndarray:
    """The slowly varying part of a gyro's error, as the gyro with that seed would add it.

    A gyro built from ``numpy.random.default_rng(rng_seed)`` draws its white noise, bias
    instability and rate random walk from three independent child streams, so the same seed
    with the angle random walk switched off (and no quantization) reproduces the gyro's
    constant bias plus its bias instability and rate random walk exactly, averaged over each
    output period the way the gyro averages a rate.

    Parameters
    ----------
    config : GyroConfig
    rng_seed : sequence of int
        The seed the measuring gyro's generator was built from.
    count : int
        Number of output periods (the first ``count`` outputs of a record fed one output
        period of rest first, as :func:`simulate_closed_loop` does).

    Returns
    -------
    ndarray, shape (count, 3)
        Bias [rad/s] of outputs ``0 .. count - 1``.

    Examples
    --------
    >>> bias = true_bias(GyroConfig(bias=(0.1, 0.0, 0.0), bias_instability=0.0), [0, 1], 4)
    >>> (bias[:, 0] * 180 / np.pi).round(12).tolist()
    [0.1, 0.1, 0.1, 0.1]
    """
    dt = 1.0 / config.resolved().output_rate
    return drift_angles(config, np.random.default_rng(list(rng_seed)), count) / dt


@dataclass
class _Log:
    """What the flight loop records at each period start (lists of rows)."""

    attitude: list
    estimated_attitude: list
    reference: list
    rate: list
    estimated_rate: list
    bias_estimate: list


class _TruthLoop:
    """The flight loop's feedback with ideal attitude determination (the plant's state)."""

    def __init__(self, controller: Controller, reference: Callable[[float], np.ndarray],
                 period: float):
        self.controller = controller
        self.reference = reference
        self.period = period
        self.held = [0.0, 0.0, 0.0]
        self.log = _Log([], [], [], [], [], [])

    def __call__(self, period: int, attitude: np.ndarray, rate: np.ndarray) -> list[float]:
        target = self.reference(period * self.period)
        self._record(attitude, rate, attitude, rate, (0.0, 0.0, 0.0), target)
        applied, self.held = self.held, [float(c) for c in
                                         self.controller(period, target.T @ attitude, rate)]
        return applied

    def _record(self, attitude, rate, estimate, estimated_rate, bias, target):
        log = self.log
        log.attitude.append(attitude)
        log.rate.append(rate)
        log.estimated_attitude.append(estimate)
        log.estimated_rate.append(estimated_rate)
        log.bias_estimate.append(bias)
        log.reference.append(target)


class _MekfLoop(_TruthLoop):
    """The flight loop's feedback on the MEKF: gyro fed the fine-rate bus, star tracker fixes.

    Used as both the plant's ``monitor`` (every integration step's bus rate goes to the gyro)
    and its ``feedback`` (at each period start: the gyro's delta angle of the last period
    propagates the filter, due fixes update it, the controller acts on the estimate).

    The gyro's filter delays its delta angles by ``gyro.delay`` (31.5 ms for the G364's paired
    moving average at 20 Sps), so the filter runs on the gyro's clock: its state after delta
    angle ``k`` is the attitude at ``t_k - delay``, a fix tagged ``t_s`` is used once the
    filter has reached ``t_s``, and the attitude given to the controller (and recorded) is the
    filter's, carried forward over ``delay`` at the rate extrapolated from the last two gyro
    periods (:mod:`acs.sensor_delay`, which also gives the covariance of the carried estimate).
    The controller's rate is the bias-corrected mean rate of the last gyro period.

    The loop runs between two Exudyn integrations every period, so it keeps its per-period
    Python work small: the fine-rate samples of a period are gathered in one list handed to
    the gyro in one step, and the tracker is asked only when its next fix is due.
    """

    def __init__(self, controller: Controller, reference: Callable[[float], np.ndarray],
                 period: float, gyro: GyroStream, tracker: StarTracker, mekf: Mekf,
                 substeps: int):
        super().__init__(controller, reference, period)
        self.gyro = gyro
        self.tracker = tracker
        self.mekf = mekf
        self.substeps = substeps
        self.delay = gyro.delay
        self.rates: list[list[float]] = []  # this period's fine-rate samples, so far
        self.delta_angles: list[tuple[float, float, float]] = []
        self.carried_rates: list[tuple[float, float, float]] = []
        self.previous_rate: tuple[float, float, float] | None = None
        self.pending: list[Fix] = []
        self.next_fix = tracker.next_time - 1e-9  # the first period start that takes a fix
        self.target: np.ndarray | None = None
        self.target_inverse = (0.0, 0.0, 0.0, 1.0)

    def monitor(self, step: int, rate: list[float]) -> None:
        if step == 0:  # one period of rest before t = 0 gives the gyro's sample at t = 0
            self.rates.extend([rate] * self.substeps)
        self.rates.append(rate)

    def __call__(self, period: int, attitude: np.ndarray, rate: np.ndarray) -> list[float]:
        T = self.period
        t = period * T
        rates = self.rates
        dx, dy, dz = delta = self.gyro.step(rates)[0]
        rates.clear()  # the stream keeps what it still needs of them
        self.delta_angles.append((dx, dy, dz))  # tuples of floats leave the collector's lists
        mekf = self.mekf
        mekf.propagate(delta, T)
        if t >= self.next_fix:
            tracker = self.tracker
            fix = tracker.take(t, attitude)
            self.next_fix = tracker.next_time - 1e-9
            if fix is not None:
                self.pending.append(fix)
        pending = self.pending
        while pending and pending[0].arrival <= t + 1e-9 and pending[0].t <= mekf.t + 1e-9:
            fix = pending.pop(0)
            mekf.update(fix.attitude, fix.covariance, fix.t)
        quaternion, bias = mekf.estimate
        bx, by, bz = bias
        mean_rate = (dx / T - bx, dy / T - by, dz / T - bz)
        carried = carry_rate(mean_rate, self.previous_rate or mean_rate, T, self.delay)
        self.previous_rate = mean_rate
        self.carried_rates.append(carried)
        d = self.delay
        estimate = rotated_by(quaternion, (carried[0] * d, carried[1] * d, carried[2] * d))
        target = self.reference(t)
        if target is not self.target:  # a fixed reference is the same array every period
            self.target, self.target_inverse = target, _inverse(quaternion_from_matrix(target))
        self._record(attitude, rate, estimate, mean_rate, bias, target)
        applied, self.held = self.held, [float(c) for c in self.controller(
            period, matrix_from_quaternion(multiply(self.target_inverse, estimate)),
            np.array(mean_rate))]
        return applied


def _inverse(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    return (-q[0], -q[1], -q[2], q[3])


def filter_noise(gyro: GyroConfig) -> tuple[float, float]:
    """The MEKF's gyro noise for a gyro config: ARW [rad/sqrt(s)], RRW [rad/s^1.5].

    The filter's bias model is a random walk; the gyro's bias instability (a bank of
    Gauss-Markov processes, :func:`gyro.noise.flicker_bank`) is given to it as the rate random
    walk whose Allan deviation ``K sqrt(tau / 3)`` equals the flicker plateau ``0.664 B`` at the
    plateau's start ``flicker_tau_min`` (the shortest time over which the bias wanders by B:
    a filter tuned so keeps tracking it), added in quadrature to the gyro's own RRW.

    Examples
    --------
    >>> arw, rrw = filter_noise(GyroConfig())
    >>> f"{arw:.4e} {rrw:.3e}"
    '2.6180e-05 3.879e-06'
    """
    arw, bias_instability, rrw = noise_densities(gyro)
    flicker = 0.664 * bias_instability * math.sqrt(3.0 / gyro.flicker_tau_min)
    return arw, math.hypot(rrw, flicker)


def _reference_function(reference: Reference | None) -> Callable[[float], np.ndarray]:
    if reference is None:
        identity = np.eye(3)
        return lambda t: identity
    if callable(reference):
        def checked(t: float) -> np.ndarray:
            return check_rotation(reference(t), f"reference({t:g})")
        return checked
    fixed = check_rotation(reference, "reference")
    return lambda t: fixed


def _torque_record(excitation: Excitation | np.ndarray | None, periods: int, dt: float,
                   axis: int) -> np.ndarray:
    torque = np.zeros((periods, 3))
    if excitation is None:
        return torque
    if isinstance(excitation, Excitation):
        if abs(excitation.dt - dt) > 1e-12 * dt:
            raise ValueError(f"excitation dt {excitation.dt} s must equal the control period "
                             f"{dt} s")
        values = np.asarray(excitation.u, dtype=float)[:, None] * np.eye(3)[axis]
    else:
        values = np.asarray(excitation, dtype=float)
        if values.ndim == 1:
            values = values[:, None] * np.eye(3)[axis]
    if values.ndim != 2 or values.shape[1] != 3 or len(values) > periods:
        raise ValueError(f"excitation must be an Excitation or (n,) / (n, 3) torques with "
                         f"n <= {periods} periods, got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError("excitation must be finite everywhere")
    torque[: len(values)] = values
    return torque


def simulate_closed_loop(study, controller: Controller, duration_s: float, *,
                         reference: Reference | None = None, seed: int | None = None,
                         excitation: Excitation | np.ndarray | None = None,
                         iteration: int = 0) -> ClosedLoopResult:
    """Fly the study's spacecraft from rest under ``controller`` for ``duration_s`` seconds.

    Parameters
    ----------
    study : runs.study.StudyConfig
        The spacecraft, gyro, star tracker and run settings; ``run.attitude_determination``
        says whether the controller sees the MEKF's estimate or the truth.
    controller : callable
        ``controller(period, attitude, rate) -> 3 wheel torques [N m]`` (the signature of
        :class:`acs.AttitudeHold`): ``attitude`` is the body-to-target rotation
        ``R_ref^T R`` it must drive to identity, ``rate`` the body rate [rad/s].
    duration_s : float
        Length of the run [s]: ``round(duration_s / T)`` control periods.
    reference : (3, 3) array or callable of t, optional
        Target body-to-inertial attitude (default: the initial attitude, identity).
    seed : int, optional
        Seed of the sensors' noise (default ``study.run.seed``).
    excitation : Excitation or array, optional
        Torque added to the command of each period from ``t = 0`` on: an
        :class:`identification.Excitation` (on the x wheel) or an (n,) x-wheel / (n, 3)
        array [N m], n at most the number of periods.
    iteration : int
        Third word of the sensors' seed sequence ``(seed, stream, iteration)`` (a campaign
        passes its iteration so each experiment has its own noise).

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    ValueError
        For a duration shorter than one period, a reference that is not a rotation, or an
        excitation of the wrong shape or period.

    Examples
    --------
    >>> from acs import AttitudeHold
    >>> from runs.study import StudyConfig
    >>> roll = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # 90 deg
    >>> truth = StudyConfig.from_dict({"run": {"attitude_determination": "truth"}})
    >>> run = simulate_closed_loop(truth, AttitudeHold(0.57, 0.01), 0.2, reference=roll)
    >>> run.commanded_torque[:2, 0].round(6).tolist()  # one period of delay, J w^2 (-pi / 2)
    [0.0, -0.003535]
    """
    period = study.spacecraft.control_period
    if not (isinstance(duration_s, int | float) and math.isfinite(duration_s)
            and duration_s >= period):
        raise ValueError(f"duration_s must be a finite number >= one control period "
                         f"({period} s), got {duration_s!r}")
    periods = round(duration_s / period)
    torque = _torque_record(excitation, periods, period, 0)
    seed = study.run.seed if seed is None else seed
    return fly(Spacecraft(study.spacecraft), study.gyro, study.star_tracker,
               study.run.attitude_determination, controller, torque, [seed, iteration],
               reference)


def fly(plant: Spacecraft, gyro: GyroConfig, tracker: StarTrackerConfig, determination: str,
        controller: Controller, torque: np.ndarray, seed: Sequence[int],
        reference: Reference | None = None) -> ClosedLoopResult:
    """Run the flight loop on a plant from rest: the core of :func:`simulate_closed_loop`.

    Parameters
    ----------
    plant : spacecraft.Spacecraft
    gyro : GyroConfig
    tracker : acs.StarTrackerConfig
    determination : {"mekf", "truth"}
    controller : callable
    torque : ndarray, shape (N, 3)
        Excitation torque of each period [N m].
    seed : sequence of int
        ``(seed, iteration, ...)``: the gyro draws from ``(seed, 1, iteration, ...)``, the
        star tracker and the filter's initial error from ``(seed, 2, iteration, ...)``, the
        wheels' torque noise from ``(seed, 3, iteration, ...)`` (a campaign on the y or z axis
        adds the axis, so that each axis has its own noise; :mod:`runs.experimenters.streams`).
    reference : optional
        As in :func:`simulate_closed_loop`.

    Returns
    -------
    ClosedLoopResult

    Examples
    --------
    >>> from acs import AttitudeHold
    >>> from spacecraft import SpacecraftConfig
    >>> run = fly(Spacecraft(), GyroConfig(), StarTrackerConfig(), "mekf",
    ...           AttitudeHold(0.57, 0.01), np.zeros((100, 3)), [0, 0])
    >>> bool(np.max(np.abs(run.knowledge_error)) < 3 * INITIAL_ATTITUDE_SIGMA)
    True
    """
    if determination not in ("mekf", "truth"):
        raise ValueError(f"determination must be 'mekf' or 'truth', got {determination!r}")
    period = plant.config.control_period
    periods = len(torque)
    gyro_seed = [seed[0], GYRO_STREAM, *seed[1:]]
    wheel_seed = (seed[0], FLIGHT_WHEEL_STREAM, *seed[1:])
    target = _reference_function(reference)
    if determination == "truth":
        loop = _TruthLoop(controller, target, period)
        result = plant.simulate(torque, period, feedback=loop, noise_seed=wheel_seed)
        rest = np.repeat(result.fine_bus_rate[:1], plant.config.substeps, axis=0)
        delta = Gyro(gyro, np.random.default_rng(gyro_seed)).measure(
            np.vstack([rest, result.fine_bus_rate]), result.fine_dt).delta_angle[:periods]
        covariance = np.zeros((periods, 6, 6))
        bias = true_bias(gyro, gyro_seed, periods)
    else:
        rng = np.random.default_rng([seed[0], TRACKER_STREAM, *seed[1:]])
        error = rng.normal(scale=INITIAL_ATTITUDE_SIGMA, size=3)
        start = matrix_from_quaternion(quaternion_from_vector(error))
        arw, rrw = filter_noise(gyro.resolved())
        stream = GyroStream(gyro, np.random.default_rng(gyro_seed), plant.config.integration_step,
                            periods)
        mekf = Mekf(start, arw, rrw, initial_attitude_sigma=INITIAL_ATTITUDE_SIGMA,
                    initial_bias_sigma=INITIAL_BIAS_SIGMA, t0=-period - stream.delay,
                    max_latency_s=tracker.latency_s + 2 * period, record_covariance=True)
        loop = _MekfLoop(controller, target, period, stream, StarTracker(tracker, rng), mekf,
                         plant.config.substeps)
        result = plant.simulate(torque, period, feedback=loop, monitor=loop.monitor,
                                noise_seed=wheel_seed)
        delta = np.array(loop.delta_angles)
        loop.log.estimated_attitude = matrices_from_quaternions(
            np.array(loop.log.estimated_attitude))
        covariance = carried_covariance(
            mekf.covariance_record, np.array(loop.carried_rates), np.array(loop.log.estimated_rate),
            period, stream.delay, arw, rrw)
        bias = stream.bias_record
    return _result(loop.log, result, plant, delta, covariance, bias, determination)


def _result(log: _Log, result, plant: Spacecraft, delta: np.ndarray, covariance: np.ndarray,
            bias: np.ndarray, determination: str) -> ClosedLoopResult:
    spin = np.array([w.spin_inertia for w in plant.config.wheels])
    speed = np.vstack([plant.rest_state().velocities[plant.wheel_slice][None],
                       result.wheel_speed[:-1]])
    periods = len(result.t)
    return ClosedLoopResult(
        t=np.arange(periods) * plant.config.control_period,
        attitude=np.array(log.attitude),
        estimated_attitude=np.array(log.estimated_attitude),
        reference=np.array(log.reference),
        covariance=covariance,
        rate=np.array(log.rate),
        estimated_rate=np.array(log.estimated_rate),
        bias_estimate=np.array(log.bias_estimate),
        true_bias=bias,
        delta_angle=delta,
        commanded_torque=result.commanded_torque,
        applied_torque=result.applied_torque,
        wheel_momentum=speed * spin,
        attitude_determination=determination,
    )
