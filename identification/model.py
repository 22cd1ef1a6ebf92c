"""Identified polynomial models and what they answer: one class hierarchy for every structure.

:class:`PolynomialModel` holds the general model (see :mod:`identification.polynomials`)::

    A(q) y(t) = B(q) / F(q) u(t - nk) + C(q) / (D(q) (1 - q^-1)^i) e(t)

and everything that follows from it: frequency response and disturbance spectrum with their
delta-method uncertainty, poles, zeros, stability, modes, prediction, simulation, residuals,
``to_control`` and JSON. Each structure is a subclass that only fixes which polynomials are
free: :class:`ArmaxModel` (D = F = 1), :class:`ArxModel` (C = D = F = 1), :class:`OeModel`
(A = C = D = 1, no noise model) and :class:`BjModel` (A = 1). :func:`load_model` reads any.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Self

import control
import numpy as np
from scipy import signal

from identification.data import Experiment, as_experiments
from identification.polynomials import NAMES, Polynomials
from identification.predictor import predict_output
from identification.roots import (
    INTEGRATOR_SIGMAS,
    ModeEstimate,
    RealPole,
    modes_with_uncertainty,
    plant_roots,
    real_poles,
)
from identification.uncertainty import (
    check_frequencies,
    frequency_response_jacobian,
    re_im_covariance,
    spectrum_with_variance,
)

__all__ = [
    "MODEL_CLASSES",
    "ArmaxModel",
    "ArxModel",
    "BjModel",
    "ModeEstimate",
    "OeModel",
    "PolynomialModel",
    "RealPole",
    "load_model",
]

_ONE = (1.0,)
_ARRAYS = ("a", "b", "c", "d", "f", "parameter_covariance")
_SCALARS = (
    "nk",
    "dt",
    "noise_variance",
    "loss",
    "n_samples",
    "fit_percent",
    "iterations",
    "converged",
    "termination",
    "integrator",
)
_OPTIONAL = {"d": [1.0], "f": [1.0], "integrator": False}  # absent from older files


@dataclass(frozen=True, eq=False)
class PolynomialModel:
    """A linear model ``A y = B/F u(t - nk) + C/(D (1 - q^-1)^i) e`` with estimation statistics.

    Use a structure's subclass (:class:`ArmaxModel`, :class:`ArxModel`, :class:`OeModel`,
    :class:`BjModel`); they share every method here.

    Parameters
    ----------
    a, c, d, f : array_like
        Monic polynomials in powers of ``q^-1`` (``[1, a1, ..., a_na]`` ...); the ones a
        structure does not have are ``[1]``.
    b : array_like
        ``[0] * nk + [b_0, ..., b_{nb-1}]`` so that ``scipy.signal.lfilter(b, a, u)``
        simulates an ARMAX plant (``lfilter(b, np.convolve(a, f), u)`` in general).
    nk : int
        Input delay in samples (the number of leading zeros of ``b``).
    dt : float
        Sample period [s].
    noise_variance : float
        Innovation variance ``lambda = V / (N - d)`` (V the sum of squared prediction errors,
        N = ``n_samples``, d the number of parameters).
    parameter_covariance : array_like, shape (d, d)
        ``P = lambda (Psi^T Psi)^-1`` in the order of :attr:`parameters`.
    loss : float
        Mean squared one-step prediction error ``V / N`` (MATLAB ``LossFcn``).
    n_samples : int
        Number of prediction errors in the criterion (each experiment's length minus its
        conditioning samples).
    fit_percent : float
        Simulation fit ``100 (1 - |y - y_sim| / |y - mean(y)|)`` on the estimation data
        (norms over all experiments, each with its own mean; see :meth:`predict`); with a noise
        integrator the fit of the 2 s-ahead prediction instead
        (:func:`identification.armax.simulation_fit`).
    iterations : int
        Accepted Gauss-Newton / Levenberg-Marquardt steps.
    converged : bool
        Whether the search stopped on a tolerance (not on the iteration limit).
    termination : str
        Why the search stopped: ``"cost"``, ``"step"``, ``"no_decrease"``,
        ``"max_iterations"`` or ``"given"`` (a model built by hand).
    integrator : bool
        A fixed integrator ``1 / (1 - q^-1)`` in the noise model (ARIMAX-style).

    Examples
    --------
    >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0, 0.2], dt=0.1)
    >>> m.na, m.nb, m.nc, m.nk, m.parameters
    (1, 1, 1, 1, array([-0.5,  1. ,  0.2]))
    >>> float(abs(m.frequency_response(0.0)[0]))
    2.0
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    nk: int
    dt: float
    noise_variance: float
    parameter_covariance: np.ndarray
    loss: float
    n_samples: int
    fit_percent: float = math.nan
    iterations: int = 0
    converged: bool = True
    termination: str = "given"
    d: np.ndarray = _ONE
    f: np.ndarray = _ONE
    integrator: bool = False

    STRUCTURE: ClassVar[str] = "polynomial"
    """Short name of the structure (``satid identify --structure``)."""
    FREE: ClassVar[tuple[str, ...]] = NAMES
    """The polynomials this structure estimates; the others must be ``[1]``."""
    NOISE_MODEL: ClassVar[bool] = True
    """Whether the structure has a noise model (else ``H = 1`` and no integrator)."""
    SEPARATE_PLANT: ClassVar[bool] = False
    """Whether the plant ``B / F`` is parametrised apart from the noise model (OE, BJ): fitted
    to open-loop data it is consistent whatever the noise's colour, and its covariance is
    Ljung's sandwich form, which holds when the residuals are not white
    (:func:`identification.validity.whiteness_binds`)."""

    def __post_init__(self) -> None:
        for name in NAMES:
            array = np.array(getattr(self, name), dtype=float)
            if array.ndim != 1 or array.size == 0 or not np.all(np.isfinite(array)):
                raise ValueError(f"{name} must be a non-empty 1-D array of finite numbers")
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        for name in ("a", "c", "d", "f"):
            if getattr(self, name)[0] != 1.0:
                raise ValueError(f"{name} must be monic (first coefficient 1)")
            if name not in self.FREE and getattr(self, name).size != 1:
                raise ValueError(f"{name} must be [1] in a {self.STRUCTURE.upper()} model")
        if self.integrator and not self.NOISE_MODEL:
            raise ValueError(f"integrator: a {self.STRUCTURE.upper()} model has no noise "
                             "model to hold it")
        nk = int(self.nk)
        if nk < 0 or self.b.size <= nk or np.any(self.b[:nk] != 0):
            raise ValueError(
                f"b must hold nk = {self.nk} leading zeros and at least one coefficient after them"
            )
        d = sum(self.polynomials.sizes) if nk == self.nk else -1
        cov = np.array(self.parameter_covariance, dtype=float)
        if cov.shape != (d, d):
            raise ValueError(f"parameter_covariance must have shape ({d}, {d}), got {cov.shape}")
        cov.setflags(write=False)
        object.__setattr__(self, "parameter_covariance", cov)
        converted = {
            "nk": nk,
            "dt": float(self.dt),
            "noise_variance": float(self.noise_variance),
            "loss": float(self.loss),
            "n_samples": int(self.n_samples),
            "fit_percent": float(self.fit_percent),
            "iterations": int(self.iterations),
            "converged": bool(self.converged),
            "termination": str(self.termination),
            "integrator": bool(self.integrator),
        }
        for name, value in converted.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_polynomials(
        cls,
        a: Sequence[float] = _ONE,
        b: Sequence[float] = _ONE,
        c: Sequence[float] = _ONE,
        dt: float = 1.0,
        noise_variance: float = 1.0,
        *,
        d: Sequence[float] = _ONE,
        f: Sequence[float] = _ONE,
        integrator: bool = False,
    ) -> Self:
        """Return a hand-made model (zero covariance) from its polynomials; nk from b's zeros.

        Examples
        --------
        >>> ArmaxModel.from_polynomials([1.0], [0.0, 0.0, 2.0], [1.0], dt=1.0).nk
        2
        >>> BjModel.from_polynomials(b=[0.0, 1.0], d=[1.0, -0.5], f=[1.0, -0.9], dt=0.1).nf
        1
        """
        b_array = np.asarray(b, dtype=float)
        nonzero = np.flatnonzero(b_array)
        nk = int(nonzero[0]) if nonzero.size else 0
        size = (len(a) - 1 + b_array.size - nk + len(c) - 1 + len(d) - 1 + len(f) - 1)
        return cls(a, b, c, nk, dt, noise_variance, np.zeros((size, size)), noise_variance, 1,
                   d=d, f=f, integrator=integrator)

    # ----- sizes and parameters -------------------------------------------------------------

    @property
    def polynomials(self) -> Polynomials:
        """The model's polynomials, delay and integrator flag."""
        return Polynomials(self.a, self.b, self.c, self.d, self.f, self.nk, self.integrator)

    @property
    def na(self) -> int:
        """Order of A."""
        return self.a.size - 1

    @property
    def nb(self) -> int:
        """Number of B coefficients after the delay."""
        return self.b.size - self.nk

    @property
    def nc(self) -> int:
        """Order of C."""
        return self.c.size - 1

    @property
    def nd(self) -> int:
        """Order of D."""
        return self.d.size - 1

    @property
    def nf(self) -> int:
        """Order of F."""
        return self.f.size - 1

    @property
    def orders(self) -> dict[str, int]:
        """The structure's orders by name (its free polynomials and nk), e.g. for tables.

        Examples
        --------
        >>> OeModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=1.0).orders
        {'nb': 1, 'nf': 1, 'nk': 1}
        """
        return {**{f"n{name}": getattr(self, f"n{name}") for name in self.FREE}, "nk": self.nk}

    @property
    def label(self) -> str:
        """Structure and orders in one line, e.g. ``"ARMAX na=8 nb=8 nc=8 nk=1"``.

        Examples
        --------
        >>> BjModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=1.0, integrator=True).label
        'BJ nb=1 nc=0 nd=0 nf=1 nk=1, noise integrator'
        """
        return f"{self.STRUCTURE.upper()} {self._orders_text()}"

    @property
    def noise_text(self) -> str:
        """The noise model H as text, e.g. ``"C/A"`` (ARMAX) or ``"C/(D (1 - z^-1))"``.

        Examples
        --------
        >>> BjModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=1.0,
        ...                          integrator=True).noise_text
        'C/(D (1 - z^-1))'
        >>> OeModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=1.0).noise_text
        '1'
        """
        numerator = "C" if "c" in self.FREE else "1"
        below = [name.upper() for name in ("a", "d") if name in self.FREE]
        below += ["(1 - z^-1)"] * self.integrator
        if not below:
            return numerator
        return f"{numerator}/" + (below[0] if len(below) == 1 else f"({' '.join(below)})")

    def _orders_text(self) -> str:
        orders = " ".join(f"{key}={value}" for key, value in self.orders.items())
        return orders + ", noise integrator" * self.integrator

    @property
    def parameters(self) -> np.ndarray:
        """The parameter vector ``a1..a_na, b_0..b_{nb-1}, c1..c_nc, d1..d_nd, f1..f_nf``."""
        return self.polynomials.vector()

    @property
    def parameter_std(self) -> np.ndarray:
        """Standard deviations of :attr:`parameters` (square roots of the diagonal of P)."""
        return np.sqrt(np.clip(np.diag(self.parameter_covariance), 0.0, None))

    @property
    def fpe(self) -> float:
        """Akaike final prediction error ``loss (1 + d/N) / (1 - d/N)`` (MATLAB ``fpe``).

        Examples
        --------
        >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 1.0]), np.array([1.0]), 1, 1.0, 1.0,
        ...                np.zeros((1, 1)), 2.0, 101)
        >>> round(m.fpe, 6), round(m.aic - m.bic, 6)
        (2.04, -2.615121)
        """
        ratio = self.parameters.size / self.n_samples
        return self.loss * (1 + ratio) / (1 - ratio)

    @property
    def aic(self) -> float:
        """Raw AIC ``N log(loss) + 2 d + N (log(2 pi) + 1)`` (MATLAB ``aic(sys)``)."""
        n = self.n_samples
        return n * math.log(self.loss) + 2 * self.parameters.size + n * (math.log(2 * math.pi) + 1)

    @property
    def bic(self) -> float:
        """BIC ``N log(loss) + N (log(2 pi) + 1) + d log N`` (MATLAB ``aic(sys, 'BIC')``)."""
        n = self.n_samples
        return (
            n * math.log(self.loss)
            + n * (math.log(2 * math.pi) + 1)
            + self.parameters.size * math.log(n)
        )

    # ----- poles, zeros, stability ----------------------------------------------------------

    def poles(self) -> np.ndarray:
        """Plant poles in z: roots of A and F (the delay's poles at the origin left out).

        Examples
        --------
        >>> ArmaxModel.from_polynomials([1.0, -1.5, 0.56], [0.0, 1.0], [1.0], dt=1.0).poles()
        array([0.8, 0.7])
        """
        return np.real_if_close(plant_roots(self.polynomials, self.parameter_covariance, "pole")[0])

    def zeros(self) -> np.ndarray:
        """Plant zeros in z: roots of ``b_0 z^(nb-1) + ... + b_{nb-1}``.

        Examples
        --------
        >>> OeModel.from_polynomials(b=[0.0, 1.0, -0.5], f=[1.0, -0.9], dt=1.0).zeros()
        array([0.5])
        """
        return np.real_if_close(plant_roots(self.polynomials, self.parameter_covariance, "zero")[0])

    @property
    def is_stable(self) -> bool:
        """True when no plant pole lies outside the unit circle.

        A pole counts as outside when ``|z| - 1`` exceeds ``INTEGRATOR_SIGMAS`` (3) of its
        standard deviations (and 1e-6), so an integrator, ``z = 1`` within its uncertainty
        (the spacecraft's rigid-body mode), is marginally stable, not unstable.

        Examples
        --------
        >>> ArmaxModel.from_polynomials([1.0, -1.11], [0.0, 1.0], [1.0], dt=1.0).is_stable
        False
        >>> ArmaxModel.from_polynomials([1.0, -1.0], [0.0, 1.0], [1.0], dt=1.0).is_stable
        True
        """
        roots, sd = plant_roots(self.polynomials, self.parameter_covariance, "pole")
        outside = np.abs(roots) - 1.0 > np.maximum(INTEGRATOR_SIGMAS * sd, 1e-6)
        return not bool(np.any(outside))

    # ----- frequency functions --------------------------------------------------------------

    def frequency_response(self, f_hz: object) -> np.ndarray:
        """Return ``G = B/(A F)`` at ``z = exp(j 2 pi f dt)`` for ``f_hz`` in [0, Nyquist].

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=0.1)
        >>> np.round(m.frequency_response([0.0, 5.0]), 6)
        array([ 2.      +0.j, -0.666667-0.j])
        """
        return self.frequency_response_covariance(f_hz)[0]

    def frequency_response_covariance(self, f_hz: object) -> tuple[np.ndarray, np.ndarray]:
        """Return ``G`` and the (F, 2, 2) covariance of ``(Re G, Im G)`` from P.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0], dt=1.0)
        >>> m.frequency_response_covariance([0.0])[1].shape
        (1, 2, 2)
        """
        f = check_frequencies(f_hz, self.dt)
        G, jac = frequency_response_jacobian(self.polynomials, f, self.dt)
        return G, re_im_covariance(jac, self.parameter_covariance)

    def frequency_response_uncertainty(self, f_hz: object) -> tuple[np.ndarray, np.ndarray]:
        """Return ``G`` and ``sigma_G = sqrt(var Re G + var Im G)``.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0], dt=1.0)
        >>> m.frequency_response_uncertainty([0.1])[1]
        array([0.])
        """
        G, cov = self.frequency_response_covariance(f_hz)
        return G, np.sqrt(cov[:, 0, 0] + cov[:, 1, 1])

    def relative_uncertainty_db(self, f_hz: object) -> np.ndarray:
        """Return ``20 log10(sigma_G / |G|)`` [dB].

        Examples
        --------
        >>> m = ArmaxModel(np.array([1.0]), np.array([0.0, 2.0]), np.array([1.0]), 1, 1.0,
        ...                1.0, np.array([[0.04]]), 1.0, 100)
        >>> np.round(m.relative_uncertainty_db([0.1]), 3)
        array([-20.])
        """
        G, sigma = self.frequency_response_uncertainty(f_hz)
        with np.errstate(divide="ignore", invalid="ignore"):
            return 20.0 * np.log10(sigma / np.abs(G))

    def disturbance_spectrum(self, f_hz: object) -> np.ndarray:
        """Return ``Phi_v = lambda |H|^2``, ``H = C / (A D (1 - z^-1)^i)``, on ``f_hz``.

        Units are output units squared per unit of normalised frequency: the variance of
        the disturbance ``v = H e`` is the mean of ``Phi_v`` over ``[-1/(2 dt), 1/(2 dt)]``.
        Multiply by ``dt`` for a two-sided density [units^2/Hz] (MATLAB ``spectrum`` uses
        ``lambda dt |H|^2`` per rad/s), by ``2 dt`` for the one-sided density that
        ``scipy.signal.welch`` returns. With the integrator it is infinite at 0 Hz.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0], dt=1.0, noise_variance=3.0)
        >>> m.disturbance_spectrum([0.2])
        array([3.])
        """
        return self.disturbance_spectrum_uncertainty(f_hz)[0]

    def disturbance_spectrum_uncertainty(self, f_hz: object) -> tuple[np.ndarray, np.ndarray]:
        """Return ``Phi_v`` and its standard deviation, from P and ``var(lambda) = 2 lambda^2 / N``.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0], dt=1.0, noise_variance=3.0)
        >>> m.disturbance_spectrum_uncertainty([0.2])[1].round(6)
        array([4.242641])
        """
        f = check_frequencies(f_hz, self.dt)
        phi, variance = spectrum_with_variance(
            self.polynomials,
            self.noise_variance,
            self.parameter_covariance,
            self.n_samples,
            f,
            self.dt,
        )
        return phi, np.sqrt(variance)

    # ----- time domain ----------------------------------------------------------------------

    def predict(
        self, data: Experiment | Sequence[Experiment], horizon: float | None = 1
    ) -> np.ndarray | list[np.ndarray]:
        """Return the ``horizon``-step-ahead prediction of each experiment's output.

        ``horizon = 1``: ``y_hat = (1 - H^-1) y + H^-1 G u``; an integer ``k > 1``: the k-step
        predictor; ``math.inf`` or ``None``: simulation ``G u``. Each experiment is taken
        conditionally on its first samples (measured initial state, returned unchanged as
        predictions) and, with F != 1, its own estimated initial state of ``B/F``; see
        :func:`identification.predictor.condition`.

        Returns one array for an Experiment, a list of arrays for a list.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=1.0)
        >>> m.predict(Experiment([1.0, 0.0, 0.0], [0.0, 1.0, 0.5], dt=1.0))
        array([0. , 1. , 0.5])
        """
        if horizon is None:
            horizon = math.inf
        valid = isinstance(horizon, numbers.Real) and not isinstance(horizon, bool)
        if not valid or not (horizon == math.inf or (horizon >= 1 and horizon == int(horizon))):
            raise ValueError(f"horizon must be an integer >= 1, math.inf or None, got {horizon!r}")
        experiments = self._check_data(data)
        p = self.polynomials
        out = [predict_output(p, e.y, e.u, horizon) for e in experiments]
        return out[0] if isinstance(data, Experiment) else out

    def residuals(self, data: Experiment | Sequence[Experiment]) -> np.ndarray | list[np.ndarray]:
        """Return ``y`` minus the one-step prediction (zero over the conditioning samples).

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=1.0)
        >>> m.residuals(Experiment([1.0, 0.0, 0.0], [0.0, 1.0, 1.0], dt=1.0))
        array([0. , 0. , 0.5])
        """
        predictions = self.predict(data, 1)
        if isinstance(data, Experiment):
            return data.y - predictions
        return [e.y - p for e, p in zip(data, predictions, strict=True)]

    def simulate(self, u: object) -> np.ndarray:
        """Return the noise-free output ``B/(A F) u`` from rest.

        Examples
        --------
        >>> ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=1.0).simulate([1, 0, 0])
        array([0. , 1. , 0.5])
        """
        return signal.lfilter(self.b, np.convolve(self.a, self.f), np.asarray(u, dtype=float))

    def to_control(self) -> tuple[control.TransferFunction, control.TransferFunction]:
        """Return the plant ``B/(A F)`` and the noise model ``C/(A D (1 - z^-1)^i)`` in z.

        Examples
        --------
        >>> plant, noise = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0],
        ...                                            dt=0.1).to_control()
        >>> float(plant.dcgain()), plant.dt
        (2.0, 0.1)
        """
        noise = np.convolve(self.a, self.polynomials.noise_denominator)
        return (_transfer(self.b, np.convolve(self.a, self.f), self.dt),
                _transfer(self.c, noise, self.dt))

    def modes(self) -> list[ModeEstimate]:
        """Return the complex plant pole and zero pairs as :class:`ModeEstimate`, by frequency.

        Real poles and integrators are in :meth:`real_poles`.

        Examples
        --------
        >>> r = 0.95 * np.exp(0.3j)
        >>> m = ArmaxModel.from_polynomials(np.real(np.poly([r, np.conj(r)])), [0.0, 1.0],
        ...                                 [1.0], dt=0.05)
        >>> [(x.kind, round(x.frequency_hz, 3), round(x.damping, 3)) for x in m.modes()]
        [('pole', 0.969, 0.169)]
        """
        return modes_with_uncertainty(self.polynomials, self.parameter_covariance, self.dt)

    def real_poles(self) -> list[RealPole]:
        """Return the real plant poles (integrators, stable and unstable ones), largest first.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0, -1.9, 0.9], [0.0, 1.0], [1.0], dt=0.05)
        >>> [(p.kind, round(p.z, 6)) for p in m.real_poles()]
        [('integrator', 1.0), ('real', 0.9)]
        """
        return real_poles(self.polynomials, self.parameter_covariance, self.dt)

    def present(self) -> str:
        """Return a text summary: polynomials with standard deviations and fit statistics.

        Examples
        --------
        >>> print(ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=0.1).present())
        ... # doctest: +ELLIPSIS
        Discrete-time ARMAX model: A(z) y(t) = B(z) u(t) + C(z) e(t), dt = 0.1 s
          A(z) = 1 - 0.5 (+/- 0) z^-1
          B(z) = z^-1 (1 (+/- 0))
        ...
        """
        std = self.parameter_std
        cut = self.polynomials.slices()
        lines = [f"Discrete-time {self.STRUCTURE.upper()} model: {self._equation()}, "
                 f"dt = {self.dt:g} s"]
        for name in self.FREE:
            values = getattr(self, name)
            if name == "b":
                text = ((f"z^-{self.nk} (" if self.nk else "(")
                        + _polynomial_text(self.b[self.nk:], std[cut["b"]], False) + ")")
            else:
                text = _polynomial_text(values[1:], std[cut[name]], True)
            lines.append(f"  {name.upper()}(z) = {text}")
        lines += [
            f"  orders {self._orders_text()}; {self.n_samples} prediction errors; "
            f"{self.iterations} iterations, termination: {self.termination}",
            f"  noise variance {self.noise_variance:.6g}, loss {self.loss:.6g}, FPE {self.fpe:.6g},"
            f" fit {self.fit_percent:.2f} %",
        ]
        return "\n".join(lines)

    def _equation(self) -> str:
        numerator = "C(z)" if "c" in self.FREE else "1"
        below = ["D(z)"] * ("d" in self.FREE) + ["(1 - z^-1)"] * self.integrator
        if not below:
            noise = "" if numerator == "1" else f"{numerator} "
        else:
            joined = " ".join(below)
            noise = f"{numerator}/{f'({joined})' if len(below) > 1 else joined} "
        left = "A(z) y(t)" if "a" in self.FREE else "y(t)"
        plant = "B(z)/F(z) u(t)" if "f" in self.FREE else "B(z) u(t)"
        return f"{left} = {plant} + {noise}e(t)"

    # ----- persistence ----------------------------------------------------------------------

    def to_json(self) -> str:
        """Return the model as JSON text; :meth:`from_json` restores every float exactly.

        Examples
        --------
        >>> m = ArmaxModel.from_polynomials([1.0, -0.1], [0.0, 0.3], [1.0], dt=0.05)
        >>> ArmaxModel.from_json(m.to_json()).b.tolist() == m.b.tolist()
        True
        """
        record: dict[str, Any] = {name: getattr(self, name).tolist() for name in _ARRAYS}
        record.update({name: getattr(self, name) for name in _SCALARS})
        return json.dumps({"kind": type(self).__name__, "structure": self.STRUCTURE, **record})

    @classmethod
    def from_json(cls, text: str) -> Self:
        """Return the model stored by :meth:`to_json` (or the model of an iteration file).

        ``PolynomialModel.from_json`` accepts every structure; a subclass only its own.

        Examples
        --------
        >>> ArmaxModel.from_json('{"kind": "other"}')
        Traceback (most recent call last):
        ...
        ValueError: JSON does not hold an ArmaxModel (kind 'other')
        """
        record = json.loads(text)
        if isinstance(record, dict) and isinstance(record.get("model"), dict):
            record = record["model"]  # an iterations/NN.json file of a run folder
        kind = record.pop("kind", None) if isinstance(record, dict) else None
        target = _STRUCTURES.get(kind) if isinstance(kind, str) else None
        if target is None or not issubclass(target, cls):
            raise ValueError(f"JSON does not hold an {cls.__name__} (kind {kind!r})")
        record.pop("structure", None)
        record = {**_OPTIONAL, **record}
        if record.get("fit_percent", 0.0) is None:  # a non-finite fit stored as JSON null
            record["fit_percent"] = math.nan
        missing = sorted(set(_ARRAYS + _SCALARS) - set(record))
        if missing:
            raise ValueError(f"{kind} JSON is missing fields {missing}")
        return target(**{name: record[name] for name in _ARRAYS + _SCALARS})

    def save(self, path: str | Path) -> None:
        """Write :meth:`to_json` to ``path``.

        Examples
        --------
        >>> import os, tempfile
        >>> path = os.path.join(tempfile.mkdtemp(), "model.json")
        >>> ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=0.1).save(path)
        >>> ArmaxModel.load(path).a
        array([ 1. , -0.5])
        """
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> Self:
        """Read a model written by :meth:`save` or an iteration file (example there).

        Raises OSError if unreadable, ValueError naming the file if it holds no such model.
        """
        try:
            return cls.from_json(Path(path).read_text(encoding="utf-8"))
        except (ValueError, TypeError, UnicodeDecodeError) as err:
            raise ValueError(f"{path}: {err}") from None

    def _check_data(self, data: Experiment | Sequence[Experiment]) -> list[Experiment]:
        experiments = as_experiments(data)
        if experiments[0].dt != self.dt:
            raise ValueError(
                f"data sample period dt = {experiments[0].dt} s differs from the model's "
                f"dt = {self.dt} s"
            )
        k0 = self.polynomials.start
        for index, e in enumerate(experiments):
            if len(e) <= k0:
                raise ValueError(
                    f"experiment {index} has {len(e)} samples; the model needs more than "
                    f"its {k0} conditioning samples"
                )
        return experiments


