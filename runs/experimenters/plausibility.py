"""Is a hardware reply a response to its profile?  A statistical check against the study's model.

:func:`reply_plausibility` compares a reply's delta angles with the response to the whole
profile that the study's linear model predicts, segment-averaged at the bins of the profile's
band: a response must be present (Fisher's sum of the magnitude-squared coherences, which are
Beta(1, K-1) under no response; false-alarm probability :data:`FALSE_ALARM` = 1e-6), of
plausible magnitude (within :data:`GAIN_FACTOR` = 10 of the prediction) and of the right sign.
A record too short for :data:`MIN_SEGMENTS` segments, or with no bin near its band, is not
tested (:attr:`Plausibility.tested` is False).

Notes
-----
The statistics and the margins behind the factor 10: docs/formats.md#real-hardware-through-files
and ``tests/test_reply_plausibility.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft
from scipy import signal, stats

__all__ = ["FALSE_ALARM", "GAIN_FACTOR", "MAX_SEGMENT", "MIN_SEGMENTS", "Plausibility",
           "predicted_response", "reply_plausibility"]

FALSE_ALARM = 1e-6
"""Probability that the coherence test refuses a reply that does respond (pure chance)."""

GAIN_FACTOR = 10.0
"""Largest accepted ratio between the measured and the predicted response RMS, either way."""

MIN_SEGMENTS = 8
"""Fewest non-overlapping segments the coherence is estimated on."""

MAX_SEGMENT = 512
"""Longest segment [samples] (25.6 s at 20 Hz: bins 0.039 Hz apart)."""

_EXCITED = 1e-4  # a bin is excited if its predicted response power is >= this share of the most


@dataclass(frozen=True)
class Plausibility:
    """The statistics of one reply against its profile and the model.

    Attributes
    ----------
    segments : int
        Number ``K`` of segments (0 if the record was too short to test).
    bins : int
        Number ``M`` of uncorrelated excited bins in the coherence test.
    statistic : float
        Fisher's ``T`` over those bins.
    threshold : float
        Its chi-square(2 M) quantile at :data:`FALSE_ALARM`.
    gain_ratio : float
        ``rho``, measured over predicted response RMS.
    correlation : float
        ``c``, the sign agreement in [-1, 1].

    Examples
    --------
    >>> Plausibility(8, 3, 5.0, 40.3, 1.0, 0.9).problem()  # doctest: +ELLIPSIS
    'the reply does not cohere with the profile (coherence statistic 5 < 40.3 over 3 bins, ...'
    >>> Plausibility(8, 3, 900.0, 40.3, 1e3, 0.9).problem()  # doctest: +ELLIPSIS
    'the reply is 1e+03 times the response the study predicts (allowed 0.1 to 10): ...'
    >>> Plausibility(0, 0, 0.0, 0.0, 0.0, 0.0).problem() is None
    True
    >>> round(Plausibility(8, 1, 2.0, 27.6, 1.0, 1.0).p_value, 4)  # chi-square(2): exp(-T / 2)
    0.3679
    """

    segments: int
    bins: int
    statistic: float
    threshold: float
    gain_ratio: float
    correlation: float

    @property
    def p_value(self) -> float:
        """Probability that a reply without response gives a coherence statistic this large."""
        return float(stats.chi2.sf(self.statistic, 2 * self.bins)) if self.tested else 1.0

    @property
    def tested(self) -> bool:
        """Whether the record was long enough to test."""
        return self.segments > 0

    def problem(self) -> str | None:
        """Why the reply is not a response to the profile, in one line, or None."""
        if not self.tested:
            return None
        if not self.statistic >= self.threshold:
            return (f"the reply does not cohere with the profile (coherence statistic "
                    f"{self.statistic:.3g} < {self.threshold:.3g} over {self.bins} bins, "
                    f"false-alarm probability {FALSE_ALARM:g}): noise, not a response (a dead "
                    "or disconnected gyro, or the reply to another profile)")
        if not 1.0 / GAIN_FACTOR <= self.gain_ratio <= GAIN_FACTOR:
            return (f"the reply is {self.gain_ratio:.3g} times the response the study predicts "
                    f"(allowed {1.0 / GAIN_FACTOR:g} to {GAIN_FACTOR:g}): wrong units or scale "
                    "(rad expected)")
        if not self.correlation > 0.0:
            return (f"the reply moves against the response the study predicts (correlation "
                    f"{self.correlation:.2f}): its sign is flipped")
        return None


def reply_plausibility(u: np.ndarray, delta: np.ndarray, dt: float,
                       band_hz: tuple[float, float],
                       response: Callable[[np.ndarray], np.ndarray]) -> Plausibility:
    """Test a reply's delta angles against its profile and the model's predicted response.

    Parameters
    ----------
    u : array_like, shape (N,)
        The profile (held inputs).
    delta : array_like, shape (N,)
        The reply's delta angles [rad], ``delta[k]`` read at ``k dt``.
    dt : float
        Sample period [s].
    band_hz : (float, float)
        The band the profile excites [Hz].
    response : callable
        ``response(f_hz)``: the predicted complex response from ``u`` to ``delta`` at those
        frequencies (0 < f < 1 / (2 dt)).

    Returns
    -------
    Plausibility

    Examples
    --------
    A first-order lag driven by white noise, read with a little noise, against its own model;
    then pure noise, and the response in mrad:

    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(4000)
    >>> d = lfilter([0.0, 0.1], [1.0, -0.9], u) + 0.01 * rng.standard_normal(4000)
    >>> model = lambda f: 0.1 * np.exp(-2j * np.pi * f * 0.05) / (
    ...     1.0 - 0.9 * np.exp(-2j * np.pi * f * 0.05))
    >>> check = reply_plausibility(u, d, 0.05, (0.1, 5.0), model)
    >>> check.problem() is None, round(check.gain_ratio, 2), check.correlation > 0.99
    (True, 1.0, True)
    >>> reply_plausibility(u, rng.standard_normal(4000), 0.05, (0.1, 5.0), model).problem()[:35]
    'the reply does not cohere with the '
    >>> reply_plausibility(u, 1e3 * d, 0.05, (0.1, 5.0), model).problem()[:30]
    'the reply is 1e+03 times the r'
    """
    u = np.asarray(u, dtype=float)
    delta = np.asarray(delta, dtype=float)
    length = min(MAX_SEGMENT, 2 ** math.floor(math.log2(max(len(u) // MIN_SEGMENTS, 1))))
    k = np.arange(1, length // 2)
    f = k / (length * dt)
    spacing = 1.0 / (length * dt)  # the band widened by a bin: a dwell may fall between bins
    in_band = k[(f >= band_hz[0] - spacing) & (f <= band_hz[1] + spacing)]
    if length < 4 or in_band.size == 0:
        return Plausibility(0, 0, 0.0, 0.0, 0.0, 0.0)
    with np.errstate(all="ignore"):  # extreme replies give inf / nan: refused below
        return _statistics(predicted_response(u, dt, band_hz, response), delta, length,
                           in_band)


def _statistics(p: np.ndarray, delta: np.ndarray, length: int, in_band: np.ndarray
                ) -> Plausibility:
    """The three checks' statistics of the reply ``delta`` against the prediction ``p``."""
    count = len(p) // length
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(length) / length)
    spectra = [np.fft.rfft(window * _detrended(x[: count * length].reshape(count, length)),
                           axis=1)[:, in_band] for x in (p, delta)]
    s_pp = np.sum(np.abs(spectra[0]) ** 2, axis=0)
    if not (np.all(np.isfinite(s_pp)) and np.max(s_pp) > 0):
        return Plausibility(0, 0, 0.0, 0.0, 0.0, 0.0)  # the model predicts no response here
    s_dd = np.sum(np.abs(spectra[1]) ** 2, axis=0)
    s_dp = np.sum(np.conj(spectra[0]) * spectra[1], axis=0)
    excited = s_pp >= _EXCITED * np.max(s_pp)
    bins, s_pp, s_dd, s_dp = in_band[excited], s_pp[excited], s_dd[excited], s_dp[excited]
    coherence = np.abs(s_dp) ** 2 / (s_pp * s_dd)
    coherence = np.where(np.isfinite(coherence), coherence, 0.0)
    tested = _spaced(bins)
    statistic = float(-2.0 * (count - 1) * np.sum(
        np.log(np.maximum(1.0 - coherence[tested], 1e-300))))
    measured = np.sum(np.abs(s_dp) ** 2 / s_pp)
    ratio = float(np.sqrt(measured / np.sum(s_pp)))
    agreement = float(np.sum(np.real(s_dp)) / np.sqrt(measured * np.sum(s_pp)))
    threshold = float(stats.chi2.isf(FALSE_ALARM, 2 * int(np.count_nonzero(tested))))
    return Plausibility(count, int(np.count_nonzero(tested)), statistic, threshold,
                        ratio if math.isfinite(ratio) else math.inf,
                        agreement if math.isfinite(agreement) else 0.0)


