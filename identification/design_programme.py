"""The least-costly design programme on candidate frequencies, solved by cutting planes.

Minimise the duration ``T`` over the seconds ``T_k`` spent at candidate frequencies ``f_k`` such
that ``g_j^H (I_0 + T R + sum_k T_k e_k M_k)^-1 g_j <= gamma_j`` at every constrained grid
frequency (:class:`DesignProgramme`; ``e_k`` the energy one second at ``f_k`` adds).  Each
ratio is convex in the variables, so Kelley's cutting-plane method with HiGHS solves it, and
SLSQP polishes the result.  :func:`identification.input_design.design_experiment` realises its
solution as a stepped dwell; :mod:`identification.time_bound` solves it with the energy any
input could carry, for a lower bound on the time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize

from identification.data import Experiment
from identification.excitation import MIN_PERIODS, Excitation
from identification.information import (
    noise_information_rate,
    response_jacobian,
    spectral_information,
)
from identification.model import ArmaxModel
from identification.settings import CampaignSettings
from identification.stepped import stepped_dwell, tone_limit, tone_power

__all__ = ["ACTIVE", "CANDIDATES", "CUTS_PER_ROUND", "MAX_CUTS", "TOLERANCE", "DesignProgramme",
           "energy_slopes"]

CANDIDATES = 32
"""Log-spaced candidate frequencies of a design (the model's modes in band are added)."""
ACTIVE = 1e-3
"""A candidate takes part in the realised dwell if its seconds exceed this share of the most."""
TOLERANCE = 0.02
"""Relative excess of the worst ratio over its limit at which the cutting planes stop."""
MAX_CUTS = 200
"""Most rounds of cutting planes."""
CUTS_PER_ROUND = 16
"""Most tangent planes added per round (at the worst ratios)."""
_SCALE = 100.0
_POLISH_ITERATIONS = 300


@dataclass
class DesignProgramme:
    """The least-costly design programme on candidate frequencies, in seconds of full power.

    :meth:`build` sets it up from a model, the data so far and the allowed ``sigma_G^2``
    (``gamma``) at the constrained frequencies; :meth:`solve` gives the least duration and
    the seconds per candidate, :meth:`realise` the stepped dwell that spends them.

    Examples
    --------
    ``y = 2 u + e``: the programme on one allowed ``sigma_G`` of 0.05 at 1 Hz needs more
    time than nothing and spends it where the limits allow the most energy:

    >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1e-3, 0.05,
    ...                np.array([[0.04]]), 1.0, 100)
    >>> s = CampaignSettings(na=0, nb=1, nc=0, band_hz=(0.2, 2.0), torque_limit=0.007)
    >>> problem = DesignProgramme.build(m, (), s, np.array([1.0]), np.array([-20.0]),
    ...                                 noise_rate=np.zeros((1, 1)), candidates=4)
    >>> duration, seconds, feasible = problem.solve(problem.energy_rate)
    >>> feasible, bool(duration > 0.0), problem.candidates.size == seconds.size
    (True, True, True)
    """

    model: ArmaxModel
    settings: CampaignSettings
    candidates: np.ndarray      # (K,) frequencies [Hz]
    energy_rate: np.ndarray     # (K,) energy per second of a tone at its limit [unit^2]
    spectral: np.ndarray        # (K, d) complex F_u
    noise_rate: np.ndarray      # (d, d) per sample
    info0: np.ndarray           # (d, d)
    gradient: np.ndarray        # (J, d) complex g_j
    gamma: np.ndarray           # (J,) allowed sigma_G^2

    @classmethod
    def build(cls, model: ArmaxModel, experiments: Sequence[Experiment],
              settings: CampaignSettings, f: np.ndarray, limit_db: np.ndarray, *,
              info0: np.ndarray | None = None, noise_rate: np.ndarray | None = None,
              candidates: int = CANDIDATES, span: tuple[float, float] | None = None
              ) -> DesignProgramme:
        low, high = settings.band_hz
        top = min(high, 0.95 * 0.5 / settings.dt)
        if span is not None:
            low, top = span
        modes = [m.frequency_hz for m in model.modes() if low <= m.frequency_hz <= top]
        grid = np.unique(np.concatenate((np.geomspace(low, top, candidates), modes)))
        limits = settings.limits()
        G, jac = response_jacobian(model, f)
        return cls(model, settings, grid,
                   tone_power(limits) * tone_limit(grid, limits) ** 2,
                   spectral_information(model, grid),
                   noise_rate=(noise_information_rate(model, experiments)
                               if noise_rate is None else noise_rate),
                   info0=np.linalg.inv(model.parameter_covariance) if info0 is None else info0,
                   gradient=jac,
                   gamma=np.abs(G) ** 2 * 10.0 ** (limit_db / 10.0))

    def with_candidates(self, f: np.ndarray) -> DesignProgramme:
        """The same programme on the candidate frequencies ``f`` [Hz]."""
        grid = np.unique(f)
        limits = self.settings.limits()
        return replace(self, candidates=grid,
                       energy_rate=tone_power(limits) * tone_limit(grid, limits) ** 2,
                       spectral=spectral_information(self.model, grid))

    def solved_gradient(self, energy: np.ndarray, duration: float) -> np.ndarray:
        """``v_j = I^-1 g_j`` (d, J), ``energy`` [unit^2 s] on the candidates in ``duration``."""
        weighted = self.spectral * np.sqrt(energy)[:, None]
        info = (self.info0 + duration / self.model.dt * self.noise_rate
                + (weighted.T.conj() @ weighted).real)
        return np.linalg.solve(info, self.gradient.T)

    def ratios(self, z: np.ndarray, per_second: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``sigma_G^2 / gamma`` at the constrained frequencies and its gradient (J, K + 1).

        ``z`` holds the seconds of full power per candidate and the duration, in units of
        ``_SCALE`` seconds; ``per_second`` the energy one such second puts at each candidate.
        """
        k = self.candidates.size
        v = self.solved_gradient(per_second * z[:k], z[k] * _SCALE)     # (d, J)
        value = np.sum(self.gradient.T.conj() * v, axis=0).real
        d_energy = -per_second[:, None] * energy_slopes(self.spectral, v)
        d_time = -np.sum(v.conj() * (self.noise_rate @ v), axis=0).real * _SCALE / self.model.dt
        gamma = self.gamma[:, None]
        return value / self.gamma, np.vstack((d_energy, d_time[None, :])).T / gamma

    def solve(self, energy_rate: np.ndarray, *, shortest: float | None = None,
              tolerance: float = TOLERANCE) -> tuple[float, np.ndarray, bool]:
        """Duration [s], seconds per candidate, and whether the target is met.

        ``energy_rate`` is the energy one second at each candidate adds [unit^2], or a
        row of such rates for each of several limits that must all hold (the seconds at the
        first row's rates, added over the candidates with the ratio of the rates, stay within
        the duration for every row);
        ``shortest`` the least duration [s] (default: MIN_PERIODS of the lowest candidate).

        Kelley's cutting-plane method: each ratio is convex in the variables, so its tangent
        planes bound it from below and the linear programme over the cuts so far (HiGHS) is a
        relaxation; it stops when its solution meets every constraint within ``tolerance``.
        A relaxation without solution within ``max_experiment_duration`` proves the target
        infeasible; the longest experiment then minimises the largest ratio the same way.
        """
        k = self.candidates.size
        rates = np.atleast_2d(energy_rate)
        per_second = rates[0] * _SCALE
        if shortest is None:
            shortest = MIN_PERIODS / self.candidates[0]
        shortest = shortest / _SCALE
        longest = self.settings.max_experiment_duration / _SCALE
        # sum_k z_k rate_0k / rate_rk <= T for every limit r (z_k: seconds at rate 0)
        power = np.hstack((rates[0] / rates, -np.ones((rates.shape[0], 1))))
        cost = np.concatenate((np.zeros(k), [1.0]))
        bounds = [(0.0, None)] * k + [(shortest, longest)]
        cuts = _Cuts(k + 1)
        z = self._cutting_planes(cost, power, bounds, per_second, cuts, tolerance,
                                 with_level=False)
        if z is not None:
            return float(z[k] * _SCALE), z[:k] * _SCALE, True
        # The tangent planes found so far bound the ratios below for the level problem too.
        fixed = [(0.0, None)] * k + [(longest, longest), (0.0, None)]
        w = self._cutting_planes(np.concatenate((np.zeros(k + 1), [1.0])),
                                 np.hstack((power, np.zeros((power.shape[0], 1)))), fixed,
                                 per_second, cuts,
                                 tolerance, with_level=True)
        assert w is not None
        return float(longest * _SCALE), w[:k] * _SCALE, False

    def polish(self, seconds: np.ndarray, duration: float, energy_rate: np.ndarray
               ) -> tuple[float, np.ndarray]:
        """A closer approach to the optimum of :meth:`solve`'s programme, from its solution.

        Sequential quadratic programming (SLSQP) with the exact ratios and gradients; Kelley's
        method converges slowly when many candidates share the energy.  Returns the duration
        [s] and the seconds per candidate.
        """
        k = self.candidates.size
        rates = np.atleast_2d(energy_rate)
        per_second = rates[0] * _SCALE
        power = np.hstack((rates[0] / rates, -np.ones((rates.shape[0], 1))))
        objective = np.concatenate((np.zeros(k), [1.0]))
        constraints = [
            {"type": "ineq", "fun": lambda z: 1.0 - self.ratios(z, per_second)[0],
             "jac": lambda z: -self.ratios(z, per_second)[1]},
            {"type": "ineq", "fun": lambda z: -power @ z, "jac": lambda z: -power}]
        start = np.concatenate((np.clip(seconds, 0.0, None), [duration])) / _SCALE
        solution = optimize.minimize(lambda z: z[k], start, jac=lambda z: objective,
                                     method="SLSQP", bounds=[(0.0, None)] * (k + 1),
                                     constraints=constraints,
                                     options={"maxiter": _POLISH_ITERATIONS, "ftol": 1e-12})
        z = np.clip(solution.x, 0.0, None)
        return float(z[k] * _SCALE), z[:k] * _SCALE

    def _cutting_planes(self, cost: np.ndarray, power: np.ndarray, bounds: list,
                        per_second: np.ndarray, cuts: _Cuts, tolerance: float, *,
                        with_level: bool) -> np.ndarray | None:
        """Kelley's method for ``min cost z`` s.t. ratios <= 1 (or <= the level variable)."""
        k = self.candidates.size
        best: tuple[float, np.ndarray] | None = None
        z = None
        for _ in range(MAX_CUTS):
            rows, limits = cuts.system(power, with_level)
            solution = optimize.linprog(cost, A_ub=rows, b_ub=limits, bounds=bounds,
                                        method="highs")
            if solution.status == 2:
                return None
            z = solution.x
            ratio, jac = self.ratios(z[: k + 1], per_second)
            level = z[-1] if with_level else 1.0
            worst = float(np.max(ratio))
            if best is None or worst < best[0]:
                best = (worst, z)
            if worst <= level * (1.0 + tolerance):
                return z
            chosen = np.argsort(ratio)[::-1][:CUTS_PER_ROUND]
            chosen = chosen[ratio[chosen] > level]
            cuts.add(jac[chosen], jac[chosen] @ z[: k + 1] - ratio[chosen])
        assert best is not None
        return best[1] if with_level else z

    def realise(self, duration: float, seconds: np.ndarray) -> Excitation:
        """The stepped dwell spending ``seconds`` at the candidates, stretched to ``duration``.

        More time at the same tones only adds information, so the tones share out what the
        programme left free (the duration's floor, or the longest experiment when infeasible).
        When the model already meets the target (no tone needs time) the campaign still needs
        an experiment, e.g. fresh data for the validation gate: the floor is spread evenly.
        """
        if not np.any(seconds > 0.0):
            seconds = np.ones_like(seconds)
        active = seconds > ACTIVE * np.max(seconds)
        share = seconds[active]
        length = min(max(duration, float(np.sum(share))), self.settings.max_experiment_duration)
        return stepped_dwell(self.candidates[active], share * (length / np.sum(share)),
                             self.settings.dt, self.settings.limits())


def energy_slopes(spectral: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v_j^H Re[F F^H] v_j`` (F, J): minus the slope of ``g_j^H I^-1 g_j`` per unit energy.

    ``spectral`` holds ``F`` at each candidate (rows), ``v`` the solved gradients
    ``I^-1 g_j`` (columns).

    Examples
    --------
    >>> energy_slopes(np.array([[1.0 + 1.0j]]), np.array([[2.0]])).round(9).tolist()
    [[8.0]]
    """
    first, second = spectral.conj() @ v, spectral @ v
    return 0.5 * (np.abs(first) ** 2 + np.abs(second) ** 2)


class _Cuts:
    """Tangent planes ``ratio_j(z) >= jac z - offset`` of the convex ratios, gathered so far."""

    def __init__(self, size: int):
        self.jac = np.zeros((0, size))
        self.offset = np.zeros(0)

    def add(self, jac: np.ndarray, offset: np.ndarray) -> None:
        self.jac = np.vstack((self.jac, jac))
        self.offset = np.concatenate((self.offset, offset))

    def system(self, power: np.ndarray, with_level: bool) -> tuple[np.ndarray, np.ndarray]:
        """``A z <= b``: the power rows, then ``jac z <= offset + 1`` (or ``- level`` column)."""
        free = np.zeros(power.shape[0])
        if with_level:
            rows = np.hstack((self.jac, -np.ones((self.offset.size, 1))))
            return np.vstack((power, rows)), np.concatenate((free, self.offset))
        return np.vstack((power, self.jac)), np.concatenate((free, self.offset + 1.0))
