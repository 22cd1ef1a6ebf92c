"""Linear models of the testbed: motor torque to block roll rate, and the closed speed loop.

* :func:`linearized_plant` linearises the Exudyn model of :mod:`spacecraft.testbed.model` about
  its static equilibrium (``exudyn.ComputeLinearizedSystem``: ``M q'' + D q' + K q = b u``,
  gravity and the springs' pre-load included) and keeps the minimal part
  (:func:`spacecraft.linear.minimal_part`) from motor torque to (block x-rate, wheel speed
  relative to the block).
* :func:`testbed_linear_model` is its first output alone: torque to x-rate, whose flexible
  poles are the pendulum (~2 Hz) and rocking (~6 Hz) modes; :func:`spacecraft.linear.modes`
  reads them.
* :func:`speed_loop_model` closes the discrete PI speed loop around the zero-order-hold
  discretisation of the plant: the torque ``u[k]`` held over period ``k`` as a function of
  the commanded speed ``r[k]``, with the speed measured at ``t = k T``.  The response from
  commanded speed to gyro angle is this times the torque-to-angle response (see
  :mod:`runs.experimenters.testbed`); it has a zero at DC, since a constant wheel speed exerts
  no torque.

Examples
--------
>>> from spacecraft.linear import modes
>>> [(m.kind, round(m.frequency_hz, 2)) for m in modes(testbed_linear_model())]
[('pole', 2.0), ('pole', 6.0), ('zero', 2.16)]
"""

from __future__ import annotations

import control
import numpy as np

from spacecraft.exudyn_model import exudyn_module, solver_settings
from spacecraft.linear import minimal_part
from spacecraft.testbed.config import TestbedConfig
from spacecraft.testbed.model import WHEEL_INDEX, build_testbed_system
from spacecraft.testbed.speed_loop import SpeedLoop

__all__ = ["linearized_plant", "loop_torque_ratio", "speed_loop_model", "testbed_linear_model"]

_ROLL_RATE = 3


def linearized_plant(config: TestbedConfig | None = None) -> control.StateSpace:
    """Exudyn model linearised about rest: torque to (x-rate, wheel speed), continuous time.

    Parameters
    ----------
    config : TestbedConfig, optional
        Defaults to ``TestbedConfig()``.

    Returns
    -------
    control.StateSpace
        One input (motor torque [N m]), two outputs (block x-rate and wheel speed relative to
        the block [rad/s]), minimal.

    Examples
    --------
    >>> plant = linearized_plant()
    >>> plant.ninputs, plant.noutputs, plant.nstates
    (1, 2, 5)
    """
    config = TestbedConfig() if config is None else config
    system = build_testbed_system(config, record=False)
    mass, stiffness, damping = exudyn_module().ComputeLinearizedSystem(
        system.mbs, solver_settings(1, config.integration_step))
    n = mass.shape[0]
    inverse = np.linalg.inv(mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ stiffness, -inverse @ damping]])
    force = np.zeros((n, 1))
    force[WHEEL_INDEX, 0] = 1.0
    b = np.vstack([np.zeros((n, 1)), inverse @ force])
    c = np.zeros((2, 2 * n))
    c[0, n + _ROLL_RATE] = 1.0
    c[1, n + WHEEL_INDEX] = 1.0
    a, b, c = minimal_part(a, b, c)
    return control.ss(a, b, c, np.zeros((2, 1)))


def testbed_linear_model(config: TestbedConfig | None = None) -> control.StateSpace:
    """Motor torque [N m] to block x-rate [rad/s], continuous time, minimal.

    Examples
    --------
    >>> testbed_linear_model().nstates
    4
    """
    plant = linearized_plant(config)
    a, b, c = minimal_part(plant.A, plant.B, plant.C[:1])
    return control.ss(a, b, c, np.zeros((1, 1)))


def speed_loop_model(config: TestbedConfig | None = None) -> control.StateSpace:
    """Discrete closed speed loop: commanded speed ``r[k]`` [rad/s] to held torque ``u[k]`` [N m].

    States: the plant's zero-order-hold states at ``t = k T`` and the loop's integral.
    ``u[k] = Kp (r[k] - w[k]) + I[k]``, ``I[k+1] = I[k] + Ki T (r[k] - w[k])`` with ``w[k]``
    the wheel speed at ``k T``.  Valid while the torque stays below its limit.

    Examples
    --------
    >>> loop = speed_loop_model()
    >>> loop.dt, bool(np.all(np.abs(loop.poles()) < 1.0))
    (0.05, True)
    """
    config = TestbedConfig() if config is None else config
    period = config.control_period
    plant = control.c2d(linearized_plant(config), period, method="zoh")
    phi, gamma, wheel = plant.A, plant.B, plant.C[1:2]
    pi = SpeedLoop(config.speed_gain, config.speed_integral_gain, config.wheel.torque_limit,
                   period).linear()
    kp, ki_t = float(pi.D[0, 0]), float(pi.B[0, 0])
    a = np.block([[phi - kp * gamma @ wheel, gamma], [-ki_t * wheel, np.ones((1, 1))]])
    b = np.vstack([kp * gamma, [[ki_t]]])
    c = np.hstack([-kp * wheel, np.ones((1, 1))])
    return control.ss(a, b, c, np.array([[kp]]), period)


def loop_torque_ratio(config: TestbedConfig | None = None, points: int = 2000) -> float:
    """Peak over frequency of the loop's torque per sine command over ``J_w 2 pi f``.

    An excitation that keeps ``J_w |dw/dt|`` below ``torque_limit / ratio`` keeps the speed
    loop's torque (whose PI overshoot makes it larger than the wheel's own ``J_w dw/dt``
    around the loop bandwidth) below the limit in steady state.

    Examples
    --------
    >>> round(loop_torque_ratio(), 2)
    1.24
    """
    config = TestbedConfig() if config is None else config
    loop = speed_loop_model(config)
    f = np.geomspace(1e-3, 0.999 * 0.5 / config.control_period, points)
    response = np.abs(np.asarray(loop.horner(np.exp(2j * np.pi * f * loop.dt))).ravel())
    return float(np.max(response / (config.wheel.spin_inertia * 2.0 * np.pi * f)))
