"""Output-error and Box-Jenkins estimation: structures whose plant has its own denominator F.

``fit_bj`` estimates ``y = B/F u(t - nk) + C/(D (1 - q^-1)^i) e`` and ``fit_oe`` the case
``C = D = 1`` (MATLAB ``bj`` and ``oe``) by the search of :mod:`identification.pem` on all
experiments jointly.  Each experiment's initial state of ``1/F`` is estimated by least squares
at every evaluation and projected out of the gradient (variable projection); OE's start is a
Hannan-Rissanen ARMAX, BJ's the better of that refined by whitened Steiglitz-McBride
iterations and an OE fit's plant.  Both covariances are Ljung's sandwich form, which holds
when the residuals are coloured (OE's output noise, or noise BJ's ``C / D`` does not whiten),
and is the Fisher-information one where they are white.

Notes
-----
The gradients and the start: docs/identification.md#prediction-error-fit.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy import signal

from identification.armax import MIN_SAMPLES_PER_PARAMETER, fit_armax, simulation_fit
from identification.autoregressive import ar_polynomial, ar_residuals
from identification.bj_criterion import BjCriterion
from identification.data import Experiment, as_experiments
from identification.model import BjModel, OeModel
from identification.pem import (
    inside_unit_circle,
    minimise,
    solve,
    sum_of_squares,
)
from identification.polynomials import Polynomials
from identification.predictor import condition

__all__ = ["fit_bj", "fit_oe"]


def fit_bj(
    data: Experiment | Sequence[Experiment],
    nb: int = 8,
    nc: int = 8,
    nd: int = 8,
    nf: int = 8,
    nk: int = 1,
    *,
    integrator: bool = False,
    max_iterations: int = 100,
    tolerance: float = 1e-7,
    initial: OeModel | BjModel | None = None,
) -> BjModel:
    """Estimate the Box-Jenkins model ``y = B/F u(t - nk) + C/D e`` (MATLAB ``bj``).

    Parameters
    ----------
    data : Experiment or sequence of Experiment
        Estimation data; several experiments are fitted jointly, each with its own initial
        state. Remove the means first (:meth:`Experiment.detrend`).
    nb : int
        Number of B coefficients (>= 1).
    nc, nd : int
        Orders of the noise model's C and D (>= 0).
    nf : int
        Order of F (>= 1).
    nk : int
        Input delay in samples (>= 0).
    integrator : bool
        Fix an integrator in the noise model, ``C / (D (1 - q^-1))``.
    max_iterations, tolerance
        As for :func:`~identification.armax.fit_armax`.
    initial : OeModel or BjModel, optional
        Start the plant at this model's ``B/F`` (the same ``nb``, ``nf``, ``nk``) and the
        noise model at an ARMA fit of its output error.  Without it the search runs from two
        starts and keeps the better minimum (a converged search over one that stopped at the
        iteration limit, else the first unless the second's cost is lower by more than a
        relative 1e-6): the Hannan-Rissanen ARMAX start refined by whitened
        Steiglitz-McBride iterations, and the plant of an OE fit of the same ``nb``, ``nf``
        (consistent in open loop whatever the noise).  A pole between two close zeros, the
        near-cancelling cluster of two wings that differ a little, is merged into one zero
        by the first start on some spacecraft and kept by the second, at a lower cost
        (docs/identification.md#prediction-error-fit).

    Returns
    -------
    BjModel

    Raises
    ------
    ValueError
        For orders out of range (named), too few samples per parameter, or an input or
        output without variation.

    Examples
    --------
    A second-order plant with a first-order noise model of its own poles:

    >>> rng = np.random.default_rng(1)
    >>> u, e = rng.standard_normal(3000), 0.1 * rng.standard_normal(3000)
    >>> y = signal.lfilter([0.0, 1.0, 0.5], [1.0, -1.5, 0.7], u)
    >>> y += signal.lfilter([1.0, 0.4], [1.0, -0.95], e)
    >>> m = fit_bj(Experiment(u, y, dt=0.05), nb=2, nc=1, nd=1, nf=2)
    >>> np.round(m.parameters, 2), m.converged
    (array([ 1.  ,  0.5 ,  0.39, -0.95, -1.5 ,  0.7 ]), True)
    """
    sizes = _check_orders({"nb": nb, "nc": nc, "nd": nd, "nf": nf, "nk": nk})
    return _fit(BjModel, data, sizes, bool(integrator), max_iterations, tolerance, initial)


def fit_oe(
    data: Experiment | Sequence[Experiment],
    nb: int = 8,
    nf: int = 8,
    nk: int = 1,
    *,
    max_iterations: int = 100,
    tolerance: float = 1e-7,
) -> OeModel:
    """Estimate the output-error model ``y = B/F u(t - nk) + e`` (MATLAB ``oe``).

    Parameters as :func:`fit_bj` (no noise model: the criterion is the simulation error).
    The output noise need not be white: the estimate stays consistent when it is coloured,
    and the covariance accounts for the colour (Ljung's covariance for a fixed noise model,
    with the residuals' autocovariance from an AR model of them; it is ``lambda
    (Psi^T Psi)^-1`` again when they are white).

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> u = rng.standard_normal(2000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + 0.1 * rng.standard_normal(2000)
    >>> m = fit_oe(Experiment(u, y, dt=0.1), nb=1, nf=1)
    >>> np.round(m.parameters, 2).tolist(), round(m.fit_percent)
    ([0.5, -0.9], 90)
    """
    sizes = _check_orders({"nb": nb, "nc": 0, "nd": 0, "nf": nf, "nk": nk})
    return _fit(OeModel, data, sizes, False, max_iterations, tolerance)


Sizes = dict[str, int]


def _check_orders(orders: dict[str, object]) -> Sizes:
    for name, value in orders.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        smallest = 1 if name in ("nb", "nf") else 0
        if value < smallest:
            raise ValueError(f"{name} = {value} is not allowed: need {name} >= {smallest}")
    return {name: int(value) for name, value in orders.items()}  # type: ignore[arg-type]


def _fit(cls: type[OeModel] | type[BjModel], data: Experiment | Sequence[Experiment],
         sizes: Sizes, integrator: bool, max_iterations: int, tolerance: float,
         initial: OeModel | BjModel | None = None) -> OeModel | BjModel:
    experiments = as_experiments(data)
    if (isinstance(max_iterations, bool) or not isinstance(max_iterations, numbers.Integral)
            or max_iterations < 0):
        raise ValueError(f"max_iterations must be an integer >= 0, got {max_iterations!r}")
    if not isinstance(tolerance, numbers.Real) or not (0 < tolerance < 1):
        raise ValueError(f"tolerance must be a number in (0, 1), got {tolerance!r}")
    template = _template(sizes, integrator)
    n_samples = _check_data(experiments, template, sizes)
    criterion = BjCriterion(experiments, template)
    start = (_initial_estimate(experiments, template, sizes) if initial is None
             else _plant_start(experiments, template, sizes, initial))
    found = _search(criterion, start, max_iterations, tolerance)
    if cls is BjModel and initial is None:  # the second start (fit_bj's docstring)
        second = _second_start(experiments, template, sizes, criterion, max_iterations,
                               tolerance)
        if second is not None and _better(second, found, tolerance):
            found = second
    theta, cost = found.theta, found.cost
    noise_variance = cost / (n_samples - theta.size)
    hessian, _ = criterion.normal_equations(theta, found.errors)
    p = template.with_vector(theta)
    p_theta = criterion.coloured_noise_covariance(theta, hessian, noise_variance)
    return cls(p.a, p.b, p.c, p.nk, experiments[0].dt, noise_variance,
               p_theta, cost / n_samples, n_samples,
               simulation_fit(experiments, p), found.iterations, found.converged,
               found.termination, d=p.d, f=p.f, integrator=integrator)


class _Minimum(NamedTuple):
    """Where one search from one start ended."""

    theta: np.ndarray
    iterations: int
    termination: str
    errors: list[np.ndarray]
    cost: float

    @property
    def converged(self) -> bool:
        return self.termination != "max_iterations"


def _search(criterion: BjCriterion, start: np.ndarray, max_iterations: int,
            tolerance: float) -> _Minimum:
    theta, iterations, termination = minimise(criterion, criterion.stabilised(start),
                                              max_iterations, tolerance)
    errors = criterion.errors(theta)
    return _Minimum(theta, iterations, termination, errors, sum_of_squares(errors))


def _second_start(experiments: list[Experiment], template: Polynomials, sizes: Sizes,
                  criterion: BjCriterion, max_iterations: int, tolerance: float
                  ) -> _Minimum | None:
    """BJ's search from the plant of an OE fit of the same ``nb``, ``nf`` (None where that
    fit or its start cannot be made: the first start's result stands)."""
    plain = sizes | {"nc": 0, "nd": 0}
    oe_template = _template(plain, False)
    try:
        oe = _search(BjCriterion(experiments, oe_template),
                     _initial_estimate(experiments, oe_template, plain), max_iterations,
                     tolerance)
        plant = oe_template.with_vector(oe.theta)
        start = _start_at(experiments, template, sizes, plant.b, plant.f)
        return _search(criterion, start, max_iterations, tolerance)
    except (ValueError, np.linalg.LinAlgError):
        return None


def _better(second: _Minimum, first: _Minimum, tolerance: float) -> bool:
    """Whether the second start's minimum replaces the first's: a converged search beats one
    that stopped at the iteration limit; between two of the same kind, a cost lower by more
    than :data:`_DISTINCT_MINIMUM` (or ten times the tolerance, if larger) relative; a finite
    cost beats a non-finite one."""
    if not np.isfinite(first.cost):
        return bool(np.isfinite(second.cost))
    if second.converged != first.converged:
        return second.converged
    margin = max(_DISTINCT_MINIMUM, 10.0 * tolerance)
    return bool(second.cost < (1.0 - margin) * first.cost)


def _template(sizes: Sizes, integrator: bool) -> Polynomials:
    def monic(n: int) -> np.ndarray:
        return np.concatenate(([1.0], np.zeros(n)))

    b = np.concatenate((np.zeros(sizes["nk"]), np.ones(sizes["nb"])))
    return Polynomials(np.ones(1), b, monic(sizes["nc"]), monic(sizes["nd"]),
                       monic(sizes["nf"]), sizes["nk"], integrator)


def _check_data(experiments: list[Experiment], template: Polynomials, sizes: Sizes) -> int:
    k0 = template.start
    for index, e in enumerate(experiments):
        if len(e) <= k0 + template.transient_states:
            raise ValueError(
                f"experiment {index} has {len(e)} samples; the orders need more than "
                f"{k0 + template.transient_states} (conditioning and initial state)")
    n_samples = sum(len(e) - k0 for e in experiments)
    d = template.vector().size
    needed = MIN_SAMPLES_PER_PARAMETER * (d + template.transient_states * len(experiments))
    if n_samples < needed:
        orders = ", ".join(f"{k}={v}" for k, v in sizes.items())
        raise ValueError(
            f"orders {orders} give {d} parameters (and {template.transient_states} initial-state "
            f"coefficients per experiment), which need at least {needed} prediction errors "
            f"({MIN_SAMPLES_PER_PARAMETER} per parameter); the data give {n_samples}")
    for name in ("u", "y"):
        if all(np.ptp(getattr(e, name)) == 0 for e in experiments):
            raise ValueError(f"{name} has zero variance in every experiment: nothing to identify")
    return n_samples


_REFINEMENTS = 12
"""Most Steiglitz-McBride refinements of the starting plant."""

_DISTINCT_MINIMUM = 1e-6
"""Relative cost by which BJ's second start (from an OE fit) must beat the first to be kept
(or ten times the search's tolerance, if larger; the default tolerance is 1e-7), so two
starts that reach the same minimum keep the first's bits, and only a distinct, lower minimum
replaces it."""

_WHITENING_ORDER = 20
"""Order of the AR model of the output error that whitens the refinement's regression."""


def _initial_estimate(experiments: list[Experiment], template: Polynomials, sizes: Sizes
                      ) -> np.ndarray:
    nb, nf, nk = sizes["nb"], sizes["nf"], sizes["nk"]
    plant = fit_armax(experiments, nf, nb, nf, nk, max_iterations=0)
    f = inside_unit_circle(plant.a)  # an unstable start would make the simulation diverge
    p = template._replace(b=plant.b, f=f)
    if sizes["nc"] + sizes["nd"] or template.integrator:  # BJ: its criterion whitens
        p = _refined_plant(experiments, p)
    return _vector(experiments, template, sizes, p)


def _plant_start(experiments: list[Experiment], template: Polynomials, sizes: Sizes,
                 initial: OeModel | BjModel) -> np.ndarray:
    """The start at ``initial``'s plant (:func:`fit_bj`'s ``initial``)."""
    if not isinstance(initial, OeModel | BjModel):
        raise ValueError(f"initial must be an OeModel or BjModel, got {type(initial).__name__}")
    theirs = {"nb": initial.orders["nb"], "nf": initial.orders["nf"],
              "nk": initial.orders["nk"]}
    if theirs != {name: sizes[name] for name in theirs}:
        raise ValueError(f"initial has orders {theirs}; the fit's are nb={sizes['nb']}, "
                         f"nf={sizes['nf']}, nk={sizes['nk']}")
    return _start_at(experiments, template, sizes, np.asarray(initial.b, float), initial.f)


def _start_at(experiments: list[Experiment], template: Polynomials, sizes: Sizes,
              b: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The start at the plant ``B/F`` (``F`` reflected inside the unit circle, so the
    simulation does not diverge), with an ARMA start of its output error as the noise."""
    return _vector(experiments, template, sizes,
                   template._replace(b=b, f=inside_unit_circle(f)))


def _vector(experiments: list[Experiment], template: Polynomials, sizes: Sizes,
            p: Polynomials) -> np.ndarray:
    """The parameter vector of the start plant ``p``, with an ARMA start of its output
    error as the noise model."""
    nk = sizes["nk"]
    noise = np.zeros(sizes["nc"] + sizes["nd"])
    if noise.size:
        noise = _arma_start(experiments, p, sizes["nd"], sizes["nc"])
    cut = template.slices()
    theta = np.zeros(template.vector().size)
    theta[cut["b"]] = p.b[nk:]
    theta[cut["f"]] = p.f[1:]
    theta[cut["c"]] = noise[sizes["nd"]:]
    theta[cut["d"]] = noise[: sizes["nd"]]
    return theta


def _refined_plant(experiments: list[Experiment], p: Polynomials) -> Polynomials:
    """``B/F`` of ``p`` refined by Steiglitz-McBride iterations with a whitening prefilter.

    Each refinement regresses ``L y / F`` on its past and on ``L u / F`` (``F`` the current
    estimate, ``L`` an AR whitening filter of the current output error ``y - B/F u``), a
    linear least-squares problem whose fixed point is close to the prediction-error estimate
    of the plant when ``L`` whitens the noise (Steiglitz and McBride 1965; Ljung 1999, sec.
    10.4). It brings the lightly damped poles the search would otherwise reach slowly (an
    ARMAX start lumps ``F`` with the noise poles) for the cost of a few filters per
    refinement. The refined plant is kept only if its output error is smaller. Used for BJ
    only: its fixed point approximates the plant of the whitened (BJ) criterion, not OE's
    (on the robot-arm record it led OE(4) to a local minimum of 2.4 times the cost).
    """
    nb, nf, nk = p.sizes[1], p.sizes[4], p.nk
    lag = nf + nb + nk + _WHITENING_ORDER
    refined = p
    for _ in range(_REFINEMENTS):
        residuals = [e.y - signal.lfilter(refined.b, refined.f, e.u) for e in experiments]
        whitening = ar_polynomial([r[lag:] for r in residuals if r.size > 2 * lag],
                                   _WHITENING_ORDER)
        hessian, gradient = np.zeros((nf + nb, nf + nb)), np.zeros(nf + nb)
        for e in experiments:
            if len(e) <= 2 * lag:
                continue
            yf = signal.lfilter(whitening, refined.f, e.y)
            uf = signal.lfilter(whitening, refined.f, e.u)
            rows = np.vstack([-yf[lag - i: yf.size - i] for i in range(1, nf + 1)]
                             + [uf[lag - nk - j: uf.size - nk - j] for j in range(nb)])
            hessian += rows @ rows.T
            gradient += rows @ yf[lag:]
        x = solve(hessian, gradient, 0.0)
        if not np.all(np.isfinite(x)):
            break
        f = inside_unit_circle(np.concatenate(([1.0], x[:nf])))
        step = np.max(np.abs(f - refined.f))
        refined = refined._replace(f=f, b=np.concatenate((np.zeros(nk), x[nf:])))
        if step < 1e-6:
            break

    def cost(q: Polynomials) -> float:
        plain = q._replace(c=np.ones(1), d=np.ones(1), integrator=False)
        return sum_of_squares([condition(plain, e.y, e.u).e for e in experiments])

    return refined if cost(refined) < cost(p) else p


def _arma_start(experiments: list[Experiment], p: Polynomials, nd: int, nc: int
                ) -> np.ndarray:
    """Hannan-Rissanen ARMA(nd, nc) of the output error ``v``: ``[d1..d_nd, c1..c_nc]``."""
    plain = p._replace(c=np.ones(1), d=np.ones(1))
    series = [condition(plain, e.y, e.u).v[plain.start:] for e in experiments]
    order = max(3 * max(nd, nc), 8)
    innovations = ar_residuals(series, order)
    regressors, targets = [], []
    for v, eps in zip(series, innovations, strict=True):
        lag = order + max(nd, nc)
        rows = [-v[lag - i: v.size - i] for i in range(1, nd + 1)]
        rows += [eps[lag - i: v.size - i] for i in range(1, nc + 1)]
        regressors.append(np.vstack(rows))
        targets.append(v[lag:])
    x = np.hstack(regressors)
    theta = solve(x @ x.T, x @ np.concatenate(targets), 0.0)
    theta[nd:] = inside_unit_circle(np.concatenate(([1.0], theta[nd:])))[1:]
    return theta
