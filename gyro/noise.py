"""Gyro rate noise at the 2 kHz internal rate: white (ARW), bias instability, rate random walk.

Bias instability ``B`` is realised as a sum of stationary first-order Gauss-Markov processes,
each started from its stationary distribution, with time constants spaced two per decade from
``flicker_tau_min / sqrt(10)`` to ``flicker_tau_max * sqrt(10)`` and variances fitted
(non-negative least squares) so that their summed Allan deviation equals
``FLICKER_FACTOR * B`` (``sqrt(2 ln 2 / pi) = 0.664``) over ``[flicker_tau_min,
flicker_tau_max]``; the design is flat there to well under 1 %.

Each noise term draws from its own child of the generator given to :class:`RateNoise`, in
time order, so drawing a record in pieces gives the same numbers as drawing it at once.

The bias-instability processes are slow (time constants of seconds and more against the 0.5 ms
internal step), so :class:`RateNoise` generates them at the rate they need: exactly, as the
same Gauss-Markov processes, on a coarse grid of nodes ``hop`` internal samples apart (``hop =
markov_hop(smallest time constant)``, at most 64, so that a node step is at most 1/50 of the
fastest time constant), and linearly interpolated between nodes.  The process is exact at the
nodes; between them interpolation lowers its variance by at most ``hop dt / (4 T) < 0.5 %``,
which changes the total Allan variance of the default gyro by less than 1e-3 of itself at every
averaging time (``tests/test_gyro_noise.py`` computes it exactly from the covariance).  This is
about 30 times cheaper than advancing nine processes at 2 kHz.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from gyro.config import INTERNAL_RATE, GyroConfig

__all__ = [
    "DEG",
    "FLICKER_FACTOR",
    "MarkovTerm",
    "RateNoise",
    "flicker_bank",
    "gauss_markov_allan_variance",
    "markov_hop",
    "noise_densities",
    "noise_processes",
]

DEG = math.pi / 180.0
"""One degree [rad]."""

FLICKER_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)
"""Allan deviation plateau of flicker rate noise per unit bias instability (0.664)."""

_PER_DECADE = 2
_FIT_POINTS = 60
_MAX_HOP = 64
_HOP_FRACTION = 50.0  # nodes per fastest time constant, at least


def markov_hop(time_constant: float) -> int:
    """Internal samples between the nodes of slow Gauss-Markov noise with this time constant.

    Parameters
    ----------
    time_constant : float
        The fastest time constant of the bank [s].

    Examples
    --------
    >>> markov_hop(3.16), markov_hop(0.01), markov_hop(1e-4)
    (64, 1, 1)
    """
    return max(1, min(_MAX_HOP, math.floor(time_constant * INTERNAL_RATE / _HOP_FRACTION)))


def noise_densities(config: GyroConfig) -> tuple[float, float, float]:
    """Convert the datasheet noise figures of a config to SI.

    Parameters
    ----------
    config : GyroConfig

    Returns
    -------
    arw : float
        Angle random walk [rad/sqrt(s)] (from deg/sqrt(h)).
    bias_instability : float
        Bias instability [rad/s] (from deg/h).
    rate_random_walk : float
        Rate random walk [rad/s/sqrt(s)] (from deg/h/sqrt(h)).

    Examples
    --------
    >>> [f"{v:.4e}" for v in noise_densities(GyroConfig())]
    ['2.6180e-05', '1.0666e-05', '0.0000e+00']
    """
    full = config.resolved()
    return (full.arw * DEG / 60.0, full.bias_instability * DEG / 3600.0,
            full.rate_random_walk * DEG / 3600.0 / 60.0)


def gauss_markov_allan_variance(tau: np.ndarray, time_constant: float,
                                variance: float) -> np.ndarray:
    """Allan variance of a stationary first-order Gauss-Markov rate process.

    ``AVAR(tau) = q^2 (T/tau)^2 (2 tau/T - 3 + 4 exp(-tau/T) - exp(-2 tau/T))`` for the
    autocovariance ``q^2 exp(-|s|/T)``.

    Parameters
    ----------
    tau : array_like
        Averaging times [s].
    time_constant : float
        Correlation time ``T`` [s].
    variance : float
        Process variance ``q^2`` [(rad/s)^2].

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> float(gauss_markov_allan_variance(1e6, 1.0, 1.0) * 1e6)  # white limit 2 q^2 T / tau
    1.999997
    """
    x = np.asarray(tau, dtype=float) / time_constant
    return variance * (2.0 / x - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / x**2)


def flicker_bank(bias_instability: float, tau_min: float,
                 tau_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Time constants and variances of the Gauss-Markov sum that models bias instability.

    Parameters
    ----------
    bias_instability : float
        ``B`` [rad/s]; the summed Allan deviation is ``FLICKER_FACTOR * B``.
    tau_min, tau_max : float
        Averaging times [s] between which the Allan deviation is flat.

    Returns
    -------
    time_constants : numpy.ndarray
        [s], ascending.
    variances : numpy.ndarray
        [(rad/s)^2], non-negative.

    Examples
    --------
    >>> T, q2 = flicker_bank(1.0, 10.0, 1e4)
    >>> len(T), float(T[0]).__round__(3)
    (9, 3.162)
    >>> tau = np.logspace(1, 4, 7)
    >>> adev = np.sqrt(sum(gauss_markov_allan_variance(tau, t, v) for t, v in zip(T, q2)))
    >>> bool(np.all(np.abs(adev / FLICKER_FACTOR - 1) < 0.005))
    True
    """
    low, high = math.log10(tau_min) - 0.5, math.log10(tau_max) + 0.5
    count = round((high - low) * _PER_DECADE) + 1
    time_constants = np.logspace(low, high, count)
    tau = np.logspace(math.log10(tau_min), math.log10(tau_max), _FIT_POINTS)
    basis = np.column_stack([gauss_markov_allan_variance(tau, t, 1.0) for t in time_constants])
    unit, _ = optimize.nnls(basis, np.ones(_FIT_POINTS))
    return time_constants, unit * (FLICKER_FACTOR * bias_instability) ** 2


