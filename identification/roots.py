"""The roots of an identified model with their first-order uncertainty: modes, real poles.

Each function takes the model's :class:`~identification.polynomials.Polynomials` and its
parameter covariance ``P``; a root ``r`` of a polynomial with coefficients ``p`` moves by
``dr/dp_i = -r^(n-i) / p'(r)`` (invalid for repeated roots), and a derived quantity's
covariance is ``J P J^T`` with ``J`` its exact Jacobian.  :func:`modes_with_uncertainty` gives
the oscillatory pole and zero pairs (natural frequency and damping of ``s = ln(z) / dt``),
:func:`real_poles` the real poles with integrators marked, :func:`plant_roots` every pole or
zero with the sd of its radius.  (The classification of modes as physical, spurious, ... is
:mod:`identification.modes`.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from identification.polynomials import Polynomials

__all__ = [
    "INTEGRATOR_SIGMAS",
    "ModeEstimate",
    "RealPole",
    "modes_with_uncertainty",
    "plant_roots",
    "real_poles",
    "roots_with_gradient",
]


@dataclass(frozen=True)
class ModeEstimate:
    """One oscillatory pole or zero pair of an identified model, with standard deviations.

    Attributes
    ----------
    kind : str
        ``"pole"`` (root of A) or ``"zero"`` (root of B).
    frequency_hz : float
        Natural frequency ``|s| / (2 pi)`` of ``s = ln(z) / dt`` [Hz].
    damping : float
        Damping ratio ``-Re(s) / |s|`` (negative for roots outside the unit circle).
    frequency_sd_hz, damping_sd : float
        First-order standard deviations propagated from the parameter covariance.

    Examples
    --------
    >>> ModeEstimate("pole", 0.8, 0.01, 0.002, 0.001).kind
    'pole'
    """

    kind: str
    frequency_hz: float
    damping: float
    frequency_sd_hz: float
    damping_sd: float


INTEGRATOR_SIGMAS = 3.0
"""A real pole within this many standard deviations of ``z = 1`` is an integrator; a pole
further than this outside the unit circle makes a model unstable."""


@dataclass(frozen=True)
class RealPole:
    """One real plant pole of an identified model.

    Attributes
    ----------
    kind : str
        ``"integrator"`` (``z = 1`` within its uncertainty), ``"real"`` (inside, or not
        significantly outside, the unit circle) or ``"unstable"``.
    z : float
        The pole.
    z_sd : float
        Its first-order standard deviation.
    time_constant_s : float
        ``-dt / ln|z|`` [s] (negative for an unstable pole, inf for an integrator; a negative
        ``z`` also alternates in sign every sample).

    Examples
    --------
    >>> RealPole("real", 0.9, 0.01, 0.474561).kind
    'real'
    """

    kind: str
    z: float
    z_sd: float
    time_constant_s: float


def _root_gradients(coefficients: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots ``r`` of ``sum_i p_i x^(n-i)`` and ``dr/dp_i = -r^(n-i) / p'(r)`` (roots x coeffs)."""
    roots = np.roots(coefficients)
    n = coefficients.size - 1
    slope = np.polyval(np.polyder(coefficients), roots)
    powers = roots[:, None] ** np.arange(n, -1, -1)[None, :]
    return roots, -powers / slope[:, None]


def _pair_modes(
    kind: str, roots: np.ndarray, gradient: np.ndarray, covariance: np.ndarray, dt: float
) -> list[ModeEstimate]:
    modes = []
    for root, grad in zip(roots, gradient, strict=True):
        if root.imag <= 0:
            continue
        s = np.log(root) / dt
        ds = grad / (root * dt)
        omega = abs(s)
        sigma, wd = s.real, s.imag
        chain = np.array(
            [[sigma / omega, wd / omega], [-(wd**2) / omega**3, sigma * wd / omega**3]]
        )
        jac = chain @ np.vstack((ds.real, ds.imag))
        cov = jac @ covariance @ jac.T
        modes.append(
            ModeEstimate(
                kind,
                float(omega / (2 * np.pi)),
                float(-sigma / omega),
                float(np.sqrt(max(cov[0, 0], 0.0)) / (2 * np.pi)),
                float(np.sqrt(max(cov[1, 1], 0.0))),
            )
        )
    return sorted(modes, key=lambda m: m.frequency_hz)


