"""Automated synthesis of the attitude controller from an identified model and its uncertainty.

Loop convention (docs/conventions.md#the-control-loop): the identified ``G`` maps the x-wheel
torque command to the gyro's delta angle per period; the plant is ``P = G / (1 - z^-1)`` (torque
to attitude angle), the controller ``C(z)`` maps the attitude error [rad] to the torque command
[N m], and the loop with one period of computational delay is ``L = z^-1 C P``.

The search is a 1-D sweep over the crossover frequency ``f_c`` for each of a small set of
structures (:mod:`acs.structure`); for each ``(structure, f_c)`` the shape comes from the
loop-shaping rules, the gain from ``|L(f_c)| = 1``, and every requirement is checked on a
dense frequency grid (margins, peak sensitivity, flexible-mode attenuation, robust index), by
the closed-loop poles (nominal stability) and by a simulated attitude step (torque and
momentum).  The design is the highest crossover meeting every requirement, refined by
bisection between grid points, with the margins then refined at every crossing; when nothing
meets every requirement, the candidate failing the fewest (highest crossover first) is
returned, ``certified = False``, with the reasons.

The grid: ``GRID_POINTS`` log-spaced frequencies from ``2e-4`` x Nyquist (0.002 Hz at 20 Hz)
to just below Nyquist; the robust index is its maximum on this grid.  Its lower end matters:
an ARMAX model estimates the rigid-body integrator as a free pole near ``z = 1``, so
``sigma_G / |G|`` grows like ``1 / f`` far below the identification band and, with
``|T| = 1`` there, the index is often largest at the grid's lowest frequency (a drift slower
than ~10 minutes per cycle, which the attitude loop's low-frequency gain dominates anyway).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from scipy import signal

from acs.margins import LoopMargins, loop_margins
from acs.requirements import Requirements
from acs.structure import FlexibleMode, Structure, candidate_structures, shape_polynomials
from identification import ROBUST_K, ArmaxModel, Certification
from identification.modes import physical_modes

__all__ = ["SETTLING_BAND", "StepResponse", "SynthesisCertifier", "SynthesisResult", "certifier",
           "flexible_mode", "loop_response", "rigid_body_model", "settling_time", "slew_failures",
           "synthesize"]

GRID_POINTS = 1000
MAX_CONTROLLER_ORDER = 8  # lead 1 + integral 1 + roll-off 2 + notch 2, with room
CROSSOVERS = 32
MAX_FLEX_DAMPING = 0.2
SETTLING_BAND = 0.02  # settled: within 2 % of the step for good


def settling_time(t: np.ndarray, angle: np.ndarray, step: float) -> float:
    """The first time after which ``|angle - step|`` stays within 2 % of ``|step|`` [s].

    ``inf`` when the last sample is still outside (the response never settles in ``t``).

    Examples
    --------
    >>> t = np.arange(6.0)
    >>> settling_time(t, np.array([0.0, 1.5, 0.9, 1.01, 0.99, 1.0]), 1.0)
    3.0
    >>> settling_time(t, np.array([0.0, 0.5, 0.9, 0.95, 0.97, 0.9]), 1.0)
    inf
    """
    outside = np.flatnonzero(np.abs(np.asarray(angle) - step) > SETTLING_BAND * abs(step))
    settled = int(outside[-1]) + 1 if outside.size else 0
    return float(t[settled]) if settled < len(t) else math.inf


def slew_failures(step_deg: float, overshoot_percent: float, settling_s: float,
                  requirements: Requirements) -> tuple[str, ...]:
    """The slew requirements (``max_overshoot_percent``, ``max_settling_s``) a step misses.

    Examples
    --------
    >>> slew_failures(1.0, 45.0, 20.0, Requirements(max_settling_s=30.0))
    ('1 deg step overshoots 45 % > max_overshoot_percent 25 %',)
    >>> slew_failures(1.0, 10.0, 20.0, Requirements())
    ()
    """
    found = []
    if overshoot_percent > requirements.max_overshoot_percent:
        found.append(f"{step_deg:g} deg step overshoots {overshoot_percent:.0f} % > "
                     f"max_overshoot_percent {requirements.max_overshoot_percent:g} %")
    if settling_s > requirements.max_settling_s:
        found.append(f"{step_deg:g} deg step settles (2 %) in {settling_s:.3g} s > "
                     f"max_settling_s {requirements.max_settling_s:g} s")
    return tuple(found)


@dataclass(frozen=True, eq=False)
class StepResponse:
    """The linear closed loop's response to an attitude step on the identified model.

    Attributes
    ----------
    t : ndarray
        Times [s] (sample k at ``k dt``).
    angle : ndarray
        Attitude [rad].
    torque : ndarray
        Torque command [N m].
    momentum : ndarray
        Wheel momentum change ``dt sum(torque)`` [N m s].
    """

    t: np.ndarray
    angle: np.ndarray
    torque: np.ndarray
    momentum: np.ndarray

    @property
    def peak_torque(self) -> float:
        """Largest ``|torque|`` [N m]."""
        return float(np.max(np.abs(self.torque)))

    @property
    def peak_momentum(self) -> float:
        """Largest ``|momentum|`` [N m s]."""
        return float(np.max(np.abs(self.momentum)))

    @property
    def overshoot_percent(self) -> float:
        """Largest excursion past the step [% of the step], 0 for none."""
        step = self.angle[-1] if self.angle[-1] != 0.0 else 1.0
        return float(max(0.0, float(np.max(self.angle / step)) - 1.0) * 100.0)

    @property
    def settling_s(self) -> float:
        """Time after which the angle stays within 2 % of the step [s]; inf if it never does
        within the simulated response."""
        return settling_time(self.t, self.angle, float(self.angle[-1]))


@dataclass(frozen=True, eq=False)
class SynthesisResult:
    """A synthesised controller, its margins on the identified model, and its certification.

    Attributes
    ----------
    controller : control.TransferFunction
        ``C(z)`` with ``dt`` (attitude error [rad] -> torque command [N m]).
    num, den : ndarray
        Coefficients of ``C`` in powers of ``z^-1`` (``den[0] = 1``).
    dt : float
    structure : Structure
    margins : LoopMargins
    robust_stability_index : float
        ``max |T| k sigma_G / |G|`` over ``f_hz``.
    certified : bool
        Every requirement met.
    failures : tuple of str
        One line per failed requirement, naming it.
    f_hz, loop, index : ndarray
        The grid [Hz], ``L`` on it, and ``|T| k sigma_G / |G|`` on it.
    sigma_ratio : ndarray
        ``k sigma_G / |G|`` on the grid (the radius of the 95 % disc of ``L``, relative).
    step : StepResponse or None
        The step response (None when the closed loop is unstable).
    flex_mode : FlexibleMode or None
    requirements : Requirements
    """

    controller: control.TransferFunction
    num: np.ndarray
    den: np.ndarray
    dt: float
    structure: Structure
    margins: LoopMargins
    robust_stability_index: float
    certified: bool
    failures: tuple[str, ...]
    f_hz: np.ndarray
    loop: np.ndarray
    index: np.ndarray
    sigma_ratio: np.ndarray
    step: StepResponse | None
    flex_mode: FlexibleMode | None
    requirements: Requirements

    @property
    def sensitivity(self) -> np.ndarray:
        """``S = 1 / (1 + L)`` on ``f_hz``."""
        return 1.0 / (1.0 + self.loop)

    @property
    def complementary(self) -> np.ndarray:
        """``T = L / (1 + L)`` on ``f_hz``."""
        return self.loop / (1.0 + self.loop)

    def certification(self) -> Certification:
        """The campaign's view: certified, ``|T|``, the index curve and the reasons."""
        return Certification(self.certified, self.f_hz, np.abs(self.complementary),
                             self.index, self.failures)


