"""Will the integrator follow the plant?  Stiffness and damping against the step size.

The plants are integrated with explicit fourth-order Runge-Kutta (``RK44``) at
``control_period / substeps``, and wheel friction is a torque held over each control period.
Both diverge when a configuration asks for a mode faster than the step can follow: a stiff
hinge on a tiny panel, a huge hinge or spring damper, a featherweight testbed block, a huge
viscous friction.  Exudyn then returned non-finite coordinates after the run had started.

:func:`spacecraft_step_check` and :func:`testbed_step_check` decide it before anything runs,
from the model itself: the linearised mass, stiffness and damping matrices of the very Exudyn
system the simulation builds (so every spring, damper and mass the model holds is covered,
whatever field sets it), whose eigenvalues ``lambda`` must satisfy ``|R(lambda h)| <= 1`` for
the RK4 amplification ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``; and the held friction
``w[k+1] = (1 - c T / I) w[k]`` which needs ``c T / I < 2``.  The error names the fields of
the element whose coordinate carries the fastest unstable mode and the ``substeps`` that
would do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from tomlconfig import ConfigError

__all__ = ["HELD_FRICTION_LIMIT", "fastest_unstable_mode", "friction_problem",
           "rk4_amplification", "spacecraft_step_check", "testbed_step_check"]

HELD_FRICTION_LIMIT = 2.0  # c T / I above which the held friction torque diverges
_GROWTH_TOLERANCE = 1e-9
_MAX_SUBSTEPS = 1000


def rk4_amplification(z: complex | np.ndarray) -> np.ndarray:
    """``|R(z)|`` of classical Runge-Kutta for ``y' = lambda y`` with ``z = lambda h``.

    Examples
    --------
    >>> [round(float(rk4_amplification(z)), 4) for z in (-1.0, -2.785, -3.0, 2.8j)]
    [0.375, 0.9996, 1.375, 0.9307]
    """
    z = np.asarray(z, dtype=complex)
    return np.abs(1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0)


def fastest_unstable_mode(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                          step: float) -> tuple[complex, int] | None:
    """The fastest eigenvalue RK4 at ``step`` cannot follow, and its dominant coordinate.

    Parameters
    ----------
    mass, stiffness, damping : ndarray, shape (n, n)
        ``M q'' + D q' + K q = 0``.
    step : float
        Integration step [s].

    Returns
    -------
    (complex, int) or None
        The eigenvalue [1/s] and the coordinate its mode moves most, or None if all are
        followed.

    Examples
    --------
    >>> m, k = np.eye(1), np.array([[1e6]])            # 159 Hz oscillator
    >>> fastest_unstable_mode(m, k, np.zeros((1, 1)), 1e-3) is None
    True
    >>> value, coordinate = fastest_unstable_mode(m, k, np.zeros((1, 1)), 1e-2)
    >>> round(abs(value)), coordinate
    (1000, 0)
    """
    n = mass.shape[0]
    try:
        inverse = np.linalg.inv(mass)
    except np.linalg.LinAlgError:
        return complex(np.inf), 0
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ stiffness, -inverse @ damping]])
    if not np.all(np.isfinite(a)):
        return complex(np.inf), 0
    values, vectors = np.linalg.eig(a)
    growth = rk4_amplification(values * step)
    unstable = np.flatnonzero(growth > 1.0 + _GROWTH_TOLERANCE)
    if unstable.size == 0:
        return None
    worst = unstable[np.argmax(np.abs(values[unstable]))]
    vector = vectors[:, worst]
    scale = max(abs(values[worst]), 1e-300)
    weight = np.abs(vector[:n]) + np.abs(vector[n:]) / scale
    return complex(values[worst]), int(np.argmax(weight))


def _substeps_needed(value: complex, period: float, substeps: int) -> str:
    for count in range(substeps, _MAX_SUBSTEPS + 1):
        if rk4_amplification(value * period / count) <= 1.0 + _GROWTH_TOLERANCE:
            return f", or raise substeps to >= {count}"
    return f" (no substeps <= {_MAX_SUBSTEPS} are enough)"


def _mode_problem(companions: str, value: complex, period: float, substeps: int) -> str:
    rate = abs(value)
    shown = "an infinitely fast mode" if not math.isfinite(rate) else (
        f"a mode at |lambda| = {rate:.3g} 1/s")
    return (f"with {companions} gives {shown} that RK4 integration at control_period / substeps = "
            f"{period / substeps:.3g} s cannot follow (|lambda| x step must stay below about "
            f"2.8): lower the stiffness or damping or raise the inertia"
            f"{_substeps_needed(value, period, substeps)}")


def friction_problem(viscous: float, inertia: float, period: float) -> str | None:
    """Why a viscous friction held over a control period diverges, or None if it does not.

    Examples
    --------
    >>> friction_problem(1e-6, 7.96e-5, 0.05) is None
    True
    >>> friction_problem(1e6, 7.96e-5, 0.05)  # doctest: +ELLIPSIS
    'with spin_inertia 7.96e-05 kg m^2 and control_period 0.05 s gives c T / I = 6.28e+08:...'
    """
    ratio = viscous * period / inertia
    if ratio < HELD_FRICTION_LIMIT:
        return None
    return (f"with spin_inertia {inertia:.3g} kg m^2 and control_period {period:g} s gives "
            f"c T / I = {ratio:.3g}: the friction torque held over a period reverses the "
            f"wheel and diverges; it must be < {HELD_FRICTION_LIMIT:g} I / T = "
            f"{HELD_FRICTION_LIMIT * inertia / period:.3g} N m s/rad")


def _check(matrices: Callable[[], Sequence[np.ndarray]], period: float, substeps: int,
           name_of: Callable[[int], tuple[str, str]]) -> None:
    value_coordinate = fastest_unstable_mode(*matrices(), period / substeps)
    if value_coordinate is not None:
        value, coordinate = value_coordinate
        field, companions = name_of(coordinate)
        raise ConfigError(field, _mode_problem(companions, value, period, substeps))


def spacecraft_step_check(config) -> None:
    """Raise ConfigError if the spacecraft's integration would diverge (see module text).

    Examples
    --------
    >>> from spacecraft.config import PanelConfig, SpacecraftConfig
    >>> spacecraft_step_check(SpacecraftConfig())
    >>> stiff = SpacecraftConfig(panels=(PanelConfig(hinge_damping=1e6),))
    >>> spacecraft_step_check(stiff)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: panels[0].hinge_damping with ... cannot follow ...
    """
    from spacecraft.exudyn_model import build_tree_system, exudyn_module, solver_settings
    from spacecraft.tree import tree_layout

    period = config.control_period
    for index, wheel in enumerate(config.wheels):
        problem = friction_problem(wheel.viscous_friction, wheel.spin_inertia, period)
        if problem:
            raise ConfigError(f"wheels[{index}].viscous_friction", problem)
    layout = tree_layout(config)

    def matrices() -> Sequence[np.ndarray]:
        system = build_tree_system(layout, record=False)
        return exudyn_module().ComputeLinearizedSystem(
            system.mbs, solver_settings(1, config.integration_step))

    def name_of(coordinate: int) -> tuple[str, str]:
        panel = coordinate - layout.panel_index
        if 0 <= panel < len(config.panels) and coordinate < layout.wheel_index:
            field = f"panels[{panel}].hinge_damping"
            return field, "hinge_stiffness and the panel's mass and size"
        wheel = coordinate - layout.wheel_index
        if 0 <= wheel < len(config.wheels):
            return f"wheels[{wheel}].spin_inertia", "the wheel's transverse inertia and mass"
        return "bus.mass", "the bus size and the panel hinges"

    _check(matrices, period, config.substeps, name_of)


def testbed_step_check(config) -> None:
    """Raise ConfigError if the testbed's integration would diverge (see module text).

    Examples
    --------
    >>> from spacecraft.testbed import TestbedConfig
    >>> testbed_step_check(TestbedConfig())
    >>> testbed_step_check(TestbedConfig(spring_damping=1e6))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: spring_damping with spring_stiffness ... cannot follow ...
    """
    from spacecraft.exudyn_model import exudyn_module, solver_settings
    from spacecraft.testbed.model import WHEEL_INDEX, build_testbed_system

    period = config.control_period
    problem = friction_problem(config.wheel.viscous_friction, config.wheel.spin_inertia, period)
    if problem:
        raise ConfigError("wheel.viscous_friction", problem)

    def matrices() -> Sequence[np.ndarray]:
        system = build_testbed_system(config, record=False)
        return exudyn_module().ComputeLinearizedSystem(
            system.mbs, solver_settings(1, config.integration_step))

    def name_of(coordinate: int) -> tuple[str, str]:
        if coordinate == WHEEL_INDEX:
            return "wheel.spin_inertia", "the wheel's other inertias"
        return "spring_damping", ("spring_stiffness and the block mass "
                                  "(density x block_size)")

    _check(matrices, period, config.substeps, name_of)
