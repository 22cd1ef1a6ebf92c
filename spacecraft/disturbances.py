"""Environmental disturbance torques on the bus: the ``[disturbances]`` study table.

All terms are off by default: gravity gradient on the rigid inertia, aerodynamic and solar
pressure torques (a constant plus an orbital-rate term each) and a residual magnetic dipole in
the Earth's dipole field, on a circular orbit of ``altitude`` and ``inclination``.  The plant
evaluates the torque every 0.5 s and holds it.

Notes
-----
Formulas (Wertz, *Spacecraft Attitude Determination and Control*, section 17.2) and 12U
magnitudes: docs/plant.md#environmental-torques-spacecraftdisturbancespy.

Examples
--------
>>> config = DisturbanceConfig(residual_dipole=(0.0, 0.0, 0.1))
>>> config.enabled, round(config.orbital_rate, 6)
(True, 0.001107)
>>> DisturbanceConfig(altitude=120e3)
Traceback (most recent call last):
...
tomlconfig.errors.ConfigError: altitude must be >= 150000, got 120000.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from spacecraft.cardan import rotate
from spacecraft.tree import TreeLayout
from tomlconfig import check_fields, setting

__all__ = ["EARTH_MU", "EARTH_RADIUS", "EQUATOR_FIELD", "DisturbanceConfig", "EnvironmentTorque",
           "rigid_inertia"]

EARTH_MU = 3.986004418e14
"""Earth's gravitational parameter [m^3/s^2]."""
EARTH_RADIUS = 6378137.0
"""Earth's equatorial radius [m]."""
EQUATOR_FIELD = 3.12e-5
"""Dipole field magnitude at the equator on the surface [T]."""


@dataclass(frozen=True)
class DisturbanceConfig:
    """The ``[disturbances]`` table: orbit and environmental torques (all off by default).

    Examples
    --------
    >>> DisturbanceConfig().enabled
    False
    """

    altitude: float = setting(500e3, ge=150e3, doc="circular orbit altitude [m]")
    inclination: float = setting(
        math.radians(51.6), ge=0, le=math.pi, doc="orbit inclination [rad]")
    orbit_phase: float = setting(0.0, doc="argument of latitude at t = 0 [rad]")
    gravity_gradient: bool = setting(False, doc="apply the gravity-gradient torque")
    aero_torque: tuple[float, ...] = setting(
        (0.0, 0.0, 0.0), length=3, doc="constant aerodynamic torque, body axes [N m]")
    aero_orbital_torque: tuple[float, ...] = setting(
        (0.0, 0.0, 0.0), length=3, doc="aerodynamic torque amplitude at the orbital rate [N m]")
    solar_torque: tuple[float, ...] = setting(
        (0.0, 0.0, 0.0), length=3, doc="constant solar-pressure torque, body axes [N m]")
    solar_orbital_torque: tuple[float, ...] = setting(
        (0.0, 0.0, 0.0), length=3, doc="solar-pressure torque amplitude at the orbital rate "
                                       "[N m]")
    residual_dipole: tuple[float, ...] = setting(
        (0.0, 0.0, 0.0), length=3, doc="residual magnetic dipole, body axes [A m^2]")

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def enabled(self) -> bool:
        """Whether any torque is on."""
        vectors = (self.aero_torque, self.aero_orbital_torque, self.solar_torque,
                   self.solar_orbital_torque, self.residual_dipole)
        return self.gravity_gradient or any(any(v) for v in vectors)

    @property
    def orbital_rate(self) -> float:
        """Mean motion ``n = sqrt(mu / r^3)`` of the circular orbit [rad/s]."""
        return math.sqrt(EARTH_MU / (EARTH_RADIUS + self.altitude) ** 3)


