"""A first-order lower bound on the time of *any* experiment, and its duality certificate.

The least-costly design programme of :mod:`identification.design_programme` (minimise the
duration ``T`` such that the predicted frequency-response uncertainty meets its target at
every grid frequency) with the tones' power replaced by what *any* input within the peak
limits can carry: its energy per second is at most the peak squared, and its integral (the
momentum) obeys the momentum limit (:func:`_peak_rates`).  :func:`experiment_time_bound`
solves it on candidate frequencies (a relaxation of every design whose energy lies on them);
:func:`certified_time_bound` proves a bound for input energy anywhere in a span by Lagrangian
duality (:class:`TimeBoundCertificate`).  Benchmarks and tests use them to judge how far the
designs are from the least time; the campaign does not.

Examples
--------
For ``y = 2 u + e`` (``lambda`` = 1e-3, dt = 0.05 s) one second within the 0.007 N m limit adds
at most 0.98 to the information on ``b``; taking it from 25 to 100 needs ``75 / 0.98`` s:

>>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1e-3, 0.05,
...                np.array([[0.04]]), 1.0, 100)
>>> s = CampaignSettings(na=0, nb=1, nc=0, band_hz=(0.2, 2.0), torque_limit=0.007)
>>> f = np.geomspace(0.2, 2.0, 5)
>>> bound = experiment_time_bound(m, np.array([[25.0]]), np.zeros((1, 1)), s, f,
...                               np.full(5, 20 * np.log10(0.05)))
>>> bool(0.97 * 75.0 / 0.98 <= bound <= 75.0 / 0.98)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from identification.design_programme import (
    ACTIVE,
    CANDIDATES,
    CUTS_PER_ROUND,
    MAX_CUTS,
    TOLERANCE,
    DesignProgramme,
    energy_slopes,
)
from identification.excitation import ActuatorLimits, SpeedLimits
from identification.information import spectral_information
from identification.model import ArmaxModel
from identification.settings import CampaignSettings

__all__ = ["TimeBoundCertificate", "certified_time_bound", "experiment_time_bound"]

_CHECK_POINTS = 100_000
_CHECK_TOLERANCE = 1e-9
_CERTIFICATE_ROUNDS = 3
_LOWEST = 1e-12


def experiment_time_bound(
    model: ArmaxModel,
    prior_information: np.ndarray,
    noise_rate: np.ndarray,
    settings: CampaignSettings,
    f_hz: np.ndarray,
    target_db: np.ndarray,
    span_hz: tuple[float, float] | None = None,
) -> float:
    """Least experiment time [s] in which *any* input within the peak limits meets ``target_db``.

    To first order at ``model``: an input whose peaks stay within the limits carries at most the
    peak squared of energy per second, however it spreads it over frequency, and so does its
    integral (the momentum) within the momentum limit (:func:`_peak_rates`).  So the programme
    of :func:`~identification.input_design.design_experiment` with these limits instead of the
    tones' (on six times as many candidates over ``span_hz``, without the design margin or a
    least duration), started from ``prior_information`` and with ``noise_rate`` per sample, is a
    relaxation of every experiment design whose input energy lies on those candidates; the value
    of its last cutting-plane linear programme is below the exact optimum (each cut under-
    estimates a convex ratio).  Over the band the value is a smooth function of the candidates
    (the designs' own frequencies); far outside it, where the model is extrapolated, narrow
    features can make it depend on where the candidates fall.

    Parameters
    ----------
    model : ArmaxModel
        The reference model (ideally the truth, or a fit to a long record).
    prior_information : ndarray, shape (d, d)
        Information of the data before the experiment (e.g. the first two experiments).
    noise_rate : ndarray, shape (d, d)
        Information per sample the innovations carry (:func:`noise_information_rate`).
    settings : CampaignSettings
        Band, limits, ``dt``; ``max_experiment_duration`` is the longest time searched.
    f_hz, target_db : ndarray
        As for :func:`~identification.input_design.design_experiment`.
    span_hz : (float, float), optional
        Lowest and highest candidate [Hz]; default the band of interest (below 0.95 x
        Nyquist), where :func:`~identification.input_design.design_experiment` puts its tones too.

    Returns
    -------
    float
        The bound [s]; ``inf`` when not even ``max_experiment_duration`` can meet the target.

    Examples
    --------
    For ``y = 2 u + e`` (``lambda`` = 1e-3, dt = 0.05 s) a second within the 0.007 N m limit
    adds at most ``0.007^2 / (lambda dt) = 0.98`` to the information on ``b``; bringing
    ``sigma_G / |G|`` from 0.1 to 0.05 takes it from 25 to 100:

    >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1e-3, 0.05,
    ...                np.array([[0.04]]), 1.0, 100)
    >>> s = CampaignSettings(na=0, nb=1, nc=0, band_hz=(0.2, 2.0), torque_limit=0.007)
    >>> f = np.geomspace(0.2, 2.0, 5)
    >>> bound = experiment_time_bound(m, np.array([[25.0]]), np.zeros((1, 1)), s, f,
    ...                               np.full(5, 20 * np.log10(0.05)))
    >>> exact = 75.0 / 0.98
    >>> round(exact, 2), bool(0.97 * exact <= bound <= exact)
    (76.53, True)
    """
    problem, rates = _relaxed_programme(model, prior_information, noise_rate, settings, f_hz,
                                        target_db, span_hz)
    duration, _, feasible = problem.solve(rates, shortest=0.0, tolerance=TOLERANCE / 10.0)
    return duration if feasible else math.inf


def _relaxed_programme(model: ArmaxModel, prior_information: np.ndarray,
                       noise_rate: np.ndarray, settings: CampaignSettings, f_hz: np.ndarray,
                       target_db: np.ndarray, span_hz: tuple[float, float] | None
                       ) -> tuple[DesignProgramme, np.ndarray]:
    """The design programme on six times the candidates over ``span_hz``, constrained where
    ``target_db`` is finite, and the peak limits' energy rates on its candidates."""
    f = np.asarray(f_hz, dtype=float)
    target = np.asarray(target_db, dtype=float)
    constrained = np.isfinite(target)
    problem = DesignProgramme.build(model, (), settings, f[constrained], target[constrained],
                                    info0=prior_information, noise_rate=noise_rate,
                                    candidates=6 * CANDIDATES, span=span_hz)
    return problem, _peak_rates(problem.candidates, settings.limits())


