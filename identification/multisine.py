"""A multisine of given component amplitudes, with a low crest factor, within actuator limits.

The components are put on the frequency grid ``m / T`` of the record (``T = N dt``), so the
untapered sum is periodic in the record and each component is orthogonal to the others.  Their
phases start from Schroeder's formula (generalised to unequal powers) and are improved by
iterative clipping (Van der Ouderaa, Schoukens and Renneboog, 1988): clip the signal below its
peak, transform, keep the new phases and restore the amplitudes; the lowest crest factor seen is
kept.  Everything is deterministic (no random phases), so the same design gives the same bits.

The signal is then finished as every excitation is (:mod:`identification.excitation`):
raised-cosine tapers at both ends, the slow drift removed, and one rescale of the *realised*
sequence so the binding limit (torque, momentum or angle; speed or loop torque for a
speed-commanded wheel) is just reached.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from identification.excitation import (
    ActuatorLimits,
    Excitation,
    SpeedLimits,
    _check_design,
    _finish,
    _frequencies,
    _taper,
)

__all__ = ["crest_factor", "multisine"]

_CLIP = 0.85
_ITERATIONS = 80


def crest_factor(u: np.ndarray) -> float:
    """Peak over RMS, ``max |u| / sqrt(mean u^2)`` (sqrt 2 for a sine).

    Examples
    --------
    >>> round(crest_factor(np.sin(2 * np.pi * np.arange(100) / 100)), 4)
    1.4142
    """
    u = np.asarray(u, dtype=float)
    return float(np.max(np.abs(u)) / np.sqrt(np.mean(u**2)))


def multisine(
    f_hz: Any,
    amplitudes: Any,
    duration: float,
    dt: float,
    limits: ActuatorLimits | SpeedLimits,
    *,
    taper_seconds: float | None = None,
) -> Excitation:
    """Sum of cosines with the given relative amplitudes, crest factor minimised, within limits.

    Parameters
    ----------
    f_hz : array_like, shape (K,)
        Component frequencies [Hz], > 0 and below 0.95 x Nyquist; each is moved to the nearest
        bin ``m / (N dt)`` (components that land on one bin are joined, powers added).
    amplitudes : array_like, shape (K,)
        Relative amplitudes, >= 0, one > 0 at least; the final rescale sets the level.
    duration : float
        Length [s], at least :data:`~identification.excitation.MIN_PERIODS` periods of the
        lowest component; rounded to whole periods ``dt``.
    dt : float
        Hold period [s].
    limits : ActuatorLimits or SpeedLimits
    taper_seconds : float or None
        Raised-cosine ramp at each end [s]; default ``max(2 s, 2 / f_min)`` capped at a quarter
        of the duration.

    Returns
    -------
    Excitation
        ``kind="multisine"``; metadata holds the bins' frequencies and amplitudes as realised
        (after the rescale) and the crest factor before tapering.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> e = multisine([0.3, 0.8, 1.2], [1.0, 2.0, 1.0], 100.0, 0.05, limits)
    >>> e.kind, len(e), float(e.u[0]), float(e.u[-1])
    ('multisine', 2000, 0.0, 0.0)
    >>> bool(np.max(np.abs(e.u)) <= 0.007), e.metadata["f_hz"]
    (True, [0.3, 0.8, 1.2])
    """
    f = _frequencies(f_hz)
    weights = np.asarray(amplitudes, dtype=float)
    if weights.shape != f.shape or f.ndim != 1:
        raise ValueError(f"amplitudes must have the shape of f_hz {f.shape}, got {weights.shape}")
    if not np.all(np.isfinite(weights)) or np.any(weights < 0) or not np.any(weights > 0):
        raise ValueError("amplitudes must be finite, >= 0 and not all zero")
    keep = weights > 0
    f, weights = f[keep], weights[keep]
    band = (float(np.min(f)), float(np.max(f)))
    if band[0] == band[1]:
        band = (band[0] / 1.05, band[1] * 1.05)
    _, _, n, taper = _check_design((band[0], min(band[1], 0.99 * 0.5 / dt)), duration, dt,
                                   taper_seconds)
    record = n * dt
    bins = np.clip(np.rint(f * record).astype(int), 1, n // 2 - 1)
    power = np.zeros(n // 2 + 1)
    np.add.at(power, bins, weights**2)
    used = np.flatnonzero(power)
    magnitude = 0.5 * n * np.sqrt(power[used])
    phase = _schroeder(power[used])
    best_u, best_crest = None, np.inf
    for _ in range(_ITERATIONS):
        spectrum = np.zeros(n // 2 + 1, dtype=complex)
        spectrum[used] = magnitude * np.exp(1j * phase)
        u = np.fft.irfft(spectrum, n=n)
        crest = crest_factor(u)
        if crest < best_crest:
            best_u, best_crest = u, crest
        peak = _CLIP * np.max(np.abs(u))
        phase = np.angle(np.fft.rfft(np.clip(u, -peak, peak))[used])
    assert best_u is not None
    u = best_u * _taper(n, dt, taper)
    excitation = _finish(u, dt, "multisine", band, limits,
                         {"taper_seconds": taper, "crest_factor": best_crest})
    scale = excitation.metadata["scale"]
    metadata = {**excitation.metadata, "f_hz": (used / record).tolist(),
                "amplitudes": (scale * 2.0 * magnitude / n).tolist()}
    return Excitation(excitation.u, dt, "multisine", excitation.band_hz, metadata)


def _schroeder(power: np.ndarray) -> np.ndarray:
    """Schroeder's low-crest phases for components of relative ``power`` (in bin order)."""
    share = power / power.sum()
    k = np.arange(share.size)
    return -2.0 * np.pi * np.array([np.sum((j - k[:j]) * share[:j]) for j in k])
