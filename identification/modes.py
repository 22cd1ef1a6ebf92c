"""Which identified modes the data support: every pole and zero pair put in one class.

An over-parametrised model carries modes the data never asked for (a pole and a zero that
cancel, a resonance the data cannot place, a zero outside the unit circle); only the
*physical* ones are for control design, trade tables and truth scores.  The rules, applied to
every complex pole and zero pair of :meth:`PolynomialModel.modes`, in this order, with
``k = MODE_SIGMAS`` (3):

1. ``"cancelling"``: a pole and a zero that cancel within their uncertainty.  Their roots
   ``p``, ``q`` (in z) differ by ``p - q`` with covariance ``J P J^T`` (``J`` the exact root
   sensitivity, the pole's and the zero's correlation included); they cancel when the
   Mahalanobis distance ``d^2`` is within the 2-D k-sigma region, ``d^2 <= CANCEL_CHI2``
   (``-2 ln(1 - erf(k / sqrt 2))`` = 11.83: the chi-square(2) quantile of the same 99.73 %
   as ``|x| <= 3 sigma`` in one dimension), *and* each lies within the other's half-power
   half-width (its distance to the unit circle), ``|p - q| < |1 - |p||`` and
   ``< |1 - |q||`` (so a vague root cannot cancel a sharp one: a resonance the data pin down
   is not explained away by a zero the data cannot place).  Pairs are taken one-to-one, the
   smallest ``d^2`` first.  For a pair that cancels exactly the delta method understates the
   scatter of ``p - q`` (over seeded over-fitted OE fits ``d^2`` averages about 4, not 2); an
   extra pair this rule does not take has so far always been unresolved (rule 3).
2. ``"non_minimum_phase"``: a zero outside the unit circle (negative damping).
3. ``"out_of_band"``: a mode outside the band of interest, resolved or not: the campaign
   neither excites nor validates it there, so it makes no claim about it (an over-fitted
   9.3 Hz pole above a 5 Hz band is out of band, not spurious).  One that fails rule 4's
   resolution tests says so in its reason, and a pole raises a warning: a lightly damped pole
   above the band that the data cannot place is a spillover risk for the controller.
4. ``"spurious"``: an in-band mode not resolved by the data: its k-sigma uncertainty is at
   least its half-power half-width, ``k sd_f >= |zeta| f`` or ``k sd_zeta >= |zeta|`` (the
   data place the resonance no better than its own width, or cannot tell its damping from
   zero), or its uncertainty cannot be computed (a repeated root).
5. ``"physical"``: the rest: in band, resolved, no cancelling partner.

The rules use the model alone (its roots and parameter covariance), so they hold for every
structure (ARMAX, ARX, OE, BJ) and order, and synthesis, which has only the model, applies
the same ones as the campaign's summary.

Examples
--------
A well-identified resonance and a pole/zero pair that cancels within its uncertainty:

>>> from identification.model import ArmaxModel
>>> dt = 0.05
>>> def pair(f, zeta):
...     s = 2 * np.pi * f * (-zeta + 1j * np.sqrt(1 - zeta**2))
...     return np.exp(s * dt)
>>> a = np.real(np.poly([pair(1.4, 0.02), pair(1.4, 0.02).conjugate(),
...                      pair(3.0, 0.1), pair(3.0, 0.1).conjugate()]))
>>> b = np.concatenate([[0.0], np.real(np.poly([pair(3.001, 0.1), pair(3.001, 0.1).conjugate()]))])
>>> model = ArmaxModel.from_polynomials(a, b, [1.0], dt=dt)
>>> model = ArmaxModel(model.a, model.b, model.c, 1, dt, 1.0, 1e-8 * np.eye(7), 1.0, 1000)
>>> [(c.mode.kind, round(c.mode.frequency_hz, 3), c.mode_class)
...  for c in classify_modes(model, (0.1, 5.0))]
[('pole', 1.4, 'physical'), ('pole', 3.0, 'cancelling'), ('zero', 3.001, 'cancelling')]
>>> mode_warnings(classify_modes(model, (0.1, 5.0)))  # doctest: +ELLIPSIS
['cancelling pole/zero pair at 3 Hz (... sigma apart, within 3)']
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import special

from identification.roots import ModeEstimate, roots_with_gradient

__all__ = [
    "CANCEL_CHI2",
    "MODE_CLASSES",
    "MODE_CLASS_LABELS",
    "MODE_SIGMAS",
    "ClassifiedMode",
    "classify_modes",
    "mode_warnings",
    "physical_modes",
]

MODE_CLASSES = ("physical", "out_of_band", "cancelling", "non_minimum_phase", "spurious")
"""Every class a mode can be put in (``summary.json`` ``modes[i]["class"]``)."""

MODE_CLASS_LABELS = {"physical": "physical", "out_of_band": "out of band",
                     "cancelling": "cancelling", "non_minimum_phase": "non-minimum phase",
                     "spurious": "spurious"}
"""Each class as printed in tables."""

MODE_SIGMAS = 3.0
"""k of the k-sigma rules."""

CANCEL_CHI2 = -2.0 * math.log1p(-math.erf(MODE_SIGMAS / math.sqrt(2.0)))
"""Largest Mahalanobis ``d^2`` of ``p - q`` (2-D) at which a pole and a zero cancel (11.83)."""

_PHRASES = {"cancelling": "cancelling pole/zero pair", "non_minimum_phase":
            "non-minimum-phase zero", "spurious": "spurious {kind}"}
_UNRESOLVED_OUTSIDE = "spillover risk: {kind}"


@dataclass(frozen=True)
class ClassifiedMode:
    """One identified mode, its class and why.

    Attributes
    ----------
    mode : ModeEstimate
        The pole or zero pair (frequency, damping and their standard deviations).
    mode_class : str
        One of :data:`MODE_CLASSES`.
    reason : str
        Why, in a few words (with the numbers that decided it).
    partner : ModeEstimate or None
        The zero (or pole) a ``"cancelling"`` mode cancels.
    unresolved : bool
        An ``"out_of_band"`` mode that fails rule 4's resolution tests; a pole raises a
        warning (a lightly damped pole the data cannot place above the band is a spillover
        risk).

    Examples
    --------
    >>> c = ClassifiedMode(ModeEstimate("pole", 9.3, 0.01, 0.05, 0.004), "spurious",
    ...                    "3 sd_f 0.15 Hz >= half-power half-width 0.093 Hz")
    >>> c.summary_entry()["class"], c.warning()
    ('spurious', 'spurious pole at 9.3 Hz (3 sd_f 0.15 Hz >= half-power half-width 0.093 Hz)')
    """

    mode: ModeEstimate
    mode_class: str
    reason: str
    partner: ModeEstimate | None = None
    unresolved: bool = False

    def summary_entry(self) -> dict[str, Any]:
        """The ``summary.json`` ``modes`` entry: the mode's fields and its ``class``."""
        m = self.mode
        return {"kind": m.kind, "frequency_hz": m.frequency_hz, "damping": m.damping,
                "frequency_sd_hz": m.frequency_sd_hz, "damping_sd": m.damping_sd,
                "class": self.mode_class}

    def warning(self) -> str | None:
        """The ``summary.json`` warning this mode raises (None for physical, resolved out of
        band)."""
        spillover = self.unresolved and self.mode.kind == "pole"
        phrase = _UNRESOLVED_OUTSIDE if spillover else _PHRASES.get(self.mode_class)
        if phrase is None:
            return None
        return (f"{phrase.format(kind=self.mode.kind)} at {self.mode.frequency_hz:.3g} Hz "
                f"({self.reason})")