@dataclass(frozen=True, eq=False)
class TimeBoundCertificate:
    """A first-order lower bound on the time of *any* experiment, proven by Lagrangian duality.

    Attributes
    ----------
    seconds : float
        The bound [s]: to first order at the model, no input within the peak limits whose
        energy lies anywhere in the checked span meets the target in less time.
    tangent_seconds : float
        Duration of the tangent point, the cutting-plane optimum on candidate frequencies [s]
        (the bound is at most a little below it when that point is near the optimum).
    multipliers : ndarray, shape (J,)
        ``mu_j >= 0`` of the ratio constraints at the constrained frequencies.
    limit_multipliers : ndarray, shape (L,)
        ``nu_l >= 0`` of the peak limits' power rows (torque, momentum[, angle]).
    checked : int
        Number of frequencies at which the energy coefficient was checked (>= 0 at each).
    residual : float
        Largest relative shortfall of the energy coefficient found at the checked
        frequencies before the repair (``max_f A(f) / N(f) - 1``, see
        :func:`certified_time_bound`); the limit multipliers were scaled up by it.
    energy_hz, energy_seconds : ndarray
        Where the tangent point puts its energy [Hz], in seconds at the first limit's rate
        (the torque limit squared): where a least-time input spends its time.
    active_hz : ndarray
        Frequencies where the certificate's energy coefficient vanishes (local minima within
        0.1 %): the only ones where an input that attains the bound can put energy.

    Examples
    --------
    See :func:`certified_time_bound`.
    """

    seconds: float
    tangent_seconds: float
    multipliers: np.ndarray
    limit_multipliers: np.ndarray
    checked: int
    residual: float
    energy_hz: np.ndarray
    energy_seconds: np.ndarray
    active_hz: np.ndarray


