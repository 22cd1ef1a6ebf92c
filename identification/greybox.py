"""Grey-box (structured) prediction-error identification of a continuous-time model.

The caller writes the physics: ``model(theta)`` returns the continuous-time plant (a
``control.StateSpace`` or transfer function) for a dict of named parameters. The fit then

1. discretises the plant exactly for a zero-order-hold input (the input is held over each
   sample period ``[k dt, (k+1) dt)``) and passes its output through the known, fixed sensor:
   ``None`` (the output sampled at ``k dt``), a discrete response in z with the same ``dt``
   (applied to those samples), or a :class:`SampledSensor` that weights the continuous output
   on a finer grid (an integrating, filtering sensor such as a gyro's delta angles; the plant
   is solved exactly between the fine samples, so nothing is approximated);
2. adds a Box-Jenkins-like noise model ``H = C(q) / (D(q) (1 - q^-1)^i)`` (orders
   ``noise = (nc, nd)``, optional integrator);
3. fits the plant alone first (output error, a loose search; skipped when a noise start is
   given), then minimises the sum of squared one-step prediction errors over all experiments
   jointly, each experiment with its own initial state (the free response of the sampled
   plant, as :func:`identification.fit_bj` does), by the Levenberg-Marquardt search every
   structure uses (:func:`identification.pem.minimise`), trial points projected onto the
   bounds. The gradient is the chain rule of the sampled model's analytic BJ gradient and
   the derivatives of its plant coefficients (forward differences of the exact sampling for
   the search, central ones for the covariance). A parameter with a lower bound >= 0 is
   searched in its logarithm, so a positive parameter stays positive and its steps are
   relative, unless it is named in ``linear`` (searched in its own units, projected onto its
   bounds: for parameters whose valley is straight in them and curved in their logarithms);
4. returns the parameter covariance from the Fisher information, ``P = lambda (J^T J)^-1``
   at the optimum (``J`` the Jacobian of the prediction errors, ``lambda = V / (N - d)``),
   or Ljung's sandwich when an AR model of the residuals (order by BIC) finds them still
   coloured (:func:`identification.bj_criterion.sandwich_covariance`), mapped to the
   natural parameters by the delta method. A positive parameter that the search drove
   towards 0 (its logarithm towards -inf, where the errors stop depending on it, so its sd
   collapses with it) or whose relative sd exceeds 1 is reported as not a free minimum.

The result (:class:`GreyboxModel`) keeps the sampled model as a
:class:`~identification.model.BjModel` whose coefficient covariance is the delta-method
image of ``P``, so everything a polynomial model answers (frequency response with its
uncertainty, poles, zeros, modes, prediction, residuals) it answers too, and it is saved
and loaded without the Python callable.

A parametrisation whose Fisher information is rank-deficient at the initial point (two
parameters that only enter as a combination) is refused, naming the combination.

Examples
--------
A mass-spring-damper ``1 / (m s^2 + c s + k)`` read by an ideal sampler:

>>> import control
>>> from scipy import signal
>>> def plant(p):
...     return control.tf([1.0], [p["m"], p["c"], p["k"]])
>>> truth = {"m": 1.0, "c": 0.4, "k": 4.0}
>>> b, f = sampled_polynomials(control.ss(plant(truth)), 0.1, None)
>>> rng = np.random.default_rng(0)
>>> u = rng.standard_normal(2000)
>>> y = signal.lfilter(b, f, u) + 1e-3 * rng.standard_normal(2000)
>>> fit = fit_greybox(Experiment(u, y, 0.1), plant, {"m": 2.0, "c": 1.0, "k": 2.0},
...                   noise=(0, 0))
>>> {name: round(value, 2) for name, value in fit.parameters.items()}
{'m': 1.0, 'c': 0.4, 'k': 4.0}
>>> fit.converged, fit.warnings
(True, ())
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar, Self

import control
import numpy as np

from identification.bj_criterion import BjCriterion, sandwich_covariance
from identification.data import Experiment, as_experiments
from identification.model import BjModel
from identification.pem import (
    inside_unit_circle,
    minimise,
    pinned_rows,
    stabilised_slice,
)
from identification.polynomials import Polynomials

__all__ = ["GreyboxModel", "SampledSensor", "fit_greybox", "sampled_polynomials"]

Plant = control.StateSpace | control.TransferFunction | tuple
Sensor = Any  # None | SampledSensor | control.TransferFunction | (num, den)

_RANK_RATIO = 1e-7
"""Smallest singular value of the column-scaled Jacobian, relative to the largest, below
which the initial point's Fisher information counts as rank-deficient."""

_MIN_SAMPLES_PER_PARAMETER = 10

_LOG_SPREAD = 1.0
"""Largest relative sd of a parameter bounded below by 0 (the sd of its logarithm) with which
the data still hold it away from 0: beyond it (its covariance, or its Fisher information
alone, the search having drifted towards log 0 = -inf where the errors no longer depend on
it), the fit says its value is not that of a free minimum.  A parameter searched in its own
units (``linear``) is held to the same relative sd."""


@dataclass(frozen=True)
class SampledSensor:
    """A sensor that weights the continuous output on a grid ``substeps`` times finer.

    Sample ``k`` (read at ``t = k dt``, before the input ``u[k]`` is applied) is::

        y[k] = sum_j weights[j] r(k dt - j dt / substeps)

    with ``r`` the plant's continuous output: a filter and an accumulation such as a gyro's
    delta angle (weights in seconds for a rate, summing to the accumulation period).

    Parameters
    ----------
    weights : array_like
        Finite weights, at least one.
    substeps : int
        Fine samples per sample period, >= 1.

    Examples
    --------
    >>> s = SampledSensor([0.5, 0.5], 2)
    >>> s.weights.tolist(), s.substeps
    ([0.5, 0.5], 2)
    """

    weights: np.ndarray
    substeps: int

    def __post_init__(self) -> None:
        weights = np.array(self.weights, dtype=float)
        if weights.ndim != 1 or weights.size == 0 or not np.all(np.isfinite(weights)):
            raise ValueError("sensor weights must be a non-empty 1-D array of finite numbers")
        substeps = self.substeps
        if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or substeps < 1:
            raise ValueError(f"sensor substeps must be an integer >= 1, got {substeps!r}")
        weights.setflags(write=False)
        object.__setattr__(self, "weights", weights)
        object.__setattr__(self, "substeps", int(substeps))