@dataclass(frozen=True, eq=False)
class ArmaxModel(PolynomialModel):
    """An ARMAX model ``A(q) y(t) = B(q) u(t - nk) + C(q) e(t)`` (MATLAB ``armax``).

    With ``integrator=True`` the noise model is ``C / (A (1 - q^-1))`` (ARIMAX). Fields and
    methods: :class:`PolynomialModel` (``d`` and ``f`` are ``[1]``).

    Examples
    --------
    >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0, 0.2], dt=0.1)
    >>> m.na, m.nb, m.nc, m.nk, m.is_stable, m.poles()
    (1, 1, 1, 1, True, array([0.5]))
    """

    STRUCTURE: ClassVar[str] = "armax"
    FREE: ClassVar[tuple[str, ...]] = ("a", "b", "c")


@dataclass(frozen=True, eq=False)
class ArxModel(PolynomialModel):
    """An ARX model ``A(q) y(t) = B(q) u(t - nk) + e(t)`` (MATLAB ``arx``).

    With ``integrator=True`` the noise model is ``1 / (A (1 - q^-1))`` (ARIX).

    Examples
    --------
    >>> ArxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], dt=0.1).orders
    {'na': 1, 'nb': 1, 'nk': 1}
    """

    STRUCTURE: ClassVar[str] = "arx"
    FREE: ClassVar[tuple[str, ...]] = ("a", "b")


