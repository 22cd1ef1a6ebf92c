"""Prediction-error (maximum-likelihood for Gaussian noise) estimation of ARMAX models.

``fit_armax`` minimises ``V = sum_t e(t)^2`` over the one-step prediction errors of all
experiments jointly. Each experiment is conditioned on its own first ``max(na, nb + nk - 1)``
samples (its measured initial state; the noise filter 1/C starts at rest there), so records
are never joined into one series (see :mod:`identification.predictor`).

Algorithm:

1. Start (unless ``initial`` is given) by Hannan-Rissanen multi-stage least squares: a long
   ARX model estimates the innovations, then A, B and C follow from one linear regression on
   past outputs, inputs and estimated innovations.
2. Levenberg-Marquardt (Gauss-Newton with Marquardt's diagonal damping, first tried
   undamped) using the exact gradient ``Psi``: regressors filtered through 1/C. Roots of C on
   or outside the unit circle are reflected inside (and kept at radius <= 1 - 1e-6) so the
   predictor stays stable.
3. Stop when an accepted step lowers V by a relative amount below ``tolerance``, or when
   the undamped Gauss-Newton step predicts such a decrease (that last step is kept if it
   does not raise V) (``"cost"``), when the step is below ``tolerance`` relative to
   ``|theta|`` (``"step"``), when no damping gives a decrease (``"no_decrease"``: a minimum
   to working precision) or at ``max_iterations`` (``converged = False``).

The covariance is ``P = lambda (Psi^T Psi)^-1`` at the estimate with
``lambda = V / (N - d)``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from identification.data import Experiment, as_experiments
from identification.model import ArmaxModel
from identification.pem import (
    covariance,
    minimise,
    pinned_rows,
    solve,
    stabilised_slice,
    sum_of_squares,
)
from identification.polynomials import Polynomials
from identification.predictor import (
    gradient_rows,
    predict_output,
    prediction_errors,
    start_index,
)

__all__ = ["MIN_SAMPLES_PER_PARAMETER", "PREDICTION_SECONDS", "differenced", "fit_armax",
           "simulation_fit"]

MIN_SAMPLES_PER_PARAMETER = 10
"""Fewest prediction errors per estimated parameter that ``fit_armax`` accepts."""


Orders = tuple[int, int, int, int]


def fit_armax(
    data: Experiment | Sequence[Experiment],
    na: int = 8,
    nb: int = 8,
    nc: int = 8,
    nk: int = 1,
    *,
    max_iterations: int = 100,
    tolerance: float = 1e-7,
    initial: ArmaxModel | None = None,
    integrator: bool = False,
) -> ArmaxModel:
    """Estimate ``A(q) y(t) = B(q) u(t - nk) + C(q) e(t)`` by the prediction-error method.

    Parameters
    ----------
    data : Experiment or sequence of Experiment
        Estimation data; several experiments are fitted jointly, each with its own
        initial state.
    na, nc : int
        Orders of A and C (>= 0).
    nb : int
        Number of B coefficients (>= 1), MATLAB convention.
    nk : int
        Input delay in samples (>= 0; 0 gives a direct feed-through term).
    max_iterations : int
        Most Levenberg-Marquardt steps (>= 0; 0 returns the initial estimate).
    tolerance : float
        Relative cost change and relative step size that stop the search (> 0).
    initial : ArmaxModel, optional
        Warm start (same orders), e.g. the previous model of a campaign.
    integrator : bool
        Fix an integrator in the noise model, ``C / (A (1 - q^-1))`` (ARIMAX), for outputs
        that integrate their disturbance (an angle read from integrated rate): the fit is the
        ARMAX fit of the differenced records ``(1 - q^-1) y``, ``(1 - q^-1) u``, which have the
        same plant and the noise model C/A.

    The model has no offset term: remove the means first (:meth:`Experiment.detrend`).

    Returns
    -------
    ArmaxModel

    Raises
    ------
    ValueError
        For orders out of range, fewer than ``MIN_SAMPLES_PER_PARAMETER`` prediction errors
        per parameter, an experiment shorter than its conditioning samples, an input or
        output without variation, or an ``initial`` model of other orders.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> u, e = rng.standard_normal(2000), 0.1 * rng.standard_normal(2000)
    >>> from scipy import signal
    >>> y = signal.lfilter([0.0, 1.0], [1.0, -0.8], u)
    >>> y += signal.lfilter([1.0, 0.5], [1.0, -0.8], e)
    >>> m = fit_armax(Experiment(u, y, dt=0.05), 1, 1, 1)
    >>> np.round(m.parameters, 2), m.converged
    (array([-0.8 ,  1.  ,  0.49]), True)
    """
    orders = _check_orders(na, nb, nc, nk)
    experiments = as_experiments(data)
    _check_settings(max_iterations, tolerance)
    if integrator:
        model = fit_armax([differenced(e) for e in experiments], na, nb, nc, nk,
                          max_iterations=max_iterations, tolerance=tolerance, initial=initial)
        p = model.polynomials._replace(integrator=True)
        return replace(model, integrator=True, fit_percent=simulation_fit(experiments, p))
    n_samples = _check_data(experiments, orders)
    if initial is None:
        theta = _initial_estimate(experiments, orders)
    else:
        theta = _warm_start(initial, orders)
    theta, iterations, termination = minimise(
        _Criterion(experiments, orders), theta, max_iterations, tolerance
    )
    return _finish(experiments, orders, theta, n_samples, iterations, termination)


def differenced(experiment: Experiment) -> Experiment:
    """The record of ``(1 - q^-1) u`` and ``(1 - q^-1) y`` (one sample shorter).

    Examples
    --------
    >>> differenced(Experiment([1.0, 3.0, 6.0], [0.0, 1.0, 1.0], dt=0.5)).u.tolist()
    [2.0, 3.0]
    """
    return Experiment(np.diff(experiment.u), np.diff(experiment.y), experiment.dt,
                      experiment.name, experiment.metadata)


# ----- validation ------------------------------------------------------------------------


def _check_orders(na: object, nb: object, nc: object, nk: object) -> Orders:
    values = {"na": na, "nb": nb, "nc": nc, "nk": nk}
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        smallest = 1 if name == "nb" else 0
        if value < smallest:
            allowed = "nb >= 1 (ARMAX needs an input)" if name == "nb" else f"{name} >= 0"
            raise ValueError(f"{name} = {value} is not allowed: need {allowed}")
    return int(na), int(nb), int(nc), int(nk)


def _check_settings(max_iterations: object, tolerance: object) -> None:
    if (
        isinstance(max_iterations, bool)
        or not isinstance(max_iterations, numbers.Integral)
        or max_iterations < 0
    ):
        raise ValueError(f"max_iterations must be an integer >= 0, got {max_iterations!r}")
    if not isinstance(tolerance, numbers.Real) or not (0 < tolerance < 1):
        raise ValueError(f"tolerance must be a number in (0, 1), got {tolerance!r}")


def _check_data(experiments: list[Experiment], orders: Orders) -> int:
    """Check lengths and excitation; return the number of prediction errors."""
    na, nb, nc, nk = orders
    k0 = start_index(na, nb, nk)
    for index, e in enumerate(experiments):
        if len(e) <= k0:
            raise ValueError(
                f"experiment {index} has {len(e)} samples; orders na={na}, nb={nb}, nk={nk} "
                f"need more than max(na, nb + nk - 1) = {k0}"
            )
    n_samples = sum(len(e) - k0 for e in experiments)
    d = na + nb + nc
    if n_samples < MIN_SAMPLES_PER_PARAMETER * d:
        raise ValueError(
            f"orders na={na}, nb={nb}, nc={nc} give {d} parameters, which need at least "
            f"{MIN_SAMPLES_PER_PARAMETER * d} prediction errors "
            f"({MIN_SAMPLES_PER_PARAMETER} per parameter); the data give {n_samples}"
        )
    for name in ("u", "y"):
        if all(np.ptp(getattr(e, name)) == 0 for e in experiments):
            raise ValueError(f"{name} has zero variance in every experiment: nothing to identify")
    return n_samples


def _warm_start(initial: ArmaxModel, orders: Orders) -> np.ndarray:
    if not isinstance(initial, ArmaxModel):
        raise ValueError(f"initial must be an ArmaxModel or None, got {type(initial).__name__}")
    given = (initial.na, initial.nb, initial.nc, initial.nk)
    if given != orders:
        raise ValueError(
            f"initial model has orders (na, nb, nc, nk) = {given}, the fit asks for {orders}"
        )
    return _stabilised(initial.parameters, orders)


# ----- parameters and criterion ----------------------------------------------------------


def _polynomials(theta: np.ndarray, orders: Orders) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    na, nb, _, nk = orders
    a = np.concatenate(([1.0], theta[:na]))
    b = np.concatenate((np.zeros(nk), theta[na : na + nb]))
    c = np.concatenate(([1.0], theta[na + nb :]))
    return a, b, c


def _c_slice(orders: Orders) -> slice:
    na, nb, nc, _ = orders
    return slice(na + nb, na + nb + nc)


def _stabilised(theta: np.ndarray, orders: Orders, reflect: bool = True) -> np.ndarray:
    """Return ``theta`` with the roots of C moved into the disc of radius ``MAX_ROOT_RADIUS``."""
    return stabilised_slice(theta, _c_slice(orders), reflect)


def _errors(experiments: list[Experiment], orders: Orders, theta: np.ndarray) -> list[np.ndarray]:
    a, b, c = _polynomials(theta, orders)
    k0 = start_index(orders[0], orders[1], orders[3])
    return [prediction_errors(a, b, c, e.y, e.u, k0) for e in experiments]


def _normal_equations(
    experiments: list[Experiment],
    orders: Orders,
    c: np.ndarray,
    errors: list[np.ndarray],
    target: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``Psi^T Psi`` and ``Psi^T r`` summed over experiments (``r`` = errors or target)."""
    na, nb, nc, nk = orders
    k0 = start_index(na, nb, nk)
    d = na + nb + nc
    hessian, gradient = np.zeros((d, d)), np.zeros(d)
    for index, (e, err) in enumerate(zip(experiments, errors, strict=True)):
        rows = gradient_rows(e.y, e.u, err, c, orders)
        right = err if target is None else target[index]
        hessian += rows @ rows.T
        gradient += np.dot(rows, right[k0:])  # np.dot: matmul's matrix-vector path is slower
    return hessian, gradient