def predicted_response(u: np.ndarray, dt: float, band_hz: tuple[float, float],
                       response: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """The model's response to ``u`` from rest, in and near the band (FFT, zero-padded).

    The record is padded with at least ``max(N, 2400)`` zeros, so that a lightly damped
    mode rings down before the circular convolution wraps; only the bins within a factor 2
    of the band, where ``u`` has power, are filtered (the rest is left out: the checks look
    inside the band).

    Examples
    --------
    A pure one-sample delay returns the record delayed (inside the band):

    >>> u = np.sin(2 * np.pi * 1.0 * np.arange(400) * 0.05)
    >>> p = predicted_response(u, 0.05, (0.5, 2.0), lambda f: np.exp(-2j * np.pi * f * 0.05))
    >>> bool(np.max(np.abs(p[50:350] - u[49:349])) < 0.05)
    True
    """
    padded = scipy.fft.next_fast_len(len(u) + max(len(u), 2400), real=True)
    spectrum = np.fft.rfft(np.asarray(u, dtype=float), padded)
    f = np.fft.rfftfreq(padded, dt)
    power = np.abs(spectrum) ** 2
    near = (f >= 0.5 * band_hz[0]) & (f <= min(2.0 * band_hz[1], 0.999 * 0.5 / dt))
    near &= power >= 1e-8 * np.max(power[near], initial=0.0)
    filtered = np.zeros_like(spectrum)
    filtered[near] = spectrum[near] * np.asarray(response(f[near]), dtype=complex)
    return np.fft.irfft(filtered, padded)[: len(u)]


def _detrended(segments: np.ndarray) -> np.ndarray:
    """Each segment less its least-squares line (offsets and drifts of the reply)."""
    return signal.detrend(segments, axis=1, type="linear")


def _spaced(bins: np.ndarray) -> np.ndarray:
    """Mask of bins at least three apart (uncorrelated under the periodic Hann window)."""
    keep = np.zeros(bins.size, dtype=bool)
    last = -3
    for index, k in enumerate(bins):
        if k - last >= 3:
            keep[index] = True
            last = k
    return keep
