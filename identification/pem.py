"""The prediction-error search shared by every structure: Levenberg-Marquardt and covariance.

A structure supplies a :class:`Criterion`: its one-step prediction errors for a parameter
vector, the normal equations ``Psi^T Psi`` and ``Psi^T e`` of its gradient ``Psi = -de/dtheta``,
the projection that keeps its predictor stable and the roots that projection holds at its
limit. :func:`minimise` then runs the same search for all of them, and :func:`covariance`
gives ``P = lambda (Psi^T Psi)^-1``.

The predictor's denominator C must keep its roots inside the unit circle; its optimum can
lie on the circle (an over-differenced output: the noise then has a zero at z = 1). A trial
that leaves the disc is reflected into it (``1/conj r``, as MATLAB does); a root just
outside (radius <= 1.01) is also tried clipped to the limit radius ``MAX_ROOT_RADIUS`` and
the lower cost wins, so the search reaches the limit instead of bouncing off it (clipping a
root from far outside would trap the search on the circle). A root at the limit is a bound
the search holds: the step is taken with the radius of such a root fixed to first order
whenever the free step would push it outward (an equality-constrained Gauss-Newton step),
and the convergence test is that of this constrained step (the KKT point on the bound).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Protocol

import numpy as np
import scipy.linalg

__all__ = ["MAX_ROOT_RADIUS", "Criterion", "covariance", "inside_unit_circle", "minimise",
           "pinned_rows", "roots_at_limit", "solve", "stabilised_slice", "sum_of_squares"]

MAX_ROOT_RADIUS = 1.0 - 1e-6
"""Largest root radius :func:`inside_unit_circle` leaves in a predictor's denominator."""

_BOUNCE = 1.01
"""Radius up to which a root outside the circle is also tried clipped to the limit."""

_AT_LIMIT = 1.0 - 2e-6
"""Root radius from which a root counts as held at the limit."""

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

    def stabilised(self, theta: np.ndarray, reflect: bool = True) -> np.ndarray:
        """``theta`` with the predictor's denominator roots moved inside the unit circle.

        Returns ``theta`` itself when nothing moved (see :func:`stabilised_slice`).
        """
        ...

    def pinned(self, theta: np.ndarray) -> np.ndarray:
        """Rows ``d|r|/dtheta`` of the denominator's roots held at the limit (k x d)."""
        ...


def sum_of_squares(errors: list[np.ndarray]) -> float:
    """``sum_i e_i^T e_i`` over experiments.

    Examples
    --------
    >>> sum_of_squares([np.array([1.0, 2.0]), np.array([3.0])])
    14.0
    """
    return float(sum(e @ e for e in errors))


def inside_unit_circle(coefficients: np.ndarray, reflect: bool = True) -> np.ndarray:
    """Monic ``[1, p1..pn]`` with roots outside reflected in (``1/conj r``) and clipped.

    Roots are kept at radius <= ``MAX_ROOT_RADIUS``; the array is returned unchanged (same
    object) when every root already is. ``reflect=False`` clips the roots just beyond the
    circle (radius up to ``_BOUNCE``, whose reflection would bounce off the circle) to the
    limit (same angle) instead of reflecting them; roots farther out are reflected still.

    Examples
    --------
    >>> inside_unit_circle(np.array([1.0, -2.0])).tolist()
    [1.0, -0.5]
    >>> inside_unit_circle(np.array([1.0, -1.001]), reflect=False).tolist()
    [1.0, -0.999999]
    """
    if coefficients.size < 2:
        return coefficients
    roots = _roots(coefficients)
    radius = np.abs(roots)
    if np.all(radius < MAX_ROOT_RADIUS):
        return coefficients
    outside = radius > (_BOUNCE if not reflect else 1.0)
    roots = np.where(outside, 1.0 / np.conj(roots), roots)
    radius = np.abs(roots)
    roots = np.where(radius > MAX_ROOT_RADIUS, roots * (MAX_ROOT_RADIUS / radius), roots)
    return np.real(np.poly(roots))


def stabilised_slice(theta: np.ndarray, cut: slice, reflect: bool = True) -> np.ndarray:
    """``theta`` with the monic polynomial ``[1, theta[cut]]`` moved inside the unit circle.

    Returns ``theta`` itself (same object) when its roots already are.

    Examples
    --------
    >>> stabilised_slice(np.array([5.0, -2.0]), slice(1, 2)).tolist()
    [5.0, -0.5]
    """
    if cut.stop == cut.start:
        return theta
    c = np.concatenate(([1.0], theta[cut]))
    inside = inside_unit_circle(c, reflect)
    if inside is c:
        return theta
    out = theta.copy()
    out[cut] = inside[1:]
    return out


def roots_at_limit(coefficients: np.ndarray) -> np.ndarray:
    """Roots of the monic ``coefficients`` at the limit radius (one of each complex pair).

    Examples
    --------
    >>> roots_at_limit(np.array([1.0, -MAX_ROOT_RADIUS])).round(6).tolist()
    [0.999999]
    >>> roots_at_limit(np.array([1.0, -0.5])).size
    0
    """
    if coefficients.size < 2:
        return np.zeros(0, dtype=complex)
    roots = _roots(coefficients)
    return roots[(np.abs(roots) >= _AT_LIMIT) & (roots.imag >= 0.0)]


