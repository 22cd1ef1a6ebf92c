"""The simulated testbed experimenter and the testbed's truth (speed command to gyro angle).

Every experiment starts with the block at rest in its static equilibrium and the wheel
stopped; the gyro noise comes from a generator seeded with ``(seed, 1, iteration)``, so any
experiment can be run again alone and gives the same bits (what lets a campaign resume).

Pairing of samples, as for the spacecraft (:mod:`runs.experimenters.simulated`): ``u[k]`` is
the wheel speed commanded for ``[k T, (k+1) T)``; ``y[k]`` is the gyro's integrated angle read
at ``t = k T`` before ``u[k]`` is commanded, the sum of the delta angles up to ``k T`` (zero at
``t = 0``).
The measured wheel speed ``wheel_speed[k]`` is the tachometer reading at ``(k + 1) T``.

Truth (:func:`testbed_truth_response`): the closed speed loop
(:func:`spacecraft.testbed.speed_loop_model`, command to held torque) times the exact
held-torque-to-delta-angle response of the linearised block seen through the gyro
(:func:`runs.experimenters.truth.sampled_response`), summed into an angle:
``G = L(z) G_d(z) / (1 - z^-1)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gyro import Gyro, GyroConfig
from identification import Excitation, Experiment
from runs.experimenters.streams import GYRO_STREAM
from runs.experimenters.truth import sampled_response
from spacecraft import frequency_response, modes
from spacecraft.testbed import (
    Testbed,
    TestbedConfig,
    loop_torque_ratio,
    speed_loop_model,
    testbed_linear_model,
)

__all__ = ["TRANSIENT_MARGIN", "SimulatedTestbed", "TestbedMeasurement", "design_torque_limit",
           "testbed_truth_document", "testbed_truth_response"]

TRANSIENT_MARGIN = 1.1
"""Extra factor on the speed loop's steady-state torque overshoot for transients."""


def design_torque_limit(testbed: TestbedConfig) -> float:
    """Torque the excitation design may ask of the wheel, ``J_w |dw/dt|`` [N m].

    The wheel's torque limit divided by the loop's torque overshoot
    (:func:`spacecraft.testbed.loop_torque_ratio`) and :data:`TRANSIENT_MARGIN`, so that the
    speed loop stays below its limit; this is the ``torque_limit`` of a testbed campaign's
    :class:`identification.excitation.SpeedLimits`.

    Examples
    --------
    >>> round(design_torque_limit(TestbedConfig()), 5)
    0.00514
    """
    return testbed.wheel.torque_limit / (TRANSIENT_MARGIN * loop_torque_ratio(testbed))


@dataclass(frozen=True, eq=False)
class TestbedMeasurement:
    """What the testbed's data logger records for one speed-command profile.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Read-out times ``k T`` [s].
    angle : ndarray, shape (N,)
        Gyro integrated x angle read at ``t`` [rad].
    wheel_speed : ndarray, shape (N,)
        Measured wheel speed relative to the block at ``t + T`` [rad/s].
    metadata : dict
        Peaks of the wheel speed and torque, whether the loop hit its torque limit.

    Examples
    --------
    Two seconds of a zero speed command on the simulated testbed with a noiseless gyro: the
    block stays at rest.

    >>> quiet = GyroConfig(arw=0.0, bias_instability=0.0, rate_random_walk=0.0)
    >>> logged = SimulatedTestbed(TestbedConfig(), quiet, seed=0).measure(np.zeros(40), 1)
    >>> len(logged.t), logged.t[:2].tolist(), float(np.max(np.abs(logged.angle)))
    (40, [0.0, 0.05], 0.0)
    >>> logged.metadata["torque_limited"]
    False
    """

    __test__ = False  # not a pytest test class despite its name

    t: np.ndarray
    angle: np.ndarray
    wheel_speed: np.ndarray
    metadata: dict[str, Any]