def certified_time_bound(
    model: ArmaxModel,
    prior_information: np.ndarray,
    noise_rate: np.ndarray,
    settings: CampaignSettings,
    f_hz: np.ndarray,
    target_db: np.ndarray,
    span_hz: tuple[float, float] | None = None,
    points: int = _CHECK_POINTS,
) -> TimeBoundCertificate:
    """Least experiment time [s] of any peak-limited input, energy anywhere in ``span_hz``.

    The programme of :func:`experiment_time_bound` over input energy *densities* ``E(f) >= 0``
    on the whole span instead of candidate frequencies: minimise ``T`` subject to
    ``ratio_j(E, T) = g_j^H I(E, T)^-1 g_j / gamma_j <= 1`` (``I`` affine in ``E`` and ``T``)
    and ``int E / r_l df <= T`` for each peak limit (:func:`_peak_rates`).  Each ratio is
    convex, so its tangent plane at any point ``(E*, T*)`` lies below it everywhere, and for
    multipliers ``mu, nu >= 0`` weak duality gives

        T >= sum_j mu_j (ratio_j* - 1 - <grad ratio_j*, (E*, T*)>)

    for every feasible ``(E, T)``, provided the coefficient of ``T`` in the Lagrangian,
    ``1 + sum_j mu_j d ratio_j / dT - sum_l nu_l``, and that of ``E(f)``,
    ``N(f) - A(f)`` with ``N = sum_l nu_l / r_l(f)`` and ``A = sum_j mu_j v_j^H Re[F F^H]
    v_j / gamma_j`` (``v_j = I*^-1 g_j``, ``F = F_u(f)``), are ``>= 0`` at *every* ``f``.

    The tangent point is the optimum on candidates over the span (cutting planes, then
    sequential quadratic programming); the multipliers maximise the bound (a linear programme,
    HiGHS) with the ``E(f)`` constraint imposed where it binds, found among ``points``
    log-spaced frequencies from ``1e-12`` x Nyquist (or the span's lower edge) to the upper
    edge, plus 2001 within 30 bandwidths of each lightly damped root of ``A`` and ``C``, where
    ``F_u`` is sharp.  Every local maximum of ``A / N`` is then refined ten times finer, and
    ``nu`` is scaled up by the largest shortfall left (``residual``), all multipliers shrunk if
    the ``T`` coefficient turns negative.  (Below ``1e-12`` x Nyquist ``A / N`` has reached its
    limit: with the momentum limit both go as ``1 / f^2`` when ``A`` has a root at 1, else ``A``
    stays finite.)  While the bound is more than 2 % below the tangent point, the frequencies
    where the ``E(f)`` coefficient nearly vanishes join the candidates and all is repeated
    (three rounds at most); the highest bound is returned.  The bound is first order at the
    model, as the design's predictions are.

    Parameters
    ----------
    model, prior_information, noise_rate, settings, f_hz, target_db
        As for :func:`experiment_time_bound`.
    span_hz : (float, float), optional
        Where the input may put energy [Hz]; default ``(0, Nyquist)``.
    points : int
        Log-spaced check frequencies.

    Returns
    -------
    TimeBoundCertificate

    Examples
    --------
    The case of :func:`experiment_time_bound`, whose exact answer is ``75 / 0.98`` s, now for
    any input spectrum up to Nyquist:

    >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1e-3, 0.05,
    ...                np.array([[0.04]]), 1.0, 100)
    >>> s = CampaignSettings(na=0, nb=1, nc=0, band_hz=(0.2, 2.0), torque_limit=0.007)
    >>> f = np.geomspace(0.2, 2.0, 5)
    >>> c = certified_time_bound(m, np.array([[25.0]]), np.zeros((1, 1)), s, f,
    ...                          np.full(5, 20 * np.log10(0.05)), points=2000)
    >>> exact = 75.0 / 0.98
    >>> round(c.seconds, 2), bool(c.seconds <= exact), bool(c.residual < 1e-9)
    (76.53, True, True)
    """
    nyquist = 0.5 / settings.dt
    low, high = (0.0, nyquist) if span_hz is None else span_hz
    candidates = (max(low, settings.band_hz[0] / 30.0), min(high, 0.95 * nyquist))
    problem, rates = _relaxed_programme(model, prior_information, noise_rate, settings, f_hz,
                                        target_db, candidates)
    limits = settings.limits()
    check = _DualCheck.build(model, limits, low, high, points)
    duration, seconds, _ = problem.solve(rates, shortest=0.0, tolerance=TOLERANCE / 10.0)
    best: TimeBoundCertificate | None = None
    for _ in range(_CERTIFICATE_ROUNDS):
        duration, seconds = problem.polish(seconds, duration, rates)
        certificate = check.certify(problem, seconds * rates[0], duration)
        if best is None or certificate.seconds > best.seconds:
            best = certificate
        if certificate.seconds >= (1.0 - TOLERANCE) * duration:
            break
        old = problem.candidates
        problem = problem.with_candidates(np.concatenate((old, certificate.active_hz)))
        seconds = _spread(seconds, old, problem.candidates)
        rates = _peak_rates(problem.candidates, limits)
    assert best is not None
    return best


