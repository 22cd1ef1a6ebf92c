"""The criterion of the structures with a plant denominator: ``B/F u + C/(D (1 - q^-1)^i) e``.

:class:`BjCriterion` gives the one-step prediction errors of an OE or BJ model on every
experiment, each with its initial state of ``1/F`` estimated by least squares, and the
gradient rows with those initial-state directions projected out (variable projection), for
the search of :mod:`identification.pem`; the grey-box fit uses the same rows.

Notes
-----
The gradients: docs/identification.md#prediction-error-fit.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from identification.autoregressive import ar_by_bic
from identification.data import Experiment
from identification.pem import covariance, pinned_rows, stabilised_slice
from identification.polynomials import Polynomials
from identification.predictor import Conditioned, condition

__all__ = ["COVARIANCE_AR_ORDER", "BjCriterion", "sandwich_covariance"]

COVARIANCE_AR_ORDER = 30
"""Highest order of the AR model of OE or BJ residuals behind the coloured-noise covariance."""


class BjCriterion:
    """Prediction errors and projected gradient of B/F + C/(D (1 - q^-1)^i) structures.

    ``template`` fixes the structure (its sizes, delay and integrator); a parameter vector
    ``theta`` is laid out as :meth:`Polynomials.vector`.  The prediction errors of one
    ``theta`` are computed once and reused by the next call with the same ``theta``.

    Examples
    --------
    OE(1, 1) on noise-free data from ``y = 0.5 q^-1 / (1 - 0.8 q^-1) u``: the true
    parameters predict with zero error, and the gradient has one row per parameter:

    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(200)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.8], u)
    >>> one = np.ones(1)
    >>> template = Polynomials(one, np.array([0.0, 0.5]), one, one, np.array([1.0, -0.8]), 1,
    ...                        False)
    >>> criterion = BjCriterion([Experiment(u, y, 1.0)], template)
    >>> theta = template.vector()
    >>> bool(np.max(np.abs(criterion.errors(theta)[0])) < 1e-12)
    True
    >>> [rows.shape for rows in criterion.projected_rows(theta)]
    [(2, 200)]
    """

    def __init__(self, experiments: list[Experiment], template: Polynomials):
        self.experiments = experiments
        self.template = template
        self._seen: tuple[bytes, list[Conditioned]] | None = None

    def conditioned(self, theta: np.ndarray) -> list[Conditioned]:
        key = theta.tobytes()
        if self._seen is None or self._seen[0] != key:
            p = self.template.with_vector(theta)
            self._seen = (key, [condition(p, e.y, e.u) for e in self.experiments])
        return self._seen[1]

    def errors(self, theta: np.ndarray) -> list[np.ndarray]:
        return [seen.e for seen in self.conditioned(theta)]

    def stabilised(self, theta: np.ndarray, reflect: bool = True) -> np.ndarray:
        return stabilised_slice(theta, self.template.slices()["c"], reflect)

    def pinned(self, theta: np.ndarray) -> np.ndarray:
        return pinned_rows(theta, self.template.slices()["c"])

    def normal_equations(self, theta: np.ndarray, errors: list[np.ndarray]
                         ) -> tuple[np.ndarray, np.ndarray]:
        hessian, gradient = 0.0, 0.0
        for seen, rows in zip(self.conditioned(theta), self.projected_rows(theta), strict=True):
            hessian = hessian + rows @ rows.T
            gradient = gradient + rows @ seen.e[self.template.start:]
        return hessian, gradient

    def coloured_noise_covariance(self, theta: np.ndarray, hessian: np.ndarray,
                                  white_variance: float) -> np.ndarray:
        """Ljung's covariance of the estimate, valid when its noise model (OE's ``H = 1``,
        or BJ's ``C / D``) does not whiten the errors: :func:`sandwich_covariance` of this
        criterion's residuals and projected rows (``lambda H^-1``, ``lambda`` the
        ``white_variance``, where the residuals are white)."""
        k0 = self.template.start
        residuals = [seen.e[k0:] for seen in self.conditioned(theta)]
        return sandwich_covariance(residuals, self.projected_rows(theta), hessian,
                                   white_variance)

    def projected_rows(self, theta: np.ndarray) -> list[np.ndarray]:
        """``Psi^T`` of each experiment (t >= start) with the initial-state directions removed."""
        p = self.template.with_vector(theta)
        out = []
        for e, seen in zip(self.experiments, self.conditioned(theta), strict=True):
            rows = _gradient_rows(p, e.u, seen)
            if seen.basis is not None:  # the basis is zero after its length
                q = seen.basis
                rows[:, : q.shape[0]] -= (rows[:, : q.shape[0]] @ q) @ q.T
            out.append(rows)
        return out


def _gradient_rows(p: Polynomials, u: np.ndarray, seen: Conditioned) -> np.ndarray:
    """``Psi^T`` for ``t >= start`` (rows in parameter order).

    Each family of rows is the shifts of one signal: the filters that run from the record's
    start (``1/F``, ``D (1 - q^-1)^i``) commute with the shifts and are applied once; only
    ``1/C``, which starts at rest at ``p.start``, is applied to the shifted rows (in one call).
    """
    nb, nc, nd, nf = p.sizes[1], p.sizes[2], p.sizes[3], p.sizes[4]
    k0, n = p.start, u.size
    denominator = p.noise_denominator

    def noise_filtered(s: np.ndarray) -> np.ndarray:
        s = signal.lfilter([1.0], p.f, s)
        return np.convolve(s, denominator)[:n] if denominator.size > 1 else s

    dw = np.diff(seen.w, prepend=0.0) if p.integrator else seen.w
    families = ((noise_filtered(u), range(p.nk, p.nk + nb), 1.0),
                (noise_filtered(seen.x), range(1, nf + 1), -1.0),
                (dw, range(1, nd + 1), -1.0))
    stacked = np.zeros((nb + nf + nd, n - k0))
    row = 0
    for source, lags, sign in families:
        for lag in lags:  # source(t - lag) for t >= k0 (zero before the record)
            first = max(lag - k0, 0)
            stacked[row, first:] = sign * source[k0 + first - lag: n - lag]
            row += 1
    if nc and stacked.shape[0]:
        stacked = signal.lfilter([1.0], p.c, stacked, axis=1)
    # e is zero before the start, so 1/C commutes with its shifts: one filter for all lags.
    filtered = signal.lfilter([1.0], p.c, seen.e) if nc else seen.e
    noise = np.zeros((nc, n - k0))
    for lag in range(1, nc + 1):
        noise[lag - 1, lag:] = filtered[k0: n - lag]
    return np.vstack((stacked[:nb], noise, stacked[nb + nf:], stacked[nb:nb + nf]))


def sandwich_covariance(residuals: list[np.ndarray], rows: list[np.ndarray],
                        hessian: np.ndarray, white_variance: float) -> np.ndarray:
    """Ljung's covariance ``P = H^-1 (Psi^T R_v Psi) H^-1`` of residuals that may be coloured.

    ``H = Psi^T Psi`` (``hessian``), ``rows`` each experiment's ``Psi^T`` (parameters x
    samples, aligned with its ``residuals``) and ``R_v`` the covariance of the residuals
    (Ljung 1999, eq. 9.42 and sec. 9.3: an estimate whose noise model does not whiten the
    errors stays consistent, but ``lambda H^-1`` is then wrong).  ``R_v`` is that of an AR
    model of the residuals (order by BIC, at most ``COVARIANCE_AR_ORDER``), ``v = e / A_v``,
    so ``Psi^T R_v Psi = lambda_e Phi^T Phi`` with ``Phi`` the rows filtered by ``1/A_v``
    backwards in time.  White residuals (order 0) give ``lambda H^-1`` with ``lambda`` the
    ``white_variance`` (the Fisher-information covariance of a fit whose ``lambda = V / (N -
    d)``).  Where a BJ noise model is too small for the data only the plant's block is
    calibrated (in open loop, where the plant and noise blocks of ``H`` are uncorrelated),
    not the noise parameters': the Gauss-Newton ``H`` leaves out second derivatives that do
    not average out when the model is wrong.

    Examples
    --------
    White residuals and ``white_variance``: the Fisher-information covariance.

    >>> rng = np.random.default_rng(0)
    >>> rows = [rng.standard_normal((2, 4000))]
    >>> hessian = rows[0] @ rows[0].T
    >>> p = sandwich_covariance([rng.standard_normal(4000)], rows, hessian, 2.0)
    >>> bool(np.allclose(p, covariance(hessian, 2.0)))
    True
    """
    a, innovation_variance = ar_by_bic(residuals, COVARIANCE_AR_ORDER)
    if a.size == 1:
        return covariance(hessian, white_variance)
    middle = 0.0
    for part in rows:
        part = signal.lfilter([1.0], a, part[:, ::-1], axis=1)[:, ::-1]
        middle = middle + part @ part.T
    inverse = covariance(hessian, 1.0)
    p = innovation_variance * inverse @ middle @ inverse
    return 0.5 * (p + p.T)
