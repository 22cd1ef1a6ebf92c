"""The pole-zero map of a model, each root with its 95 % region from the parameter covariance.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from runs.report.style import BAND, ETFE, MODEL

__all__ = ["CHI2_2_95", "poles_figure", "root_covariances"]


CHI2_2_95 = 5.991464547107979  # 95 % quantile of chi-square with 2 degrees of freedom


def root_covariances(model: Any, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Plant poles (``"pole"``) or zeros (``"zero"``) in z and the 2 x 2 covariance of each.

    First order: with ``dr/dtheta`` the root sensitivity (``-r^(n-i) / p'(r)``, as the modes
    table uses) and ``J = [Re dr/dtheta; Im dr/dtheta]``, ``cov(Re r, Im r) = J P J^T`` with
    ``P`` the parameter covariance.  The 95 % region of a root is the ellipse
    ``d^T C^-1 d <= chi2_2(0.95)``.

    Examples
    --------
    A first-order pole ``z = 0.5`` (``a_1 = -0.5``) with var(a_1) = 0.01 moves along the real
    axis with sd 0.1:

    >>> from identification.model import ArmaxModel
    >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=1.0)
    >>> m = ArmaxModel(m.a, m.b, m.c, 1, 1.0, 1.0, np.diag([0.01, 0.0]), 1.0, 100)
    >>> roots, cov = root_covariances(m, "pole")
    >>> roots.real.tolist(), np.round(cov, 6).tolist()
    ([0.5], [[[0.01, 0.0], [0.0, 0.0]]])
    """
    from identification.roots import roots_with_gradient

    names = ("a", "f") if kind == "pole" else ("b",)
    roots, grad = roots_with_gradient(model.polynomials, names)
    if roots.size == 0:
        return roots, np.zeros((0, 2, 2))
    jacobian = np.stack([grad.real, grad.imag], axis=1)  # (roots, 2, parameters)
    covariance = np.einsum("rip,pq,rjq->rij", jacobian, model.parameter_covariance, jacobian)
    return roots, covariance


def _ellipse(centre: complex, covariance: np.ndarray, points: int = 60) -> np.ndarray:
    values, vectors = np.linalg.eigh(covariance)
    angle = np.linspace(0.0, 2.0 * np.pi, points)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    shape = vectors @ (np.sqrt(np.clip(values, 0.0, None) * CHI2_2_95)[:, None] * circle)
    return centre + shape[0] + 1j * shape[1]


def poles_figure(model: Any, band_hz: Sequence[float]) -> Figure:
    """Pole-zero map in z of the plant with each root's 95 % region, whole and in band.

    Left: the unit disc with every pole (x) and zero (o).  Right: a zoom on the roots in the
    upper half plane whose angle ``2 pi f dt`` lies in the band of interest and whose radius
    exceeds 0.8 (the lightly damped modes, near the unit circle); a region smaller than its
    marker is hidden under it (its size is in the modes table).  The green arc marks the band
    of interest on the unit circle; the legend sits below the axes, where it hides nothing.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> m = ArmaxModel.from_polynomials([1.0, -1.8, 0.95], [0.0, 0.1, 0.05], [1.0], dt=0.05)
    >>> [ax.get_xlabel() for ax in poles_figure(m, (0.2, 3.0)).axes]
    ['Re z', 'Re z']
    """
    fig = Figure(figsize=(10.0, 5.4), layout="constrained")
    axes = fig.subplots(1, 2)
    circle = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 400))
    arc = np.exp(1j * 2.0 * np.pi * np.geomspace(band_hz[0], band_hz[1], 200) * model.dt)
    inside = []
    for ax in axes:
        ax.plot(circle.real, circle.imag, color="0.5", lw=0.8)
        ax.plot(arc.real, arc.imag, color=BAND, lw=3.0, alpha=0.5,
                label="band of interest" if ax is axes[0] else None)
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.axvline(0.0, color="0.7", lw=0.6)
    for kind, marker, colour in (("pole", "x", MODEL), ("zero", "o", ETFE)):
        roots, covariance = root_covariances(model, kind)
        for k, (root, cov) in enumerate(zip(roots, covariance, strict=True)):
            region = _ellipse(root, cov)
            for ax in axes:
                ax.fill(region.real, region.imag, color=colour, alpha=0.3, lw=0.8,
                        label=f"{kind} 95 % regions" if ax is axes[0] and k == 0 else None)
                ax.plot(root.real, root.imag, marker=marker, color=colour, ms=7,
                        mfc="none" if marker == "o" else colour, ls="none",
                        label=f"{kind}s" if ax is axes[0] and k == 0 else None)
            frequency = abs(np.angle(root)) / (2.0 * np.pi * model.dt)
            if band_hz[0] <= frequency <= band_hz[1] and abs(root) > 0.8 and root.imag >= 0:
                inside.append(region)
    axes[0].set_xlim(-1.1, 1.1)
    axes[0].set_ylim(-1.1, 1.1)
    axes[0].set_title("plant poles and zeros in z", fontsize=10)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=4,
               fontsize=8)  # outside: inside the disc it would hide a root's region
    if inside:
        points = np.concatenate(inside)
        half = 0.5 * max(float(np.ptp(points.real)), float(np.ptp(points.imag))) + 0.02
        middle = 0.5 * (points.real.min() + points.real.max()), 0.5 * (
            points.imag.min() + points.imag.max())
        axes[1].set_xlim(middle[0] - 1.2 * half, middle[0] + 1.2 * half)
        axes[1].set_ylim(middle[1] - 1.2 * half, middle[1] + 1.2 * half)
    axes[1].set_title("in-band roots (zoom)" if inside else "no root in the band", fontsize=10)
    for ax in axes:
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("Re z")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("Im z")
    return fig