class SimulatedTestbed:
    """Experimenter that runs each speed-command excitation on the simulated testbed.

    Parameters
    ----------
    testbed : TestbedConfig
    gyro : GyroConfig
        Its output rate must be ``1 / testbed.control_period``.
    seed : int
        Seed of the gyro noise of every experiment.

    Examples
    --------
    >>> from identification.excitation import SpeedLimits, dwell_chirp
    >>> quiet = GyroConfig(arw=0.0, bias_instability=0.0, rate_random_walk=0.0)
    >>> rig = SimulatedTestbed(TestbedConfig(), quiet, seed=0)
    >>> e = dwell_chirp((2.0, 2.5), 2.0, 0.05, SpeedLimits(0.007, 628.0, 7.96e-5))
    >>> experiment = rig.run(e)
    >>> len(experiment), float(experiment.y[0]), experiment.metadata["torque_limited"]
    (40, 0.0, False)
    """

    def __init__(self, testbed: TestbedConfig, gyro: GyroConfig, seed: int):
        if abs(gyro.output_rate * testbed.control_period - 1.0) > 1e-9:
            raise ValueError(f"gyro.output_rate must equal 1 / testbed.control_period = "
                             f"{1.0 / testbed.control_period:g} Hz, got {gyro.output_rate:g}")
        self.testbed = Testbed(testbed)
        self.gyro = gyro
        self.seed = seed

    def measure(self, command: np.ndarray, iteration: int) -> TestbedMeasurement:
        """Run one speed-command profile [rad/s] and return the logged angle and wheel speed."""
        config = self.testbed.config
        period = config.control_period
        result = self.testbed.simulate(command, period)
        gyro = Gyro(self.gyro, np.random.default_rng([self.seed, GYRO_STREAM, iteration]))
        # One control period of rest before t = 0 gives the sample read at t = 0.
        rest = np.repeat(result.fine_body_rate[:1], config.substeps, axis=0)
        measured = gyro.measure(np.vstack([rest, result.fine_body_rate]), result.fine_dt)
        delta = measured.delta_angle[: len(result.t), 0]
        limit = config.wheel.torque_limit
        metadata = {
            "iteration": int(iteration),
            # the command is the designed profile: the gyro's noise never reaches it
            "open_loop": True,
            "max_wheel_speed": float(np.max(np.abs(result.wheel_speed))),
            "max_applied_torque": float(np.max(np.abs(result.torque))),
            "torque_limited": bool(np.any(np.abs(result.torque) >= limit * (1.0 - 1e-12))),
            "max_body_rate": float(np.max(np.abs(result.body_rate))),
        }
        return TestbedMeasurement(result.t - period, np.cumsum(delta), result.wheel_speed,
                                  metadata)

    def run(self, excitation: Excitation) -> Experiment:
        """Apply the excitation as the wheel speed command; return command and gyro angle."""
        period = self.testbed.config.control_period
        if abs(excitation.dt - period) > 1e-12 * period:
            raise ValueError(f"excitation dt {excitation.dt} s must equal the control period "
                             f"{period} s")
        iteration = int(excitation.metadata.get("iteration", 0))
        logged = self.measure(excitation.u, iteration)
        return Experiment(excitation.u, logged.angle, period,
                          name=f"{iteration:02d} {excitation.kind}", metadata=logged.metadata)


def testbed_truth_response(testbed: TestbedConfig, gyro: GyroConfig, f_hz: Any) -> np.ndarray:
    """Exact linear response from commanded wheel speed ``u[k]`` to the gyro angle ``y[k]``.

    Parameters
    ----------
    testbed : TestbedConfig
    gyro : GyroConfig
    f_hz : array_like
        Frequencies [Hz], 0 < f < 1 / (2 T).

    Returns
    -------
    ndarray of complex
        [rad per rad/s].

    Examples
    --------
    >>> g = testbed_truth_response(TestbedConfig(), GyroConfig(), [0.01, 0.1])
    >>> bool(abs(g[0]) < abs(g[1]) / 5)  # the zero at DC
    True
    """
    period = testbed.control_period
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    loop = frequency_response(speed_loop_model(testbed), f)
    delta = sampled_response(testbed_linear_model(testbed), gyro, period, f)
    return loop * delta / (1.0 - np.exp(-2j * np.pi * f * period))


def testbed_truth_document(testbed: TestbedConfig, gyro: GyroConfig,
                           band_hz: tuple[float, float], points: int = 600) -> dict[str, Any]:
    """``truth.json`` of a testbed campaign: the truth response and the block's flexible modes.

    The modes are those of the linearised block driven by wheel torque (the pendulum and
    rocking modes and the zero between them); closing the speed loop moves them by less than
    0.1 % for the default testbed.

    Examples
    --------
    >>> doc = testbed_truth_document(TestbedConfig(), GyroConfig(), (0.5, 8.0), points=5)
    >>> [round(m["frequency_hz"], 2) for m in doc["modes"]]
    [2.0, 6.0, 2.16]
    """
    period = testbed.control_period
    f_hz = np.geomspace(band_hz[0] / 5.0, 0.99 * 0.5 / period, points)
    response = testbed_truth_response(testbed, gyro, f_hz)
    return {
        "description": "testbed: closed speed loop x Exudyn block model linearised about its "
                       "static equilibrium, sampled through the gyro and integrated to angle",
        "f_hz": f_hz,
        "re": response.real,
        "im": response.imag,
        "modes": [{"kind": m.kind, "frequency_hz": m.frequency_hz, "damping": m.damping,
                   "frequency_sd_hz": 0.0, "damping_sd": 0.0}
                  for m in modes(testbed_linear_model(testbed))],
    }