@dataclass(frozen=True)
class _DualCheck:
    """The check frequencies of :func:`certified_time_bound`, with ``F_u`` and ``1 / r_l``."""

    model: ArmaxModel
    limits: ActuatorLimits | SpeedLimits
    f: np.ndarray               # (n,) [Hz]
    spectral: np.ndarray        # (n, d)
    inverse_rates: np.ndarray   # (L, n) in units of the first limit's rate

    @classmethod
    def build(cls, model: ArmaxModel, limits: ActuatorLimits | SpeedLimits, low: float,
              high: float, points: int) -> _DualCheck:
        bottom = low if low > 0.0 else _LOWEST * 0.5 / model.dt
        parts = [np.geomspace(bottom, high, points)]
        for root in np.concatenate((np.roots(model.a), np.roots(model.c))):
            if abs(root) > 0.9 and root.imag >= 0.0:
                centre = np.angle(root) / (2.0 * np.pi * model.dt)
                width = max(-math.log(abs(root)), 1e-9) / (2.0 * np.pi * model.dt)
                parts.append(centre + width * np.linspace(-30.0, 30.0, 2001))
        f = np.unique(np.concatenate(parts))
        return cls._at(model, limits, f[(f >= bottom) & (f <= high)])

    @classmethod
    def _at(cls, model: ArmaxModel, limits: ActuatorLimits | SpeedLimits, f: np.ndarray
            ) -> _DualCheck:
        rates = _peak_rates(f, limits)
        return cls(model, limits, f, spectral_information(model, f), rates[0] / rates)

    def certify(self, problem: DesignProgramme, energy: np.ndarray, duration: float
                ) -> TimeBoundCertificate:
        """The best multipliers for the tangent point ``(energy, duration)`` and their bound."""
        dt = self.model.dt
        unit = float(_peak_rates(problem.candidates[:1], self.limits)[0, 0])  # energy per s
        v = problem.solved_gradient(energy, duration)                         # (d, J)
        gamma = problem.gamma
        ratio = np.sum(problem.gradient.T.conj() * v, axis=0).real / gamma
        d_time = -np.sum(v.conj() * (problem.noise_rate @ v), axis=0).real / (dt * gamma)
        slopes = energy_slopes(problem.spectral, v) / gamma                  # (K, J)
        offset = ratio - 1.0 + energy @ slopes - d_time * duration
        rows = np.unique(np.searchsorted(self.f, np.concatenate(
            (np.geomspace(self.f[0], self.f[-1], 2000), problem.candidates))).clip(
            0, self.f.size - 1))
        # mu_j = column_j m_j with m_j = O(1): the slopes span many decades
        column = 1.0 / np.max(unit * energy_slopes(self.spectral[rows], v) / gamma, axis=0)
        levels = self.inverse_rates.shape[0]
        cost = -np.concatenate((offset * column, np.zeros(levels)))
        time_row = np.concatenate((-d_time * column, np.ones(levels)))[None, :]
        for _ in range(MAX_CUTS):
            block = np.hstack((unit * energy_slopes(self.spectral[rows], v) * (column / gamma),
                               -self.inverse_rates[:, rows].T))
            block /= np.max(np.abs(block), axis=1, keepdims=True)
            solution = optimize.linprog(cost, A_ub=np.vstack((time_row, block)),
                                        b_ub=np.concatenate(([1.0], np.zeros(rows.size))),
                                        bounds=[(0.0, None)] * cost.size, method="highs")
            x = np.clip(solution.x, 0.0, None)  # HiGHS may return -1e-11
            mu, nu = x[: gamma.size] * column, x[gamma.size :]
            shortfall = self._shortfall(v, mu / gamma * unit, nu)
            worst = _local_maxima(shortfall)
            new = np.setdiff1d(worst[shortfall[worst] > _CHECK_TOLERANCE], rows)
            if new.size == 0:
                break
            rows = np.union1d(rows, new[np.argsort(shortfall[new])[::-1][:CUTS_PER_ROUND]])
        residual = max(0.0, self._refined_shortfall(v, mu / gamma * unit, nu, shortfall))
        nu = nu * (1.0 + residual)
        spent_time = float(np.concatenate((-d_time, np.ones(levels))) @ np.concatenate((mu, nu)))
        scale = min(1.0, 1.0 / spent_time)
        active = np.unique(self.f[worst[shortfall[worst] > -1e-3]])
        spent = energy > ACTIVE * np.max(energy)
        return TimeBoundCertificate(float(scale * (offset @ mu)), duration, scale * mu,
                                    scale * nu, self.f.size, residual,
                                    problem.candidates[spent], energy[spent] / unit, active)

    def _shortfall(self, v: np.ndarray, weights: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """``A(f) / N(f) - 1`` at the check frequencies (``A`` per first-limit second)."""
        demand = _weighted_demand(self.spectral, v, weights)
        supply = nu @ self.inverse_rates
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(supply > 0.0, demand / supply, np.where(demand > 0, np.inf, 0.0)) - 1

    def _refined_shortfall(self, v: np.ndarray, weights: np.ndarray, nu: np.ndarray,
                           shortfall: np.ndarray) -> float:
        """The largest shortfall, ten times finer around each local maximum."""
        peaks = _local_maxima(shortfall)
        f = self.f
        finer = []
        for i in peaks:
            finer.append(np.linspace(f[max(i - 1, 0)], f[min(i + 1, f.size - 1)], 21))
        refined = _DualCheck._at(self.model, self.limits, np.unique(np.concatenate(finer)))
        return float(max(np.max(shortfall), np.max(refined._shortfall(v, weights, nu))))


def _weighted_demand(spectral: np.ndarray, v: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``sum_j w_j v_j^H Re[F F^H] v_j`` at each row ``F`` of ``spectral`` (``w_j > 0`` only)."""
    used = weights > 0.0
    return energy_slopes(spectral, v[:, used]) @ weights[used]


def _spread(seconds: np.ndarray, old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """``seconds`` at the candidates ``old`` placed on ``new`` (which holds them), else 0."""
    spread = np.zeros(new.size)
    spread[np.searchsorted(new, old)] = seconds
    return spread


def _local_maxima(values: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``values`` (ends included)."""
    padded = np.concatenate(([-np.inf], values, [-np.inf]))
    return np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]))


def _peak_rates(f: np.ndarray, limits: ActuatorLimits | SpeedLimits) -> np.ndarray:
    """Energy per second at ``f`` each peak limit allows any signal, one row per limit.

    A signal's mean square is at most its peak squared, and the energy at ``f`` of its
    integral (the momentum) is the torque's over ``(2 pi f)^2``: so the energies ``x_k`` of a
    torque within the torque, momentum and angle limits obey ``sum_k x_k / r_k <= T`` with
    ``r = torque_limit^2``, ``(momentum_limit 2 pi f)^2``, ``(angle_limit J (2 pi f)^2)^2``
    (a speed command: ``speed_amplitude^2`` and ``(torque_limit / (J_w 2 pi f))^2``).
    """
    omega = 2.0 * np.pi * f
    if isinstance(limits, SpeedLimits):
        rows = [np.full(f.size, limits.speed_amplitude**2),
                (limits.torque_limit / (limits.wheel_inertia * omega)) ** 2]
    else:
        rows = [np.full(f.size, limits.torque_limit**2), (limits.momentum_limit * omega) ** 2]
        if limits.angle_limit is not None:
            rows.append((limits.angle_limit * limits.inertia * omega**2) ** 2)
    return np.array(rows)