def classify_modes(model: Any, band_hz: Sequence[float] | None = None,
                   sigmas: float = MODE_SIGMAS) -> list[ClassifiedMode]:
    """Put every mode of ``model`` in one of :data:`MODE_CLASSES` (rules: module docstring).

    Parameters
    ----------
    model : PolynomialModel
        Any structure; its parameter covariance gives the uncertainties.
    band_hz : (float, float), optional
        Band of interest [Hz]; None: the whole Nyquist band (no mode is out of band).
    sigmas : float
        k of the k-sigma rules (> 0); the cancelling bound is the 2-D region of the same
        probability.

    Returns
    -------
    list of ClassifiedMode
        In the order of ``model.modes()`` (poles, then zeros, each by frequency).

    Examples
    --------
    A lone lightly damped pole whose frequency is known only to +- 0.011 Hz:

    >>> import dataclasses
    >>> from identification.model import OeModel
    >>> r = np.exp(0.05 * 2 * np.pi * 2.0 * (-0.01 + 1j))
    >>> m = OeModel.from_polynomials(b=[0.0, 1.0], f=np.real(np.poly([r, r.conjugate()])),
    ...                              dt=0.05)
    >>> m = dataclasses.replace(m, parameter_covariance=np.diag([0.0, 1e-5, 1e-5]))
    >>> c = classify_modes(m, (0.1, 5.0))[0]
    >>> c.mode_class, c.reason  # doctest: +ELLIPSIS
    ('spurious', '3 sd_f 0.033 Hz >= half-power half-width 0.02 Hz')
    >>> above = classify_modes(m, (0.1, 1.0))[0]  # unresolved, but above the band
    >>> above.mode_class, above.warning()
    ('out_of_band', 'spillover risk: pole at 2 Hz (outside the band 0.1-1 Hz; unresolved: 3 \
sd_f 0.033 Hz >= half-power half-width 0.02 Hz)')
    """
    if not (isinstance(sigmas, int | float) and math.isfinite(sigmas) and sigmas > 0):
        raise ValueError(f"sigmas must be a finite number > 0, got {sigmas!r}")
    low, high = _band(band_hz, float(model.dt))
    roots = _mode_roots(model)
    chi2 = -2.0 * math.log1p(-math.erf(sigmas / math.sqrt(2.0)))
    classes = _cancelling(roots, model.parameter_covariance, chi2, sigmas)
    for index, (mode, _, _) in enumerate(roots):
        if index not in classes:
            classes[index] = _single(mode, low, high, sigmas)
    return [classes[index] for index in range(len(roots))]