# ----- exact sampling --------------------------------------------------------------------


def _matrices(plant: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C, D of a continuous-time SISO plant (a transfer function is realised; a tuple
    ``(A, B, C, D)`` of arrays is taken as it is, checked for shapes)."""
    if isinstance(plant, tuple) and len(plant) == 4:
        a, b, c, d = (np.atleast_2d(np.asarray(m, dtype=float)) for m in plant)
        n = a.shape[0]
        if a.shape != (n, n) or b.shape != (n, 1) or c.shape != (1, n) or d.shape != (1, 1):
            raise ValueError("model(theta) as (A, B, C, D) must be one input and one output: "
                             f"shapes (n, n), (n, 1), (1, n), (1, 1), got {a.shape}, {b.shape}, "
                             f"{c.shape}, {d.shape}")
        return a, b, c, d
    if not isinstance(plant, control.StateSpace | control.TransferFunction):
        raise ValueError("model(theta) must return a control.StateSpace, "
                         "control.TransferFunction or (A, B, C, D) tuple, got "
                         f"{type(plant).__name__}")
    if not control.isctime(plant, strict=True):
        raise ValueError(f"model(theta) must be continuous-time (dt = 0), got dt = {plant.dt}")
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise ValueError(f"model(theta) must have one input and one output, got "
                         f"{plant.ninputs} and {plant.noutputs}")
    ss = control.ss(plant) if isinstance(plant, control.TransferFunction) else plant
    return tuple(np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))


def _expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix by scaling, a Taylor series and squaring.

    NumPy products only: ``scipy.linalg.expm`` goes through threaded BLAS calls that cost
    milliseconds for a 4 x 4 matrix on a busy machine, and the fit calls this hundreds of
    times. The series is summed on ``x = m / 2^s`` with ``|x|_1 <= 1/2`` to the first
    term ``K`` whose bound ``|x|^(K+1) / (K+1)!`` falls below 1e-18 (at most 18 terms; 9
    for the gyro's fine step of a spacecraft mode).

    Examples
    --------
    >>> m = np.array([[0.0, 1.0], [-4.0, -0.4]]) * 3.0
    >>> from scipy import linalg
    >>> bool(np.allclose(_expm(m), linalg.expm(m), rtol=1e-13, atol=1e-15))
    True
    >>> small = m * 1e-3
    >>> bool(np.allclose(_expm(small), linalg.expm(small), rtol=1e-15, atol=1e-17))
    True
    """
    norm = float(np.abs(m).sum(axis=0).max()) if m.size else 0.0
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    x = m / 2.0**squarings
    scaled, bound, terms = norm / 2.0**squarings, 1.0, 0
    while terms < 18 and bound > 1e-18:
        terms += 1
        bound *= scaled / (terms + 1)
    term = np.eye(m.shape[0])
    total = term.copy()
    for k in range(1, terms + 1):
        term = term @ x / k
        total += term
    for _ in range(squarings):
        total = total @ total
    return total


def _hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``Phi = e^(A dt)`` and ``Gamma = int_0^dt e^(A s) ds B`` (zero-order hold)."""
    n = a.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n:] = a, b
    transition = _expm(block * dt)
    return transition[:n, :n], transition[:n, n]


def _z_to_q(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A causal ``num(z) / den(z)`` (descending powers of z) in powers of ``q^-1``, den monic."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if den.size == 0 or num.size > den.size:
        raise ValueError("the sensor response must be causal (numerator degree <= denominator's)")
    num = np.concatenate((np.zeros(den.size - num.size), num)) if num.size else np.zeros(1)
    return num / den[0], den / den[0]


def _sensor_polynomials(sensor: Sensor, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A discrete sensor as ``(num, den)`` in powers of ``q^-1`` (den monic)."""
    if isinstance(sensor, control.TransferFunction):
        if sensor.ninputs != 1 or sensor.noutputs != 1 or not control.isdtime(sensor, strict=True):
            raise ValueError("sensor must be a discrete-time SISO transfer function")
        if not math.isclose(float(sensor.dt), dt, rel_tol=1e-9):
            raise ValueError(f"sensor dt = {sensor.dt} s differs from the data's dt = {dt} s")
        return _z_to_q(sensor.num[0][0], sensor.den[0][0])
    if isinstance(sensor, tuple) and len(sensor) == 2:
        num, den = (np.atleast_1d(np.asarray(p, dtype=float)) for p in sensor)
        if (num.ndim != 1 or den.ndim != 1 or den.size == 0 or den[0] == 0
                or not np.all(np.isfinite(num)) or not np.all(np.isfinite(den))):
            raise ValueError("sensor (num, den) must be finite 1-D arrays in powers of z^-1 "
                             "with den[0] != 0")
        return num / den[0], den / den[0]
    raise ValueError("sensor must be None, a SampledSensor, a discrete control.TransferFunction "
                     f"or a (num, den) pair, got {type(sensor).__name__}")


def sampled_polynomials(plant: Plant, dt: float, sensor: Sensor = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The exact sampled response ``B(q) / F(q)`` from the held input to the sensor output.

    Parameters
    ----------
    plant : control.StateSpace or control.TransferFunction
        Continuous-time SISO plant.
    dt : float
        Sample period [s]; the input is held over ``[k dt, (k+1) dt)``.
    sensor : None, SampledSensor, control.TransferFunction or (num, den)
        ``None``: ``y[k] = r(k dt)`` (the zero-order-hold model). A :class:`SampledSensor`:
        its weights on the fine grid, the plant solved exactly between fine samples. A
        discrete transfer function in z with the same ``dt`` (or ``(num, den)`` in powers of
        ``z^-1``): applied to the samples ``r(k dt)``.

    Returns
    -------
    (b, f) : ndarray
        Coefficients in powers of ``q^-1``; ``f`` monic; ``scipy.signal.lfilter(b, f, u)``
        simulates the sensor output from rest.

    Examples
    --------
    An integrator ``1/s`` sampled with a hold is ``dt q^-1 / (1 - q^-1)``:

    >>> b, f = sampled_polynomials(control.tf([1.0], [1.0, 0.0]), 0.5)
    >>> b.round(12).tolist(), f.round(12).tolist()
    ([0.0, 0.5], [1.0, -1.0])

    A sensor that averages the two fine samples ``r(k dt)`` and ``r(k dt - dt/2)``:

    >>> b, f = sampled_polynomials(control.tf([1.0], [1.0, 0.0]), 0.5, SampledSensor([0.5, 0.5], 2))
    >>> b.round(12).tolist(), f.round(12).tolist()
    ([0.0, 0.375, 0.125], [1.0, -1.0])
    """
    a, b, c, d = _matrices(plant)
    if isinstance(sensor, SampledSensor):
        return _fine_sampled(a, b, c, d, dt, sensor)
    phi, gamma = _hold(a, b, dt)
    den = _characteristic(phi)
    num = _numerators(phi, gamma, c, d[0], den)[0]
    if sensor is None:
        return num, den
    s_num, s_den = _sensor_polynomials(sensor, dt)
    return np.convolve(num, s_num), np.convolve(den, s_den)


def _fine_sampled(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, dt: float,
                  sensor: SampledSensor) -> tuple[np.ndarray, np.ndarray]:
    """``y[k] = sum_s (L_s x_(k-s) + m_s u[k-s])`` gathered per period back, as B/F.

    The weight ``w[j]`` reads the output ``i = -j mod D`` fine samples into the period ``s``
    periods back; the output there is ``C (Phi_i x + Gamma_i u) + D u``, whose rows
    ``[C Phi_i, C Gamma_i]`` are the rows ``[C, 0] E^i`` of the hold's augmented transition.
    """
    steps = sensor.substeps
    n = a.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n:] = a, b
    step = _expm(block * (dt / steps))
    period = np.linalg.matrix_power(step, steps)  # E^steps: the fine steps' own product
    rows = np.empty((1 << (steps - 1).bit_length(), n + 1))
    rows[0] = np.concatenate((c[0], [0.0]))
    done = 1
    while done < steps:  # rows 0..2m-1 from rows 0..m-1 and E^m
        rows[done: 2 * done] = rows[:done] @ step
        step = step @ step
        done *= 2
    gathered = _gathered(sensor)
    gains = gathered @ rows[:steps]
    feeds = gains[:, n] + d[0, 0] * gathered.sum(axis=1)
    phi, gamma = period[:n, :n], period[:n, n]
    den = _characteristic(phi)
    numerators = _numerators(phi, gamma, gains[:, :n], feeds, den)
    total = np.zeros(n + gathered.shape[0])
    for shift, numerator in enumerate(numerators):
        total[shift: shift + n + 1] += numerator
    return total, den


_GATHERED: dict[tuple[bytes, int], np.ndarray] = {}
"""The last sensors' weights gathered per period back (:func:`_gathered`)."""


def _gathered(sensor: SampledSensor) -> np.ndarray:
    """``(periods back, fine sample)`` matrix of the sensor's weights: the weight ``w[j]``
    reads fine sample ``-j mod D`` of the period ``ceil(j / D)`` back (kept per sensor)."""
    key = (sensor.weights.tobytes(), sensor.substeps)
    if key not in _GATHERED:
        steps = sensor.substeps
        lags = np.arange(sensor.weights.size)
        back = -np.floor_divide(-lags, steps)  # periods before k (0 for the sample at k dt)
        gathered = np.zeros((int(back.max()) + 1, steps))
        np.add.at(gathered, (back, (-lags) % steps), sensor.weights)
        gathered.setflags(write=False)
        if len(_GATHERED) >= 8:
            _GATHERED.clear()
        _GATHERED[key] = gathered
    return _GATHERED[key]


def _characteristic(phi: np.ndarray) -> np.ndarray:
    """Monic characteristic polynomial of ``phi`` in powers of ``q^-1`` (``[1]`` if empty)."""
    return np.real(np.poly(phi)) if phi.size else np.ones(1)


def _numerators(phi: np.ndarray, gamma: np.ndarray, rows: np.ndarray, feeds: np.ndarray,
                den: np.ndarray) -> np.ndarray:
    """Numerators over ``den`` of ``row (zI - phi)^-1 gamma + feed`` in powers of ``q^-1``,
    one per row of ``rows`` (and entry of ``feeds``).

    With the Markov parameters ``h_0 = feed``, ``h_k = row phi^(k-1) gamma``, the numerator
    is ``den(q^-1) sum_k h_k q^-k`` truncated at degree n (exact by Cayley-Hamilton).
    """
    n = phi.shape[0]
    krylov = np.empty((n, n))  # columns phi^k gamma, k = 0..n-1
    vector = gamma
    for k in range(n):
        krylov[:, k] = vector
        vector = phi @ vector
    markov = np.column_stack((feeds, rows @ krylov))
    return np.array([np.convolve(den, h)[: n + 1] for h in markov])


# ----- the fit ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Layout:
    """How the search vector maps to the parameters and the noise coefficients."""

    names: tuple[str, ...]
    free: tuple[int, ...]      # indices into names of the searched parameters
    log: np.ndarray            # per free parameter: searched in its logarithm
    fixed_values: np.ndarray   # every parameter's value (the free ones overwritten)
    nc: int
    nd: int
    integrator: bool

    def natural(self, phi: np.ndarray) -> np.ndarray:
        values = self.fixed_values.copy()
        part = phi[: len(self.free)]
        values[list(self.free)] = np.where(self.log, np.exp(part), part)
        return values

    def noise(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = len(self.free)
        c = inside_unit_circle(np.concatenate(([1.0], phi[k: k + self.nc])))
        d = np.concatenate(([1.0], phi[k + self.nc: k + self.nc + self.nd]))
        return c, d


class _Problem:
    """The prediction errors of every experiment for a search vector (plant cached)."""

    def __init__(self, experiments: list[Experiment], model: Callable[[dict[str, float]], Plant],
                 layout: _Layout, sensor: Sensor):
        self.experiments = experiments
        self.model = model
        self.layout = layout
        self.sensor = sensor
        self.dt = experiments[0].dt
        self._cache: tuple[bytes, tuple[np.ndarray, np.ndarray]] | None = None
        self._criterion: tuple[bytes, BjCriterion] | None = None
        self._central: tuple[bytes, np.ndarray] | None = None
        self.size = sum(len(e) for e in experiments)  # of the errors, once they are known

    def plant(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = values.tobytes()
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, self.sampled(values))
        return self._cache[1]

    def sampled(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(b, f)`` of the sampled plant at ``values`` (not cached: the difference
        Jacobian's trial points leave the cached search point in place)."""
        theta = dict(zip(self.layout.names, map(float, values), strict=True))
        plant = self.model(theta)
        with np.errstate(all="ignore"):  # an extreme trial point: refused below
            try:
                sampled = sampled_polynomials(plant, self.dt, self.sensor)
            except np.linalg.LinAlgError:  # numpy's unnamed refusal of a non-finite matrix
                sampled = None
        if sampled is None or not all(np.all(np.isfinite(part)) for part in sampled):
            raise ValueError(f"the sampled model is not finite at {theta}")
        return sampled

    def polynomials(self, phi: np.ndarray) -> Polynomials:
        b, f = self.plant(self.layout.natural(phi))
        nonzero = np.flatnonzero(b)
        nk = int(nonzero[0]) if nonzero.size else 0
        c, d = self.layout.noise(phi)
        return Polynomials(np.ones(1), b, c, d, f, nk, self.layout.integrator)

    def criterion(self, phi: np.ndarray) -> tuple[Polynomials, BjCriterion]:
        """The sampled model's polynomials and BJ criterion at ``phi`` (the last one kept, so
        the gradient reuses the conditioned records its errors computed)."""
        key = phi.tobytes()
        if self._criterion is None or self._criterion[0] != key:
            self._criterion = (key, BjCriterion(self.experiments, self.polynomials(phi)))
        criterion = self._criterion[1]
        return criterion.template, criterion

    def errors(self, phi: np.ndarray) -> np.ndarray:
        """Prediction errors (t >= start) of all experiments; infinite where the model is not
        finite (a trial step the search then rejects)."""
        with np.errstate(all="ignore"):
            try:
                p, criterion = self.criterion(phi)
                out = np.concatenate([seen.e[p.start:]
                                      for seen in criterion.conditioned(p.vector())])
            except (ValueError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError):
                out = np.full(1, np.inf)
        if not np.all(np.isfinite(out)):
            return np.full(1, np.inf)
        self.size = out.size
        return out

    def jacobian(self, phi: np.ndarray, central: bool = False,
                 coefficients: np.ndarray | None = None) -> np.ndarray:
        """``de/dphi`` by the chain rule: the sampled model's analytic gradient (the BJ rows,
        initial-state directions projected out) times the coefficients' derivatives (forward
        differences for the search, central ones for the covariance; or ``coefficients``,
        that derivative already computed).  The last central one is kept and serves a
        search step from the same point (the start's, made for the identifiability check)."""
        key = phi.tobytes()
        if coefficients is None and self._central is not None and self._central[0] == key:
            return self._central[1]
        with np.errstate(all="ignore"):
            try:
                p, criterion = self.criterion(phi)
                rows = np.hstack(criterion.projected_rows(p.vector()))
                if coefficients is None:
                    coefficients = self.coefficient_jacobian(phi, central)
                out = -(rows.T @ coefficients)
            except (ValueError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError):
                out = np.full((1, phi.size), np.nan)
        if not np.all(np.isfinite(out)):  # no direction to trust: the search stops here
            return np.zeros((self.size, phi.size))
        if central:
            self._central = (key, out)
        return out

    def coefficient_jacobian(self, phi: np.ndarray, central: bool = True) -> np.ndarray:
        """``d(b, c, d, f coefficients)/dphi``: differences of the exact sampling for the
        physical parameters (the plant's ``b`` and ``f`` alone: the noise coefficients do not
        depend on them), the identity for the noise coefficients."""
        k = len(self.layout.free)
        p = self.polynomials(phi)
        cut = p.slices()

        def plant(x: np.ndarray) -> np.ndarray:
            b, f = self.sampled(self.layout.natural(x))
            return np.concatenate((b[p.nk:], f[1:]))

        physical = _difference_jacobian(plant, phi, range(k), central,
                                        np.concatenate((p.b[p.nk:], p.f[1:])))
        out = np.zeros((p.vector().size, phi.size))
        size = cut["b"].stop - cut["b"].start
        out[cut["b"], :k] = physical[:size]
        out[cut["f"], :k] = physical[size:]
        for name, offset in (("c", k), ("d", k + self.layout.nc)):
            span = cut[name]
            out[span, offset: offset + span.stop - span.start] = np.eye(span.stop - span.start)
        return out


def _difference_jacobian(function: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                         columns: Sequence[int], central: bool, here: np.ndarray
                         ) -> np.ndarray:
    """Central- (or forward-) difference Jacobian of ``function`` at ``x`` (whose value there
    is ``here``), given columns."""
    out = []
    for j in columns:
        h = (1e-5 if central else 1e-7) * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        if central:
            out.append((function(up) - function(down)) / (2.0 * h))
        else:
            out.append((function(up) - here) / h)
    return np.column_stack(out)


def _check_parameters(initial: Mapping[str, float], fixed: Sequence[str],
                      bounds: Mapping[str, tuple[float, float]] | None,
                      linear: Sequence[str] = ()
                      ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(initial, Mapping) or not initial:
        raise ValueError("initial must be a non-empty dict of parameter name -> value")
    names = tuple(initial)
    for name in names:
        if not isinstance(name, str) or not name:
            raise ValueError(f"initial: parameter names must be non-empty strings, got {name!r}")
    values = np.array([initial[n] for n in names], dtype=float)
    bounds = {} if bounds is None else dict(bounds)
    unknown = sorted((set(bounds) | set(fixed) | set(linear)) - set(names))
    if unknown:
        raise ValueError(f"fixed/bounds/linear name {unknown[0]!r}, which is not in initial "
                         f"(parameters: {', '.join(names)})")
    low, high = np.zeros(len(names)), np.full(len(names), np.inf)
    for index, name in enumerate(names):
        if name in bounds:
            pair = bounds[name]
            if (not isinstance(pair, Sequence) or len(pair) != 2
                    or not all(isinstance(v, numbers.Real) for v in pair)
                    or math.isnan(pair[0]) or math.isnan(pair[1]) or not pair[0] < pair[1]):
                raise ValueError(f"bounds[{name!r}] must be (low, high) with low < high, "
                                 f"got {pair!r}")
            low[index], high[index] = float(pair[0]), float(pair[1])
        value = values[index]
        if not math.isfinite(value) or not low[index] <= value <= high[index]:
            raise ValueError(f"initial[{name!r}] = {initial[name]!r} must be finite and within "
                             f"its bounds [{low[index]:g}, {high[index]:g}]")
        if low[index] >= 0.0 and value <= 0.0 and name not in fixed and name not in linear:
            raise ValueError(f"initial[{name!r}] = {value:g}: a parameter bounded below by "
                             f"{low[index]:g} >= 0 is searched in its logarithm and must "
                             "start > 0 (or give it bounds that allow <= 0)")
    return names, values, low, high


def _check_initial_noise(initial: object, nc: int, nd: int) -> tuple[np.ndarray, np.ndarray]:
    """The searched noise coefficients ``(c[1:], d[1:])``: given, or ``C = 1`` and ``D`` with
    its roots at 0.5."""
    if initial is None:
        return np.zeros(nc), np.real(np.atleast_1d(np.poly(np.full(nd, 0.5))))[1:]
    try:
        c, d = (np.asarray(part, dtype=float) for part in initial)
    except (TypeError, ValueError):
        c = d = None
    if (c is None or c.shape != (nc + 1,) or d.shape != (nd + 1,) or c[0] != 1.0
            or d[0] != 1.0 or not np.all(np.isfinite(c)) or not np.all(np.isfinite(d))):
        raise ValueError(f"initial_noise must be (c, d), finite and monic, of lengths {nc + 1} "
                         f"and {nd + 1} (the noise orders), got {initial!r}")
    return c[1:], d[1:]


def _check_noise(noise: object, integrator: object) -> tuple[int, int]:
    valid = (isinstance(noise, tuple | list) and len(noise) == 2
             and all(isinstance(v, numbers.Integral) and not isinstance(v, bool) and v >= 0
                     for v in noise))
    if not valid:
        raise ValueError(f"noise must be (nc, nd), two integers >= 0, got {noise!r}")
    if not isinstance(integrator, bool):
        raise ValueError(f"integrator must be True or False, got {integrator!r}")
    return int(noise[0]), int(noise[1])


def _refuse_unidentifiable(jacobian: np.ndarray, names: Sequence[str], log: np.ndarray) -> None:
    """Raise ValueError naming the combination the Jacobian's columns leave undetermined."""
    scale = np.linalg.norm(jacobian, axis=0)
    dead = np.flatnonzero(scale == 0.0)
    if dead.size:
        raise ValueError(f"unidentifiable parametrisation: the output does not depend on "
                         f"{names[dead[0]]} at the initial point (fix it)")
    _, singular, right = np.linalg.svd(jacobian / scale, full_matrices=False)
    if singular[-1] >= _RANK_RATIO * singular[0]:
        return
    direction = right[-1] / scale
    direction /= direction[np.argmax(np.abs(direction))]
    terms = [f"{value:+.3g} {'log ' if is_log else ''}{name}"
             for value, name, is_log in zip(direction, names, log, strict=True)
             if abs(value) > 1e-3]
    rank = int(np.sum(singular >= _RANK_RATIO * singular[0]))
    raise ValueError(
        f"unidentifiable parametrisation: the data do not determine the combination "
        f"{' '.join(terms)} at the initial point (Fisher information rank {rank} of "
        f"{len(names)}): fix or tie these parameters")


def fit_greybox(
    data: Experiment | Sequence[Experiment],
    model: Callable[[dict[str, float]], Plant],
    initial: Mapping[str, float],
    *,
    fixed: Sequence[str] = (),
    bounds: Mapping[str, tuple[float, float]] | None = None,
    linear: Sequence[str] = (),
    sensor: Sensor = None,
    noise: tuple[int, int] = (2, 2),
    integrator: bool = False,
    initial_noise: tuple[Sequence[float], Sequence[float]] | None = None,
    max_iterations: int = 100,
    tolerance: float = 1e-9,
) -> GreyboxModel:
    """Fit the named parameters of a continuous-time model by the prediction-error method.

    Parameters
    ----------
    data : Experiment or sequence of Experiment
        Estimation data (input held over each period); several experiments are fitted
        jointly, each with its own initial state. Remove offsets first if the plant has none.
    model : callable
        ``model(theta) -> control.StateSpace | control.TransferFunction``, continuous time,
        one input, one output, for ``theta`` a dict name -> value (all parameters); or the
        plain arrays ``(A, B, C, D)`` of such a state space (no python-control object per
        call: the fit evaluates the model tens of times).
    initial : dict
        Starting value of every parameter (its order is that of :attr:`GreyboxModel.names`).
    fixed : sequence of str
        Parameters held at their initial value (covariance zero).
    bounds : dict, optional
        ``name -> (low, high)``; default ``(0, inf)`` for every parameter. A parameter
        whose lower bound is >= 0 is searched in its logarithm (it must start > 0).
    linear : sequence of str
        Parameters searched in their own units even when bounded below by 0 (projected onto
        their bounds). For those whose valley is straight in them: the dampings of two
        overlapping modes trade at a nearly constant sum, a valley that is curved in their
        logarithms, along which a log search creeps (and can stall with one driven to 0).
        Their covariance and warnings are as for any parameter (a relative sd above
        ``_LOG_SPREAD`` says the data do not hold it away from 0).
    sensor : None, SampledSensor, control.TransferFunction or (num, den)
        Known, fixed sensor dynamics (see :func:`sampled_polynomials`).
    noise : (int, int)
        Orders ``(nc, nd)`` of the noise model ``C / D``; ``(0, 0)`` is output error.
    integrator : bool
        A fixed integrator ``1 / (1 - q^-1)`` in the noise model.
    initial_noise : (c, d), optional
        Starting noise polynomials (monic, lengths ``nc + 1`` and ``nd + 1``), e.g. those of
        a neighbouring model's fit (:attr:`GreyboxModel.discrete`). Given, the search starts
        there at once; otherwise an output-error fit of the plant alone comes first, so a
        poor noise start cannot lead the plant astray.
    max_iterations : int
        Most Levenberg-Marquardt steps (>= 1); stopping on it is reported as not converged.
    tolerance : float
        Relative cost decrease (predicted or achieved) and relative step that stop the search
        (:func:`identification.pem.minimise`).

    Returns
    -------
    GreyboxModel

    Raises
    ------
    ValueError
        For bad arguments (named), too few data for the parameters, or an unidentifiable
        parametrisation: a Fisher information that is rank-deficient at the initial point,
        the message naming the combination the data do not determine.

    Examples
    --------
    Two parameters that enter only as a product are refused:

    >>> u = np.random.default_rng(1).standard_normal(500)
    >>> gain = lambda p: control.tf([p["a"] * p["b"]], [1.0, 1.0])
    >>> fit_greybox(Experiment(u, u, 0.1), gain, {"a": 1.0, "b": 2.0})
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: unidentifiable parametrisation: the data do not determine the combination \
... log a ... log b at the initial point (Fisher information rank 1 of 2): fix or tie these ...
    """
    experiments = as_experiments(data)
    if not callable(model):
        raise ValueError(f"model must be a callable theta -> control.StateSpace, got "
                         f"{type(model).__name__}")
    fixed, linear = tuple(fixed), tuple(linear)
    names, values, low, high = _check_parameters(initial, fixed, bounds, linear)
    nc, nd = _check_noise(noise, integrator)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, numbers.Integral) \
            or max_iterations < 1:
        raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if not isinstance(tolerance, numbers.Real) or not 0.0 < tolerance < 1.0:
        raise ValueError(f"tolerance must be a number in (0, 1), got {tolerance!r}")
    if sensor is not None and not isinstance(sensor, SampledSensor):
        _sensor_polynomials(sensor, experiments[0].dt)
    free = tuple(i for i, name in enumerate(names) if name not in fixed)
    if not free:
        raise ValueError("fixed holds every parameter: nothing to fit")
    log = np.array([low[i] >= 0.0 and names[i] not in linear for i in free], dtype=bool)
    layout = _Layout(names, free, log, values, nc, nd, integrator)
    problem = _Problem(experiments, model, layout, sensor)
    noise_start = _check_initial_noise(initial_noise, nc, nd)
    start = np.concatenate((np.where(log, np.log(values[list(free)]), values[list(free)]),
                            *noise_start))
    first = problem.polynomials(start)
    n_samples = sum(max(len(e) - first.start, 0) for e in experiments)
    d = start.size
    if n_samples < _MIN_SAMPLES_PER_PARAMETER * d:
        raise ValueError(f"{d} parameters (with the noise model) need at least "
                         f"{_MIN_SAMPLES_PER_PARAMETER * d} prediction errors; the data give "
                         f"{n_samples}")
    free_names = [names[i] for i in free]
    _refuse_unidentifiable(problem.jacobian(start, central=True)[:, : len(free)], free_names,
                           log)
    with np.errstate(divide="ignore"):
        lower = np.concatenate((np.where(log, np.log(low[list(free)]), low[list(free)]),
                                np.full(nc + nd, -np.inf)))
        upper = np.concatenate((np.where(log, np.log(high[list(free)]), high[list(free)]),
                                np.full(nc + nd, np.inf)))
    k = len(free)
    if nc + nd and initial_noise is None:  # first the plant alone (output error)
        plant_only = _Problem(experiments, model, replace(layout, nc=0, nd=0), sensor)
        search = _Search(plant_only, lower[:k], upper[:k])
        phi, _, _ = minimise(search, search.stabilised(start[:k]), _PLANT_ITERATIONS,
                             _PLANT_TOLERANCE)
        start = np.concatenate((phi, start[k:]))
    search = _Search(problem, lower, upper)
    phi, iterations, termination = minimise(search, search.stabilised(start), max_iterations,
                                            tolerance)
    return _finish(problem, phi, iterations, termination, n_samples, (lower, upper))


def _covariance(jacobian: np.ndarray, errors: np.ndarray, sizes: Sequence[int],
                noise_variance: float) -> np.ndarray:
    """``lambda (J^T J)^-1``, or Ljung's sandwich when the residuals are still coloured
    (:func:`identification.bj_criterion.sandwich_covariance`): a noise model too simple for
    the data (slow gyro bias drift, say) widens the intervals instead of leaving them too
    narrow."""
    edges = np.cumsum([0, *sizes])
    parts = [slice(edges[i], edges[i + 1]) for i in range(len(sizes))]
    return sandwich_covariance([errors[part] for part in parts],
                               [jacobian[part].T for part in parts], jacobian.T @ jacobian,
                               noise_variance)


_PLANT_ITERATIONS = 30
_PLANT_TOLERANCE = 1e-4
"""Iteration limit and tolerance of the output-error stage that starts a fit with a noise
model (a start for the full search, not an estimate)."""


class _Search:
    """The grey-box criterion in the form :func:`identification.pem.minimise` searches.

    Trial points are projected onto the bounds (and the noise numerator into the unit disc),
    so the search never leaves them; a parameter that ends on a bound is reported.
    """

    def __init__(self, problem: _Problem, lower: np.ndarray, upper: np.ndarray):
        self.problem = problem
        self.lower, self.upper = lower, upper
        k = len(problem.layout.free)
        self.c_slice = slice(k, k + problem.layout.nc)

    def errors(self, phi: np.ndarray) -> list[np.ndarray]:
        return [self.problem.errors(phi)]

    def normal_equations(self, phi: np.ndarray, errors: list[np.ndarray]
                         ) -> tuple[np.ndarray, np.ndarray]:
        jacobian = self.problem.jacobian(phi)
        return jacobian.T @ jacobian, -(jacobian.T @ errors[0])

    def stabilised(self, phi: np.ndarray, reflect: bool = True) -> np.ndarray:
        clipped = np.clip(phi, self.lower, self.upper)
        out = stabilised_slice(clipped, self.c_slice, reflect)
        return phi if np.array_equal(out, phi) else out

    def pinned(self, phi: np.ndarray) -> np.ndarray:
        return pinned_rows(phi, self.c_slice)


def _finish(problem: _Problem, phi: np.ndarray, iterations: int, termination: str,
            n_samples: int, limits: tuple[np.ndarray, np.ndarray]) -> GreyboxModel:
    layout = problem.layout
    k = len(layout.free)
    converged = termination != "max_iterations"
    errors = problem.errors(phi)
    cost = float(errors @ errors)
    d = phi.size
    noise_variance = cost / (n_samples - d)
    coefficient_jacobian = problem.coefficient_jacobian(phi)
    jacobian = problem.jacobian(phi, coefficients=coefficient_jacobian)
    search_covariance = _covariance(jacobian, errors, [len(e) - problem.polynomials(phi).start
                                                       for e in problem.experiments],
                                    noise_variance)
    values = layout.natural(phi)
    chain = np.where(layout.log, values[list(layout.free)], 1.0)
    natural = np.zeros((len(layout.names), len(layout.names)))
    natural[np.ix_(layout.free, layout.free)] = (
        chain[:, None] * search_covariance[:k, :k] * chain[None, :])
    p = problem.polynomials(phi)
    poly_covariance = coefficient_jacobian @ search_covariance @ coefficient_jacobian.T
    discrete = BjModel(a=np.ones(1), b=p.b, c=p.c, d=p.d, f=p.f, nk=p.nk, dt=problem.dt,
                       noise_variance=noise_variance,
                       parameter_covariance=0.5 * (poly_covariance + poly_covariance.T),
                       loss=cost / n_samples, n_samples=n_samples,
                       iterations=iterations, converged=converged, termination=termination,
                       integrator=layout.integrator)
    warnings = []
    if not converged:
        warnings.append(f"grey-box fit did not converge in {iterations} iterations: its values "
                        "are not a minimum of the prediction errors")
    lower, upper = limits
    information = np.sum(jacobian**2, axis=0) / noise_variance  # of each search parameter alone
    scale = np.where(layout.log, 1.0, np.abs(phi[:k]))  # relative sd = search sd / scale
    for index, name in enumerate(layout.names[i] for i in layout.free):
        span = 1e-6 * max(1.0, abs(phi[index]))
        if phi[index] - lower[index] <= span or upper[index] - phi[index] <= span:
            warnings.append(f"grey-box parameter {name} = {values[layout.free[index]]:.6g} is "
                            "at its bound: its value and sd are not those of a free minimum")
        elif _positive(layout.log[index], lower[index]) and (
                information[index] * (_LOG_SPREAD * scale[index])**2 < 1.0
                or search_covariance[index, index] > (_LOG_SPREAD * scale[index])**2):
            spread = math.sqrt(max(search_covariance[index, index],
                                   1.0 / max(information[index], 1e-300))) / scale[index]
            shown = f"{spread:.2g}" if spread < 1e6 else "unbounded"
            warnings.append(f"grey-box parameter {name} = {values[layout.free[index]]:.6g} is "
                            f"not bounded away from 0 by the data (relative sd {shown}): its "
                            "value and sd are not those of a free minimum")
    a, b, cc, dd = _matrices(problem.model(dict(zip(layout.names, map(float, values),
                                                    strict=True))))
    return GreyboxModel(layout.names, values, natural, tuple(n for i, n in enumerate(layout.names)
                                                            if i not in layout.free),
                        discrete, (a, b, cc, dd), converged, tuple(warnings))


def _positive(log: bool, lower: float) -> bool:
    """Whether a searched parameter is bounded below by 0 exactly: in its logarithm (lower
    bound -inf there) or, named in ``linear``, in its own units."""
    return lower == -np.inf if log else lower == 0.0


# ----- result ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GreyboxModel:
    """A fitted grey-box model: named physical parameters, their covariance, the sampled model.

    Attributes
    ----------
    names : tuple of str
        Every parameter, in the order of ``initial``.
    values : ndarray
        Their estimates (fixed ones at their given value).
    covariance : ndarray, shape (p, p)
        Parameter covariance in the natural parameters, ordered as :attr:`names` (rows and
        columns of fixed parameters are zero).
    fixed : tuple of str
        The parameters that were held.
    discrete : BjModel
        The sampled model from the held input to the sensor output, ``B/F`` with the noise
        model ``C / (D (1 - q^-1)^i)``, carrying the delta-method covariance of its
        coefficients (what its frequency-response uncertainty uses).
    continuous_matrices : tuple of ndarray
        ``(A, B, C, D)`` of ``model(parameters)``: the physical plant, without the sensor.
    converged : bool
        Whether the search stopped on a tolerance.
    warnings : tuple of str
        Not converged; a parameter at its bound, or bounded below by 0 and not held away
        from it by the data (relative sd above ``_LOG_SPREAD``, or no Fisher information
        left). A value is never to be quoted without them.

    Examples
    --------
    >>> m = GreyboxModel(("k",), np.array([2.0]), np.array([[0.01]]), (),
    ...                  BjModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=0.1),
    ...                  (np.array([[-1.0]]), np.array([[1.0]]), np.array([[2.0]]),
    ...                   np.zeros((1, 1))), True, ())
    >>> m.parameters, m.sd
    ({'k': 2.0}, {'k': 0.1})
    """

    names: tuple[str, ...]
    values: np.ndarray
    covariance: np.ndarray
    fixed: tuple[str, ...]
    discrete: BjModel
    continuous_matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    converged: bool
    warnings: tuple[str, ...]

    STRUCTURE: ClassVar[str] = "greybox"

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=float)
        cov = np.array(self.covariance, dtype=float)
        names = tuple(str(n) for n in self.names)
        if values.shape != (len(names),) or cov.shape != (len(names), len(names)):
            raise ValueError(f"values and covariance must match the {len(names)} names")
        for array in (values, cov):
            array.setflags(write=False)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "covariance", cov)
        object.__setattr__(self, "fixed", tuple(str(n) for n in self.fixed))
        object.__setattr__(self, "continuous_matrices",
                           tuple(np.array(m, dtype=float) for m in self.continuous_matrices))
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))
        object.__setattr__(self, "converged", bool(self.converged))

    @property
    def parameters(self) -> dict[str, float]:
        """Estimates by name."""
        return dict(zip(self.names, map(float, self.values), strict=True))

    @property
    def sd(self) -> dict[str, float]:
        """Standard deviations by name (0 for fixed parameters)."""
        spread = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        return dict(zip(self.names, map(float, spread), strict=True))

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return self.discrete.dt

    def correlation(self) -> np.ndarray:
        """Parameter correlation matrix (zero rows and columns for fixed parameters)."""
        spread = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        scale = np.where(spread > 0, spread, 1.0)
        return self.covariance / np.outer(scale, scale)

    # ----- what the sampled model answers -------------------------------------------------

    def frequency_response(self, f_hz: object) -> np.ndarray:
        """Sampled response ``B/F`` from input to sensor output at ``f_hz`` [Hz]."""
        return self.discrete.frequency_response(f_hz)

    def frequency_response_uncertainty(self, f_hz: object) -> tuple[np.ndarray, np.ndarray]:
        """``G`` and ``sigma_G`` (delta method from the parameter covariance)."""
        return self.discrete.frequency_response_uncertainty(f_hz)

    def frequency_response_covariance(self, f_hz: object) -> tuple[np.ndarray, np.ndarray]:
        """``G`` and the (F, 2, 2) covariance of its real and imaginary parts."""
        return self.discrete.frequency_response_covariance(f_hz)

    def relative_uncertainty_db(self, f_hz: object) -> np.ndarray:
        """``20 log10(sigma_G / |G|)`` [dB]."""
        return self.discrete.relative_uncertainty_db(f_hz)

    def disturbance_spectrum(self, f_hz: object) -> np.ndarray:
        """``lambda |H|^2`` of the noise model."""
        return self.discrete.disturbance_spectrum(f_hz)

    def poles(self) -> np.ndarray:
        """Sampled plant poles in z."""
        return self.discrete.poles()

    def zeros(self) -> np.ndarray:
        """Sampled plant zeros in z (the sensor's included)."""
        return self.discrete.zeros()

    @property
    def is_stable(self) -> bool:
        """No sampled plant pole outside the unit circle (an integrator is allowed)."""
        return self.discrete.is_stable

    def modes(self) -> list:
        """Complex pole and zero pairs of the sampled model (:class:`ModeEstimate`)."""
        return self.discrete.modes()

    def predict(self, data: Experiment | Sequence[Experiment], horizon: float | None = 1
                ) -> np.ndarray | list[np.ndarray]:
        """``horizon``-step-ahead prediction (see :meth:`PolynomialModel.predict`)."""
        return self.discrete.predict(data, horizon)

    def residuals(self, data: Experiment | Sequence[Experiment]
                  ) -> np.ndarray | list[np.ndarray]:
        """One-step prediction errors on ``data``."""
        return self.discrete.residuals(data)

    def to_control(self) -> tuple[control.TransferFunction, control.TransferFunction]:
        """The sampled plant and noise model in z, as every model gives them."""
        return self.discrete.to_control()

    def continuous(self) -> control.StateSpace:
        """The continuous-time physical plant at the estimate (without the sensor).

        Examples
        --------
        >>> m = GreyboxModel(("k",), np.array([2.0]), np.zeros((1, 1)), (),
        ...                  BjModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=0.1),
        ...                  ([[-1.0]], [[1.0]], [[2.0]], [[0.0]]), True, ())
        >>> float(m.continuous().dcgain())
        2.0
        """
        return control.ss(*self.continuous_matrices)

    def present(self) -> str:
        """Parameters with standard deviations and the fit's flags, as text.

        Examples
        --------
        >>> m = GreyboxModel(("k", "c"), np.array([2.0, 0.5]), np.diag([0.01, 0.0]), ("c",),
        ...                  BjModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=0.1),
        ...                  ([[-1.0]], [[1.0]], [[2.0]], [[0.0]]), True, ())
        >>> print(m.present())
        Grey-box model, dt = 0.1 s, converged
          k = 2 +/- 0.1
          c = 0.5 (fixed)
        """
        flag = "converged" if self.converged else "NOT converged"
        lines = [f"Grey-box model, dt = {self.dt:g} s, {flag}"]
        for name, value in self.parameters.items():
            tail = "(fixed)" if name in self.fixed else f"+/- {self.sd[name]:.6g}"
            lines.append(f"  {name} = {value:.6g} {tail}")
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    # ----- persistence --------------------------------------------------------------------

    def to_json(self) -> str:
        """The model as JSON (parameter table, sampled model, continuous matrices).

        Examples
        --------
        >>> m = GreyboxModel(("k",), np.array([2.0]), np.array([[0.01]]), (),
        ...                  BjModel.from_polynomials(b=[0.0, 1.0], f=[1.0, -0.5], dt=0.1),
        ...                  ([[-1.0]], [[1.0]], [[2.0]], [[0.0]]), True, ())
        >>> GreyboxModel.from_json(m.to_json()).parameters
        {'k': 2.0}
        """
        return json.dumps({
            "kind": type(self).__name__,
            "structure": self.STRUCTURE,
            "names": list(self.names),
            "values": self.values.tolist(),
            "covariance": self.covariance.tolist(),
            "fixed": list(self.fixed),
            "discrete": json.loads(self.discrete.to_json()),
            "continuous": {key: np.asarray(m).tolist()
                           for key, m in zip("ABCD", self.continuous_matrices, strict=True)},
            "converged": self.converged,
            "warnings": list(self.warnings),
        })

    @classmethod
    def from_json(cls, text: str) -> Self:
        """The model stored by :meth:`to_json` (example there)."""
        record = json.loads(text)
        if not isinstance(record, dict) or record.get("kind") != cls.__name__:
            kind = record.get("kind") if isinstance(record, dict) else None
            raise ValueError(f"JSON does not hold a {cls.__name__} (kind {kind!r})")
        missing = sorted({"names", "values", "covariance", "fixed", "discrete", "continuous",
                          "converged", "warnings"} - set(record))
        if missing:
            raise ValueError(f"{cls.__name__} JSON is missing fields {missing}")
        continuous = record["continuous"]
        return cls(tuple(record["names"]), record["values"], record["covariance"],
                   tuple(record["fixed"]), BjModel.from_json(json.dumps(record["discrete"])),
                   tuple(np.array(continuous[key], dtype=float).reshape(_shape(continuous, key))
                         for key in "ABCD"),
                   record["converged"], tuple(record["warnings"]))

    def save(self, path: str | Path) -> None:
        """Write :meth:`to_json` to ``path``."""
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> Self:
        """Read a model written by :meth:`save`; ValueError naming the file if it holds none."""
        try:
            return cls.from_json(Path(path).read_text(encoding="utf-8"))
        except (ValueError, TypeError, KeyError, UnicodeDecodeError) as err:
            raise ValueError(f"{path}: {err}") from None


def _shape(continuous: dict[str, Any], key: str) -> tuple[int, int]:
    """Shape of a stored matrix (an empty state-space keeps its 0 x m, n x 0 shapes)."""
    n = len(continuous["A"])
    sizes = {"A": (n, n), "B": (n, 1), "C": (1, n), "D": (1, 1)}
    return sizes[key]