def roots_with_gradient(p: Polynomials, names: tuple[str, ...]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Roots (in z) of the named polynomials and their gradients w.r.t. the parameter vector.

    ``names`` are polynomial names of ``p`` (``"a"``, ``"b"``, ``"f"``, ...); row ``k`` of the
    gradient is ``d root_k / d theta`` over :meth:`Polynomials.vector`, zero outside the
    polynomial the root belongs to.

    Examples
    --------
    ``A = 1 - 0.5 q^-1``: its root is ``-a_1``, so the gradient is -1 on ``a_1``:

    >>> p = Polynomials(np.array([1.0, -0.5]), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
    ...                 np.ones(1), 1, False)
    >>> roots, gradient = roots_with_gradient(p, ("a",))
    >>> roots.real.tolist(), gradient.real.tolist()
    ([0.5], [[-1.0, 0.0]])
    """
    cut = p.slices()
    d = p.vector().size
    roots, gradients = [np.zeros(0, dtype=complex)], [np.zeros((0, d), dtype=complex)]
    for name in names:
        coefficients = p.b[p.nk:] if name == "b" else getattr(p, name)
        if coefficients.size < 2 or coefficients[0] == 0:
            continue
        r, grad = _root_gradients(coefficients)
        full = np.zeros((r.size, d), dtype=complex)
        full[:, cut[name]] = grad if name == "b" else grad[:, 1:]
        roots.append(r)
        gradients.append(full)
    return np.concatenate(roots), np.concatenate(gradients)


def plant_roots(p: Polynomials, covariance: np.ndarray, kind: str
                ) -> tuple[np.ndarray, np.ndarray]:
    """Plant poles (roots of A and F) or zeros (roots of B) in z with the sd of ``|root|``.

    Examples
    --------
    >>> p = Polynomials(np.array([1.0, -0.5]), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
    ...                 np.array([1.0, -1.0]), 1, False)
    >>> roots, sd = plant_roots(p, np.diag([0.01, 0.0, 0.04]), "pole")
    >>> np.sort(roots.real).tolist(), np.round(sd, 3).tolist()
    ([0.5, 1.0], [0.1, 0.2])
    """
    roots, grad = roots_with_gradient(p, ("a", "f") if kind == "pole" else ("b",))
    if roots.size == 0:
        return roots, np.zeros(0)
    unit = np.conj(roots) / np.where(roots == 0, 1.0, np.abs(roots))
    radius_grad = (unit[:, None] * grad).real
    variance = np.einsum("ri,ij,rj->r", radius_grad, covariance, radius_grad)
    return roots, np.sqrt(np.clip(variance, 0.0, None))


def modes_with_uncertainty(p: Polynomials, covariance: np.ndarray, dt: float
                           ) -> list[ModeEstimate]:
    """Return the complex pole pairs (roots of A and F) and zero pairs (roots of B) as modes.

    Only roots with positive imaginary part are listed (one per complex pair); real roots
    carry no oscillation (see :func:`real_poles`). Standard deviations use the root
    sensitivity ``dr/dp = -r^(n-i) / p'(r)`` (invalid for repeated roots), mapped through
    ``s = ln(r) / dt``.

    Examples
    --------
    >>> r = 0.9 * np.exp(1j * 0.5)
    >>> p = Polynomials(np.real(np.poly([r, np.conj(r)])), np.array([0.0, 1.0]), np.ones(1),
    ...                 np.ones(1), np.ones(1), 1, False)
    >>> [round(m.frequency_hz, 4) for m in modes_with_uncertainty(p, np.zeros((3, 3)), 1.0)]
    [0.0813]
    """
    modes = []
    for kind, names in (("pole", ("a", "f")), ("zero", ("b",))):
        roots, grad = roots_with_gradient(p, names)
        modes += _pair_modes(kind, roots, grad, covariance, dt)
    return sorted(modes, key=lambda m: (m.kind != "pole", m.frequency_hz))


def real_poles(p: Polynomials, covariance: np.ndarray, dt: float) -> list[RealPole]:
    """Return the real plant poles, integrators marked, by decreasing ``z``.

    A pole is an integrator when ``|z - 1|`` is within ``INTEGRATOR_SIGMAS`` standard
    deviations of zero (or below ``1e-6`` for a model without covariance).

    Examples
    --------
    >>> p = Polynomials(np.real(np.poly([1.0, 0.5])), np.array([0.0, 1.0]), np.ones(1),
    ...                 np.ones(1), np.ones(1), 1, False)
    >>> [(r.kind, round(r.z, 6), r.time_constant_s) for r in real_poles(p, np.zeros((3, 3)),
    ...                                                                    0.1)]
    [('integrator', 1.0, inf), ('real', 0.5, 0.14427)]
    """
    roots, sd = plant_roots(p, covariance, "pole")
    out = []
    for root, root_sd in zip(roots, sd, strict=True):
        if abs(root.imag) > 1e-9 * max(1.0, abs(root)):
            continue
        z = float(root.real)
        if abs(z - 1.0) <= max(INTEGRATOR_SIGMAS * root_sd, 1e-6):
            out.append(RealPole("integrator", z, float(root_sd), math.inf))
            continue
        kind = "unstable" if abs(z) > 1.0 + INTEGRATOR_SIGMAS * root_sd else "real"
        tau = -dt / math.log(abs(z)) if z != 0 and abs(z) != 1 else math.inf
        out.append(RealPole(kind, z, float(root_sd), round(tau, 6)))
    return sorted(out, key=lambda r: -r.z)
