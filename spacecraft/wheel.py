"""Reaction-wheel imperfections: friction with a Stribeck peak, motor torque noise, quantization.

The terms of :class:`spacecraft.config.WheelConfig`, each off until given a nonzero value:
friction between rotor and bus (viscous, Coulomb and a Stribeck peak, the dry part capped so it
cannot reverse a wheel within one period), friction compensation by the drive, white motor
torque noise held per period, command quantization, and static and dynamic imbalance as mass
properties of the rotor link.

Notes
-----
Formulas, representative 12U magnitudes and their sources:
docs/plant.md#wheel-imperfections-spacecraftwheelpy.

Examples
--------
>>> [round(friction_torque(w, 1e-8, 1e-5, 1e-5, 2.0, 1.0), 10) for w in (-5.0, 0.0, 5.0)]
[1.00693e-05, 0.0, -1.00693e-05]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["NOISE_BLOCK", "TorqueNoise", "friction_torque", "quantize"]

NOISE_BLOCK = 1024
"""Control periods of torque noise drawn from one generator (block ``k`` covers periods
``k NOISE_BLOCK .. (k + 1) NOISE_BLOCK - 1``)."""


def friction_torque(speed: float, viscous: float, coulomb: float, stribeck: float,
                    stribeck_speed: float, reach: float) -> float:
    """Friction torque on one wheel (its reaction acts on the bus) [N m], plain floats.

    Parameters
    ----------
    speed : float
        Wheel speed relative to the bus [rad/s].
    viscous, coulomb, stribeck, stribeck_speed : float
        The wheel's friction fields (see the module text).
    reach : float
        Largest dry-friction torque, the one that would stop the wheel in one period [N m].

    Examples
    --------
    Just above zero speed the full static peak ``T_c + T_s`` acts; at 1e-4 rad/s it is cut to
    the stopping torque (here ``0.1 |w|``); far above the Stribeck speed only Coulomb remains:

    >>> [round(friction_torque(w, 0.0, 1e-5, 1e-5, 2.0, 0.1 * w), 10) for w in (1e-3, 1e-4, 20.0)]
    [-2e-05, -1e-05, -1e-05]
    >>> friction_torque(0.0, 1e-8, 1e-5, 1e-5, 2.0, 0.0)
    0.0
    """
    dry = coulomb + stribeck * math.exp(-((speed / stribeck_speed) ** 2)) if stribeck else coulomb
    return -viscous * speed - math.copysign(min(dry, reach), speed) if speed else 0.0


def quantize(command: list[float], lsb: Sequence[float]) -> list[float]:
    """Round each command to a whole number of its LSB (an LSB of 0 leaves it as is).

    Examples
    --------
    >>> quantize([1.26e-3, -0.74e-3, 0.3], [0.5e-3, 0.5e-3, 0.0])
    [0.0015, -0.0005, 0.3]
    """
    return [round(c / q) * q if q > 0 else c for c, q in zip(command, lsb, strict=True)]


class TorqueNoise:
    """White motor torque noise held over each control period, the same for any record split.

    The noise of period ``p`` comes from block ``p // NOISE_BLOCK``, drawn from a generator
    seeded with ``(*seed, block)``, so it depends on the period index only: simulating a record
    in pieces gives the same noise as one call.

    Parameters
    ----------
    density : sequence of float
        One-sided amplitude spectral density per wheel [N m/sqrt(Hz)].
    period : float
        Control period ``T`` [s]; the held value has standard deviation ``density / sqrt(2 T)``.
    seed : sequence of int

    Examples
    --------
    >>> noise = TorqueNoise([1e-5, 0.0, 0.0], 0.05, (7,))
    >>> a = noise.periods(1000, 1100)
    >>> bool(np.array_equal(a[:40], noise.periods(1000, 1040))), a.shape, float(a[0, 1])
    (True, (100, 3), 0.0)
    >>> noise.sd.round(8).tolist()
    [3.162e-05, 0.0, 0.0]
    """

    def __init__(self, density: Sequence[float], period: float, seed: Sequence[int]):
        self.sd = np.asarray(density, dtype=float) / math.sqrt(2.0 * period)
        self.seed = tuple(int(s) for s in seed)

    def _block(self, block: int) -> np.ndarray:
        rng = np.random.default_rng([*self.seed, block])
        return self.sd * rng.standard_normal((NOISE_BLOCK, len(self.sd)))

    def periods(self, start: int, stop: int) -> np.ndarray:
        """Held noise of periods ``start .. stop - 1``, shape (stop - start, n) [N m]."""
        first, last = start // NOISE_BLOCK, max(start, stop - 1) // NOISE_BLOCK
        blocks = [self._block(b) for b in range(first, last + 1)]
        offset = start - first * NOISE_BLOCK
        return np.concatenate(blocks)[offset:offset + stop - start]