@dataclass(frozen=True, eq=False)
class OeModel(PolynomialModel):
    """An output-error model ``y(t) = B(q) / F(q) u(t - nk) + e(t)`` (MATLAB ``oe``).

    Examples
    --------
    >>> m = OeModel.from_polynomials(b=[0.0, 0.5], f=[1.0, -0.5], dt=0.1)
    >>> float(abs(m.frequency_response(0.0)[0])), m.orders
    (1.0, {'nb': 1, 'nf': 1, 'nk': 1})
    """

    STRUCTURE: ClassVar[str] = "oe"
    FREE: ClassVar[tuple[str, ...]] = ("b", "f")
    NOISE_MODEL: ClassVar[bool] = False
    SEPARATE_PLANT: ClassVar[bool] = True


@dataclass(frozen=True, eq=False)
class BjModel(PolynomialModel):
    """A Box-Jenkins model ``y(t) = B(q) / F(q) u(t - nk) + C(q) / D(q) e(t)`` (MATLAB ``bj``).

    With ``integrator=True`` the noise model is ``C / (D (1 - q^-1))``.

    Examples
    --------
    >>> m = BjModel.from_polynomials(b=[0.0, 0.5], c=[1.0, 0.3], d=[1.0, -0.9],
    ...                              f=[1.0, -0.5], dt=0.1)
    >>> m.parameters.tolist(), m.orders
    ([0.5, 0.3, -0.9, -0.5], {'nb': 1, 'nc': 1, 'nd': 1, 'nf': 1, 'nk': 1})
    """

    STRUCTURE: ClassVar[str] = "bj"
    FREE: ClassVar[tuple[str, ...]] = ("b", "c", "d", "f")
    SEPARATE_PLANT: ClassVar[bool] = True


