"""Empirical transfer-function estimate (ETFE) by Welch-averaged spectra, with coherence.

The H1 estimate ``G = Puy / Puu`` from one-sided Welch spectra in which every sample of every
record counts (:func:`identification.segments.record_segments`; a segment never straddles two
experiments), with the coherence and the first-order random error of Bendat & Piersol for the
equivalent number of independent averages of the overlapping windows (``n_effective``, about
half the segment count for Hann windows at 75 % overlap).  Leakage bias is ignored.

Notes
-----
The error formula and the equivalent number of averages:
docs/identification.md#empirical-transfer-function-estimate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from identification.data import Experiment, as_experiments
from identification.segments import record_segments

__all__ = ["EtfeResult", "etfe"]

_MIN_SEGMENT = 4


@dataclass(frozen=True, eq=False)
class EtfeResult:
    """Welch H1 transfer-function estimate with coherence and random-error estimate.

    Attributes
    ----------
    f_hz : ndarray, shape (F,)
        Frequencies [Hz], from ``1 / (nperseg dt)`` up to Nyquist (the DC bin, which the
        record's mean removal nearly empties, is left out).
    response : ndarray of complex, shape (F,)
        ``G = Puy / Puu`` (output units per input unit); NaN where the input has no power.
    coherence : ndarray, shape (F,)
        Magnitude-squared coherence ``|Puy|^2 / (Puu Pyy)`` in [0, 1]; NaN where undefined.
    magnitude_sd : ndarray, shape (F,)
        Approximate standard deviation of ``|G|`` (module docstring); inf where coherence is 0.
    phase_sd : ndarray, shape (F,)
        Approximate standard deviation of ``arg G`` [rad].
    input_spectrum, output_spectrum : ndarray, shape (F,)
        One-sided power spectral densities ``Puu``, ``Pyy`` [units^2 / Hz].
    cross_spectrum : ndarray of complex, shape (F,)
        One-sided cross spectral density ``Puy = E[conj(U) Y]`` [units^2 / Hz].
    n_averages : int
        Number of segments averaged, over all experiments (partial ones at the ends included).
    n_effective : float
        Equivalent number of independent averages (overlap and partial segments accounted
        for, module docstring); the one used in ``magnitude_sd`` and ``phase_sd``.
    nperseg : int
        Segment length [samples].

    Examples
    --------
    An inverting gain: 2048 samples in Hann segments of 256 at 75 % overlap give 35
    segments (hop 64, whole record covered), worth 16.9 independent averages; coherence 1
    makes the random error vanish:

    >>> rng = np.random.default_rng(2)
    >>> u = rng.standard_normal(2048)
    >>> result = etfe(Experiment(u, -u, dt=0.1), nperseg=256)
    >>> result.f_hz.shape, result.n_averages, round(result.n_effective, 1)
    ((128,), 35, 16.9)
    >>> bool(np.allclose(result.response, -1.0)), bool(np.allclose(result.magnitude_sd, 0.0))
    (True, True)
    >>> bool(np.allclose(result.output_spectrum, result.input_spectrum))
    True
    """

    f_hz: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    magnitude_sd: np.ndarray
    phase_sd: np.ndarray
    input_spectrum: np.ndarray
    output_spectrum: np.ndarray
    cross_spectrum: np.ndarray
    n_averages: int
    n_effective: float
    nperseg: int


def etfe(
    data: Experiment | Sequence[Experiment],
    nperseg: int | None = None,
    window: str | tuple = "hann",
    overlap: float = 0.75,
) -> EtfeResult:
    """Estimate the frequency response from input/output data by Welch-averaged spectra.

    Parameters
    ----------
    data : Experiment or sequence of Experiment
        One or several records with a common sample period.
    nperseg : int, optional
        Segment length [samples], 4 <= nperseg <= length of the shortest experiment. Default:
        the largest power of two not above 1/8 of the shortest experiment (at least 16, at most
        that experiment's length), giving about 17 independent averages per experiment at
        the default 75 % overlap.
    window : str or tuple
        Window specification accepted by :func:`scipy.signal.get_window`.
    overlap : float
        Fraction of a segment shared with the next one, 0 <= overlap < 1; 0.75 weighs every
        sample equally with the Hann window.

    Returns
    -------
    EtfeResult

    Raises
    ------
    ValueError
        If ``nperseg``, ``window`` or ``overlap`` is out of range, or ``data`` is not valid
        multi-experiment data.

    Examples
    --------
    A static gain of 2 is recovered exactly, with unit coherence:

    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(1024)
    >>> result = etfe(Experiment(u, 2.0 * u, dt=0.05))
    >>> result.nperseg, result.n_averages, float(result.f_hz[-1])
    (128, 35, 10.0)
    >>> bool(np.allclose(result.response, 2.0)), bool(np.allclose(result.coherence, 1.0))
    (True, True)
    """
    experiments = as_experiments(data)
    dt = experiments[0].dt
    shortest = min(len(e) for e in experiments)
    nperseg = _segment_length(nperseg, shortest)
    taper = _window(window, nperseg)
    noverlap = _overlap_samples(overlap, nperseg)
    hop = nperseg - noverlap
    scale = 1.0 / (float(np.dot(taper, taper)) / dt)  # density: 1 / (fs sum w^2)
    puu = pyy = puy = 0.0
    n_averages = 0
    energy = overlap_energy = 0.0
    for experiment in experiments:
        spectra = [
            np.fft.rfft(taper * record_segments(x - np.mean(x), nperseg, hop), axis=-1)
            for x in (experiment.u, experiment.y)
        ]
        puu = puu + np.sum(np.abs(spectra[0]) ** 2, axis=0)
        pyy = pyy + np.sum(np.abs(spectra[1]) ** 2, axis=0)
        puy = puy + np.sum(np.conj(spectra[0]) * spectra[1], axis=0)
        n_averages += spectra[0].shape[0]
        terms = _window_overlaps(taper, hop, len(experiment))
        energy += terms[0]
        overlap_energy += terms[1]
    n_effective = energy**2 / overlap_energy
    # One-sided density, each sample weighed by hop / N (Parseval), bin 0 (DC) left out.
    one_sided = np.full(nperseg // 2 + 1, 2.0)
    one_sided[0] = 1.0
    if nperseg % 2 == 0:
        one_sided[-1] = 1.0
    weight = one_sided * scale * hop / sum(len(e) for e in experiments)
    puu, pyy, puy = (spectrum[1:] * weight[1:] for spectrum in (puu, pyy, puy))
    f = np.fft.rfftfreq(nperseg, dt)[1:]
    response = _ratio(puy, puu)
    coherence = np.clip(_ratio(np.abs(puy) ** 2, puu * pyy), 0.0, 1.0)
    phase_sd = _relative_error(coherence, n_effective)
    return EtfeResult(
        f_hz=f,
        response=response,
        coherence=coherence,
        magnitude_sd=np.abs(response) * phase_sd,
        phase_sd=phase_sd,
        input_spectrum=puu,
        output_spectrum=pyy,
        cross_spectrum=puy,
        n_averages=n_averages,
        n_effective=n_effective,
        nperseg=nperseg,
    )


def _segment_length(nperseg: int | None, shortest: int) -> int:
    if nperseg is None:
        power = 2 ** int(np.floor(np.log2(max(shortest / 8, 1.0))))
        return min(shortest, max(16, power))
    if isinstance(nperseg, bool) or not isinstance(nperseg, int | np.integer):
        raise ValueError(f"nperseg must be an integer, got {nperseg!r}")
    if not _MIN_SEGMENT <= nperseg <= shortest:
        raise ValueError(
            f"nperseg must be between {_MIN_SEGMENT} and the shortest experiment length "
            f"{shortest}, got {nperseg}"
        )
    return int(nperseg)


def _window(window: str | tuple, nperseg: int) -> np.ndarray:
    try:
        taper = signal.get_window(window, nperseg)
    except (ValueError, TypeError) as error:
        raise ValueError(f"window {window!r} is not a scipy.signal window: {error}") from None
    if not np.any(taper > 0):
        raise ValueError(f"window {window!r} is zero everywhere for nperseg={nperseg}")
    return taper


def _overlap_samples(overlap: float, nperseg: int) -> int:
    if not (isinstance(overlap, int | float) and 0.0 <= overlap < 1.0):
        raise ValueError(f"overlap must be a fraction in [0, 1), got {overlap!r}")
    return min(round(overlap * nperseg), nperseg - 1)


def _window_overlaps(taper: np.ndarray, hop: int, size: int) -> tuple[float, float]:
    """Sums ``sum_i C_ii`` and ``sum_ij C_ij^2`` of one record's segment-window overlaps.

    ``C_ij = sum_n w_i(n) w_j(n)`` over the record's samples, ``w_i`` segment ``i``'s window
    restricted to the record (padding carries no data).
    """
    masked = taper * record_segments(np.ones(size), taper.size, hop)
    energies = np.sum(masked**2, axis=1)
    total = float(np.sum(energies**2))
    for lag in range(1, -(-taper.size // hop)):
        shift = lag * hop
        overlaps = np.sum(masked[:-lag, shift:] * masked[lag:, : taper.size - shift], axis=1)
        total += 2.0 * float(np.sum(overlaps**2))
    return float(np.sum(energies)), total


def _ratio(numerator: np.ndarray, denominator: np.ndarray) -> np.ndarray:
    out = np.full(np.shape(numerator), np.nan, dtype=np.result_type(numerator, float))
    return np.divide(numerator, denominator, out=out, where=denominator > 0)


def _relative_error(coherence: np.ndarray, n_effective: float) -> np.ndarray:
    out = np.full(coherence.shape, np.inf)
    nonzero = coherence > 0
    np.sqrt((1.0 - coherence) / (2.0 * n_effective * coherence), out=out, where=nonzero)
    out[np.isnan(coherence)] = np.nan
    return out
