"""Gyro rate noise: white (ARW), bias instability, rate random walk, generated per output.

Each axis's sensed rate carries first-order noise terms ``x[n] = a x[n-1] + d e[n]`` at the
2 kHz internal rate (:func:`noise_processes`): white noise, a bias-instability bank of
Gauss-Markov processes whose summed Allan deviation is 0.664 B over its range, and the rate
random walk.  :class:`OutputNoise` draws their sum through the gyro's filter and delta-angle
accumulation directly at the output rate, exactly in law (:func:`block_innovations`), from one
child generator per term in time order, so drawing a record in pieces equals drawing it at once.

Notes
-----
The block innovations' covariance: docs/gyro.md#noise-at-the-output-rate-exactly-in-law.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from gyro.config import INTERNAL_RATE, GyroConfig
from gyro.response import delta_angle_weights

__all__ = [
    "DEG",
    "FLICKER_FACTOR",
    "MarkovTerm",
    "OutputNoise",
    "block_innovations",
    "flicker_bank",
    "gauss_markov_allan_variance",
    "noise_densities",
    "noise_processes",
]

DEG = math.pi / 180.0
"""One degree [rad]."""

FLICKER_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)
"""Allan deviation plateau of flicker rate noise per unit bias instability (0.664)."""

_PER_DECADE = 2
_FIT_POINTS = 60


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


@dataclass(frozen=True)
class BlockInnovations:
    """One noise term seen block by block at the output rate (:func:`block_innovations`).

    Attributes
    ----------
    root : numpy.ndarray
        (k, P + 1): ``eta[b] = root^T g_b`` with ``g_b`` standard normal (drive included).
    state_gain : numpy.ndarray
        (P,) ``a_p``: the weight of the state before a block in each phase.
    decay : float
        ``a^D``, the state's decay over one block.
    start_sd : float
        Standard deviation of the state before block 0.

    Examples
    --------
    >>> term = MarkovTerm(pole=0.0, drive=1.0, start_sd=0.0)
    >>> block = block_innovations(term, np.full(3, 1.0), 2)
    >>> block.root.shape, block.decay
    ((2, 3), 0.0)
    """

    root: np.ndarray
    state_gain: np.ndarray
    decay: float
    start_sd: float


def block_innovations(term: MarkovTerm, weights: np.ndarray, decimation: int) -> BlockInnovations:
    """The per-block innovation factor of one first-order term (module text).

    Parameters
    ----------
    term : MarkovTerm
    weights : numpy.ndarray
        :func:`gyro.response.delta_angle_weights`.
    decimation : int
        ``D``, internal samples per output period.

    Returns
    -------
    BlockInnovations

    Examples
    --------
    White noise through a 2-sample sum at D = 2: one phase, variance 2 d^2 per output.

    >>> block = block_innovations(MarkovTerm(0.0, 1.0, 0.0), np.array([1.0, 1.0]), 2)
    >>> round(float((block.root[:, 0] ** 2).sum()), 12)
    2.0
    """
    D = decimation
    phases = -(-len(weights) // D)
    W = np.zeros(phases * D)
    W[:len(weights)] = weights
    W = W.reshape(phases, D)
    powers = term.pole ** np.arange(D + 1)
    spread = np.array([np.convolve(row, powers) for row in W])
    lags = D - np.arange(1, D + 1)
    F = np.vstack([spread[:, lags], powers[lags]])
    root = term.drive * np.linalg.qr(F.T, mode="r")
    return BlockInnovations(root, spread[:, D], float(term.pole**D), term.start_sd)


class _TermGroup:
    """Terms that share one random stream, drawn together block by block."""

    def __init__(self, terms: list[MarkovTerm], weights: np.ndarray, decimation: int):
        blocks = [block_innovations(t, weights, decimation) for t in terms
                  if t.drive > 0 or t.start_sd > 0]
        self.size = len(blocks)
        if blocks:
            self.roots = np.stack([b.root for b in blocks])          # (n, k, P + 1)
            self.gains = np.stack([b.state_gain for b in blocks])    # (n, P)
            self.decays = [b.decay for b in blocks]
            self.start_sd = np.array([b.start_sd for b in blocks])
        self.states: np.ndarray | None = None  # (n, 3) state before the next block
        self.carry: np.ndarray | None = None   # (n, 1, 3) lfilter state for the next block

    def parts(self, stream: np.random.Generator, blocks: int) -> np.ndarray:
        """Phase contributions (blocks, 3, P) of the next ``blocks`` blocks, summed over terms."""
        n, k, width = self.roots.shape
        phases = width - 1
        if self.states is None:
            self.states = self.start_sd[:, None] * stream.standard_normal((n, 3))
            self.carry = (np.array(self.decays)[:, None] * self.states)[:, None, :]
        shocks = stream.standard_normal((blocks, 3, n, k))
        # einsum's own loops (no BLAS): every element summed in the same order, however the
        # record is split
        total = np.einsum("bsj,jp->bsp", shocks.reshape(blocks, 3, n * k),
                          self.roots[:, :, :phases].reshape(n * k, phases))
        innovation = np.einsum("bsnk,nk->bsn", shocks, self.roots[:, :, phases])
        before = np.empty((blocks, 3, n))
        for i in range(n):
            after, self.carry[i] = signal.lfilter([1.0], [1.0, -self.decays[i]],
                                                  innovation[:, :, i], axis=0, zi=self.carry[i])
            before[0, :, i] = self.states[i]
            before[1:, :, i] = after[:-1]
            self.states[i] = after[-1]
        return total + np.einsum("bsn,np->bsp", before, self.gains)


class OutputNoise:
    """The noise's part of each output delta angle [rad], three axes, drawn in time order.

    Exactly in law the 2 kHz noise of :func:`noise_processes` through the gyro's filter and
    delta-angle sum (module text), without generating it at 2 kHz.

    Parameters
    ----------
    config : GyroConfig
    rng : numpy.random.Generator
        Its children (``rng.spawn``) drive the white, bias-instability and rate-random-walk
        terms; ``rng`` itself is not drawn from.

    Examples
    --------
    >>> noise = OutputNoise(GyroConfig(), np.random.default_rng(1))
    >>> a = noise.draw(100)
    >>> noise.reset()
    >>> b = np.concatenate([noise.draw(30), noise.draw(70)])
    >>> a.shape, bool(np.array_equal(a, b))
    ((100, 3), True)
    """

    def __init__(self, config: GyroConfig, rng: np.random.Generator):
        full = config.resolved()
        weights = delta_angle_weights(full)
        self.phases = -(-len(weights) // full.decimation)
        terms = noise_processes(full)
        self._groups = [_TermGroup(group, weights, full.decimation)
                        for group in (terms[:1], terms[1:-1], terms[-1:])]
        self._streams = rng.spawn(3)
        self._initial = [copy.deepcopy(s.bit_generator.state) for s in self._streams]
        self.reset()

    def reset(self) -> None:
        """Go back to the state just after construction (same numbers again)."""
        for stream, state in zip(self._streams, self._initial, strict=True):
            stream.bit_generator.state = copy.deepcopy(state)
        for group in self._groups:
            group.states = group.carry = None
        self._pending = np.zeros((self.phases - 1, 3, self.phases))
        self._started = False

    def draw(self, count: int) -> np.ndarray:
        """Return the noise of the next ``count`` outputs, shape (count, 3) [rad]."""
        P = self.phases
        if count <= 0:
            return np.zeros((0, 3))
        parts = np.zeros((count, 3, P))
        first = not self._started
        self._started = True
        blocks = count + (P - 1 if first else 0)
        for group, stream in zip(self._groups, self._streams, strict=True):
            if group.size:
                drawn = group.parts(stream, blocks)
                if first:  # blocks 0 .. P - 2 belong to outputs before the first one
                    self._pending += drawn[:P - 1]
                    drawn = drawn[P - 1:]
                parts += drawn
        window = np.concatenate([self._pending, parts])
        total = np.zeros((count, 3))
        for p in range(P):
            total += window[P - 1 - p:P - 1 - p + count, :, p]
        self._pending = window[len(window) - (P - 1):]
        return total
