"""Least-costly experiment design: the shortest experiment that brings the uncertainty down.

First-order (asymptotic) theory of the prediction-error method (Ljung, *System
Identification*, ch. 9): for the ARMAX model ``y = G u + H e`` with ``G = B/A``, ``H = C/A``
and innovations of variance ``lambda``, the inverse parameter covariance after ``N`` samples
is the information ``I = (1/lambda) sum_t psi(t) psi(t)^T`` with the predictor gradient

    psi(t) = H^-1 (dG/dtheta) u(t) + H^-1 (dH/dtheta) e(t).

Its input part is a filter of the input (:func:`input_information`: ``-B/(A C) u`` shifted for
each ``a_i``, ``u/C`` shifted for each ``b_j``), so it is *affine in the input spectrum*: a
sinusoid that carries the energy ``E`` [unit^2 s] at frequency ``w`` adds
``E / (lambda dt) Re[F_u(w) F_u(w)^H]`` with ``F_u = H^-1 dG/dtheta``
(:func:`spectral_information`).  The noise part grows with the record length only; it is
estimated per sample from the experiments already run (:func:`noise_information_rate`), which
also holds for models whose A has a root at or near 1 (the rigid-body integrator), where the
stationary formula breaks down.

After a new experiment the parameter covariance is predicted as
``P_new = (P_now^-1 + I_new)^-1`` and the frequency response variance as
``sigma_G^2(w) = g(w)^H P_new g(w)`` with ``g = dG/dtheta``, the quantity
:meth:`~identification.model.ArmaxModel.frequency_response_uncertainty` reports
(:func:`predicted_uncertainty`).

:func:`design_experiment` then solves the least-costly design problem on a frequency grid:
minimise the duration ``T`` over the seconds ``T_k`` spent at candidate frequencies ``f_k``
such that ``g_j^H (I_0 + T R + sum_k T_k p a_k^2 M_k)^-1 g_j <= gamma_j`` at every grid
frequency of the band (convex: a matrix-fractional function of the ``T_k``), with
``sum_k T_k <= T``.  The experiment is a stepped dwell (:func:`identification.stepped.
stepped_dwell`): one tone after the other, each at the peak ``a_k`` the torque and momentum
limits allow (:func:`~identification.stepped.tone_limit`), carrying ``p a_k^2`` per second at
``f_k`` (``p = 8 / pi^2`` for the square waves of a torque command).  Time-sharing keeps all of
the peak limit for every tone; a multisine shares it between its tones (the earlier design
realised one, with crest factors 2.2-2.8, i.e. a quarter of the power of a dwell chirp).  The
dwell is realised, its information recomputed *from the realised signal* (harmonics included),
and the time scaled up until the realised experiment meets the target.  When no experiment
within ``max_experiment_duration`` can, the design is the longest one that minimises the
worst ratio, and says so.

:mod:`identification.time_bound` solves the same programme for a lower bound on the time *any*
input within the peak limit needs (its energy per second is at most the peak squared).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize

from identification.data import Experiment
from identification.excitation import MIN_PERIODS, Excitation
from identification.model import ArmaxModel
from identification.predictor import gradient_rows
from identification.settings import CampaignSettings
from identification.stepped import stepped_dwell, tone_limit, tone_power

__all__ = [
    "DESIGN_MARGIN_DB",
    "ExperimentDesign",
    "design_experiment",
    "input_information",
    "noise_information_rate",
    "predicted_uncertainty",
    "spectral_information",
]

DESIGN_MARGIN_DB = 1.0
"""The design aims this far below the target [dB]: the refitted model moves a little."""

_CANDIDATES = 32
_ROUNDS = 5
_ACTIVE = 1e-3
_SCALE = 100.0
_TOLERANCE = 0.02
_MAX_CUTS = 200
_CUTS_PER_ROUND = 16
_POLISH_ITERATIONS = 300


@dataclass(frozen=True, eq=False)
class ExperimentDesign:
    """A designed experiment and what it is predicted to achieve.

    Attributes
    ----------
    excitation : Excitation
        The realised stepped dwell (``kind="stepped_dwell"``).
    duration : float
        Its length [s].
    f_hz : ndarray
        Frequency grid [Hz] of the prediction.
    predicted_relative_db : ndarray
        Predicted ``20 log10(sigma_G / |G|)`` after the experiment, from the realised signal.
    target_db : ndarray
        The relative uncertainty aimed at on ``f_hz`` [dB] (NaN outside the band).
    feasible : bool
        False when the realised experiment is predicted to miss the target somewhere: no
        experiment within ``max_experiment_duration`` meets it, and the design is the
        longest one, with the largest worst-case margin.
    reason : str
        One line saying what was designed and, when infeasible, why.

    Examples
    --------
    See :func:`design_experiment`.
    """

    excitation: Excitation
    duration: float
    f_hz: np.ndarray
    predicted_relative_db: np.ndarray
    target_db: np.ndarray
    feasible: bool
    reason: str


def input_information(model: ArmaxModel, u: np.ndarray) -> np.ndarray:
    """Information ``(1/lambda) sum_t psi_u psi_u^T`` a held input sequence adds, (d, d).

    ``psi_u`` is the input part of the predictor gradient at the model's parameters:
    ``-B/(A C) u(t - i)`` for ``a_i``, ``u(t - nk - j) / C`` for ``b_j``, zero for ``c_i``,
    i.e. the gradient :func:`~identification.armax.fit_armax` uses, evaluated on the
    noise-free output ``B/A u`` (each record conditioned on its first samples likewise).

    Examples
    --------
    For ``y = b u + e`` the information on ``b`` is ``sum u^2 / lambda``:

    >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 2.0], [1.0], dt=1.0, noise_variance=0.5)
    >>> float(input_information(m, np.ones(11))[0, 0])
    20.0
    """
    u = np.asarray(u, dtype=float)
    if model.integrator:  # the predictor of an ARIMAX model works on differenced data
        u = np.diff(u, prepend=0.0)
    orders = (model.na, model.nb, model.nc, model.nk)
    rows = gradient_rows(model.simulate(u), u, np.zeros(u.size), model.c, orders)
    return rows @ rows.T / model.noise_variance


def noise_information_rate(model: ArmaxModel, experiments: Sequence[Experiment]) -> np.ndarray:
    """Information per sample the innovations carry, estimated from the data so far, (d, d).

    ``P^-1`` minus the input information of every experiment, divided by the number of
    prediction errors, projected onto the positive semidefinite matrices.

    Examples
    --------
    A pure ARMA record (zero input) carries only noise information:

    >>> from identification.armax import fit_armax
    >>> rng = np.random.default_rng(0)
    >>> from scipy import signal
    >>> y = signal.lfilter([1.0], [1.0, -0.5], rng.standard_normal(4000))
    >>> u = np.zeros(4000); u[::50] = 1.0
    >>> m = fit_armax(Experiment(u, y + signal.lfilter([0, 1e-3], [1, -0.5], u), 1.0), 1, 1, 0)
    >>> rate = noise_information_rate(m, [Experiment(u, y, 1.0)])
    >>> round(float(rate[0, 0]), 1)  # E[y^2] / lambda = 1 / (1 - 0.25)
    1.3
    """
    info = np.linalg.inv(model.parameter_covariance)
    for experiment in experiments:
        info = info - input_information(model, experiment.u)
    values, vectors = np.linalg.eigh(0.5 * (info + info.T))
    return (vectors * np.clip(values, 0.0, None)) @ vectors.T / model.n_samples


def spectral_information(model: ArmaxModel, f_hz: np.ndarray) -> np.ndarray:
    """Complex ``F_u = H^-1 dG/dtheta / sqrt(lambda dt)`` on ``f_hz``, shape (F, d).

    A sinusoid carrying the energy ``E`` [unit^2 s] at ``f`` adds the information
    ``E Re[F_u F_u^H]``.

    Examples
    --------
    For ``y = b u + e`` a sinusoid of amplitude 1 over 100 s at dt = 1 (E = 50) adds
    ``sum u^2 / lambda = 50 / lambda``:

    >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 2.0], [1.0], dt=1.0, noise_variance=0.5)
    >>> F = spectral_information(m, np.array([0.1]))
    >>> round(float(50.0 * (F[0] @ F[0].conj()).real), 9)
    100.0
    """
    f = np.asarray(f_hz, dtype=float)
    _, jac = _response_jacobian(model, f)
    zinv = _delays(model, f)
    ratio = (zinv[:, : model.a.size] @ model.a) / (zinv[:, : model.c.size] @ model.c)
    if model.integrator:
        ratio = ratio * (1.0 - zinv[:, 1])
    return ratio[:, None] * jac / math.sqrt(model.noise_variance * model.dt)


def predicted_uncertainty(model: ArmaxModel, added: np.ndarray, f_hz: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Return ``|G|`` and the predicted ``sigma_G`` after adding the information ``added``.

    ``sigma_G^2 = g^H (P^-1 + added)^-1 g`` with ``g = dG/dtheta``; with ``added = 0`` this is
    the model's own :meth:`~ArmaxModel.frequency_response_uncertainty`.

    Examples
    --------
    >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1.0, 1.0,
    ...                np.array([[0.04]]), 1.0, 100)
    >>> gain, sigma = predicted_uncertainty(m, np.array([[75.0]]), np.array([0.1]))
    >>> round(float(gain[0]), 9), round(float(sigma[0]), 9)  # 1 / (25 + 75) = 0.01
    (2.0, 0.1)
    """
    f = np.asarray(f_hz, dtype=float)
    G, jac = _response_jacobian(model, f)
    info = np.linalg.inv(model.parameter_covariance) + added
    solved = np.linalg.solve(info, jac.T)
    variance = np.einsum("fd,df->f", jac.conj(), solved).real
    return np.abs(G), np.sqrt(np.clip(variance, 0.0, None))