def _roots(coefficients: np.ndarray) -> np.ndarray:
    """``np.roots(coefficients)`` (read-only), remembered for the last few polynomials.

    The search asks for the roots of one C up to three times (a trial's stabilisation, its
    clipped alternative, the next iteration's :func:`pinned_rows`); each is solved once. The
    same coefficients give the same roots bit for bit.
    """
    return _roots_of(np.ascontiguousarray(coefficients, dtype=float).tobytes())


@lru_cache(maxsize=8)
def _roots_of(key: bytes) -> np.ndarray:
    roots = np.roots(np.frombuffer(key))
    roots.flags.writeable = False
    return roots


def pinned_rows(theta: np.ndarray, cut: slice) -> np.ndarray:
    """Gradients ``d|r|/dtheta`` of the roots of ``[1, theta[cut]]`` held at the limit (k x d).

    For a simple root ``r`` of ``z^n + p1 z^(n-1) + ... + pn``, ``dr/dp_j = -r^(n-j) / P'(r)``;
    a multiple root (``P'(r) = 0``) has no such gradient and is left out.

    Examples
    --------
    >>> pinned_rows(np.array([3.0, -MAX_ROOT_RADIUS]), slice(1, 2)).tolist()
    [[0.0, -1.0]]
    """
    coefficients = np.concatenate(([1.0], theta[cut]))
    n = coefficients.size - 1
    rows = []
    for root in roots_at_limit(coefficients):
        slope = np.polyval(np.polyder(coefficients), root)
        if abs(slope) < 1e-8:
            continue
        row = np.zeros(theta.size)
        row[cut] = np.real(np.conj(root) * -root ** np.arange(n - 1, -1, -1) / slope) / abs(root)
        rows.append(row)
    return np.array(rows).reshape(len(rows), theta.size)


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
    ...     def stabilised(self, t, reflect=True): return t
    ...     def pinned(self, t): return np.zeros((0, 2))
    >>> theta, steps, why = minimise(Line(), np.zeros(2), 10, 1e-9)
    >>> np.round(theta, 9).tolist(), why
    ([1.0, 2.0], 'step')
    """
    errors = criterion.errors(theta)
    cost = sum_of_squares(errors)
    damping = _INITIAL_DAMPING
    for iteration in range(max_iterations):
        hessian, gradient = criterion.normal_equations(theta, errors)
        normals = criterion.pinned(theta)
        newton = _step(hessian, gradient, 0.0, normals)
        if newton @ (2 * gradient - hessian @ newton) <= tolerance * cost:
            trial = _trial(criterion, theta + newton)
            if trial is not None and trial[2] <= cost:
                return trial[0], iteration + 1, "cost"
            return theta, iteration, "cost"
        growth = 2.0
        while True:
            step = _step(hessian, gradient, damping, normals)
            predicted = step @ (2 * gradient - hessian @ step)
            trial = _trial(criterion, theta + step)
            with np.errstate(over="ignore"):  # a decrease the model all but failed to predict
                gain = (cost - trial[2]) / predicted if trial is not None and predicted > 0 \
                    else -1.0
            if gain > 0:
                # the factor is 1/3 for any gain above 0.94: cap it, so a huge one cannot overflow
                damping = max(damping * max(1.0 / 3.0, 1.0 - (2.0 * min(gain, 1.0) - 1.0) ** 3),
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


def _step(hessian: np.ndarray, gradient: np.ndarray, damping: float, normals: np.ndarray
          ) -> np.ndarray:
    """The damped Gauss-Newton step, with the radii of held roots it would raise kept fixed.

    Minimises the damped quadratic model subject to ``n_i . step = 0`` for every row ``n_i``
    of ``normals`` with ``n_i . free_step > 0`` (a root at the limit the free step would push
    outward); roots the free step moves inward are released.
    """
    step = solve(hessian, gradient, damping)
    active = normals[normals @ step > 0] if normals.size else normals
    if active.size == 0:
        return step
    towards = np.column_stack([solve(hessian, row, damping) for row in active])
    multipliers = np.linalg.lstsq(active @ towards, active @ step, rcond=None)[0]
    return step - towards @ multipliers


def _trial(criterion: Criterion, theta: np.ndarray
           ) -> tuple[np.ndarray, list[np.ndarray], float] | None:
    """The stabilised trial parameters with their errors and cost (None if not finite).

    A trial whose denominator left the disc is tried both reflected and with the roots just
    outside clipped to the limit; the one with the lower cost is returned.
    """
    if not np.all(np.isfinite(theta)):
        return None
    reflected = criterion.stabilised(theta)
    candidates = [reflected]
    if reflected is not theta:
        candidates.append(criterion.stabilised(theta, reflect=False))
    best = None
    for candidate in candidates:
        with np.errstate(over="ignore", invalid="ignore"):
            errors = criterion.errors(candidate)
            cost = sum_of_squares(errors)
        if np.isfinite(cost) and (best is None or cost < best[2]):
            best = (candidate, errors, cost)
    return best