def flexible_mode(model: Any, band_hz: Sequence[float] | None = None) -> FlexibleMode | None:
    """The identified flexible mode: the least damped *physical* pole pair below 0.9 x Nyquist.

    Physical as :func:`identification.modes.classify_modes` says for the band ``band_hz``
    (None: the whole Nyquist band): no pole that cancels a zero within its uncertainty, that
    the data do not resolve, or that lies outside the band is taken for the flexible mode.
    Poles with damping above ``MAX_FLEX_DAMPING`` (0.2) do not count; None when none is left.

    Examples
    --------
    >>> from identification import ArmaxModel
    >>> r, w = 0.99, 2 * np.pi * 1.0 * 0.05
    >>> a = np.convolve([1.0, -1.0], [1.0, -2 * r * np.cos(w), r * r])
    >>> mode = flexible_mode(ArmaxModel.from_polynomials(a, [0.0, 1e-3], [1.0], dt=0.05))
    >>> round(mode.frequency_hz, 2), round(mode.damping, 3)
    (1.0, 0.032)
    >>> flexible_mode(ArmaxModel.from_polynomials(a, [0.0, 1e-3], [1.0], dt=0.05), (2.0, 5.0))
    """
    top = 0.9 * 0.5 / model.dt
    poles = [m for m in physical_modes(model, band_hz)
             if m.kind == "pole" and m.damping < MAX_FLEX_DAMPING and m.frequency_hz < top]
    if not poles:
        return None
    best = min(poles, key=lambda m: m.damping)
    return FlexibleMode(float(best.frequency_hz), float(best.damping))