def rigid_inertia(layout: TreeLayout) -> np.ndarray:
    """Inertia of the undeflected spacecraft about its centre of mass, body axes [kg m^2].

    Examples
    --------
    >>> from spacecraft.config import SpacecraftConfig
    >>> from spacecraft.tree import tree_layout
    >>> np.diag(rigid_inertia(tree_layout(SpacecraftConfig()))).round(4).tolist()
    [0.5723, 0.2981, 0.6995]
    """
    bus = 5
    positions, inertias, masses = [], [], []
    for link in range(bus, layout.size):
        frame = np.eye(3) if link == bus else layout.transformations[link]
        offset = np.zeros(3) if link == bus else layout.offsets[link]
        positions.append(offset + frame @ layout.coms[link])
        inertias.append(frame @ layout.inertias[link] @ frame.T)
        masses.append(layout.masses[link])
    masses_a = np.array(masses)
    centre = masses_a @ np.array(positions) / masses_a.sum()
    total = np.zeros((3, 3))
    for position, inertia, mass in zip(positions, inertias, masses, strict=True):
        arm = position - centre
        total += inertia + mass * (arm @ arm * np.eye(3) - np.outer(arm, arm))
    return total


class EnvironmentTorque:
    """Body torque of the environment at a time and attitude (plain floats, per period).

    Examples
    --------
    Gravity gradient on an inertia diag(1, 2, 3) with the orbit direction at 45 deg between
    body x and y: ``3 n^2 (J_y - J_x) / 2`` about z.

    >>> config = DisturbanceConfig(gravity_gradient=True, inclination=0.0,
    ...                            orbit_phase=math.pi / 4)
    >>> torque = EnvironmentTorque(config, np.diag([1.0, 2.0, 3.0]))
    >>> tz = torque(0.0, np.eye(3))[2]
    >>> round(float(tz) / (1.5 * config.orbital_rate**2), 12)
    1.0
    """

    def __init__(self, config: DisturbanceConfig, inertia: np.ndarray):
        self.config = config
        self.rate = config.orbital_rate
        self.inertia = np.asarray(inertia, dtype=float).tolist()
        radius = EARTH_RADIUS + config.altitude
        self.field = EQUATOR_FIELD * (EARTH_RADIUS / radius) ** 3
        self.constant = np.add(config.aero_torque, config.solar_torque).tolist()
        self.orbital = np.add(config.aero_orbital_torque, config.solar_orbital_torque).tolist()
        self.dipole = list(config.residual_dipole)

    def __call__(self, t: float, attitude: np.ndarray) -> np.ndarray:
        """Torque on the bus [N m, body axes] at time ``t`` [s] and attitude (body -> inertial)."""
        rows = np.asarray(attitude, dtype=float).T.tolist()  # R^T: inertial -> body
        return np.array(self.torque(t, lambda vector: rotate(rows, vector)))

    def torque(self, t: float, to_body: Callable[[Sequence[float]], list[float]]
               ) -> list[float]:
        """The torque as plain floats, given the map of inertial vectors to body axes.

        Examples
        --------
        >>> config = DisturbanceConfig(solar_torque=(0.0, 0.0, 1e-7))
        >>> EnvironmentTorque(config, np.eye(3)).torque(0.0, list)
        [0.0, 0.0, 1e-07]
        """
        u = self.rate * t + self.config.orbit_phase
        cu, su = math.cos(u), math.sin(u)
        inclination = self.config.inclination
        position = (cu, su * math.cos(inclination), su * math.sin(inclination))
        torque = [c + o * cu for c, o in zip(self.constant, self.orbital, strict=True)]
        if self.config.gravity_gradient:
            r_b = to_body(position)
            scale = 3.0 * self.rate**2
            torque = [a + scale * b for a, b in
                      zip(torque, _cross(r_b, rotate(self.inertia, r_b)), strict=True)]
        if any(self.dipole):
            along = -position[2]  # d . r with d = (0, 0, -1)
            field = [self.field * 3.0 * along * p for p in position]
            field[2] += self.field
            torque = [a + b for a, b in
                      zip(torque, _cross(self.dipole, to_body(field)), strict=True)]
        return torque


def _cross(a: Sequence[float], b: Sequence[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
