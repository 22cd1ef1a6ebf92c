"""Validated, frozen configuration of the flexible spacecraft (bus, panels, wheels, timing).

Every number is SI (m, kg, s, rad, N m).  The defaults are the 12U of docs/plant.md: a panel
clamped at its hinge has its first mode at 0.80 Hz with 1 % damping,
``k = I_h (2 pi 0.8)^2``, ``c = 2 * 0.01 * I_h * 2 pi 0.8``, with ``I_h = m (b^2 / 3 + t^2 / 12)``
the exact hinge-axis inertia of the thin plate.  Derived defaults are numbers: changing a
panel's mass or size does not re-derive its spring.

Examples
--------
>>> config = SpacecraftConfig()
>>> round(config.wheels[0].momentum_capacity, 4)
0.05
>>> SpacecraftConfig.from_dict({"panels": [{}, {"hinge_stiffness": -3}]})
Traceback (most recent call last):
...
tomlconfig.errors.ConfigError: panels[1].hinge_stiffness must be > 0, got -3.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from tomlconfig import ConfigError, TomlConfig, check_fields, from_dict, setting

__all__ = [
    "BIAS_SPEED",
    "IMBALANCE_STEPS",
    "STUDY_TABLES",
    "BusConfig",
    "PanelConfig",
    "SpacecraftConfig",
    "WheelConfig",
    "clamped_panel_inertia",
]

_PANEL_MASS = 1.0
_PANEL_SIZE = (0.3405, 0.60, 0.005)
_HINGE_Y = 0.2263 / 2
_PANEL_MODE_HZ = 0.80
_PANEL_DAMPING_RATIO = 0.01
_WHEEL_SPEED_LIMIT = 6000.0 * 2.0 * math.pi / 60.0
_WHEEL_SPIN_INERTIA = 7.96e-5
_STRIBECK_SPEED = 2.0
BIAS_SPEED = 0.5 * _WHEEL_SPEED_LIMIT
"""Default bias speed of the x wheel [rad/s] (3000 rpm, half the speed limit)."""
IMBALANCE_STEPS = 8
"""Integration steps per wheel revolution, at the speed limit, an imbalanced wheel needs."""


def clamped_panel_inertia(mass: float, size: tuple[float, float, float]) -> float:
    """Inertia of a uniform thin plate about its hinge line (the plate's inner x edge) [kg m^2].

    Parameters
    ----------
    mass : float
        Plate mass [kg].
    size : tuple of float
        Plate extent along body x (hinge line), y (outwards) and z (thickness) [m].

    Examples
    --------
    >>> round(clamped_panel_inertia(1.0, (0.3405, 0.60, 0.005)), 8)
    0.12000208
    """
    return mass * (size[1] ** 2 / 3.0 + size[2] ** 2 / 12.0)


_OMEGA_PANEL = 2.0 * math.pi * _PANEL_MODE_HZ
_HINGE_INERTIA = clamped_panel_inertia(_PANEL_MASS, _PANEL_SIZE)
_HINGE_STIFFNESS = _HINGE_INERTIA * _OMEGA_PANEL**2
_HINGE_DAMPING = 2.0 * _PANEL_DAMPING_RATIO * _HINGE_INERTIA * _OMEGA_PANEL


def _check_direction(obj: Any, name: str) -> None:
    vector = getattr(obj, name)
    if math.hypot(*vector) < 1e-9:
        raise ConfigError(name, f"must be a nonzero direction vector, got {list(vector)}")


@dataclass(frozen=True)
class BusConfig:
    """The spacecraft bus: a uniform rigid box centred on the body origin.

    Examples
    --------
    >>> BusConfig().mass
    20.0
    """

    size: tuple[float, ...] = setting(
        (0.3405, 0.2263, 0.2263), gt=0, length=3, doc="box extent along body x, y, z [m]")
    mass: float = setting(20.0, gt=0, doc="bus mass [kg]")

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class PanelConfig:
    """A deployed solar panel: a uniform thin plate on a torsional spring-damper hinge.

    The plate lies in the body x-y plane, its inner edge on the hinge line, and extends outwards
    along body +y if ``hinge_position`` has y > 0 (along -y if y < 0).  The hinge axis must be
    perpendicular to body y.

    Examples
    --------
    >>> round(PanelConfig().hinge_stiffness, 4)
    3.032
    >>> PanelConfig(hinge_axis=(0.0, 1.0, 0.0))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: hinge_axis must be perpendicular to body y ...
    """

    mass: float = setting(_PANEL_MASS, gt=0, doc="panel mass [kg]")
    size: tuple[float, ...] = setting(
        _PANEL_SIZE, gt=0, length=3, doc="plate extent along body x, y (outwards), z [m]")
    hinge_position: tuple[float, ...] = setting(
        (0.0, _HINGE_Y, 0.0), length=3, doc="hinge line point in body axes [m]")
    hinge_axis: tuple[float, ...] = setting(
        (1.0, 0.0, 0.0), length=3, doc="hinge axis direction in body axes (normalised)")
    hinge_stiffness: float = setting(_HINGE_STIFFNESS, gt=0, doc="torsional spring [N m/rad]")
    hinge_damping: float = setting(_HINGE_DAMPING, ge=0, doc="torsional damper [N m s/rad]")

    def __post_init__(self) -> None:
        check_fields(self)
        if self.hinge_position[1] == 0.0:
            raise ConfigError(
                "hinge_position",
                "must have a nonzero y entry (the panel extends outwards along y), "
                f"got {list(self.hinge_position)}")
        _check_direction(self, "hinge_axis")
        if abs(self.hinge_axis[1]) > 1e-9 * math.hypot(*self.hinge_axis):
            raise ConfigError(
                "hinge_axis",
                "must be perpendicular to body y (the panel extends along y), "
                f"got {list(self.hinge_axis)}")

    @property
    def outward(self) -> float:
        """+1.0 if the panel extends along body +y, -1.0 if along -y.

        Examples
        --------
        >>> PanelConfig(hinge_position=(0.0, -0.1, 0.0)).outward
        -1.0
        """
        return math.copysign(1.0, self.hinge_position[1])


@dataclass(frozen=True)
class WheelConfig:
    """A reaction wheel: a rigid rotor on a motorised revolute joint at the bus centre.

    Examples
    --------
    >>> wheel = WheelConfig()
    >>> round(wheel.speed_limit, 3), round(wheel.momentum_capacity, 5)
    (628.319, 0.05001)
    """

    axis: tuple[float, ...] = setting(
        (1.0, 0.0, 0.0), length=3, doc="spin axis direction in body axes (normalised)")
    spin_inertia: float = setting(
        _WHEEL_SPIN_INERTIA, gt=0, doc="rotor inertia about the spin axis [kg m^2]")
    transverse_inertia: float = setting(
        _WHEEL_SPIN_INERTIA / 2.0, gt=0, doc="rotor inertia about a diameter [kg m^2]")
    mass: float = setting(0.24, gt=0, doc="rotor mass [kg]")
    torque_limit: float = setting(0.007, gt=0, doc="largest motor torque magnitude [N m]")
    speed_limit: float = setting(
        _WHEEL_SPEED_LIMIT, gt=0, doc="largest speed relative to the bus [rad/s]")
    viscous_friction: float = setting(0.0, ge=0, doc="viscous friction coefficient [N m s/rad]")
    coulomb_friction: float = setting(0.0, ge=0, doc="Coulomb friction torque [N m]")
    stribeck_friction: float = setting(
        0.0, ge=0, doc="static friction peak above Coulomb at zero speed [N m]")
    stribeck_speed: float = setting(
        _STRIBECK_SPEED, gt=0, doc="speed over which the Stribeck peak decays [rad/s]")
    friction_compensation: float = setting(
        0.0, ge=0, le=1, doc="share of the Coulomb and viscous friction the wheel drive adds "
        "back to the motor torque (its calibrated estimate; the Stribeck peak is not)")
    torque_noise: float = setting(0.0, ge=0, doc="white motor torque noise [N m/sqrt(Hz)]")
    torque_lsb: float = setting(0.0, ge=0, doc="torque command quantum, 0 = none [N m]")
    static_imbalance: float = setting(0.0, ge=0, doc="rotor mass times COM offset [kg m]")
    dynamic_imbalance: float = setting(
        0.0, ge=0, doc="rotor spin-radial product of inertia [kg m^2]")
    initial_speed: float = setting(
        0.0, doc="bias speed: speed relative to the bus in the rest state [rad/s]")

    def __post_init__(self) -> None:
        check_fields(self)
        _check_direction(self, "axis")
        if self.static_imbalance > 0.01 * self.mass * self.spin_radius:
            raise ConfigError("static_imbalance", "must be below 1 % of mass * rotor radius "
                              f"({0.01 * self.mass * self.spin_radius:g} kg m), got "
                              f"{self.static_imbalance!r}")
        if self.dynamic_imbalance > 0.1 * self.transverse_inertia:
            raise ConfigError("dynamic_imbalance", "must be below 10 % of transverse_inertia "
                              f"({0.1 * self.transverse_inertia:g} kg m^2), got "
                              f"{self.dynamic_imbalance!r}")
        if abs(self.initial_speed) > self.speed_limit:
            raise ConfigError(
                "initial_speed",
                f"must be within +-speed_limit ({self.speed_limit:g}), got {self.initial_speed!r}")

    @property
    def momentum_capacity(self) -> float:
        """Angular momentum at the speed limit, ``spin_inertia * speed_limit`` [N m s]."""
        return self.spin_inertia * self.speed_limit

    @property
    def spin_radius(self) -> float:
        """Radius of gyration about the spin axis, ``sqrt(spin_inertia / mass)`` [m]."""
        return math.sqrt(self.spin_inertia / self.mass)


STUDY_TABLES = ("spacecraft", "gyro", "identification", "run", "disturbances")
_DEFAULT_BUS = BusConfig()
_DEFAULT_PANELS = (PanelConfig(), PanelConfig(hinge_position=(0.0, -_HINGE_Y, 0.0)))
_DEFAULT_WHEELS = (
    WheelConfig(initial_speed=BIAS_SPEED), WheelConfig(axis=(0.0, 1.0, 0.0)),
    WheelConfig(axis=(0.0, 0.0, 1.0)))


@dataclass(frozen=True)
class SpacecraftConfig(TomlConfig):
    """The whole plant: bus, panels, three wheels and the control timing.

    ``substeps`` integration steps are taken per control period; the bus rate for the gyro is
    sampled at every integration step, ``control_period / substeps`` apart.

    Examples
    --------
    >>> config = SpacecraftConfig()
    >>> config.control_period, config.substeps, len(config.panels)
    (0.05, 2, 2)
    >>> SpacecraftConfig.from_toml_text(config.to_toml()) == config
    True
    """

    bus: BusConfig = _DEFAULT_BUS
    panels: tuple[PanelConfig, ...] = setting(
        _DEFAULT_PANELS, doc="deployed panels (any number, may be empty)")
    wheels: tuple[WheelConfig, ...] = setting(
        _DEFAULT_WHEELS, length=3, doc="the three wheels (commanded torque columns 0, 1, 2)")
    control_period: float = setting(0.05, gt=0, le=10.0, doc="torque hold period [s]")
    substeps: int = setting(2, ge=1, le=1000, doc="integration steps per control period")

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("panels", "wheels"):
            for index, entry in enumerate(getattr(self, name)):
                kind = PanelConfig if name == "panels" else WheelConfig
                if not isinstance(entry, kind):
                    problem = f"must be a {kind.__name__} table, got {entry!r}"
                    raise ConfigError(f"{name}[{index}]", problem)
        self._check_imbalance_steps()

    def _check_imbalance_steps(self) -> None:
        """An imbalanced wheel needs IMBALANCE_STEPS integration steps per revolution at its
        speed limit, or its harmonic is aliased."""
        for index, wheel in enumerate(self.wheels):
            if not (wheel.static_imbalance or wheel.dynamic_imbalance):
                continue
            revolution = 2.0 * math.pi / wheel.speed_limit  # [s] at the speed limit
            steps = revolution / self.integration_step
            if steps < IMBALANCE_STEPS * (1.0 - 1e-9):
                need = math.ceil(IMBALANCE_STEPS * self.control_period / revolution - 1e-9)
                raise ConfigError(
                    "substeps", f"= {self.substeps} gives {steps:.3g} integration steps per "
                    f"revolution of wheels[{index}] at its speed_limit {wheel.speed_limit:g} "
                    f"rad/s; its static_imbalance and dynamic_imbalance need "
                    f"{IMBALANCE_STEPS} or more: substeps >= {need} (or a lower "
                    f"wheels[{index}].speed_limit)")

    @property
    def integration_step(self) -> float:
        """Integration step ``control_period / substeps`` [s].

        Examples
        --------
        >>> SpacecraftConfig().integration_step
        0.025
        """
        return self.control_period / self.substeps

    @classmethod
    def from_document(cls, document: dict[str, Any]) -> SpacecraftConfig:
        """Build from a parsed TOML document: a bare spacecraft table, or a study file.

        A document with any of the study tables ``spacecraft``, ``gyro``, ``identification``,
        ``run`` at its top level is a study file: only ``[spacecraft]`` is read (the others
        are ignored) and errors name ``spacecraft.<field>``.

        Examples
        --------
        >>> SpacecraftConfig.from_toml_text("substeps = 4").substeps
        4
        >>> study = "[spacecraft.bus]\\nmass = 30\\n[run]\\nseed = 1"
        >>> SpacecraftConfig.from_toml_text(study).bus.mass
        30.0
        """
        if not any(name in document for name in STUDY_TABLES):
            return from_dict(cls, document)
        try:
            return from_dict(cls, document.get("spacecraft", {}))
        except ConfigError as err:
            raise err.within("spacecraft") from None