# ----- start: Hannan-Rissanen ------------------------------------------------------------


def _long_arx_order(experiments: list[Experiment], orders: Orders) -> int:
    na, nb, nc, nk = orders
    wanted = max(3 * max(na, nc), nb + nk, 8)
    shortest = min(len(e) for e in experiments)
    total = sum(len(e) for e in experiments)
    return max(1, min(wanted, (shortest - nk) // 4, total // (4 * MIN_SAMPLES_PER_PARAMETER)))


def _least_squares(
    experiments: list[Experiment], orders: Orders, noise: list[np.ndarray]
) -> np.ndarray:
    """Regress ``y(t)`` on ``-y(t-i)``, ``u(t-nk-j)`` and ``noise(t-i)`` over all experiments."""
    one = np.ones(1)
    hessian, gradient = _normal_equations(
        experiments, orders, one, noise, [e.y for e in experiments]
    )
    return solve(hessian, gradient, 0.0)


def _initial_estimate(experiments: list[Experiment], orders: Orders) -> np.ndarray:
    nc, nk = orders[2], orders[3]
    zeros = [np.zeros(len(e)) for e in experiments]
    if nc == 0:
        return _least_squares(experiments, orders, zeros)
    long = _long_arx_order(experiments, orders)
    long_orders = (long, long, 0, nk)
    innovations = _errors(experiments, long_orders, _least_squares(experiments, long_orders, zeros))
    return _stabilised(_least_squares(experiments, orders, innovations), orders)


# ----- search ----------------------------------------------------------------------------


class _Criterion:
    """The ARMAX prediction errors and gradient for :func:`identification.pem.minimise`."""

    def __init__(self, experiments: list[Experiment], orders: Orders):
        self.experiments = experiments
        self.orders = orders

    def errors(self, theta: np.ndarray) -> list[np.ndarray]:
        return _errors(self.experiments, self.orders, theta)

    def normal_equations(self, theta: np.ndarray, errors: list[np.ndarray]
                         ) -> tuple[np.ndarray, np.ndarray]:
        c = _polynomials(theta, self.orders)[2]
        return _normal_equations(self.experiments, self.orders, c, errors)

    def stabilised(self, theta: np.ndarray, reflect: bool = True) -> np.ndarray:
        return _stabilised(theta, self.orders, reflect)

    def pinned(self, theta: np.ndarray) -> np.ndarray:
        return pinned_rows(theta, _c_slice(self.orders))


# ----- result ----------------------------------------------------------------------------


def _finish(
    experiments: list[Experiment],
    orders: Orders,
    theta: np.ndarray,
    n_samples: int,
    iterations: int,
    termination: str,
) -> ArmaxModel:
    nk = orders[3]
    one = np.ones(1)
    a, b, c = _polynomials(theta, orders)
    errors = _errors(experiments, orders, theta)
    cost = sum_of_squares(errors)
    d = theta.size
    noise_variance = cost / (n_samples - d)
    hessian, _ = _normal_equations(experiments, orders, c, errors)
    return ArmaxModel(
        a,
        b,
        c,
        nk,
        experiments[0].dt,
        noise_variance,
        covariance(hessian, noise_variance),
        cost / n_samples,
        n_samples,
        simulation_fit(experiments, Polynomials(a, b, c, one, one, nk, False)),
        iterations,
        termination != "max_iterations",
        termination,
    )


PREDICTION_SECONDS = 2.0
"""Horizon of the prediction fit of a model with a noise integrator [s]."""


def simulation_fit(experiments: list[Experiment], p: Polynomials) -> float:
    """Return ``100 (1 - |y - y_sim| / |y - mean y|)`` over all experiments (-inf if diverging).

    With a noise integrator (``p.integrator``) it is the fit of the ``k``-step-ahead
    prediction instead, ``k`` the samples in :data:`PREDICTION_SECONDS`: such a model says the
    output's noise is integrated (an integrated angle's random walk and bias drift), so a pure
    simulation wanders from the output however good the plant model is, and any slow plant
    error accumulates with it; the ``k``-step predictor restarts from the measured output
    every ``k`` samples, so it judges the plant over a horizon longer than the periods of the
    band's modes and no drift accumulates.

    Examples
    --------
    >>> p = Polynomials(np.array([1.0, -0.5]), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
    ...                 np.ones(1), 1, False)
    >>> u = np.r_[1.0, np.zeros(9)]
    >>> from scipy import signal
    >>> simulation_fit([Experiment(u, signal.lfilter(p.b, p.a, u), 1.0)], p)
    100.0

    The same plant's output with a random walk on it: the output's simulation fit is poor, the
    prediction fit (the integrator's criterion) is not:

    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(4000)
    >>> y = signal.lfilter(p.b, p.a, u) + np.cumsum(0.1 * rng.standard_normal(4000))
    >>> plain, integrated = simulation_fit([Experiment(u, y, 1.0)], p), simulation_fit(
    ...     [Experiment(u, y, 1.0)], p._replace(integrator=True))
    >>> bool(plain < 0.0 < 80.0 < integrated)
    True
    """
    miss = spread = 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        for e in experiments:
            horizon = max(1, round(PREDICTION_SECONDS / e.dt)) if p.integrator else math.inf
            predicted = predict_output(p, e.y, e.u, horizon)
            miss += float(np.sum((e.y - predicted) ** 2))
            spread += float(np.sum((e.y - e.y.mean()) ** 2))
    if not math.isfinite(miss):
        return -math.inf
    return 100.0 * (1.0 - math.sqrt(miss / spread))