_STRUCTURES: dict[str, type[PolynomialModel]] = {
    cls.__name__: cls for cls in (PolynomialModel, ArmaxModel, ArxModel, OeModel, BjModel)
}
MODEL_CLASSES: dict[str, type[PolynomialModel]] = {
    cls.STRUCTURE: cls for cls in (ArmaxModel, ArxModel, OeModel, BjModel)
}
"""The model class of each structure name."""


def load_model(path: str | Path) -> PolynomialModel:
    """Read any saved model (ARMAX, ARX, OE, BJ, grey-box) or an iteration file's model.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "model.json")
    >>> OeModel.from_polynomials(b=[0.0, 0.5], f=[1.0, -0.5], dt=0.1).save(path)
    >>> type(load_model(path)).__name__
    'OeModel'
    """
    try:
        kind = json.loads(Path(path).read_text(encoding="utf-8")).get("kind")
    except (ValueError, AttributeError, UnicodeDecodeError):
        kind = None
    if kind == "GreyboxModel":
        from identification.greybox import GreyboxModel  # it builds on this module

        return GreyboxModel.load(path)
    return PolynomialModel.load(path)


def _transfer(num: np.ndarray, den: np.ndarray, dt: float) -> control.TransferFunction:
    """Return ``num(q^-1) / den(q^-1)`` as a transfer function in z (padded to equal length)."""
    n = max(num.size, den.size)
    return control.tf(np.pad(num, (0, n - num.size)), np.pad(den, (0, n - den.size)), dt)


def _polynomial_text(coefficients: np.ndarray, std: np.ndarray, monic: bool) -> str:
    """Render ``[1 +] sum p_i z^-i`` with standard deviations, powers from 1 if monic else 0."""
    text = "1" if monic else ""
    for power, (value, sd) in enumerate(zip(coefficients, std, strict=True), start=int(monic)):
        sign = "-" if value < 0 else "+"
        term = f"{abs(value):.5g} (+/- {sd:.2g})" + (f" z^-{power}" if power else "")
        text += f" {sign} {term}" if text else ("-" if value < 0 else "") + term
    return text
