"""First-order (delta-method) uncertainty of frequency functions (roots and modes:
:mod:`identification.roots`).

All functions take the model's :class:`~identification.polynomials.Polynomials` (the
parameter vector in the order a, b, c, d, f; ``b_j`` multiplies ``u(t - nk - j)``) and its
covariance ``P``; each returns the covariance of a derived quantity as ``J P J^T`` with ``J``
its exact Jacobian.
"""

from __future__ import annotations

import numpy as np

from identification.polynomials import Polynomials

__all__ = [
    "check_frequencies",
    "frequency_response_jacobian",
    "re_im_covariance",
    "spectrum_with_variance",
]


def check_frequencies(f_hz: object, dt: float) -> np.ndarray:
    """Return ``f_hz`` as a 1-D float array, checking ``0 <= f <= 1 / (2 dt)``.

    Examples
    --------
    >>> check_frequencies(0.5, 0.1)
    array([0.5])
    >>> check_frequencies([6.0], 0.1)
    Traceback (most recent call last):
    ...
    ValueError: f_hz must be finite and within [0, 5] Hz (the Nyquist band for dt = 0.1 s), got 6.0
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    nyquist = 0.5 / dt
    bad = ~np.isfinite(f) | (f < 0) | (f > nyquist * (1 + 1e-12))
    if f.ndim != 1 or np.any(bad):
        shown = f[bad][0] if np.any(bad) else f.shape
        raise ValueError(
            f"f_hz must be finite and within [0, {nyquist:g}] Hz (the Nyquist band for "
            f"dt = {dt:g} s), got {shown}"
        )
    return f


def _delays(f: np.ndarray, dt: float, count: int) -> np.ndarray:
    """Return ``z^-i`` for ``i = 0..count-1`` on the unit circle, shape (F, count)."""
    return np.exp(-2j * np.pi * np.outer(f * dt, np.arange(count)))


def _polynomial(p: np.ndarray, zinv: np.ndarray) -> np.ndarray:
    return zinv[:, : p.size] @ p


def frequency_response_jacobian(
    p: Polynomials, f: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``G = B / (A F)`` on ``f`` [Hz] and its complex Jacobian ``dG/dtheta`` (F, d).

    Columns follow the parameter layout of :class:`~identification.polynomials.Polynomials`;
    those of c and d are zero (the plant does not depend on the noise model).

    Examples
    --------
    >>> p = Polynomials(np.array([1.0, -0.5]), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
    ...                 np.ones(1), 1, False)
    >>> G, J = frequency_response_jacobian(p, np.array([0.0]), 1.0)
    >>> G.real, J.real
    (array([2.]), array([[-4.,  2.]]))
    """
    nb = p.sizes[1]
    cut = p.slices()
    zinv = _delays(f, dt, max(p.a.size, p.b.size, p.f.size))
    A = _polynomial(p.a, zinv)
    F = _polynomial(p.f, zinv)
    G = _polynomial(p.b, zinv) / (A * F)
    jac = np.zeros((f.size, p.vector().size), dtype=complex)
    jac[:, cut["a"]] = -(G / A)[:, None] * zinv[:, 1 : p.a.size]
    jac[:, cut["b"]] = zinv[:, p.nk : p.nk + nb] / (A * F)[:, None]
    jac[:, cut["f"]] = -(G / F)[:, None] * zinv[:, 1 : p.f.size]
    return G, jac


def re_im_covariance(jac: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """Return the (F, 2, 2) covariance of ``(Re, Im)`` of a complex function with Jacobian ``jac``.

    Examples
    --------
    >>> re_im_covariance(np.array([[1.0 + 1.0j]]), np.array([[4.0]]))
    array([[[4., 4.],
            [4., 4.]]])
    """
    parts = np.stack((jac.real, jac.imag), axis=1)
    return parts @ covariance @ parts.transpose(0, 2, 1)


def spectrum_with_variance(
    p: Polynomials,
    noise_variance: float,
    covariance: np.ndarray,
    n_samples: int,
    f: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``Phi = lambda |H|^2``, ``H = C / (A D (1 - z^-1)^i)``, and its first-order variance.

    The variance adds ``(Phi / lambda)^2 var(lambda)`` with ``var(lambda) = 2 lambda^2 / N``
    (Gaussian innovations; lambda uncorrelated with the parameters to first order). With the
    integrator ``Phi`` is infinite at ``f = 0``.

    Examples
    --------
    >>> p = Polynomials(np.ones(1), np.array([0.0, 1.0]), np.ones(1), np.ones(1), np.ones(1),
    ...                 1, False)
    >>> phi, var = spectrum_with_variance(p, 2.0, np.zeros((1, 1)), 100, np.array([0.1]), 1.0)
    >>> phi, var
    (array([2.]), array([0.08]))
    """
    cut = p.slices()
    denominator = p.noise_denominator
    zinv = _delays(f, dt, max(p.a.size, p.c.size, denominator.size))
    A = _polynomial(p.a, zinv)
    C = _polynomial(p.c, zinv)
    D = _polynomial(p.d, zinv)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = noise_variance * np.abs(C / (A * _polynomial(denominator, zinv))) ** 2
        jac = np.zeros((f.size, covariance.shape[0]))
        jac[:, cut["a"]] = -2.0 * phi[:, None] * (zinv[:, 1 : p.a.size] / A[:, None]).real
        jac[:, cut["c"]] = 2.0 * phi[:, None] * (zinv[:, 1 : p.c.size] / C[:, None]).real
        jac[:, cut["d"]] = -2.0 * phi[:, None] * (zinv[:, 1 : p.d.size] / D[:, None]).real
        variance = np.einsum("fi,ij,fj->f", jac, covariance, jac)
        variance += (phi / noise_variance) ** 2 * 2.0 * noise_variance**2 / n_samples
    return phi, variance