@dataclass(frozen=True)
class MarkovTerm:
    """One first-order noise term ``x[n] = pole * x[n-1] + drive * e[n]`` at 2 kHz.

    ``pole = 0`` is white noise, ``pole = 1`` a random walk (started at 0), otherwise a
    Gauss-Markov process started from its stationary distribution (``start_sd``).

    Examples
    --------
    >>> MarkovTerm(pole=0.0, drive=1.0, start_sd=0.0).pole
    0.0
    """

    pole: float
    drive: float
    start_sd: float


def noise_processes(config: GyroConfig) -> list[MarkovTerm]:
    """The noise terms of a config at the 2 kHz internal rate.

    Parameters
    ----------
    config : GyroConfig

    Returns
    -------
    list of MarkovTerm
        White noise (ARW) first, then the bias-instability Gauss-Markov terms (those with
        non-zero variance), then the rate random walk; every axis has the same terms.

    Examples
    --------
    >>> terms = noise_processes(GyroConfig())
    >>> len(terms), f"{terms[0].drive:.4e}", terms[-1].pole
    (11, '1.1708e-03', 1.0)
    """
    arw, bias_instability, rrw = noise_densities(config)
    dt = 1.0 / INTERNAL_RATE
    terms = [MarkovTerm(0.0, arw / math.sqrt(dt), 0.0)]
    if bias_instability > 0:
        time_constants, variances = flicker_bank(
            bias_instability, config.flicker_tau_min, config.flicker_tau_max)
        for time_constant, variance in zip(time_constants, variances, strict=True):
            if variance > 0:
                pole = math.exp(-dt / time_constant)
                sd = math.sqrt(variance)
                terms.append(MarkovTerm(pole, sd * math.sqrt(1.0 - pole**2), sd))
    terms.append(MarkovTerm(1.0, rrw * math.sqrt(dt), 0.0))
    return terms


