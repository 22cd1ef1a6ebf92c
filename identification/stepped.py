"""Stepped dwells: one tone after another, each at the largest amplitude the limits allow.

A multisine shares one peak limit between its components: within a torque limit ``a`` its power
is ``a^2 / c^2`` with a crest factor ``c >= sqrt 2`` that grows with the number of tones and
the spread of their powers (``c`` = 2.2-2.8, i.e. 12-19 % of ``a^2``, for the designs of the
harder study, against the 50 % of a dwell chirp).  Played one after the other, every tone gets
the whole limit for its share of the record, so the energy at ``f_k`` is ``p a_k^2 T_k``
whatever the number of tones, and the durations ``T_k`` are the design's decision variables.

For a torque command each tone is a square wave of ``+-a_k``: its fundamental carries
``(4 / pi)^2 / 2 = 8 / pi^2 = 0.81`` of ``a_k^2`` per second (a sine: 0.5) and its odd
harmonics the rest.  The value held over each period is the mean of the continuous square wave
over that period, so the momentum at every sample time is the continuous one, a triangle of
peak ``a / (4 f)`` that is back at zero after each whole cycle (every tone lasts whole cycles).
For a wheel-speed command, where a square wave would ask for unbounded torque at its steps, each
tone is a sine.  The record is finished as every excitation is
(:mod:`identification.excitation`): short raised-cosine tapers at both ends, the slow drift
removed, and one rescale of the *realised* sequence into the limits.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from identification.arguments import frequency_array
from identification.excitation import (
    SHORTEST_TAPER,
    ActuatorLimits,
    Excitation,
    SpeedLimits,
    amplitude_limit,
    taper_window,
    within_limits,
)

__all__ = ["SQUARE_POWER", "stepped_dwell", "tone_limit", "tone_power"]

SQUARE_POWER = 8.0 / math.pi**2
"""Energy per second at the fundamental of a square wave of amplitude 1, ``(4 / pi)^2 / 2``."""


def tone_limit(f_hz: Any, limits: ActuatorLimits | SpeedLimits) -> np.ndarray:
    """Peak amplitude of one tone of :func:`stepped_dwell` at each frequency within ``limits``.

    A torque square wave of amplitude ``a`` at ``f`` swings the momentum by ``+-a / (4 f)`` and
    the angle by ``+-a / (32 f^2 J)`` about its mean, so
    ``a = min(torque_limit, 4 f momentum_limit, 32 f^2 J angle_limit)``; a wheel-speed tone is
    a sine, limited as :func:`~identification.excitation.amplitude_limit` says.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> np.round(tone_limit([0.01, 0.1, 1.0], limits), 5)
    array([0.001, 0.007, 0.007])
    """
    f = frequency_array(f_hz)
    if isinstance(limits, SpeedLimits):
        return amplitude_limit(f, limits)
    amplitude = np.minimum(limits.torque_limit, 4.0 * f * limits.momentum_limit)
    if limits.angle_limit is not None:
        amplitude = np.minimum(amplitude, 32.0 * f**2 * limits.inertia * limits.angle_limit)
    return amplitude


def tone_power(limits: ActuatorLimits | SpeedLimits) -> float:
    """Energy per second and per unit amplitude squared a tone carries at its frequency.

    Examples
    --------
    >>> round(tone_power(ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)), 4)
    0.8106
    """
    return 0.5 if isinstance(limits, SpeedLimits) else SQUARE_POWER


def stepped_dwell(
    f_hz: Any,
    seconds: Any,
    dt: float,
    limits: ActuatorLimits | SpeedLimits,
) -> Excitation:
    """Tones at ``f_hz`` played one after the other, each for about ``seconds`` at its limit.

    Parameters
    ----------
    f_hz : array_like, shape (K,)
        Tone frequencies [Hz], > 0 and below 0.95 x Nyquist.  Each tone lasts a whole number of
        its cycles and a whole number of periods ``dt``, so its frequency moves slightly, to
        ``cycles / (samples dt)``.
    seconds : array_like, shape (K,)
        Wanted length of each tone [s], >= 0; rounded down to whole cycles (a tone shorter
        than one cycle is left out; one tone at least must last a cycle), and the time this
        leaves over is given, in whole cycles, to the longest tone and then to the highest, so
        the record is never longer than ``sum(seconds)`` and shorter by less than a cycle.
    dt : float
        Hold period [s].
    limits : ActuatorLimits or SpeedLimits
        Square waves of amplitude :func:`tone_limit` for a torque command, sines for a
        wheel-speed command.

    Returns
    -------
    Excitation
        ``kind="stepped_dwell"``, in increasing frequency; ``metadata["tones"]`` holds each
        tone's realised frequency, length and amplitude (after the final rescale).

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> e = stepped_dwell([0.95, 0.72], [400.0, 200.0], 0.05, limits)
    >>> e.kind, e.duration, float(e.u[0]), float(e.u[-1])
    ('stepped_dwell', 600.0, 0.0, 0.0)
    >>> [(round(t["f_hz"], 3), round(t["seconds"], 6)) for t in e.metadata["tones"]]
    [(0.72, 200.0), (0.95, 400.0)]

    Nearly all of the limit is power (a sine: one half, a multisine: less):

    >>> bool(np.max(np.abs(e.u)) <= 0.007), round(float(np.mean(e.u**2) / 0.007**2), 2)
    (True, 0.94)
    """
    f = frequency_array(f_hz)
    wanted = np.asarray(seconds, dtype=float)
    if wanted.shape != f.shape or f.ndim != 1:
        raise ValueError(f"seconds must have the shape of f_hz {f.shape}, got {wanted.shape}")
    if not np.all(np.isfinite(wanted)) or np.any(wanted < 0):
        raise ValueError("seconds must be finite and >= 0")
    if not dt > 0 or not math.isfinite(dt):
        raise ValueError(f"dt must be finite and > 0, got {dt!r}")
    if np.any(f >= 0.95 * 0.5 / dt):
        raise ValueError(f"f_hz must lie below 0.95 x Nyquist = {0.95 * 0.5 / dt:g} Hz")
    order = np.argsort(f, kind="stable")
    f, wanted = f[order], wanted[order]
    cycles = np.floor(np.round(wanted * f, 9)).astype(int)
    keep = cycles >= 1
    if not np.any(keep):
        raise ValueError("seconds must give one tone a whole cycle at least")
    budget = math.floor(round(float(np.sum(wanted)) / dt, 9))
    f, wanted, cycles = f[keep], wanted[keep], cycles[keep]
    # The time whole cycles leave over goes to the longest tone, then to the highest one.
    for k in (int(np.argmax(wanted)), f.size - 1):
        while _samples(cycles + (np.arange(f.size) == k), f, dt).sum() <= budget:
            cycles[k] += 1
    samples = _samples(cycles, f, dt)
    realised = cycles / (samples * dt)
    amplitude = tone_limit(realised, limits)
    square = isinstance(limits, ActuatorLimits)
    parts = []
    for freq, count, a in zip(realised, samples, amplitude, strict=True):
        phase = 2.0 * np.pi * freq * dt * np.arange(count + 1)
        if square:  # the mean of a sign(cos) over each hold: differences of its integral
            parts.append(a * np.diff(np.arcsin(np.sin(phase))) / (2.0 * np.pi * freq * dt))
        else:
            parts.append(a * np.sin(phase[:-1]))
    u = np.concatenate(parts)
    taper = min(SHORTEST_TAPER, 0.25 * u.size * dt)
    u = u * taper_window(u.size, dt, taper)
    band = (float(realised[0]), float(realised[-1]))
    if band[0] == band[1]:
        band = (band[0] / 1.05, band[1] * 1.05)
    excitation = within_limits(u, dt, "stepped_dwell", band, limits,
                               {"taper_seconds": taper, "waveform": "square" if square else "sine"})
    scale = excitation.metadata["scale"]
    tones = [{"f_hz": float(fr), "seconds": float(n * dt), "amplitude": float(scale * a)}
             for fr, n, a in zip(realised, samples, amplitude, strict=True)]
    return Excitation(excitation.u, dt, "stepped_dwell", excitation.band_hz,
                      {**excitation.metadata, "tones": tones})


def _samples(cycles: np.ndarray, f: np.ndarray, dt: float) -> np.ndarray:
    """Whole periods ``dt`` closest to ``cycles`` cycles of ``f`` (two per cycle at least)."""
    return np.maximum(np.rint(cycles / (f * dt)).astype(int), 2 * cycles)
