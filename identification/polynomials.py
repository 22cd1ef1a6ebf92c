"""The polynomials of the general linear model and the layout of its parameter vector.

Every structure is a special case of (MATLAB ``idpoly``)::

    A(q) y(t) = B(q) / F(q) u(t - nk) + C(q) / (D(q) (1 - q^-1)^i) e(t)

with ``i = 1`` for a fixed integrator in the noise model (ARIMAX-style, for integrated
outputs) and ``i = 0`` otherwise: ARMAX has ``D = F = 1``, ARX also ``C = 1``, OE
``A = C = D = 1`` (and no noise model to integrate), BJ ``A = 1``. The plant is
``G = B / (A F)``, the noise model ``H = C / (A D (1 - q^-1)^i)``.

The parameter vector lists the free coefficients in the order a, b, c, d, f (MATLAB's):
``a1..a_na, b_0..b_{nb-1}, c1..c_nc, d1..d_nd, f1..f_nf``; a polynomial fixed at 1 has no
entries.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["NAMES", "Polynomials"]

NAMES = ("a", "b", "c", "d", "f")
"""The polynomial names, in parameter order."""

_DIFFERENCE = np.array([1.0, -1.0])


class Polynomials(NamedTuple):
    """The five polynomials (powers of ``q^-1``), the delay and the noise integrator.

    ``b`` carries its ``nk`` leading zeros; the others are monic.

    Examples
    --------
    >>> p = Polynomials(np.array([1.0, -0.5]), np.array([0.0, 1.0, 0.5]), np.ones(1),
    ...                 np.ones(1), np.array([1.0, 0.2]), 1, False)
    >>> p.sizes, p.slices()["f"], p.start
    ((1, 2, 0, 0, 1), slice(3, 4, None), 1)
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    f: np.ndarray
    nk: int
    integrator: bool

    @property
    def sizes(self) -> tuple[int, int, int, int, int]:
        """``(na, nb, nc, nd, nf)``: free coefficients of each polynomial."""
        return (self.a.size - 1, self.b.size - self.nk, self.c.size - 1, self.d.size - 1,
                self.f.size - 1)

    def slices(self) -> dict[str, slice]:
        """Where each polynomial's free coefficients lie in the parameter vector."""
        out, start = {}, 0
        for name, size in zip(NAMES, self.sizes, strict=True):
            out[name] = slice(start, start + size)
            start += size
        return out

    @property
    def noise_denominator(self) -> np.ndarray:
        """``D (1 - q^-1)^i``: the noise model's own denominator (A excluded)."""
        return np.convolve(self.d, _DIFFERENCE) if self.integrator else self.d

    @property
    def start(self) -> int:
        """First sample with a conditioned one-step prediction error.

        ``max(na, nb + nk - 1)`` samples condition ``A y - B u`` when ``F = 1`` (only ``na``
        when F's initial state is estimated instead, see
        :mod:`identification.predictor`), plus the order of ``D (1 - q^-1)^i``.
        """
        na, nb, _, _, nf = self.sizes
        plant = max(na, nb + self.nk - 1) if nf == 0 else na
        return max(plant, 0) + self.noise_denominator.size - 1

    @property
    def transient_states(self) -> int:
        """Initial-state coefficients of ``B/F`` estimated per experiment (0 when F = 1)."""
        nf = self.f.size - 1
        return max(nf, self.b.size - 1) if nf else 0

    def vector(self) -> np.ndarray:
        """The parameter vector (free coefficients in the order a, b, c, d, f)."""
        return np.concatenate((self.a[1:], self.b[self.nk:], self.c[1:], self.d[1:],
                               self.f[1:]))

    def with_vector(self, theta: np.ndarray) -> Polynomials:
        """The same structure with the coefficients of ``theta`` (layout of :meth:`vector`).

        Examples
        --------
        >>> p = Polynomials(np.ones(1), np.array([0.0, 1.0]), np.ones(1), np.ones(1),
        ...                 np.array([1.0, 0.0]), 1, False)
        >>> p.with_vector(np.array([2.0, -0.5])).f.tolist()
        [1.0, -0.5]
        """
        cut = self.slices()
        one = np.ones(1)
        return self._replace(
            a=np.concatenate((one, theta[cut["a"]])),
            b=np.concatenate((np.zeros(self.nk), theta[cut["b"]])),
            c=np.concatenate((one, theta[cut["c"]])),
            d=np.concatenate((one, theta[cut["d"]])),
            f=np.concatenate((one, theta[cut["f"]])),
        )
