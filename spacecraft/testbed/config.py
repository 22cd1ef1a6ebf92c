"""Validated, frozen configuration of the reaction-wheel testbed (mass, springs, wheel, loop).

An aluminium block hung from two crossbeams by four helical springs, the reaction wheel on its
top face (spin axis x), the gyro on the bottom; body axes at the block's centre, z up.  The
default springs give a pendulum mode at 2 Hz and a rocking mode at 6 Hz, the damper 2 % of
critical damping in bounce, and the discrete PI speed loop a 2 Hz loop for the default wheel.
Derived defaults are numbers: changing the block does not re-derive the springs.

Notes
-----
The roll-sway stiffness and mass matrices the defaults solve:
docs/plant.md#the-laboratory-testbed-spacecrafttestbed.

Examples
--------
>>> config = TestbedConfig()
>>> round(config.block_mass, 3), round(config.spring_length, 4), round(config.spring_stiffness, 1)
(5.4, 0.0534, 648.8)
>>> TestbedConfig.from_dict({"spring_stiffness": 0})
Traceback (most recent call last):
...
tomlconfig.errors.ConfigError: spring_stiffness must be > 0, got 0.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacecraft.config import WheelConfig
from spacecraft.tree import box_inertia
from tomlconfig import ConfigError, TomlConfig, check_fields, setting

__all__ = ["TestbedConfig", "design_springs", "roll_mass_properties"]

_BLOCK_SIZE = (0.20, 0.20, 0.05)
_ALUMINIUM = 2700.0
_WHEEL_HEIGHT = 0.03
_SPACING = (0.09, 0.09)
_ATTACHMENT_HEIGHT = 0.035
_GRAVITY = 9.81
_PENDULUM_HZ = 2.0
_ROCKING_HZ = 6.0
_BOUNCE_DAMPING_RATIO = 0.02
_LOOP_HZ = 2.0


def roll_mass_properties(block_mass: float, block_size: tuple[float, ...], wheel: WheelConfig,
                         wheel_height: float, attachment_height: float
                         ) -> tuple[float, float, float]:
    """Total mass, roll inertia about the centre of mass and attachment height above it.

    The roll inertia is about the body x axis through the composite centre of mass and leaves
    out the wheel rotor's spin inertia (a free wheel does not turn with the block).

    Returns
    -------
    (float, float, float)
        ``M`` [kg], ``J`` [kg m^2], ``h`` [m].

    Examples
    --------
    >>> mass, inertia, height = roll_mass_properties(5.4, _BLOCK_SIZE, WheelConfig(), 0.03, 0.035)
    >>> round(mass, 2), round(inertia, 6), round(height, 5)
    (5.64, 0.01982, 0.05766)
    """
    top = block_size[2] / 2.0
    wheel_z = top + wheel_height
    mass = block_mass + wheel.mass
    centre = wheel.mass * wheel_z / mass
    inertia = (float(box_inertia(block_mass, block_size)[0, 0]) + block_mass * centre**2
               + wheel.mass * (wheel_z - centre) ** 2)
    return mass, inertia, top + attachment_height - centre


def design_springs(mass: float, inertia: float, height: float, half_spacing_y: float,
                   pendulum_hz: float, rocking_hz: float, gravity: float = _GRAVITY
                   ) -> tuple[float, float]:
    """Loaded spring length and spring rate that place the roll-sway modes at two frequencies.

    Solves the two equations of the module docstring for ``p = g / L`` (smaller root) and ``k``.

    Returns
    -------
    (float, float)
        Loaded length ``L`` [m] and rate ``k`` [N/m] of each of the four springs.

    Raises
    ------
    ValueError
        If no spring can give those two frequencies (coupling too strong for their ratio) or
        the rate would not be positive.

    Examples
    --------
    >>> length, rate = design_springs(5.64, 0.01982, 0.05766, 0.09, 2.0, 6.0)
    >>> round(length, 4), round(rate, 1)
    (0.0534, 648.8)
    """
    low, high = (2.0 * math.pi * pendulum_hz) ** 2, (2.0 * math.pi * rocking_hz) ** 2
    coupling = 1.0 + mass * height**2 / inertia
    total, product = low + high, low * high
    discriminant = total**2 - 4.0 * coupling * product
    if discriminant < 0.0:
        raise ValueError(f"no spring gives modes at {pendulum_hz} and {rocking_hz} Hz with "
                         f"attachment height {height} m: the coupling is too strong")
    p = (total - math.sqrt(discriminant)) / (2.0 * coupling)
    rate = (product / p * inertia - mass * gravity * height) / (4.0 * half_spacing_y**2)
    if rate <= 0.0:
        raise ValueError("the attachments are too high: gravity alone exceeds the rocking mode")
    return gravity / p, rate


_BLOCK_MASS = _ALUMINIUM * math.prod(_BLOCK_SIZE)
_WHEEL = WheelConfig()
_MASS, _INERTIA, _HEIGHT = roll_mass_properties(_BLOCK_MASS, _BLOCK_SIZE, _WHEEL, _WHEEL_HEIGHT,
                                                _ATTACHMENT_HEIGHT)
_LENGTH, _RATE = design_springs(_MASS, _INERTIA, _HEIGHT, _SPACING[1], _PENDULUM_HZ, _ROCKING_HZ)
_DAMPING = 2.0 * _BOUNCE_DAMPING_RATIO * math.sqrt(_RATE * _MASS / 4.0)
_KP = _WHEEL.spin_inertia * 2.0 * math.pi * _LOOP_HZ
_KI = _KP * 2.0 * math.pi * _LOOP_HZ / 4.0


@dataclass(frozen=True)
class TestbedConfig(TomlConfig):
    """The testbed: block, wheel, four springs, gravity, speed loop and timing.

    ``substeps`` RK44 steps are taken per control period (default 8, 6.25 ms): the sampled
    block rate is then within 1e-3 of the linear model's (4 substeps: 1e-2, the 6 Hz mode's
    phase error); the gyro gets the block rate at every step.

    Examples
    --------
    >>> config = TestbedConfig()
    >>> config.control_period, config.substeps, round(config.wheel.torque_limit, 4)
    (0.05, 8, 0.007)
    >>> TestbedConfig.from_toml_text(config.to_toml()) == config
    True
    >>> TestbedConfig(wheel=WheelConfig(axis=(0.0, 1.0, 0.0)))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: wheel.axis must be along body x (the gyro axis), got [0.0, ...]
    """

    __test__ = False  # not a pytest test class despite its name

    block_size: tuple[float, ...] = setting(
        _BLOCK_SIZE, gt=0, length=3, doc="aluminium block extent along x, y, z [m]")
    density: float = setting(_ALUMINIUM, gt=0, doc="block density [kg/m^3]")
    wheel: WheelConfig = _WHEEL
    wheel_height: float = setting(
        _WHEEL_HEIGHT, gt=0, doc="wheel centre above the block's top face [m]")
    spring_spacing: tuple[float, ...] = setting(
        _SPACING, gt=0, length=2, doc="half distances of the spring attachments along x, y [m]")
    attachment_height: float = setting(
        _ATTACHMENT_HEIGHT, ge=0, doc="spring attachments above the block's top face [m]")
    spring_length: float = setting(
        _LENGTH, gt=0, doc="loaded (static equilibrium) length of each spring [m]")
    spring_stiffness: float = setting(_RATE, gt=0, doc="rate of each spring [N/m]")
    spring_damping: float = setting(_DAMPING, ge=0, doc="axial damper of each spring [N s/m]")
    gravity: float = setting(_GRAVITY, gt=0, doc="gravitational acceleration [m/s^2]")
    speed_gain: float = setting(_KP, gt=0, doc="speed loop proportional gain [N m s/rad]")
    speed_integral_gain: float = setting(
        _KI, ge=0, doc="speed loop integral gain [N m/rad]")
    control_period: float = setting(0.05, gt=0, le=10.0, doc="speed loop period [s]")
    substeps: int = setting(8, ge=1, le=1000, doc="integration steps per control period")

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.wheel, WheelConfig):
            raise ConfigError("wheel", f"must be a WheelConfig table, got {self.wheel!r}")
        axis = self.wheel.axis
        if abs(axis[1]) > 1e-12 * abs(axis[0]) or abs(axis[2]) > 1e-12 * abs(axis[0]):
            raise ConfigError("wheel.axis", f"must be along body x (the gyro axis), got "
                              f"{list(axis)}")
        stretch = self.static_stretch
        if stretch >= self.spring_length:
            raise ConfigError("spring_length", f"must exceed the static stretch {stretch:.6g} m "
                              f"(weight / 4 / spring_stiffness), got {self.spring_length!r}")

    @property
    def block_mass(self) -> float:
        """Mass of the aluminium block [kg]."""
        return self.density * math.prod(self.block_size)

    @property
    def total_mass(self) -> float:
        """Block plus wheel [kg]."""
        return self.block_mass + self.wheel.mass

    @property
    def static_stretch(self) -> float:
        """Extension of each spring under a quarter of the weight [m]."""
        return self.total_mass * self.gravity / (4.0 * self.spring_stiffness)

    @property
    def integration_step(self) -> float:
        """Integration step ``control_period / substeps`` [s]."""
        return self.control_period / self.substeps
