"""Model reduction of an identified plant ``B/A`` by balanced truncation (MATLAB ``balred``).

python-control's ``balred`` needs Slycot for discrete systems, so square-root balanced
truncation is done here with SciPy and returned as a ``control.StateSpace``.  Poles on or
outside the unit circle are kept exactly; the stable part is balanced and truncated (or
singularly perturbed, ``"matchdc"``); with ``keep_band`` the modes above the band become their
static gain.  The order is ``order`` if given, else the fewest states within ``tolerance`` of
the band's peak gain.

Notes
-----
The steps and the error measure: docs/identification.md#model-reduction.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg

__all__ = ["METHODS", "ReducedModel", "reduce"]

METHODS = ("matchdc", "truncate")
"""Accepted values of ``reduce(method=...)``."""

_GRID_POINTS = 2000
_MARGINAL = 1e-9
_LOWEST_FRACTION_OF_NYQUIST = 1e-3


@dataclass(frozen=True, eq=False)
class ReducedModel:
    """A reduced plant model with the facts needed to judge it.

    Attributes
    ----------
    system : control.StateSpace
        The reduced discrete-time model (``dt`` set) from input to output.
    hankel_singular_values : ndarray, shape (n,)
        Of the full plant, largest first; ``inf`` for each pole on or outside the unit circle.
    order : int
        Number of states of ``system``.
    band_hz : tuple of float
        Frequency band [Hz] over which the error is measured.
    max_error : float
        ``max |G - G_r|`` over the band (output units per input unit).
    peak_gain : float
        ``max |G|`` over the band; ``max_error / peak_gain`` is what ``tolerance`` bounds.
    max_relative_error : float
        ``max |G - G_r| / |G|`` over the band: large near an anti-resonance of G even when
        the reduced model moves the notch only slightly.

    Examples
    --------
    A second-order plant truncated to one state; without ``keep_band`` the band is
    everything up to Nyquist:

    >>> from identification.model import ArmaxModel
    >>> a = np.polymul([1.0, -0.95], [1.0, -0.1])
    >>> m = ArmaxModel.from_polynomials(a, [0.0, 1.0, 0.3], [1.0], dt=0.05)
    >>> r = reduce(m, order=1, method="truncate")
    >>> r.order, r.system.nstates, r.system.dt, tuple(round(f, 3) for f in r.band_hz)
    (1, 1, 0.05, (0.0, 10.0))
    >>> bool(r.max_error <= 2 * r.hankel_singular_values[1]), r.max_relative_error >= 0
    (True, True)
    """

    system: control.StateSpace
    hankel_singular_values: np.ndarray
    order: int
    band_hz: tuple[float, float]
    max_error: float
    peak_gain: float
    max_relative_error: float


@dataclass(frozen=True)
class _Realisation:
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray

    @property
    def n(self) -> int:
        return self.a.shape[0]


def reduce(
    model: Any,
    order: int | None = None,
    keep_band: Sequence[float] | None = None,
    *,
    method: str = "matchdc",
    tolerance: float = 0.01,
) -> ReducedModel:
    """Reduce the plant ``B/A`` of an identified model by balanced truncation.

    Parameters
    ----------
    model : ArmaxModel
        Any model with ``a``, ``b`` (powers of ``q^-1``, ``a`` monic) and ``dt``.
    order : int, optional
        Balanced states to keep: at least the number of poles on or outside the unit circle,
        at most the realisation's order ``max(na, len(b) - 1)``. With ``keep_band`` too,
        modes above the band are then removed as well.
    keep_band : (f_lo, f_hi), optional
        Band of interest [Hz], 0 <= f_lo < f_hi <= Nyquist: modes above it are replaced by
        their static gain, the error is measured over it and, without ``order``, the order
        is chosen (module docstring).
    method : {"matchdc", "truncate"}
        How the weakest balanced states are removed.
    tolerance : float
        Largest in-band error ``max |G - G_r|``, as a fraction of the band's peak gain
        ``max |G|``, accepted when the order is chosen; > 0.

    Returns
    -------
    ReducedModel

    Raises
    ------
    ValueError
        If neither ``order`` nor ``keep_band`` is given, or an argument is out of range.

    Examples
    --------
    Two first-order modes, at 0.16 Hz and 7.3 Hz (dt = 0.05 s); keeping the 0.01-0.3 Hz band
    drops the fast one and keeps the DC gain:

    >>> from identification.model import ArmaxModel
    >>> a = np.polymul([1.0, -0.95], [1.0, -0.1])
    >>> m = ArmaxModel.from_polynomials(a, [0.0, 1.0, 0.3], [1.0], dt=0.05)
    >>> r = reduce(m, keep_band=(0.01, 0.3))
    >>> r.order, round(float(r.system.dcgain()), 6)
    (1, 28.888889)
    >>> round(float(m.frequency_response(0)[0].real), 6)
    28.888889
    >>> bool(r.max_error < 0.01 * r.peak_gain), r.hankel_singular_values.round(3)
    (True, array([15.028,  0.421]))
    """
    a_poly = np.convolve(np.asarray(model.a, float), np.asarray(getattr(model, "f", [1.0]), float))
    b_poly, dt = np.asarray(model.b, float), float(model.dt)
    method = _choice("method", method, METHODS)
    tolerance = _positive("tolerance", tolerance)
    band = _band(keep_band, dt)
    full = _schur(_realise(b_poly, a_poly))
    unstable, stable = _split(full, _marginal_or_unstable)
    order = _order(order, full.n, unstable.n, keep_band is None)
    balanced, sigma = _balanced(stable)
    grid = _grid(band, np.roots(a_poly), dt)
    reference = _polynomial_response(b_poly, a_poly, grid, dt)
    peak = float(np.max(np.abs(reference)))

    def assemble(states: int) -> _Realisation:
        reduced = _eliminate(balanced, states, method)
        if keep_band is not None:
            slow, fast = _split(reduced, lambda z: _natural_frequency(z, dt) <= band[1])
            gain = fast.d + fast.c @ np.linalg.solve(np.eye(fast.n) - fast.a, fast.b)
            reduced = _parallel(slow, _Realisation(*_static(gain)))
        return _parallel(unstable, reduced)

    def band_error(system: _Realisation) -> np.ndarray:
        return np.abs(_state_space_response(system, grid, dt) - reference)

    if order is not None:
        reduced = assemble(order - unstable.n)
    else:
        candidates = [assemble(states) for states in range(balanced.n + 1)]
        errors = [float(band_error(c).max()) for c in candidates]
        within = [k for k, e in enumerate(errors) if e <= tolerance * peak]
        reduced = candidates[within[0] if within else int(np.argmin(errors))]
    error = band_error(reduced)
    return ReducedModel(
        system=control.ss(reduced.a, reduced.b, reduced.c, reduced.d, dt),
        hankel_singular_values=np.concatenate((np.full(unstable.n, np.inf), sigma)),
        order=reduced.n,
        band_hz=band,
        max_error=float(error.max()),
        peak_gain=peak,
        max_relative_error=float(np.max(_ratio(error, np.abs(reference)))),
    )


# ----- argument checks ------------------------------------------------------------------


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
        raise ValueError(f"{name} must be a number > 0, got {value!r}")
    return float(value)


def _band(keep_band: Sequence[float] | None, dt: float) -> tuple[float, float]:
    nyquist = 0.5 / dt
    if keep_band is None:
        return 0.0, nyquist
    values = tuple(keep_band) if isinstance(keep_band, Sequence | np.ndarray) else ()
    numeric = len(values) == 2 and all(
        isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values
    )
    if not numeric or not 0.0 <= values[0] < values[1] <= nyquist:
        raise ValueError(
            f"keep_band must be (f_lo, f_hi) in Hz with 0 <= f_lo < f_hi <= Nyquist = "
            f"{nyquist:g}, got {keep_band!r}"
        )
    return float(values[0]), float(values[1])


def _order(order: int | None, n: int, n_unstable: int, required: bool) -> int | None:
    if order is None:
        if required:
            raise ValueError("give order or keep_band (or both): nothing says what to keep")
        return None
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise ValueError(f"order must be an integer, got {order!r}")
    if not n_unstable <= order <= n:
        raise ValueError(
            f"order must be between {n_unstable} (the poles on or outside the unit circle, kept "
            f"exactly) and the model order {n}, got {order}"
        )
    return int(order)


# ----- realisations ---------------------------------------------------------------------


def _realise(b: np.ndarray, a: np.ndarray) -> _Realisation:
    """Observer canonical realisation of ``b(q^-1) / a(q^-1)``, ``a`` monic.

    Padded to one length n + 1, these are the coefficients of polynomials in z of degree n:
    ``D = b_0`` and, with ``b' = b - b_0 a``, ``A`` has ``-a_1..-a_n`` in its first column and
    ones above the diagonal, ``B = b'_1..b'_n``, ``C = e_1``.
    """
    size = max(a.size, b.size)
    num, den = np.pad(b, (0, size - b.size)), np.pad(a, (0, size - a.size))
    n = size - 1
    d = np.array([[num[0]]])
    if n == 0:
        return _Realisation(*_static(d))
    state = np.eye(n, k=1)
    state[:, 0] = -den[1:]
    strictly_proper = num[1:] - num[0] * den[1:]
    return _Realisation(state, strictly_proper[:, None], np.eye(1, n), d)


def _static(gain: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.atleast_2d(gain)


def _empty(like: _Realisation) -> _Realisation:
    return _Realisation(*_static(np.zeros_like(like.d)))


def _schur(system: _Realisation) -> _Realisation:
    if system.n == 0:
        return system
    t, z = scipy.linalg.schur(system.a, output="real")
    return _Realisation(t, z.T @ system.b, system.c @ z, system.d)


def _split(
    system: _Realisation, first: Callable[[np.ndarray], np.ndarray]
) -> tuple[_Realisation, _Realisation]:
    """Additive decomposition: the part with the poles selected by ``first``, and the rest.

    The feed-through ``d`` goes with the second part.
    """
    if system.n == 0:
        return _empty(system), system
    t, z, k = scipy.linalg.schur(
        system.a, output="real", sort=lambda re, im: bool(first(np.array(re + 1j * im)))
    )
    b, c = z.T @ system.b, system.c @ z
    a11, a12, a22 = t[:k, :k], t[:k, k:], t[k:, k:]
    if 0 < k < system.n:
        x = scipy.linalg.solve_sylvester(a11, -a22, -a12)
    else:
        x = np.zeros((k, system.n - k))
    part_one = _Realisation(a11, b[:k] - x @ b[k:], c[:, :k], np.zeros_like(system.d))
    part_two = _Realisation(a22, b[k:], c[:, :k] @ x + c[:, k:], system.d)
    return part_one, part_two


def _parallel(one: _Realisation, two: _Realisation) -> _Realisation:
    return _Realisation(
        scipy.linalg.block_diag(one.a, two.a),
        np.vstack((one.b, two.b)),
        np.hstack((one.c, two.c)),
        one.d + two.d,
    )


def _marginal_or_unstable(z: np.ndarray) -> np.ndarray:
    return np.abs(z) >= 1.0 - _MARGINAL


def _natural_frequency(z: np.ndarray, dt: float) -> np.ndarray:
    """``|ln z| / (2 pi dt)`` [Hz]; infinite for z = 0."""
    z = np.asarray(z, dtype=complex)
    out = np.full(z.shape, np.inf)
    nonzero = np.abs(z) > 0
    out[nonzero] = np.abs(np.log(z[nonzero])) / (2 * np.pi * dt)
    return out


# ----- balanced truncation --------------------------------------------------------------


def _square_root_factors(system: _Realisation) -> tuple[np.ndarray, np.ndarray]:
    """Factors L_c, L_o with W_c = L_c L_c^T, W_o = L_o L_o^T of the discrete Gramians."""
    wc = scipy.linalg.solve_discrete_lyapunov(system.a, system.b @ system.b.T)
    wo = scipy.linalg.solve_discrete_lyapunov(system.a.T, system.c.T @ system.c)
    factors = []
    for gramian in (wc, wo):
        values, vectors = np.linalg.eigh(0.5 * (gramian + gramian.T))
        factors.append(vectors * np.sqrt(np.clip(values, 0.0, None)))
    return factors[0], factors[1]


def _balanced(system: _Realisation) -> tuple[_Realisation, np.ndarray]:
    """Balanced minimal realisation of a stable system (square-root method) and all its HSVs.

    States whose Hankel singular value is below ``n eps`` times the largest are
    uncontrollable or unobservable to working precision and are left out.
    """
    if system.n == 0:
        return system, np.zeros(0)
    lc, lo = _square_root_factors(system)
    u, sigma, vt = np.linalg.svd(lo.T @ lc)
    minimal = int(np.sum(sigma > system.n * np.finfo(float).eps * sigma[0]))
    scale = 1.0 / np.sqrt(sigma[:minimal])
    right = lc @ vt[:minimal].T * scale  # balanced -> original coordinates
    left = (u[:, :minimal] * scale).T @ lo.T  # its left inverse
    balanced = _Realisation(left @ system.a @ right, left @ system.b, system.c @ right, system.d)
    return balanced, sigma


def _eliminate(balanced: _Realisation, states: int, method: str) -> _Realisation:
    """Keep the first ``states`` balanced states (all if fewer), removing the rest."""
    keep = min(states, balanced.n)
    a, b, c, d = balanced.a, balanced.b, balanced.c, balanced.d
    if method == "truncate" or keep == balanced.n:
        return _Realisation(a[:keep, :keep], b[:keep], c[:, :keep], d)
    # singular perturbation: removed states at their steady state x2 = A22 x2 + A21 x1 + B2 u
    inverse = np.linalg.inv(np.eye(balanced.n - keep) - a[keep:, keep:])
    a12_inv = a[:keep, keep:] @ inverse
    c2_inv = c[:, keep:] @ inverse
    return _Realisation(
        a[:keep, :keep] + a12_inv @ a[keep:, :keep],
        b[:keep] + a12_inv @ b[keep:],
        c[:, :keep] + c2_inv @ a[keep:, :keep],
        d + c2_inv @ b[keep:],
    )


# ----- frequency responses and the order choice -----------------------------------------


def _grid(band: tuple[float, float], poles: np.ndarray, dt: float) -> np.ndarray:
    low = max(band[0], _LOWEST_FRACTION_OF_NYQUIST * 0.5 / dt)
    f = np.geomspace(low, band[1], _GRID_POINTS)
    modes = _natural_frequency(poles, dt)
    return np.unique(np.concatenate((f, modes[(modes >= low) & (modes <= band[1])])))


def _polynomial_response(b: np.ndarray, a: np.ndarray, f_hz: np.ndarray, dt: float) -> np.ndarray:
    z_inv = np.exp(-2j * np.pi * f_hz * dt)
    poly = np.polynomial.polynomial.polyval
    return poly(z_inv, b) / poly(z_inv, a)


def _state_space_response(system: _Realisation, f_hz: np.ndarray, dt: float) -> np.ndarray:
    z = np.exp(2j * np.pi * f_hz * dt)
    if system.n == 0:
        return np.full(f_hz.shape, system.d[0, 0], dtype=complex)
    resolvent = z[:, None, None] * np.eye(system.n) - system.a
    x = np.linalg.solve(resolvent, np.broadcast_to(system.b, (f_hz.size, system.n, 1)))
    return (system.c @ x)[:, 0, 0] + system.d[0, 0]


def _ratio(numerator: np.ndarray, denominator: np.ndarray) -> np.ndarray:
    """``numerator / denominator``, infinite where the denominator is 0 (a zero of G)."""
    out = np.full(numerator.shape, np.inf)
    return np.divide(numerator, denominator, out=out, where=denominator > 0)
