"""Reaction-wheel imperfections: friction with a Stribeck peak, motor torque noise, quantization.

The wheel model of :class:`spacecraft.config.WheelConfig` (every term off by default except the
x wheel's bias speed; each switched on by giving it a nonzero value):

* Friction between rotor and bus, for a wheel speed ``w`` relative to the bus::

      T_f(w) = -b w - sign(w) min(T_c + T_s exp(-(w / w_s)^2), T_reach(w))

  with ``b = viscous_friction``, ``T_c = coulomb_friction``, ``T_s = stribeck_friction`` (the
  static peak above Coulomb at zero speed), ``w_s = stribeck_speed``.  ``T_reach = |w| / (T g)``
  is the torque that would stop the wheel (relative to a rigid bus core, ``g`` the relative
  acceleration per unit torque) within one control period ``T``: the dry part is decided once
  per period from the speed at its start and capped there, so a wheel near zero speed is
  brought to rest and never reversed by friction.  The torque is continuous in ``w`` (it goes
  to zero linearly through zero speed) and bounded by ``T_c + T_s + b |w|``; this is the
  smooth, bounded zero crossing that lets a fixed-step integrator run through it.
* Friction compensation: the wheel drive adds its calibrated friction estimate to the motor
  torque, ``-friction_compensation`` times the model above without the Stribeck peak (the
  Coulomb and viscous parts, which a spin-down test calibrates; the static peak near zero
  speed is not known well enough to feed forward).  A biased wheel then keeps its speed under
  a zero command instead of slowing and spinning the bus up in open loop: with compensation
  0.95 the steady drag of the representative wheel at 3000 rpm falls from 1.3e-5 to 6.6e-7
  N m.  At zero crossings the uncompensated Stribeck peak still acts.  Like the noise, the
  compensation is not part of ``applied_torque`` and is not limited (it is some 1e-3 of the
  torque limit for a real wheel).
* Motor torque noise: white, one-sided amplitude spectral density ``torque_noise``
  [N m/sqrt(Hz)], held over each control period, so the held value has standard deviation
  ``torque_noise / sqrt(2 T)`` and the held sequence a one-sided density ``torque_noise^2`` at
  low frequency.  It acts between rotor and bus and is not part of ``applied_torque`` (the
  flight software does not know it).
* Command quantization: the command is rounded to a multiple of ``torque_lsb`` before the
  limits (the drive takes an integer torque word); its error is uniform in ``+-LSB / 2``, with
  standard deviation ``LSB / sqrt(12)`` for commands spread over many LSBs.
* Imbalance, as mass properties of the rotor link of the kinematic tree (so Exudyn produces the
  forces and torques exactly, at no cost per step): ``static_imbalance`` ``U = m e`` puts the
  rotor centre of mass ``e = U / m`` off the spin axis, a radial force of amplitude
  ``U w^2`` rotating at the wheel speed; ``dynamic_imbalance`` ``D`` is the spin-radial product
  of inertia, a radial torque of amplitude ``D w^2`` rotating at the wheel speed.  The
  integration step must resolve the wheel speed (about 8 steps per revolution,
  ``substeps >= 8 |w| T / (2 pi)``) for the harmonic to be right; the gyro then sees it through
  its 2 kHz filter.

Representative values for a 12U-class wheel (about 50 mN m s, 7 mN m; used in
``studies/realistic.toml``): ``coulomb_friction = 1e-5`` N m, ``stribeck_friction = 1e-5`` N m,
``stribeck_speed = 2`` rad/s, ``viscous_friction = 1e-8`` N m s/rad, ``torque_noise = 1e-5``
N m/sqrt(Hz), ``torque_lsb = 2.1e-7`` N m (a 16-bit word over +-7 mN m),
``static_imbalance = 2e-7`` kg m (0.2 g mm), ``dynamic_imbalance = 2e-9`` kg m^2 (2 g mm^2).
They are orders of magnitude, not one product's datasheet: the friction model form (Coulomb,
viscous, Stribeck) is that of Bialke, "High fidelity mathematical modeling of reaction wheel
performance", AAS 98-063 (1998), and of Basilisk's ``reactionWheelStateEffector``; the
imbalance magnitudes are scaled from the small-satellite values discussed by Ovchinnikov et
al., "Effect of reaction wheel imbalances on attitude and stabilization accuracy", Aerospace
8(9) 252 (2021); friction about 0.3 % of the torque limit and a 16-bit torque word are typical
of CubeSat wheel drives.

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