def rigid_body_model(inertia: float, dt: float, relative_sd: float) -> ArmaxModel:
    """The exact delta-angle model of a rigid body, its gain known to ``relative_sd``.

    Torque held over a period, read as the gyro's delta angle one period later:
    ``G = -T^2 / (2 J) z^-1 (1 + z^-1) / (1 - z^-1)`` (minus: the wheel's torque acts on the
    bus reversed), with B's two coefficients each of standard deviation ``relative_sd |b|``.

    Examples
    --------
    >>> model = rigid_body_model(0.5, 0.1, 0.01)
    >>> model.b.round(4).tolist(), model.a.tolist()
    ([0.0, -0.01, -0.01], [1.0, -1.0])
    """
    g = -dt**2 / (2.0 * inertia)
    covariance = np.diag([0.0, (relative_sd * g) ** 2, (relative_sd * g) ** 2])
    return ArmaxModel(np.array([1.0, -1.0]), np.array([0.0, g, g]), np.array([1.0]), 1, dt,
                      1.0, covariance, 1.0, 100)


def loop_response(num: np.ndarray, den: np.ndarray, plant_g: np.ndarray, f_hz: np.ndarray,
                  dt: float) -> np.ndarray:
    """``L = z^-1 C(z) G(z) / (1 - z^-1)`` from ``C``'s coefficients and ``G`` on ``f_hz``.

    Examples
    --------
    A unit controller on ``G = z^-1`` at a quarter of the sample rate (``z = j``):

    >>> L = loop_response(np.array([1.0]), np.array([1.0]), np.array([-1j]), np.array([5.0]),
    ...                   0.05)
    >>> np.round(L, 6)
    array([-0.5+0.5j])
    """
    zinv = np.exp(-2j * np.pi * np.asarray(f_hz, dtype=float) * dt)
    c = np.polyval(num[::-1], zinv) / np.polyval(den[::-1], zinv)
    return zinv * c * plant_g / (1.0 - zinv)


def synthesize(model: Any, settings: Requirements | None = None, *,
               band_hz: Sequence[float] | None = None) -> SynthesisResult:
    """Design and certify the attitude controller for an identified model.

    Parameters
    ----------
    model : ArmaxModel (or any model of the seam-1 API)
        x-wheel torque command -> gyro delta angle per period, with its parameter covariance.
    settings : Requirements, optional
        Requirements and the wheel's limits (defaults: the 12U wheel of docs/plant.md, the issue's
        requirements).
    band_hz : (float, float), optional
        The band the model was identified in [Hz]: the flexible mode is its least damped
        physical pole there (:func:`flexible_mode`); None: the whole Nyquist band.

    Returns
    -------
    SynthesisResult

    Examples
    --------
    A rigid body of 0.57 kg m^2 known to 1 %:

    >>> result = synthesize(rigid_body_model(0.57, 0.05, 0.01))
    >>> result.certified, result.structure.name
    (True, 'PD + roll-off')
    >>> bool(result.margins.phase_margin_deg >= 35), bool(result.step.peak_torque <= 0.007)
    (True, True)
    """
    requirements = settings if settings is not None else Requirements()
    design = _Design(model, requirements, band_hz)
    return design.run()


class SynthesisCertifier:
    """A :data:`identification.Certifier` that keeps its last synthesis for reuse.

    ``certifier(model)`` is ``synthesize(model, settings, band_hz=band_hz).certification()``;
    ``synthesis(model)``
    returns the full :class:`SynthesisResult`, computed once per model (the campaign certifies
    a model, then SYNTHESIZE and VALIDATE ask for the same one).

    Examples
    --------
    >>> model = rigid_body_model(0.57, 0.05, 0.01)
    >>> certify = certifier()
    >>> certify(model).certified, certify.synthesis(model) is certify.synthesis(model)
    (True, True)
    """

    def __init__(self, settings: Requirements | None = None,
                 band_hz: Sequence[float] | None = None):
        self.settings = settings
        self.band_hz = band_hz
        self._last: tuple[Any, SynthesisResult] | None = None

    def synthesis(self, model: Any) -> SynthesisResult:
        """The synthesis for ``model`` (cached for the last model asked)."""
        if self._last is None or self._last[0] is not model:
            self._last = (model, synthesize(model, self.settings, band_hz=self.band_hz))
        return self._last[1]

    def __call__(self, model: Any) -> Certification:
        return self.synthesis(model).certification()