def physical_modes(model: Any, band_hz: Sequence[float] | None = None) -> list[ModeEstimate]:
    """The modes :func:`classify_modes` calls ``"physical"``, in the order of ``model.modes()``.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> r = 0.99 * np.exp(0.3j)
    >>> m = ArmaxModel.from_polynomials(np.real(np.poly([r, np.conj(r)])), [0.0, 1.0], [1.0],
    ...                                 dt=0.05)
    >>> [round(p.frequency_hz, 3) for p in physical_modes(m, (0.1, 5.0))]
    [0.955]
    >>> physical_modes(m, (2.0, 5.0))
    []
    """
    return [c.mode for c in classify_modes(model, band_hz) if c.mode_class == "physical"]


def mode_warnings(classified: Sequence[ClassifiedMode]) -> list[str]:
    """One warning per cancelling pair, non-minimum-phase zero, spurious mode and unresolved
    out-of-band pole.

    Examples
    --------
    >>> zero = ModeEstimate("zero", 7.598, -0.086, 0.27, 0.014)
    >>> mode_warnings([ClassifiedMode(zero, "non_minimum_phase", "|z| = 1.04 > 1")])
    ['non-minimum-phase zero at 7.6 Hz (|z| = 1.04 > 1)']
    """
    lines = []
    for c in classified:
        text = c.warning()
        if text is not None and not (c.mode_class == "cancelling" and c.mode.kind == "zero"):
            lines.append(text)
    return lines