def design_experiment(
    model: ArmaxModel,
    experiments: Sequence[Experiment],
    settings: CampaignSettings,
    f_hz: np.ndarray,
    target_db: np.ndarray,
) -> ExperimentDesign:
    """The shortest stepped dwell after which the predicted uncertainty meets ``target_db``.

    Parameters
    ----------
    model : ArmaxModel
        The current model (fitted to ``experiments``).
    experiments : sequence of Experiment
        The data so far (for the noise information per sample).
    settings : CampaignSettings
        Band, limits, ``dt`` and ``max_experiment_duration``.
    f_hz : ndarray
        Frequency grid [Hz] of the prediction.
    target_db : ndarray
        Allowed ``20 log10(sigma_G / |G|)`` on ``f_hz`` [dB]; NaN where unconstrained.  The
        design aims :data:`DESIGN_MARGIN_DB` below it.

    Returns
    -------
    ExperimentDesign

    Examples
    --------
    A first-order plant after a short white-noise record; the target asks for 10 dB less
    uncertainty than the model has:

    >>> from identification.armax import fit_armax
    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u = 0.007 * np.sign(rng.standard_normal(1200))
    >>> y = signal.lfilter([0.0, 1.0], [1.0, -0.9], u) + 1e-3 * rng.standard_normal(1200)
    >>> data = [Experiment(u, y, 0.05)]
    >>> model = fit_armax(data, 1, 1, 1)
    >>> s = CampaignSettings(na=1, nb=1, nc=1, band_hz=(0.2, 2.0), grid_points=40)
    >>> f = np.geomspace(0.2, 2.0, 40)
    >>> G, sigma = model.frequency_response_uncertainty(f)
    >>> target = 20 * np.log10(sigma / np.abs(G)) - 10.0
    >>> design = design_experiment(model, data, s, f, target)
    >>> design.feasible, bool(np.all(design.predicted_relative_db <= target + 1e-9))
    (True, True)
    >>> design.excitation.kind, bool(np.max(np.abs(design.excitation.u)) <= s.torque_limit)
    ('stepped_dwell', True)
    """
    f = np.asarray(f_hz, dtype=float)
    limit = np.asarray(target_db, dtype=float) - DESIGN_MARGIN_DB
    constrained = np.isfinite(limit)
    if not np.any(constrained):
        raise ValueError("target_db must be finite at one frequency at least")
    problem = _Problem.build(model, experiments, settings, f[constrained], limit[constrained])
    loss = 1.0
    for _ in range(_ROUNDS):
        duration, seconds, feasible = problem.solve(problem.energy_rate / loss)
        excitation = problem.realise(duration, seconds)
        added = (input_information(model, excitation.u)
                 + len(excitation) * problem.noise_rate)
        gain, sigma = predicted_uncertainty(model, added, f)
        relative = 20.0 * np.log10(sigma / gain)
        shortfall = float(np.max(relative[constrained] - limit[constrained]))
        if shortfall <= 0.0 or not feasible:
            break
        loss *= 10.0 ** (shortfall / 10.0) * 1.02
    worst = float(np.max(relative[constrained] - limit[constrained] - DESIGN_MARGIN_DB))
    feasible = worst <= 0.0
    tones = len(excitation.metadata["tones"])
    if feasible:
        reason = (f"optimal stepped dwell of {excitation.duration:g} s ({tones} tones), "
                  f"predicted worst margin {-worst:.1f} dB below target")
    else:
        reason = (f"infeasible within max_experiment_duration "
                  f"{settings.max_experiment_duration:g} s: the longest experiment "
                  f"({tones} tones) is predicted to stay {worst:.1f} dB above target")
    return ExperimentDesign(excitation, excitation.duration, f, relative, np.asarray(target_db),
                            feasible, reason)


