"""The prediction-error search shared by every structure: Levenberg-Marquardt and covariance.

A structure supplies a :class:`Criterion`: its one-step prediction errors for a parameter
vector, the normal equations ``Psi^T Psi`` and ``Psi^T e`` of its gradient ``Psi = -de/dtheta``,
and the projection that keeps its predictor stable. :func:`minimise` then runs the same
search for all of them, and :func:`covariance` gives ``P = lambda (Psi^T Psi)^-1``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import scipy.linalg

__all__ = ["MAX_ROOT_RADIUS", "Criterion", "covariance", "inside_unit_circle", "minimise",
           "solve", "sum_of_squares"]

MAX_ROOT_RADIUS = 1.0 - 1e-6
"""Largest root radius :func:`inside_unit_circle` leaves in a predictor's denominator."""

_MAX_DAMPING = 1e12
_INITIAL_DAMPING = 1e-6
_MIN_DAMPING = 1e-12


class Criterion(Protocol):
    """What :func:`minimise` needs of a structure."""

    def errors(self, theta: np.ndarray) -> list[np.ndarray]:
        """One-step prediction errors of each experiment (zero over conditioning samples)."""
        ...

    def normal_equations(self, theta: np.ndarray, errors: list[np.ndarray]
                         ) -> tuple[np.ndarray, np.ndarray]:
        """``Psi^T Psi`` and ``Psi^T e`` summed over experiments, at ``theta``."""
        ...

    def stabilised(self, theta: np.ndarray) -> np.ndarray:
        """``theta`` with the predictor's denominator roots moved inside the unit circle."""
        ...


def sum_of_squares(errors: list[np.ndarray]) -> float:
    """``sum_i e_i^T e_i`` over experiments.

    Examples
    --------
    >>> sum_of_squares([np.array([1.0, 2.0]), np.array([3.0])])
    14.0
    """
    return float(sum(e @ e for e in errors))


def inside_unit_circle(coefficients: np.ndarray) -> np.ndarray:
    """Monic ``[1, p1..pn]`` with roots outside reflected in (``1/conj r``) and clipped.

    Roots are kept at radius <= ``MAX_ROOT_RADIUS``; the array is returned unchanged (same
    object) when every root already is.

    Examples
    --------
    >>> inside_unit_circle(np.array([1.0, -2.0])).tolist()
    [1.0, -0.5]
    """
    if coefficients.size < 2:
        return coefficients
    roots = np.roots(coefficients)
    radius = np.abs(roots)
    if np.all(radius < MAX_ROOT_RADIUS):
        return coefficients
    roots = np.where(radius > 1.0, 1.0 / np.conj(roots), roots)
    radius = np.abs(roots)
    roots = np.where(radius > MAX_ROOT_RADIUS, roots * (MAX_ROOT_RADIUS / radius), roots)
    return np.real(np.poly(roots))


def solve(hessian: np.ndarray, gradient: np.ndarray, damping: float) -> np.ndarray:
    """Solve ``(H + damping diag(H)) x = g`` with Jacobi scaling (least squares if singular).

    Examples
    --------
    >>> solve(np.array([[4.0, 0.0], [0.0, 1.0]]), np.array([2.0, 1.0]), 0.0).tolist()
    [0.5, 1.0]
    """
    scale = np.sqrt(np.diag(hessian))
    scale[scale == 0] = 1.0
    scaled = hessian / np.outer(scale, scale)
    scaled[np.diag_indices_from(scaled)] += damping
    rhs = gradient / scale
    try:
        x = scipy.linalg.cho_solve(scipy.linalg.cho_factor(scaled), rhs)
    except np.linalg.LinAlgError:
        x = np.linalg.lstsq(scaled, rhs, rcond=None)[0]
    return x / scale