class RateNoise:
    """Three-axis rate noise [rad/s] sampled at the 2 kHz internal rate, drawn in time order.

    Parameters
    ----------
    config : GyroConfig
    rng : numpy.random.Generator
        Its children (``rng.spawn``) drive the white, bias-instability and rate-random-walk
        terms; ``rng`` itself is not drawn from.

    Examples
    --------
    >>> noise = RateNoise(GyroConfig(), np.random.default_rng(1))
    >>> a = noise.draw(1000)
    >>> noise.reset()
    >>> b = np.concatenate([noise.draw(300), noise.draw(700)])
    >>> a.shape, bool(np.array_equal(a, b))
    ((1000, 3), True)
    """

    def __init__(self, config: GyroConfig, rng: np.random.Generator):
        terms = noise_processes(config)
        self._white_sd = terms[0].drive
        self._walk_sd = terms[-1].drive
        markov = terms[1:-1]
        dt = 1.0 / INTERNAL_RATE
        fastest = min((-dt / math.log(t.pole) for t in markov), default=math.inf)
        self.hop = markov_hop(fastest) if markov else 1
        # the same processes, stepped from node to node
        self._poles = np.array([term.pole**self.hop for term in markov])
        self._stationary_sd = np.array([term.start_sd for term in markov])
        self._drive = self._stationary_sd * np.sqrt(1.0 - self._poles**2)
        self._streams = rng.spawn(3)
        self._initial = [copy.deepcopy(s.bit_generator.state) for s in self._streams]
        self.reset()

    def reset(self) -> None:
        """Go back to the state just after construction (same numbers again)."""
        for stream, state in zip(self._streams, self._initial, strict=True):
            stream.bit_generator.state = copy.deepcopy(state)
        self._markov_state: np.ndarray | None = None
        self._nodes = np.zeros((0, 3))  # node sums from node self._first_node on
        self._first_node = 0
        self._drawn = 0
        self._walk_state = np.zeros((1, 3))

    def draw(self, n: int) -> np.ndarray:
        """Return the next ``n`` internal samples of rate noise, shape (n, 3) [rad/s]."""
        total = np.zeros((n, 3))
        white, markov, walk = self._streams
        if self._white_sd > 0:
            total += self._white_sd * white.standard_normal((n, 3))
        if len(self._poles):
            total += self._markov(markov, n)
        self._drawn += n
        if self._walk_sd > 0:
            steps = self._walk_sd * walk.standard_normal((n, 3))
            path, self._walk_state = signal.lfilter([1.0], [1.0, -1.0], steps, axis=0,
                                                    zi=self._walk_state)
            total += path
        return total

    def _markov(self, stream: np.random.Generator, n: int) -> np.ndarray:
        """Samples ``drawn .. drawn + n - 1``, interpolated between nodes ``hop`` apart."""
        hop = self.hop
        first, offset = divmod(self._drawn, hop)
        last = (self._drawn + n - 1) // hop  # node steps first .. last are touched
        needed = last + 2 - self._first_node
        if needed > len(self._nodes):
            self._nodes = np.concatenate([self._nodes,
                                          self._new_nodes(stream, needed - len(self._nodes))])
        nodes = self._nodes[first - self._first_node:needed]
        ramp = (np.arange(hop) / hop)[None, :, None]
        steps = nodes[:-1, None, :] * (1.0 - ramp) + nodes[1:, None, :] * ramp
        values = steps.reshape(-1, 3)[offset:offset + n]
        keep = (self._drawn + n) // hop - self._first_node
        self._nodes = self._nodes[keep:]
        self._first_node += keep
        return values

    def _new_nodes(self, stream: np.random.Generator, count: int) -> np.ndarray:
        """The next ``count`` node values, summed over the terms, shape (count, 3)."""
        terms = len(self._poles)
        if self._markov_state is None:
            start = self._stationary_sd[:, None] * stream.standard_normal((terms, 3))
            self._markov_state = (self._poles[:, None] * start)[:, None, :]
        shocks = stream.standard_normal((count, terms, 3))
        total = np.zeros((count, 3))
        for k in range(terms):
            path, self._markov_state[k] = signal.lfilter(
                [self._drive[k]], [1.0, -self._poles[k]], shocks[:, k, :], axis=0,
                zi=self._markov_state[k])
            total += path
        return total
