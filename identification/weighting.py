"""Band weighting of relative uncertainty, and the bands where it is still too high.

The identified frequency response ``G`` has a relative uncertainty ``20 log10(sigma_G / |G|)``
[dB] on a frequency grid. Only the band of interest matters, so the curve is weighted: 0 dB
inside the band, falling smoothly outside (:func:`band_weighting`). The campaign stops when the
weighted curve is below a threshold everywhere in the band (:func:`exceeds_threshold`) and
otherwise designs its next dwell chirps over the intervals :func:`uncertain_bands` returns.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from identification.arguments import finite, frequency_array, number_pair, positive

__all__ = [
    "band_weighting",
    "exceeds_threshold",
    "max_in_band",
    "uncertain_bands",
    "weighted_uncertainty_db",
]


def band_weighting(
    f_hz: Any,
    band_hz: tuple[float, float],
    rolloff_decades: float = 0.5,
    floor_db: float = -60.0,
) -> np.ndarray:
    """Weight [dB] that keeps the band of interest and de-emphasises the rest.

    0 dB for ``f_lo <= f <= f_hi``. Outside, with ``d`` the distance in decades to the nearer
    band edge, the weight falls as a raised cosine in log frequency,
    ``floor_db * (1 - cos(pi d / rolloff_decades)) / 2``, reaching ``floor_db`` at
    ``rolloff_decades`` from the edge and staying there. The shape is smooth (zero slope at both
    ends of the roll-off) and symmetric in log frequency about the band.

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz], finite and > 0.
    band_hz : tuple of float
        ``(f_lo, f_hi)`` [Hz], 0 < f_lo < f_hi.
    rolloff_decades : float
        Width of the roll-off [decades], > 0.
    floor_db : float
        Weight far outside the band [dB], < 0.

    Returns
    -------
    ndarray
        Weight [dB], same shape as ``f_hz``.

    Examples
    --------
    >>> np.round(band_weighting([0.05, 0.5, 5.0, 5.0 * 10**0.25, 500.0], (0.05, 5.0)), 6)
    array([  0.,   0.,   0., -30., -60.])
    """
    f = frequency_array(f_hz)
    f_lo, f_hi = _band(band_hz)
    rolloff = positive("rolloff_decades", rolloff_decades)
    if finite("floor_db", floor_db) >= 0.0:
        raise ValueError(f"floor_db must be < 0 dB, got {floor_db!r}")
    log_f = np.log10(f)
    decades = np.maximum(np.log10(f_lo) - log_f, log_f - np.log10(f_hi))
    progress = np.clip(decades / rolloff, 0.0, 1.0)
    return 0.5 * abs(floor_db) * (np.cos(np.pi * progress) - 1.0)


def weighted_uncertainty_db(
    f_hz: Any,
    relative_db: Any,
    band_hz: tuple[float, float],
    rolloff_decades: float = 0.5,
    floor_db: float = -60.0,
) -> np.ndarray:
    """Relative uncertainty [dB] plus :func:`band_weighting`.

    Parameters
    ----------
    f_hz : array_like, shape (M,)
        Frequencies [Hz], finite and > 0.
    relative_db : array_like, shape (M,)
        ``20 log10(sigma_G / |G|)`` at ``f_hz``; +inf (where ``|G| = 0``) is allowed, NaN is not.
    band_hz, rolloff_decades, floor_db
        As for :func:`band_weighting`.

    Returns
    -------
    ndarray, shape (M,)

    Examples
    --------
    >>> weighted_uncertainty_db([1.0, 50.0], [-10.0, -10.0], (0.05, 5.0))
    array([-10., -70.])
    """
    relative = np.asarray(relative_db, dtype=float)
    weight = band_weighting(f_hz, band_hz, rolloff_decades, floor_db)
    if relative.shape != weight.shape:
        raise ValueError(
            f"relative_db must have the shape of f_hz {weight.shape}, got {relative.shape}"
        )
    if np.any(np.isnan(relative)):
        raise ValueError("relative_db must not hold NaN")
    return relative + weight


def max_in_band(f_hz: Any, weighted_db: Any, band_hz: tuple[float, float]) -> tuple[float, float]:
    """Frequency [Hz] and value [dB] of the largest weighted uncertainty inside the band.

    Parameters
    ----------
    f_hz : array_like, shape (M,)
        Increasing frequencies [Hz] > 0, at least one inside the band.
    weighted_db : array_like, shape (M,)
    band_hz : tuple of float

    Examples
    --------
    >>> max_in_band([0.01, 0.1, 1.0, 10.0], [5.0, -30.0, -12.0, 0.0], (0.05, 5.0))
    (1.0, -12.0)
    """
    f, values = _curve(f_hz, weighted_db)
    inside = _inside(f, band_hz)
    worst = int(np.argmax(values[inside]))
    return float(f[inside][worst]), float(values[inside][worst])


def exceeds_threshold(
    f_hz: Any, weighted_db: Any, threshold_db: float, band_hz: tuple[float, float]
) -> bool:
    """True if the weighted uncertainty is above ``threshold_db`` anywhere inside the band.

    Examples
    --------
    >>> exceeds_threshold([0.1, 1.0, 10.0], [-25.0, -21.0, 3.0], -20.0, (0.05, 5.0))
    False
    """
    return max_in_band(f_hz, weighted_db, band_hz)[1] > _threshold(threshold_db)


def uncertain_bands(
    f_hz: Any,
    weighted_db: Any,
    threshold_db: float,
    max_bands: int = 2,
    min_width_hz: float = 0.0,
    *,
    band_hz: tuple[float, float] | None = None,
    min_relative_width: float = 0.2,
    merge_ratio: float = 1.1,
) -> list[tuple[float, float]]:
    """Intervals where the weighted uncertainty is above the threshold, the worst first.

    1. Restrict the curve to ``band_hz`` (default: the whole grid).
    2. Find the runs of grid points above ``threshold_db``; each run's edges are the threshold
       crossings, interpolated linearly in log frequency between grid points; a run that reaches
       the first or last grid point inside the band extends to that band edge.
    3. Merge runs whose gap is small: ``next_lo / previous_hi <= merge_ratio``.
    4. Widen each interval about its centre to at least
       ``max(min_width_hz, min_relative_width * centre)`` so a dwell chirp can be designed over
       it; where the band edge cuts the widened interval it is shifted inward, then clipped.
    5. Merge intervals that now overlap, rank them by their peak weighted uncertainty (worst
       first) and return at most ``max_bands``.

    Parameters
    ----------
    f_hz : array_like, shape (M,)
        Strictly increasing frequencies [Hz] > 0.
    weighted_db : array_like, shape (M,)
        Weighted relative uncertainty [dB] (e.g. from :func:`weighted_uncertainty_db`).
    threshold_db : float
        Level above which a frequency counts as uncertain [dB].
    max_bands : int
        Largest number of intervals returned, >= 1.
    min_width_hz : float
        Smallest interval width [Hz], >= 0.
    band_hz : tuple of float or None
        Band of interest ``(f_lo, f_hi)`` [Hz]; intervals are clipped to it.
    min_relative_width : float
        Smallest width as a fraction of the interval's centre frequency, >= 0.
    merge_ratio : float
        Runs closer than this frequency ratio are merged, >= 1.

    Returns
    -------
    list of (float, float)
        ``(f_lo, f_hi)`` [Hz] intervals, worst first; empty if nothing is above the threshold.

    Examples
    --------
    >>> f = np.linspace(0.1, 2.0, 20)
    >>> curve = np.where((f > 0.75) & (f < 1.05), -10.0, -30.0)
    >>> [(round(lo, 3), round(hi, 3)) for lo, hi in uncertain_bands(f, curve, -20.0)]
    [(0.748, 1.049)]
    """
    f, values = _curve(f_hz, weighted_db)
    threshold = _threshold(threshold_db)
    if isinstance(max_bands, bool) or not isinstance(max_bands, int | np.integer) or max_bands < 1:
        raise ValueError(f"max_bands must be an integer >= 1, got {max_bands!r}")
    for name, value, lowest in (
        ("min_width_hz", min_width_hz, 0.0),
        ("min_relative_width", min_relative_width, 0.0),
        ("merge_ratio", merge_ratio, 1.0),
    ):
        if finite(name, value) < lowest:
            raise ValueError(f"{name} must be >= {lowest:g}, got {value!r}")
    band = (float(f[0]), float(f[-1])) if band_hz is None else _band(band_hz)
    inside = _inside(f, band)
    runs = _runs(f[inside], values[inside], threshold, band)
    intervals = [
        (*_widen(lo, hi, min_width_hz, min_relative_width, band), peak)
        for lo, hi, peak in _merge(runs, merge_ratio)
    ]
    merged = _merge(sorted(intervals), 1.0)
    merged.sort(key=lambda item: item[2], reverse=True)
    return [(lo, hi) for lo, hi, _ in merged[:max_bands]]


def _runs(
    f: np.ndarray, values: np.ndarray, threshold: float, band: tuple[float, float]
) -> list[tuple[float, float, float]]:
    """(lo, hi, peak) of each run of points above the threshold, edges at the crossings."""
    above = values > threshold
    flips = np.flatnonzero(np.diff(np.concatenate(([0], above.astype(np.int8), [0]))))
    runs = []
    for start, stop in zip(flips[::2], flips[1::2], strict=True):
        lo = band[0] if start == 0 else _crossing(f, values, start - 1, threshold)
        hi = band[1] if stop == f.size else _crossing(f, values, stop - 1, threshold)
        runs.append((float(lo), float(hi), float(np.max(values[start:stop]))))
    return runs


def _crossing(f: np.ndarray, values: np.ndarray, index: int, threshold: float) -> float:
    """Frequency where the curve crosses the threshold between points index and index + 1."""
    first, second = values[index], values[index + 1]
    if not (np.isfinite(first) and np.isfinite(second)):
        return float(f[index] if first > threshold else f[index + 1])
    fraction = (threshold - first) / (second - first)
    return float(10.0 ** ((1 - fraction) * np.log10(f[index]) + fraction * np.log10(f[index + 1])))


def _merge(
    intervals: list[tuple[float, float, float]], ratio: float
) -> list[tuple[float, float, float]]:
    """Join sorted (lo, hi, peak) intervals whose gap ratio next_lo / hi is at most ``ratio``."""
    merged: list[tuple[float, float, float]] = []
    for lo, hi, peak in intervals:
        if merged and lo <= merged[-1][1] * ratio:
            last_lo, last_hi, last_peak = merged[-1]
            merged[-1] = (last_lo, max(last_hi, hi), max(last_peak, peak))
        else:
            merged.append((lo, hi, peak))
    return merged


def _widen(
    lo: float, hi: float, min_width: float, min_relative: float, edges: tuple[float, float]
) -> tuple[float, float]:
    """Widen [lo, hi] about its centre to the minimum width, kept inside ``edges``."""
    centre = 0.5 * (lo + hi)
    half = 0.5 * max(hi - lo, min_width, min_relative * centre)
    lo, hi = centre - half, centre + half
    if lo < edges[0]:
        lo, hi = edges[0], hi + (edges[0] - lo)
    if hi > edges[1]:
        lo, hi = lo - (hi - edges[1]), edges[1]
    return max(lo, edges[0]), min(hi, edges[1])


def _inside(f: np.ndarray, band_hz: tuple[float, float]) -> np.ndarray:
    f_lo, f_hi = _band(band_hz)
    inside = (f >= f_lo) & (f <= f_hi)
    if not np.any(inside):
        raise ValueError(f"f_hz must hold at least one frequency inside band_hz {band_hz!r}")
    return inside


def _curve(f_hz: Any, values_db: Any) -> tuple[np.ndarray, np.ndarray]:
    f = frequency_array(f_hz)
    values = np.asarray(values_db, dtype=float)
    if f.ndim != 1 or values.shape != f.shape:
        raise ValueError(
            f"f_hz and weighted_db must be 1-D of one length, got {f.shape} and {values.shape}"
        )
    if np.any(np.diff(f) <= 0):
        raise ValueError("f_hz must be strictly increasing")
    if np.any(np.isnan(values)):
        raise ValueError("weighted_db must not hold NaN")
    return f, values


def _band(band_hz: Any) -> tuple[float, float]:
    f_lo, f_hi = number_pair("band_hz", band_hz)
    if not 0.0 < f_lo < f_hi:
        raise ValueError(f"band_hz must satisfy 0 < f_lo < f_hi, got {band_hz!r}")
    return f_lo, f_hi


def _threshold(threshold_db: Any) -> float:
    return finite("threshold_db", threshold_db)
