"""Overlapping Allan deviation and the noise coefficients read from it.

For rate samples ``y[0..N-1]`` of period ``dt`` and a cluster of ``m`` samples
(``tau = m dt``), with the angle ``theta[k] = dt * sum_{i<k} y[i]`` (``k = 0..N``),

    AVAR(tau) = sum_{k=0}^{N-2m} (theta[k+2m] - 2 theta[k+m] + theta[k])^2
                / (2 tau^2 (N - 2m + 1)),

one cumulative sum for all taus and O(N) work per tau.

Coefficients (IEEE Std 952 slopes): angle random walk ``N`` is the ``-1/2`` line read at
``tau = 1 s`` (``N = sigma(1 s)``); bias instability is the plateau divided by 0.664, the
plateau being the minimum over ``tau <= record / 10`` of the curve smoothed by a weighted
non-negative least-squares fit ``AVAR = a / tau + b + c tau`` over ``1 s <= tau <= record/10``
(weights from the relative errors below; the raw minimum of a noisy curve is biased low, by
15-30 % for a 2 h record, because it picks the lowest of many noisy points; with fewer than
three points to fit, the raw minimum is used); rate random walk ``K`` and quantization ``Q``
are the ``+1/2`` and ``-1`` lines (``sigma = K sqrt(tau / 3)``, so ``K`` is the line's value
at ``tau = 3 s``, and ``sigma = sqrt(3) Q / tau``) drawn tangent to the curve from below over
``tau <= record / 10``.  Where the curve's local log-log slope at the touching point is not
within 0.25 of the term's own slope (quantization), or where the curve at the touching point
is not above the white + flat fit ``AVAR = a / tau + b`` by more than two standard errors of
AVAR (rate random walk: the rising tail of a short record is mostly the noise of few
clusters), the data do not resolve the term and the reading is only an upper bound; it is
flagged as such.  Confidence intervals use the relative error of an Allan
deviation estimated from ``n = record / tau`` clusters, ``1 / sqrt(2 (n - 1))``, as a normal
interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from gyro.noise import DEG, FLICKER_FACTOR

__all__ = ["Coefficient", "NoiseCoefficients", "allan_deviation", "allan_relative_error",
           "noise_coefficients"]

_PER_DECADE = 10
_SLOPE_MARGIN = 0.25  # a tangent reading counts only where the local slope is this close
_RESOLVED_Z = 2.0  # standard errors by which a rate random walk must lift the curve


def allan_deviation(rate: np.ndarray, dt: float,
                    taus: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping Allan deviation of rate samples.

    Parameters
    ----------
    rate : array_like
        (N,) or (N, k) rate samples (any unit; the deviation has the same unit).
    dt : float
        Sample period [s].
    taus : array_like, optional
        Averaging times [s], whole multiples of ``dt`` from ``dt`` to ``(N - 1) // 2 * dt``.
        Default: cluster sizes spaced ten per decade (distinct whole numbers) over that range.

    Returns
    -------
    taus : numpy.ndarray
        (n_tau,) averaging times [s].
    adev : numpy.ndarray
        (n_tau,) or (n_tau, k) Allan deviation.

    Raises
    ------
    ValueError
        For fewer than 3 samples, non-finite data, a bad ``dt`` or a tau off the grid.

    Examples
    --------
    >>> taus, adev = allan_deviation(np.array([1.0, -1.0, 1.0, -1.0, 1.0]), dt=1.0)
    >>> taus.tolist(), adev.round(12).tolist()
    ([1.0, 2.0], [1.414213562373, 0.0])
    """
    y = np.asarray(rate, dtype=float)
    if y.ndim not in (1, 2) or len(y) < 3:
        raise ValueError(f"rate must be (N,) or (N, k) with N >= 3, got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("rate must hold finite numbers only")
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    clusters = _cluster_sizes(len(y), dt, taus)
    theta = np.zeros((len(y) + 1, *y.shape[1:]))
    np.cumsum((y - y.mean(axis=0)) * dt, axis=0, out=theta[1:])
    avar = np.empty((len(clusters), *y.shape[1:]))
    work = np.empty_like(theta)
    for index, m in enumerate(clusters):
        second = work[:len(theta) - 2 * m]
        np.subtract(theta[2 * m:], theta[m:-m], out=second)
        second -= theta[m:-m]
        second += theta[:-2 * m]
        squares = np.einsum("i...,i...->...", second, second)
        avar[index] = squares / (2.0 * (m * dt) ** 2 * (len(y) - 2 * m + 1))
    return clusters * dt, np.sqrt(avar)


def _cluster_sizes(n: int, dt: float, taus: np.ndarray | None) -> np.ndarray:
    largest = (n - 1) // 2
    if taus is None:
        count = max(2, math.ceil(_PER_DECADE * math.log10(largest)) + 1)
        return np.unique(np.rint(np.logspace(0, math.log10(largest), count)).astype(int))
    wanted = np.atleast_1d(np.asarray(taus, dtype=float))
    clusters = np.rint(wanted / dt).astype(int)
    off_grid = np.abs(clusters * dt - wanted) > 1e-9 * np.abs(wanted)
    if wanted.ndim != 1 or np.any(off_grid) or np.any(clusters < 1) or np.any(clusters > largest):
        raise ValueError(f"taus must be whole multiples of dt = {dt:g} s between {dt:g} and "
                         f"{largest * dt:g} s, got {wanted.tolist()}")
    return clusters


def allan_relative_error(taus: np.ndarray, record_length: float) -> np.ndarray:
    """Relative standard error of an Allan deviation, ``1 / sqrt(2 (record/tau - 1))``.

    Parameters
    ----------
    taus : array_like
        Averaging times [s].
    record_length : float
        Length of the record [s].

    Returns
    -------
    numpy.ndarray
        ``inf`` where fewer than two clusters fit in the record.

    Examples
    --------
    >>> allan_relative_error(np.array([1.0, 50.0]), 100.0).round(4).tolist()
    [0.0711, 0.7071]
    """
    clusters = record_length / np.asarray(taus, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(clusters > 1, 1.0 / np.sqrt(2.0 * (clusters - 1.0)), np.inf)


@dataclass(frozen=True)
class Coefficient:
    """One noise coefficient in datasheet units with its confidence interval.

    Attributes
    ----------
    value, low, high : float
        Estimate and interval bounds.
    tau : float
        Averaging time [s] the estimate was read at (where the line touches the curve).
    unit : str
    upper_bound : bool
        True when the term is hidden by the others and ``value`` only bounds it.

    Examples
    --------
    >>> str(Coefficient(0.09, 0.085, 0.095, 1.0, "deg/sqrt(h)", False))
    '0.09 deg/sqrt(h) [0.085, 0.095] at tau = 1 s'
    >>> str(Coefficient(13.2, 10.4, 15.9, 180.0, "deg/h/sqrt(h)", True))
    'not resolved (< 13.2 deg/h/sqrt(h)) at tau = 180 s'
    """

    value: float
    low: float
    high: float
    tau: float
    unit: str
    upper_bound: bool

    def __str__(self) -> str:
        if self.upper_bound:  # an interval around a bound would claim a value
            return f"not resolved (< {self.value:.4g} {self.unit}) at tau = {self.tau:.4g} s"
        return (f"{self.value:.4g} {self.unit} [{self.low:.4g}, {self.high:.4g}] "
                f"at tau = {self.tau:.4g} s")


@dataclass(frozen=True)
class NoiseCoefficients:
    """Noise coefficients read from an Allan deviation curve (datasheet units).

    Attributes
    ----------
    arw : Coefficient
        Angle random walk [deg/sqrt(h)].
    bias_instability : Coefficient
        [deg/h].
    rate_random_walk : Coefficient
        [deg/h/sqrt(h)].
    quantization : Coefficient
        Angle quantization noise Q [deg] (``LSB / sqrt(12)`` for a rounding quantizer).
    confidence : float
        Probability covered by each interval.

    Examples
    --------
    >>> c = Coefficient(1.0, 0.9, 1.1, 1.0, "x", False)
    >>> NoiseCoefficients(c, c, c, c, 0.683).confidence
    0.683
    """

    arw: Coefficient
    bias_instability: Coefficient
    rate_random_walk: Coefficient
    quantization: Coefficient
    confidence: float


def noise_coefficients(taus: np.ndarray, adev: np.ndarray, record_length: float,
                       confidence: float = 0.683) -> NoiseCoefficients:
    """Read ARW, bias instability, rate random walk and quantization from an Allan deviation.

    Parameters
    ----------
    taus : array_like
        (n,) ascending averaging times [s]; must reach from at most 1 s to at least 1 s.
    adev : array_like
        (n,) Allan deviation of a rate [rad/s].
    record_length : float
        Length of the record the curve came from [s] (sets the plateau search range
        ``tau <= record_length / 10`` and the number of clusters).
    confidence : float
        Probability covered by each interval, in (0, 1).

    Returns
    -------
    NoiseCoefficients

    Raises
    ------
    ValueError
        Naming the argument that is malformed or too short.

    Examples
    --------
    >>> taus = np.logspace(-1, 3, 41)
    >>> adev = (0.1 * DEG / 60) / np.sqrt(taus)          # pure ARW of 0.1 deg/sqrt(h)
    >>> c = noise_coefficients(taus, adev, record_length=1e5)
    >>> round(c.arw.value, 6), c.rate_random_walk.upper_bound
    (0.1, True)
    """
    tau, sigma = _checked_curve(taus, adev, record_length, confidence)
    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    eligible = tau <= record_length / 10.0
    if not np.any(eligible):
        raise ValueError(f"taus must include values <= record_length / 10 = "
                         f"{record_length / 10:g} s")
    tau_e, sigma_e = tau[eligible], sigma[eligible]

    def interval(value: float, at: float, unit: str, bound: bool) -> Coefficient:
        spread = z * float(allan_relative_error(np.array([at]), record_length)[0])
        return Coefficient(float(value), max(0.0, float(value) * (1 - spread)),
                           float(value) * (1 + spread), float(at), unit, bool(bound))

    arw = math.exp(np.interp(0.0, np.log(tau), np.log(sigma * np.sqrt(tau))))
    smooth, flat = _smoothed(tau_e, sigma_e, record_length)
    plateau = int(np.argmin(smooth))
    walk = sigma_e * np.sqrt(3.0 / tau_e)
    touch_walk = int(np.argmin(walk))
    quant = sigma_e * tau_e / math.sqrt(3.0)
    touch_quant = int(np.argmin(quant))
    slope = np.gradient(np.log(sigma_e), np.log(tau_e)) if len(tau_e) > 1 else np.zeros(1)
    return NoiseCoefficients(
        arw=interval(arw / DEG * 60.0, 1.0, "deg/sqrt(h)", False),
        bias_instability=interval(smooth[plateau] / FLICKER_FACTOR / DEG * 3600.0,
                                  tau_e[plateau], "deg/h", not flat),
        rate_random_walk=interval(walk[touch_walk] / DEG * 3600.0 * 60.0, tau_e[touch_walk],
                                  "deg/h/sqrt(h)",
                                  not _walk_resolved(tau_e, sigma_e, record_length, touch_walk)),
        quantization=interval(quant[touch_quant] / DEG, tau_e[touch_quant], "deg",
                              abs(slope[touch_quant] + 1.0) > _SLOPE_MARGIN),
        confidence=confidence,
    )


def _smoothed(tau: np.ndarray, sigma: np.ndarray,
              record_length: float) -> tuple[np.ndarray, bool]:
    """Curve from the white + flat + random-walk fit, and whether the flat term is present."""
    terms = _fit(tau, sigma, record_length, (-1, 0, 1))
    if terms is None:
        return sigma, True
    fitted = np.column_stack([1.0 / tau, np.ones_like(tau), tau]) @ terms
    return np.sqrt(fitted), bool(terms[1] > 0)


def _fit(tau: np.ndarray, sigma: np.ndarray, record_length: float,
         powers: tuple[int, ...]) -> np.ndarray | None:
    """Weighted non-negative least squares of ``AVAR = sum_p c_p tau^p`` over ``tau >= 1 s``.

    The weights are the standard errors of AVAR, ``2 sigma^2 / sqrt(2 (n - 1))``; ``None``
    with fewer than three points to fit.
    """
    used = tau >= 1.0
    if np.count_nonzero(used) < 3:
        return None
    t, avar = tau[used], sigma[used] ** 2
    spread = 2.0 * allan_relative_error(t, record_length) * avar  # standard error of AVAR
    basis = np.column_stack([t ** float(p) for p in powers])
    terms, _ = optimize.nnls(basis / spread[:, None], avar / spread)
    return terms


def _walk_resolved(tau: np.ndarray, sigma: np.ndarray, record_length: float,
                   touch: int) -> bool:
    """Whether the curve where the ``+1/2`` line touches it lies above what white noise and a
    flat bias instability explain, by more than :data:`_RESOLVED_Z` standard errors.

    A rising tail of a short record is often noise (few clusters): a rate random walk read
    there is only an upper bound.
    """
    terms = _fit(tau, sigma, record_length, (-1, 0))
    if terms is None or tau[touch] < 1.0:
        return False
    explained = terms[0] / tau[touch] + terms[1]
    measured = sigma[touch] ** 2
    error = 2.0 * float(allan_relative_error(tau[touch:touch + 1], record_length)[0]) * measured
    return bool(measured - explained > _RESOLVED_Z * error)


def _checked_curve(taus: np.ndarray, adev: np.ndarray, record_length: float,
                   confidence: float) -> tuple[np.ndarray, np.ndarray]:
    tau = np.asarray(taus, dtype=float)
    sigma = np.asarray(adev, dtype=float)
    if tau.ndim != 1 or len(tau) < 2 or np.any(np.diff(tau) <= 0) or np.any(tau <= 0):
        raise ValueError("taus must be a 1-D ascending array of positive times [s]")
    if sigma.shape != tau.shape or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
        raise ValueError(f"adev must be positive finite values, one per tau ({tau.shape}); "
                         f"got shape {sigma.shape} (pass one axis at a time)")
    if not tau[0] <= 1.0 <= tau[-1]:
        raise ValueError(f"taus must span 1 s to read the angle random walk, "
                         f"got {tau[0]:g} .. {tau[-1]:g} s")
    if not (isinstance(record_length, int | float) and record_length >= tau[-1]):
        raise ValueError(f"record_length must be a number >= the largest tau ({tau[-1]:g} s),"
                         f" got {record_length!r}")
    if not (isinstance(confidence, float) and 0 < confidence < 1):
        raise ValueError(f"confidence must be a probability in (0, 1), got {confidence!r}")
    return tau, sigma