@dataclass
class _Problem:
    """The least-costly design programme on candidate frequencies, in seconds of full power."""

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
              candidates: int = _CANDIDATES, span: tuple[float, float] | None = None
              ) -> _Problem:
        low, high = settings.band_hz
        top = min(high, 0.95 * 0.5 / settings.dt)
        if span is not None:
            low, top = span
        modes = [m.frequency_hz for m in model.modes() if low <= m.frequency_hz <= top]
        grid = np.unique(np.concatenate((np.geomspace(low, top, candidates), modes)))
        limits = settings.limits()
        G, jac = _response_jacobian(model, f)
        return cls(model, settings, grid,
                   tone_power(limits) * tone_limit(grid, limits) ** 2,
                   spectral_information(model, grid),
                   noise_rate=(noise_information_rate(model, experiments)
                               if noise_rate is None else noise_rate),
                   info0=np.linalg.inv(model.parameter_covariance) if info0 is None else info0,
                   gradient=jac,
                   gamma=np.abs(G) ** 2 * 10.0 ** (limit_db / 10.0))

    def with_candidates(self, f: np.ndarray) -> _Problem:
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
        d_energy = -per_second[:, None] * _energy_slopes(self.spectral, v)
        d_time = -np.sum(v.conj() * (self.noise_rate @ v), axis=0).real * _SCALE / self.model.dt
        gamma = self.gamma[:, None]
        return value / self.gamma, np.vstack((d_energy, d_time[None, :])).T / gamma

    def solve(self, energy_rate: np.ndarray, *, shortest: float | None = None,
              tolerance: float = _TOLERANCE) -> tuple[float, np.ndarray, bool]:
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
        for _ in range(_MAX_CUTS):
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
            chosen = np.argsort(ratio)[::-1][:_CUTS_PER_ROUND]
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
        active = seconds > _ACTIVE * np.max(seconds)
        share = seconds[active]
        length = min(max(duration, float(np.sum(share))), self.settings.max_experiment_duration)
        return stepped_dwell(self.candidates[active], share * (length / np.sum(share)),
                             self.settings.dt, self.settings.limits())


def _energy_slopes(spectral: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v_j^H Re[F F^H] v_j`` (F, J): minus the slope of ``g_j^H I^-1 g_j`` per unit energy."""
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


def _delays(model: ArmaxModel, f: np.ndarray) -> np.ndarray:
    """``z^-i`` on the unit circle at ``f`` [Hz] for every power the model's polynomials hold."""
    count = max(model.a.size, model.b.size, model.c.size, 2)
    return np.exp(-2j * np.pi * np.outer(f * model.dt, np.arange(count)))


def _response_jacobian(model: ArmaxModel, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G = B/A`` on ``f`` and ``dG/dtheta`` (F, d) in the order a, b, c (c columns zero)."""
    zinv = _delays(model, f)
    A = zinv[:, : model.a.size] @ model.a
    G = (zinv[:, : model.b.size] @ model.b) / A
    na, nb, nk = model.na, model.nb, model.nk
    jac = np.zeros((f.size, na + nb + model.nc), dtype=complex)
    jac[:, :na] = -(G / A)[:, None] * zinv[:, 1 : na + 1]
    jac[:, na : na + nb] = zinv[:, nk : nk + nb] / A[:, None]
    return G, jac