def certifier(settings: Requirements | None = None, band_hz: Sequence[float] | None = None
              ) -> SynthesisCertifier:
    """A :class:`SynthesisCertifier` for these requirements and identification band (the
    campaign's certifier).

    Examples
    --------
    >>> callable(certifier())
    True
    """
    return SynthesisCertifier(settings, band_hz)


@dataclass(frozen=True, eq=False)
class _Candidate:
    structure: Structure
    crossover_hz: float
    num: np.ndarray
    den: np.ndarray
    margins: LoopMargins
    loop: np.ndarray
    index: np.ndarray
    step: StepResponse | None
    failures: tuple[str, ...]


class _Design:
    """One synthesis: the model evaluated once on the grid, then candidates checked on it."""

    def __init__(self, model: Any, requirements: Requirements,
                 band_hz: Sequence[float] | None):
        self.model = model
        self.req = requirements
        self.dt = float(model.dt)
        nyquist = 0.5 / self.dt
        self.f = np.geomspace(nyquist * 2e-4, 0.999 * nyquist, GRID_POINTS)
        g, sigma = model.frequency_response_uncertainty(self.f)
        unusable = ~(np.isfinite(g) & (np.abs(g) > 0))
        if np.any(unusable):
            raise ValueError(f"the model's frequency response is {abs(g[unusable][0]):.3g} at "
                             f"{self.f[unusable][0]:.3g} Hz: no loop can be shaped on it")
        self.g = g
        zinv = np.exp(-2j * np.pi * self.f * self.dt)
        # z^-k on the grid and z^-1 P: the loop of any C is then two small matrix products
        self.powers = zinv[:, None] ** np.arange(MAX_CONTROLLER_ORDER + 1)[None, :]
        self.delayed_plant = zinv * g / (1.0 - zinv)
        self.g_nyquist = complex(model.frequency_response([nyquist])[0])
        self.sigma_ratio = ROBUST_K * sigma / np.abs(g)
        plant = self.g / (1.0 - np.exp(-2j * np.pi * self.f * self.dt))
        # negative feedback on a double integrator: s^2 P and C have the same sign
        self.sign = -1.0 if plant[0].real > 0 else 1.0
        self.mode = flexible_mode(model, band_hz)
        self.flex_band = None
        if self.mode is not None:  # a mode near Nyquist: its band ends at the grid's top
            low, high = self.mode.band(requirements.flex_band)
            self.flex_band = (min(low, self.f[-1]), min(high, self.f[-1]))
        tf = model.to_control()[0]
        self.plant_num = np.atleast_1d(np.squeeze(tf.num[0][0]))
        self.plant_den = np.atleast_1d(np.squeeze(tf.den[0][0]))
        self.at_crossovers: dict[float, complex] = {}

    def run(self) -> SynthesisResult:
        top = 0.3 * 0.5 / self.dt
        lowest = min(max(self.f[0] * 5.0, self.req.min_crossover_hz), top / 2.0)
        crossovers = np.geomspace(lowest, top, CROSSOVERS)
        self.at_crossovers = dict(zip(crossovers.tolist(),
                                      self.model.frequency_response(crossovers), strict=True))
        best: _Candidate | None = None
        fallback: _Candidate | None = None
        structures = candidate_structures(self.mode)
        floor = 0.0  # the grid crossover below which no structure can beat the best
        for structure in structures:
            # from the top down: the first feasible grid crossover, bisected towards the next
            # one up, is this structure's best
            for fc in crossovers[::-1]:
                if fc < floor:
                    break
                candidate = self.evaluate(structure, float(fc), refine=False, complete=False)
                if not candidate.failures:
                    candidate = self.bisect(candidate, crossovers)
                    if best is None or candidate.crossover_hz > best.crossover_hz:
                        best, floor = candidate, float(fc)
                    break
        if best is None:  # nothing certifiable: the best-ranked PD candidate (``_worse``)
            for structure in structures[:3]:
                for fc in crossovers[::2]:
                    candidate = self.evaluate(structure, float(fc), refine=False)
                    if fallback is None or _worse(fallback, candidate):
                        fallback = candidate
        chosen = best if best is not None else fallback
        assert chosen is not None
        final = self.evaluate(chosen.structure, chosen.crossover_hz, refine=True)
        if best is not None and final.failures:  # refined margins slightly below: step down
            for fc in crossovers[crossovers < chosen.crossover_hz][::-1]:
                final = self.evaluate(chosen.structure, float(fc), refine=True)
                if not final.failures:
                    break
        return self.result(final)

    def bisect(self, feasible: _Candidate, crossovers: np.ndarray) -> _Candidate:
        above = crossovers[crossovers > feasible.crossover_hz]
        if above.size == 0:
            return feasible
        lo, hi = feasible.crossover_hz, float(above[0])
        for _ in range(6):
            mid = math.sqrt(lo * hi)
            candidate = self.evaluate(feasible.structure, mid, refine=False, complete=False)
            if candidate.failures:
                hi = mid
            else:
                lo, feasible = mid, candidate
        return feasible

    def evaluate(self, structure: Structure, fc: float, *, refine: bool,
                 complete: bool = True) -> _Candidate:
        """Check one design; ``complete=False`` stops at the first failure (screening)."""
        num, den = shape_polynomials(structure, fc, self.dt, self.mode)
        g_fc = self.at_crossovers.get(fc)
        if g_fc is None:
            g_fc = self.model.frequency_response([fc])[0]
        at_fc = loop_response(num, den, np.array([g_fc]), np.array([fc]), self.dt)[0]
        num = num * self.sign / abs(at_fc)
        # the step's first torque is C's direct feed-through: a necessary check, and cheap
        kick = abs(num[0]) * math.radians(self.req.step_deg)
        if not complete and kick > self.req.torque_limit:
            return _Candidate(structure, fc, num, den, _NO_MARGINS, np.empty(0), np.empty(0),
                              None, (f"{self.req.step_deg:g} deg step needs {kick:.3g} N m > "
                                     f"torque_limit {self.req.torque_limit:g} N m",))
        # elementwise sums, not BLAS: a threaded zgemv of this size only costs here
        loop = ((self.powers[:, :num.size] * num).sum(axis=1)
                / (self.powers[:, :den.size] * den).sum(axis=1) * self.delayed_plant)

        def evaluate_loop(f: np.ndarray) -> np.ndarray:
            nyquist = f.size == 1 and f[0] == 0.5 / self.dt
            g = np.array([self.g_nyquist]) if nyquist else self.model.frequency_response(f)
            return loop_response(num, den, g, f, self.dt)
        margins = loop_margins(evaluate_loop, self.f, flex_band_hz=self.flex_band,
                               refine=refine, response=loop, dt=self.dt)
        complementary = loop / (1.0 + loop)
        index = np.abs(complementary) * self.sigma_ratio
        failures = self.loop_failures(margins, float(np.max(index)))
        if failures and not complete:
            return _Candidate(structure, fc, num, den, margins, loop, index, None, failures)
        largest_pole = self.largest_closed_loop_pole(num, den)
        step = self.step(num, den, fc) if largest_pole < 1.0 else None
        failures = (*self.stability_failures(largest_pole), *failures,
                    *self.step_failures(step))
        return _Candidate(structure, fc, num, den, margins, loop, index, step, failures)

    def largest_closed_loop_pole(self, num: np.ndarray, den: np.ndarray) -> float:
        """``max |z|`` of the roots of ``D_c D_g (z - 1) + N_c N_g`` (descending powers of z)."""
        char = self.characteristic(num, den)
        return float(np.max(np.abs(np.roots(char)))) if char.size > 1 else 0.0

    def characteristic(self, num: np.ndarray, den: np.ndarray) -> np.ndarray:
        first = np.convolve(np.convolve(den, self.plant_den), [1.0, -1.0])
        second = np.convolve(num, self.plant_num)
        size = max(first.size, second.size)
        return _pad(first, size) + _pad(second, size)

    def step(self, num: np.ndarray, den: np.ndarray, fc: float) -> StepResponse:
        """The response to a ``step_deg`` attitude step: angle, torque and wheel momentum."""
        char = self.characteristic(num, den)
        torque_num = np.convolve(np.convolve(num, self.plant_den), [1.0, -1.0])
        angle_num = np.convolve(num, self.plant_num)
        length = min(math.ceil(max(12.0 / fc, 20.0) / self.dt), 40000)
        reference = np.full(length, math.radians(self.req.step_deg))
        torque = signal.lfilter(_pad(torque_num, char.size), char, reference)
        angle = signal.lfilter(_pad(angle_num, char.size), char, reference)
        momentum = np.cumsum(torque) * self.dt
        return StepResponse(np.arange(length) * self.dt, angle, torque, momentum)

    @staticmethod
    def stability_failures(largest_pole: float) -> tuple[str, ...]:
        if largest_pole < 1.0:
            return ()
        return (f"closed loop unstable on the identified model (largest pole "
                f"|z| = {largest_pole:.4g})",)

    def loop_failures(self, margins: LoopMargins, index: float) -> list[str]:
        """The frequency-domain requirements: margins, flexible mode, robust index."""
        req = self.req
        found = []
        if not margins.crossover_hz >= req.min_crossover_hz:
            found.append(f"crossover {margins.crossover_hz:.3g} Hz below min_crossover_hz "
                         f"{req.min_crossover_hz:g} Hz (the model is not trusted below its band)")
        if margins.gain_margin_db < req.gain_margin_db:
            found.append(f"gain margin {margins.gain_margin_db:.2f} dB < gain_margin_db "
                         f"{req.gain_margin_db:g} dB")
        if margins.phase_margin_deg < req.phase_margin_deg:
            found.append(f"phase margin {margins.phase_margin_deg:.2f} deg < phase_margin_deg "
                         f"{req.phase_margin_deg:g} deg")
        if margins.peak_sensitivity_db > req.peak_sensitivity_db:
            found.append(f"peak sensitivity {margins.peak_sensitivity_db:.2f} dB > "
                         f"peak_sensitivity_db {req.peak_sensitivity_db:g} dB")
        if margins.delay_margin_s < req.delay_margin_periods * self.dt:
            found.append(f"delay margin {margins.delay_margin_s:.3g} s < delay_margin_periods "
                         f"{req.delay_margin_periods:g} x {self.dt:g} s")
        if (self.mode is not None and margins.flex_attenuation_db > req.flex_attenuation_db
                and index >= 1.0):
            found.append(f"flexible mode at {self.mode.frequency_hz:.3g} Hz neither "
                         f"gain-stabilised (|L| {margins.flex_attenuation_db:.1f} dB > "
                         f"flex_attenuation_db {req.flex_attenuation_db:g} dB) nor "
                         "phase-stabilised with a robust index < 1")
        if index >= 1.0:
            found.append(f"robust stability index {index:.3g} >= 1 (|T| k sigma_G / |G|)")
        return found

    def step_failures(self, step: StepResponse | None) -> tuple[str, ...]:
        """The actuator and slew requirements on the attitude step (none without a step)."""
        req = self.req
        found = []
        if step is not None and step.peak_torque > req.torque_limit:
            found.append(f"{req.step_deg:g} deg step needs {step.peak_torque:.3g} N m > "
                         f"torque_limit {req.torque_limit:g} N m")
        if step is not None and step.peak_momentum > req.momentum_capacity:
            found.append(f"{req.step_deg:g} deg step needs {step.peak_momentum:.3g} N m s > "
                         f"momentum_capacity {req.momentum_capacity:g} N m s")
        if step is not None:
            found += slew_failures(req.step_deg, step.overshoot_percent, step.settling_s, req)
        return tuple(found)

    def result(self, chosen: _Candidate) -> SynthesisResult:
        controller = control.TransferFunction(chosen.num, chosen.den, self.dt)
        return SynthesisResult(
            controller=controller, num=chosen.num, den=chosen.den, dt=self.dt,
            structure=chosen.structure, margins=chosen.margins,
            robust_stability_index=float(np.max(chosen.index)),
            certified=not chosen.failures, failures=chosen.failures, f_hz=self.f,
            loop=chosen.loop, index=chosen.index, sigma_ratio=self.sigma_ratio,
            step=chosen.step, flex_mode=self.mode, requirements=self.req)


_NO_MARGINS = LoopMargins(math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)


def _pad(numerator: np.ndarray, size: int) -> np.ndarray:
    """Left-pad a descending-power numerator to ``size`` coefficients (same powers of z)."""
    return np.concatenate([np.zeros(size - numerator.size), numerator])


def _worse(current: _Candidate, other: _Candidate) -> bool:
    """Whether ``other`` is a better fallback: nominally stable first, then fewer failures,
    then a higher crossover."""
    def rank(candidate: _Candidate) -> tuple[bool, int, float]:
        unstable = any(r.startswith("closed loop unstable") for r in candidate.failures)
        return (unstable, len(candidate.failures), -candidate.crossover_hz)
    return rank(other) < rank(current)
