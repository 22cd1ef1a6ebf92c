"""Controller structures for the attitude loop: lead (PD), optional integral, roll-off, notch.

A structure fixes the *shape* of ``C`` relative to a crossover frequency ``f_c``; the gain is
set afterwards so that ``|L(f_c)| = 1``.  The loop-shaping rules (continuous prototype, each
corner frequency pre-warped and the factor discretised by Tustin's rule at ``dt``, so every
corner lands exactly where it is asked for on the discrete frequency axis):

- lead (PD with its derivative filtered): ``(1 + s / w_z) / (1 + s / w_p)``,
  ``w_z = w_c / r``, ``w_p = w_c r``: the most phase, ``asin((r^2 - 1) / (r^2 + 1))``, at ``w_c``;
- integral (PID): ``(s + w_i) / s`` with ``w_i = w_c / n_i`` (costs ``atan(1 / n_i)`` at ``w_c``);
- roll-off: a second-order Butterworth low-pass at ``w_r = w_c m`` (capped at 0.8 x Nyquist);
- notch on the flexible mode ``(w_n, zeta)``:
  ``(s^2 + 2 zeta_z w_n s + w_n^2) / (s^2 + 2 zeta_p w_n s + w_n^2)``, ``zeta_z = max(zeta, 0.02)``,
  ``zeta_p = 0.5``: about ``20 log10(zeta_z / zeta_p)`` dB at the mode.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FlexibleMode", "Structure", "candidate_structures", "shape_polynomials"]

NOTCH_POLE_DAMPING = 0.5
NOTCH_MIN_ZERO_DAMPING = 0.02


@dataclass(frozen=True)
class FlexibleMode:
    """A lightly damped plant resonance the controller must gain- or phase-stabilise.

    Examples
    --------
    >>> FlexibleMode(1.44, 0.018).band(0.2)
    (1.152, 1.728)
    """

    frequency_hz: float
    damping: float

    def band(self, width: float) -> tuple[float, float]:
        """``(f (1 - width), f (1 + width))`` [Hz]."""
        return (self.frequency_hz * (1.0 - width), self.frequency_hz * (1.0 + width))


@dataclass(frozen=True)
class Structure:
    """The shape of a controller relative to its crossover.

    Attributes
    ----------
    lead_ratio : float
        ``r`` > 1: lead zero at ``f_c / r``, pole at ``f_c r``.
    integral_ratio : float
        0 for PD; else the integral corner lies at ``f_c / integral_ratio``.
    rolloff_ratio : float
        Roll-off corner at ``f_c x rolloff_ratio``.
    notch : bool
        Notch on the flexible mode.

    Examples
    --------
    >>> Structure(3.0, 10.0, 8.0, True).name
    'PID + roll-off + notch'
    """

    lead_ratio: float
    integral_ratio: float
    rolloff_ratio: float
    notch: bool

    @property
    def name(self) -> str:
        """A short human name, e.g. ``'PD + roll-off'``."""
        parts = ["PID" if self.integral_ratio > 0 else "PD", "roll-off"]
        return " + ".join([*parts, "notch"] if self.notch else parts)


def candidate_structures(mode: FlexibleMode | None) -> list[Structure]:
    """The small set the synthesis searches, simplest first (PD before PID, no notch first).

    Examples
    --------
    >>> len(candidate_structures(None)), len(candidate_structures(FlexibleMode(1.4, 0.02)))
    (12, 24)
    """
    notches = (False, True) if mode is not None else (False,)
    return [Structure(lead, integral, rolloff, notch)
            for notch in notches for integral in (0.0, 10.0)
            for rolloff in (10.0, 6.0) for lead in (2.0, 3.0, 4.0)]


def shape_polynomials(structure: Structure, crossover_hz: float, dt: float,
                      mode: FlexibleMode | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the unit-gain ``C`` in powers of ``z^-1``.

    Parameters
    ----------
    structure : Structure
    crossover_hz : float
        Design crossover [Hz], below the Nyquist frequency.
    dt : float
        Sample period [s].
    mode : FlexibleMode, optional
        Required when ``structure.notch``.

    Examples
    --------
    The lead alone is 1 at DC and ``r^2`` at high frequency:

    >>> num, den = shape_polynomials(Structure(2.0, 0.0, 10.0, False), 0.1, 0.05)
    >>> round(float(np.sum(num) / np.sum(den)), 9)
    1.0
    >>> num.shape, round(float(den[0]), 9)
    ((4,), 1.0)
    """
    nyquist = 0.5 / dt
    wc = 2.0 * math.pi * crossover_hz
    r = structure.lead_ratio
    # (numerator, denominator, the frequency [rad/s] that pre-warping keeps exact)
    factors = [([r / wc, 1.0], [1.0 / (wc * r), 1.0], wc)]
    if structure.integral_ratio > 0:
        wi = wc / structure.integral_ratio
        factors.append(([1.0, wi], [1.0, 0.0], wi))
    wr = min(wc * structure.rolloff_ratio, 2.0 * math.pi * 0.8 * nyquist)
    factors.append(([wr**2], [1.0, math.sqrt(2.0) * wr, wr**2], wr))
    if structure.notch:
        if mode is None:
            raise ValueError("a notch needs the flexible mode")
        wn = 2.0 * math.pi * mode.frequency_hz
        zeta = max(mode.damping, NOTCH_MIN_ZERO_DAMPING)
        factors.append(([1.0, 2.0 * zeta * wn, wn**2],
                        [1.0, 2.0 * NOTCH_POLE_DAMPING * wn, wn**2], wn))
    num, den = np.array([1.0]), np.array([1.0])
    for b, a, w in factors:
        fb, fa = _tustin(np.asarray(b, dtype=float), np.asarray(a, dtype=float), w, dt)
        num, den = np.convolve(num, fb), np.convolve(den, fa)
    return num / den[0], den / den[0]


def _tustin(b: np.ndarray, a: np.ndarray, w: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin discretisation of one continuous factor, pre-warped at ``w`` [rad/s].

    The factor ``F(s)`` becomes ``F(s / warp)``, its roots scaled by
    ``warp = tan(w dt / 2) 2 / (w dt)``, so that its response at ``w`` maps exactly.
    """
    warp = math.tan(w * dt / 2.0) * 2.0 / dt / w
    b = b * warp ** -np.arange(b.size)[::-1].astype(float)  # F(s / warp)
    a = a * warp ** -np.arange(a.size)[::-1].astype(float)
    order = max(b.size, a.size) - 1
    basis = _tustin_basis(order, 2.0 / dt)
    return _substitute(b, basis), _substitute(a, basis)


@functools.lru_cache(maxsize=16)
def _tustin_basis(order: int, k: float) -> tuple[np.ndarray, ...]:
    """``(k (1 - z^-1))^p (1 + z^-1)^(order - p)`` for p = 0..order, in powers of z^-1."""
    basis = []
    for power in range(order + 1):
        term = np.array([k**power])
        for _ in range(power):
            term = np.convolve(term, [1.0, -1.0])
        for _ in range(order - power):
            term = np.convolve(term, [1.0, 1.0])
        basis.append(term)
    return tuple(basis)


def _substitute(coefficients: np.ndarray, basis: tuple[np.ndarray, ...]) -> np.ndarray:
    """``sum c_i s^(n-i)`` with ``s^p`` replaced by ``basis[p]`` (times ``(1 + z^-1)^order``)."""
    degree = coefficients.size - 1
    return sum(c * basis[degree - i] for i, c in enumerate(coefficients))