def covariance(hessian: np.ndarray, noise_variance: float) -> np.ndarray:
    """``P = lambda (Psi^T Psi)^-1`` (scaled pseudo-inverse, symmetrised).

    Examples
    --------
    >>> covariance(np.array([[4.0, 0.0], [0.0, 1.0]]), 2.0).tolist()
    [[0.5, 0.0], [0.0, 2.0]]
    """
    scale = np.sqrt(np.diag(hessian))
    scale[scale == 0] = 1.0
    inverse = np.linalg.pinv(hessian / np.outer(scale, scale), hermitian=True)
    p = noise_variance * inverse / np.outer(scale, scale)
    return 0.5 * (p + p.T)


def minimise(
    criterion: Criterion, theta: np.ndarray, max_iterations: int, tolerance: float
) -> tuple[np.ndarray, int, str]:
    """Levenberg-Marquardt on the summed squared prediction errors; return theta, steps, why.

    The damping follows the gain ratio rho = actual / predicted decrease (Nielsen's rule:
    multiplied by ``max(1/3, 1 - (2 rho - 1)^3)`` after an accepted step, by a growing factor
    after a rejected one) and is kept from one iteration to the next, so a lightly damped
    plant does not creep along with a damping that is reset every time.  The search stops when
    the undamped Gauss-Newton step predicts a relative decrease below ``tolerance``
    (``"cost"``), when an accepted step lowers the cost by less than that (``"cost"``) or is
    shorter than ``tolerance |theta|`` (``"step"``), when no damping decreases the cost
    (``"no_decrease"``) or at ``max_iterations``.

    Examples
    --------
    A linear least-squares criterion is solved by the first Gauss-Newton step:

    >>> class Line:
    ...     x = np.arange(5.0); y = 2.0 * np.arange(5.0) + 1.0
    ...     def errors(self, t): return [self.y - t[0] - t[1] * self.x]
    ...     def normal_equations(self, t, e):
    ...         rows = np.vstack((np.ones(5), self.x)); return rows @ rows.T, rows @ e[0]
    ...     def stabilised(self, t): return t
    >>> theta, steps, why = minimise(Line(), np.zeros(2), 10, 1e-9)
    >>> np.round(theta, 9).tolist(), why
    ([1.0, 2.0], 'step')
    """
    errors = criterion.errors(theta)
    cost = sum_of_squares(errors)
    damping = _INITIAL_DAMPING
    for iteration in range(max_iterations):
        hessian, gradient = criterion.normal_equations(theta, errors)
        newton = solve(hessian, gradient, 0.0)
        if newton @ (2 * gradient - hessian @ newton) <= tolerance * cost:
            trial = _trial(criterion, theta + newton)
            if trial is not None and trial[2] <= cost:
                return trial[0], iteration + 1, "cost"
            return theta, iteration, "cost"
        growth = 2.0
        while True:
            step = solve(hessian, gradient, damping)
            predicted = step @ (2 * gradient - hessian @ step)
            trial = _trial(criterion, theta + step)
            gain = (cost - trial[2]) / predicted if trial is not None and predicted > 0 else -1.0
            if gain > 0:
                damping = max(damping * max(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3),
                              _MIN_DAMPING)
                break
            damping *= growth
            growth *= 2.0
            if damping > _MAX_DAMPING:
                return theta, iteration, "no_decrease"
        new_theta, errors, new_cost = trial
        decrease = (cost - new_cost) / cost
        size = np.linalg.norm(new_theta - theta) / (np.linalg.norm(theta) + np.finfo(float).tiny)
        theta, cost = new_theta, new_cost
        if decrease < tolerance:
            return theta, iteration + 1, "cost"
        if size < tolerance:
            return theta, iteration + 1, "step"
    return theta, max_iterations, "max_iterations"


def _trial(criterion: Criterion, theta: np.ndarray
           ) -> tuple[np.ndarray, list[np.ndarray], float] | None:
    """The stabilised trial parameters with their errors and cost (None if not finite)."""
    if not np.all(np.isfinite(theta)):
        return None
    theta = criterion.stabilised(theta)
    with np.errstate(over="ignore", invalid="ignore"):
        errors = criterion.errors(theta)
        cost = sum_of_squares(errors)
    return (theta, errors, cost) if np.isfinite(cost) else None