def _band(band_hz: Sequence[float] | None, dt: float) -> tuple[float, float]:
    if band_hz is None:
        return 0.0, 0.5 / dt
    try:
        low, high = (float(x) for x in band_hz)
    except (TypeError, ValueError):
        raise ValueError(f"band_hz must be (low, high) in Hz, got {band_hz!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low < high):
        raise ValueError(f"band_hz must be (low, high) with 0 <= low < high, got {band_hz!r}")
    return low, high


def _mode_roots(model: Any) -> list[tuple[ModeEstimate, complex, np.ndarray]]:
    """Each mode of ``model.modes()`` with its root (in z, positive imaginary part) and the
    root's gradient with respect to the parameter vector."""
    p = model.polynomials
    modes = model.modes()
    out = []
    for kind, names in (("pole", ("a", "f")), ("zero", ("b",))):
        roots, grad = roots_with_gradient(p, names)
        upper = np.flatnonzero(roots.imag > 0)
        # the order of modes_with_uncertainty: by frequency |ln z| / (2 pi dt), stable
        frequency = [float(abs(np.log(roots[i]) / model.dt) / (2 * np.pi)) for i in upper]
        ordered = [upper[i] for i in sorted(range(upper.size), key=frequency.__getitem__)]
        of_kind = [m for m in modes if m.kind == kind]
        out += [(m, complex(roots[i]), grad[i]) for m, i in zip(of_kind, ordered, strict=True)]
    return out


def _cancelling(roots: list[tuple[ModeEstimate, complex, np.ndarray]],
                covariance: np.ndarray, chi2: float, sigmas: float
                ) -> dict[int, ClassifiedMode]:
    """The one-to-one pole/zero pairs that cancel, smallest Mahalanobis distance first."""
    candidates = []
    for i, (pole, p, gp) in enumerate(roots):
        if pole.kind != "pole":
            continue
        for j, (zero, q, gq) in enumerate(roots):
            if zero.kind != "zero" or not abs(p - q) < min(abs(1 - abs(p)), abs(1 - abs(q))):
                continue
            d2 = _mahalanobis(p - q, gp - gq, covariance)
            if d2 <= chi2:
                candidates.append((d2, i, j))
    out: dict[int, ClassifiedMode] = {}
    for d2, i, j in sorted(candidates):
        if i in out or j in out:
            continue
        # the equivalent 1-D sigma of d^2: P(chi2_2 <= d^2) = P(|N(0, 1)| <= sigma)
        apart = math.sqrt(2.0) * float(special.erfinv(-math.expm1(-d2 / 2.0)))
        reason = f"{apart:.2g} sigma apart, within {sigmas:g}"
        out[i] = ClassifiedMode(roots[i][0], "cancelling", reason, roots[j][0])
        out[j] = ClassifiedMode(roots[j][0], "cancelling", reason, roots[i][0])
    return out


def _mahalanobis(difference: complex, gradient: np.ndarray, covariance: np.ndarray) -> float:
    """``d^2`` of a complex difference with gradient ``gradient`` (its covariance ``J P J^T``)."""
    jac = np.vstack((gradient.real, gradient.imag))
    if not np.all(np.isfinite(jac)):
        return math.inf
    # a floor of 1e-12 on the sd keeps a hand-made model (P = 0) exact: only p == q cancels
    cov = jac @ covariance @ jac.T + 1e-24 * np.eye(2)
    vector = np.array([difference.real, difference.imag])
    return float(vector @ np.linalg.solve(cov, vector))


def _single(mode: ModeEstimate, low: float, high: float, sigmas: float) -> ClassifiedMode:
    """The class of a mode with no cancelling partner (rules 2-5)."""
    f, zeta = mode.frequency_hz, mode.damping
    if mode.kind == "zero" and zeta < 0:
        return ClassifiedMode(mode, "non_minimum_phase", f"damping {zeta:.3g} < 0: outside "
                              "the unit circle")
    unresolved = _unresolved(mode, sigmas)
    if not low <= f <= high:
        outside = f"outside the band {low:g}-{high:g} Hz"
        if unresolved is None:
            return ClassifiedMode(mode, "out_of_band", outside)
        return ClassifiedMode(mode, "out_of_band", f"{outside}; unresolved: {unresolved}",
                              unresolved=True)
    if unresolved is not None:
        return ClassifiedMode(mode, "spurious", unresolved)
    return ClassifiedMode(mode, "physical", "in band, resolved, no cancelling partner")


def _unresolved(mode: ModeEstimate, sigmas: float) -> str | None:
    """Why the data do not resolve ``mode`` (rule 4's tests), or None when they do."""
    width = abs(mode.damping) * mode.frequency_hz
    if not (math.isfinite(mode.frequency_sd_hz) and math.isfinite(mode.damping_sd)):
        return "uncertainty not computable (repeated root)"
    if sigmas * mode.frequency_sd_hz >= width:
        return (f"{sigmas:g} sd_f {sigmas * mode.frequency_sd_hz:.2g} Hz >= half-power "
                f"half-width {width:.2g} Hz")
    if sigmas * mode.damping_sd >= abs(mode.damping):
        return (f"{sigmas:g} sd_zeta {sigmas * mode.damping_sd:.2g} >= damping "
                f"{abs(mode.damping):.2g}")
    return None
