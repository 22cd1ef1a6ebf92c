"""Stability margins of a discrete loop from its frequency response, dense grid then refined.

The loop is any callable ``loop(f_hz) -> L`` (``L`` of ``z = exp(j 2 pi f dt)``), so the same
code measures the loop on an identified model and on the truth plant.  Crossings are found on a
dense grid and each is refined by Brent's method; the definitions are those of
``control.stability_margins`` (gain, phase and delay margins, peak sensitivity, crossover, and
the flexible-mode attenuation over a band around the mode).

Notes
-----
The definitions in full: docs/control.md#margins-acsmarginspy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize

__all__ = ["Loop", "LoopMargins", "loop_margins"]

Loop = Callable[[np.ndarray], np.ndarray]
"""``loop(f_hz) -> L``: the complex loop frequency response at frequencies [Hz]."""


@dataclass(frozen=True)
class LoopMargins:
    """The margins of one loop (the keys of ``controller.json``, docs/formats.md).

    Attributes
    ----------
    gain_margin_db : float
    phase_margin_deg : float
    delay_margin_s : float
    peak_sensitivity_db : float
    crossover_hz : float
        Lowest gain crossover [Hz] (nan when ``|L|`` never crosses 1).
    flex_attenuation_db : float
        Largest ``|L|`` [dB] over the flexible mode's band (nan when there is no mode).

    Examples
    --------
    >>> m = LoopMargins(10.0, 45.0, 0.5, 3.0, 0.2, -30.0)
    >>> m.to_dict()["phase_margin_deg"]
    45.0
    """

    gain_margin_db: float
    phase_margin_deg: float
    delay_margin_s: float
    peak_sensitivity_db: float
    crossover_hz: float
    flex_attenuation_db: float

    def to_dict(self) -> dict[str, float]:
        """The margins as a plain dict of floats (the keys of ``controller.json``)."""
        return {key: float(value) for key, value in asdict(self).items()}


def loop_margins(loop: Loop, f_hz: np.ndarray, *,
                 flex_band_hz: tuple[float, float] | None = None, refine: bool = True,
                 response: np.ndarray | None = None, dt: float | None = None) -> LoopMargins:
    """Measure the margins of ``loop`` on the dense grid ``f_hz``, refining every crossing.

    Parameters
    ----------
    loop : callable
        ``loop(f_hz) -> L`` for an array of frequencies [Hz].
    f_hz : array_like
        Increasing grid [Hz] spanning the crossings (up to just below Nyquist).
    flex_band_hz : (float, float), optional
        Band of the flexible mode over which ``flex_attenuation_db`` is measured.
    refine : bool
        Refine every crossing and the sensitivity peak on ``loop`` (Brent's method); False
        interpolates linearly between grid points (in log frequency) and never calls ``loop``
        beyond the grid: the fast screening of the synthesis.
    response : ndarray, optional
        ``loop(f_hz)`` when the caller has it already.
    dt : float, optional
        Sample period [s] of a discrete loop: ``L`` is real at the Nyquist frequency, a phase
        crossover when negative, which a grid ending below Nyquist cannot see as a sign change.

    Returns
    -------
    LoopMargins

    Examples
    --------
    An integrator with one period of delay, ``L = 0.5 z^-1 / (1 - z^-1)``: it crosses the
    negative real axis at Nyquist, where ``|L| = 0.25`` (12 dB):

    >>> dt = 0.1
    >>> def loop(f):
    ...     z = np.exp(2j * np.pi * np.asarray(f) * dt)
    ...     return 0.5 / (z - 1.0)
    >>> m = loop_margins(loop, np.linspace(0.01, 4.99, 2000), dt=dt)
    >>> round(m.gain_margin_db, 2), round(m.phase_margin_deg, 2)  # 180 - 90 - asin(1/4) deg
    (12.04, 75.52)
    """
    f = np.asarray(f_hz, dtype=float)
    response = np.asarray(loop(f) if response is None else response, dtype=complex)
    magnitude = np.log(np.abs(response))
    if refine:
        def at(x: float) -> complex:
            return complex(np.asarray(loop(np.array([x])))[0])
        gains = [_root(lambda x: math.log(abs(at(x))), lo, hi) for lo, hi in
                 _brackets(f, magnitude)]
        at_gains = [at(fc) for fc in gains]
        at_phase = [at(_root(lambda x: at(x).imag, lo, hi)) for lo, hi in
                    _brackets(f, response.imag)]
    else:
        gains, at_gains = _grid_crossings(f, response, magnitude)
        at_phase = _grid_crossings(f, response, response.imag)[1]
    gain_margins = [-20.0 * math.log10(abs(value)) for value in at_phase if value.real < 0]
    if dt is not None:
        value = complex(np.asarray(loop(np.array([0.5 / dt])))[0])
        if value.real < 0:
            gain_margins.append(-20.0 * math.log10(abs(value)))
    phases = [float(np.remainder(np.angle(value, deg=True), 360.0) - 180.0)
              for value in at_gains]
    gain_margin = min(gain_margins, key=abs) if gain_margins else math.inf
    phase_margin = min(phases, key=abs) if phases else math.inf
    delays = [max(pm, 0.0) * math.pi / 180.0 / (2.0 * math.pi * fc)
              for pm, fc in zip(phases, gains, strict=True)]
    return LoopMargins(
        gain_margin_db=float(gain_margin),
        phase_margin_deg=float(phase_margin),
        delay_margin_s=float(min(delays)) if delays else math.inf,
        peak_sensitivity_db=_peak_sensitivity_db(at if refine else None, f, response),
        crossover_hz=float(min(gains)) if gains else math.nan,
        flex_attenuation_db=_band_peak_db(loop if refine else None, f, response,
                                          flex_band_hz),
    )


def _grid_crossings(f: np.ndarray, response: np.ndarray, values: np.ndarray
                    ) -> tuple[list[float], list[complex]]:
    """Where ``values`` changes sign between grid points, by linear interpolation in log
    frequency, and ``L`` there (its real and imaginary parts interpolated the same way)."""
    sign = np.sign(values)
    i = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    share = values[i] / (values[i] - values[i + 1])
    log_f = np.log(f)
    where = np.exp(log_f[i] + share * (log_f[i + 1] - log_f[i]))
    at = response[i] + share * (response[i + 1] - response[i])
    return where.tolist(), at.tolist()


def _brackets(f: np.ndarray, values: np.ndarray) -> list[tuple[float, float]]:
    """Grid intervals over which ``values`` changes sign."""
    sign = np.sign(values)
    edges = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    return [(float(f[i]), float(f[i + 1])) for i in edges]


def _root(function: Callable[[float], float], lo: float, hi: float) -> float:
    try:
        return float(optimize.brentq(function, lo, hi, xtol=1e-12 * hi, rtol=1e-12))
    except ValueError:  # not a sign change after all (a jump of the phase): keep the midpoint
        return 0.5 * (lo + hi)


def _peak_sensitivity_db(at: Callable[[float], complex] | None, f: np.ndarray,
                         response: np.ndarray) -> float:
    sensitivity = np.abs(1.0 / (1.0 + response))
    best = int(np.argmax(sensitivity))
    lo, hi = f[max(best - 1, 0)], f[min(best + 1, f.size - 1)]
    peak = float(sensitivity[best])
    if at is not None and hi > lo:
        found = optimize.minimize_scalar(lambda x: -abs(1.0 / (1.0 + at(x))),
                                         bounds=(lo, hi), method="bounded",
                                         options={"xatol": 1e-9 * hi})
        peak = max(peak, -float(found.fun))
    return 20.0 * math.log10(peak)


def _band_peak_db(loop: Loop | None, f: np.ndarray, response: np.ndarray,
                  band_hz: tuple[float, float] | None) -> float:
    """Largest ``|L|`` [dB] over the band: on 400 points of its own, or the grid's inside it."""
    if band_hz is None:
        return math.nan
    if loop is not None:
        values = np.asarray(loop(np.geomspace(band_hz[0], band_hz[1], 400)))
    else:
        values = response[(f >= band_hz[0]) & (f <= band_hz[1])]
    return float(20.0 * np.log10(np.max(np.abs(values)))) if values.size else math.nan
