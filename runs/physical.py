"""The spacecraft's physical parameters about x, identified by a grey-box fit of the campaign data.

Model (a hub with hinged wings, small motion about rest).  Coordinates: bus roll ``theta``, bus
translation ``z`` and each wing's flap ``phi_i`` about its hinge line (parallel to x, at
``y = s_i d_i``, the wing's centre a further ``r_i`` outwards, ``s_i = +-1``).  Eliminating ``z``
(no force acts on it) leaves the mass matrix in ``(theta, phi_1 .. phi_n)``::

    M_tt = J                                   (inertia_xx: about the centre of mass)
    M_ti = I_i + m_i d_i r_i - (sum_j m_j y_j) m_i rho_i / M
    M_ii = I_i - (m_i rho_i)^2 / M,   M_ij = -(m_i rho_i)(m_j rho_j) / M

with ``y_j = s_j (d_j + r_j)``, ``rho_i = s_i r_i``, ``M`` the total mass, ``I_i`` the wing's
inertia about its hinge, springs ``k_i`` and dampers ``c_i`` on ``phi_i``; the x-wheel torque ``u``
acts on ``theta`` as ``-u`` (for a wheel along +x) and the gyro reads the bus x-rate.

What the bus rate identifies.  The flap angle is not measured, so per wing the data fix only
its clamped frequency ``sqrt(k_i / I_i)`` (the zero of the bus response), its damping and its
modal coupling ``M_ti^2 / M_ii`` (from the pole/zero ratio: ``(f_zero / f_pole)^2 = 1 -
M_ti^2 / (M_ii J)`` for one wing), not the scale of ``phi_i``.  The wing's mass, hinge offset and
size (its first moment ``m_i d_i r_i`` and the translation terms) are taken as known from the
study, which fixes that scale: then ``J``, and per wing ``I_i``, ``k_i``, ``c_i``, are identified.
Identical mirrored wings move together and show one combination only (the antisymmetric flap
is invisible in the roll rate): the tied model with one common ``I``, ``k``, ``c``, reported
with the index ``*``.  For unequal wings that the data cannot split, the tied values are
effective ones, not the wings' means: the antisymmetric flap couples in through the wings'
differences, and close to the clamped resonance two close wing modes are seen as one,
whose damping depends on their spread and on how the inputs weigh them (over 51 tied fits of
unequal dispersed wings the effective damping lay -8.4 to +5.9 of its sd from the mean); the
truth column of such rows is the tied model's own best fit to the truth
(:func:`effective_tied_truth`).  Wings of one known mass and
geometry (mirror images) that differ in their hinges are fitted with one common hinge
inertia ``panels[*].hinge_inertia`` (it follows from the mass distribution, which they share)
and their own stiffness and damping; wings of different geometry each with their own three.

Which model.  Exchanging two mirror-image wings leaves the roll rate unchanged, so the
per-wing likelihood of nearly equal wings is flat to fourth order about the tied fit and its
likelihood-ratio statistic is not chi-square there (on equal wings it averages about 6 for
two extra parameters).  A score test first (:func:`_split_score`, regular because it works
in the squared differences, 8 model evaluations): below its 95 % bound the tied model
stands; above it, or when the black box shows one zero per wing, the per-wing fit is made
and kept when the likelihood-ratio statistic also exceeds its chi-square bound.  When the
black box shows one zero per wing, the per-wing fit is first made straight from those zeros
and kept without a tied fit when it converges unflagged and the Wald statistic of equal
wings exceeds ``_DIRECT_FACTOR`` times that bound (:func:`_direct_split`); otherwise the
tied fit is made and the per-wing fit from the zeros is decided by the likelihood-ratio
test alone.  The same
exchange symmetry means the data never say which mirror-image wing is which: per-wing values
are then reported in order of clamped frequency (``panels[0]`` the lowest), said so in a
warning and in each row's ``order``, and scored against the truth ranked the same way
(:func:`physical_truth`).  Nothing the fit reports is ordered or started from the study's
stiffness or damping.

Start: the black-box model's lowest in-band zero pair (the clamped frequency and damping) and
the pole pair above it (the coupling; for close wings the antisymmetric flap's pole, and the
start then rests on the plate's inertia), as :func:`identification.classify_modes` sees them
(resolved first, no cancelling pair), the rigid inertia from its low-frequency gain, white
noise; then :func:`identification.fit_greybox` refines plant and noise model together on all
experiments jointly with the gyro's filter and delta-angle accumulation as the known sensor.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from scipy import signal, stats

from gyro import GyroConfig
from gyro.config import INTERNAL_RATE
from gyro.response import delta_angle_weights
from identification import (
    Experiment,
    GreyboxModel,
    SampledSensor,
    classify_modes,
    fit_greybox,
    residual_tests,
)
from identification.greybox import sampled_polynomials
from identification.predictor import condition
from runs.experimenters.truth import sampled_output
from spacecraft import SpacecraftConfig, linear_model
from spacecraft.config import clamped_panel_inertia
from spacecraft.tree import tree_layout

__all__ = ["FIT_FAILURES", "UNITS", "PhysicalResult", "PhysicalSummary", "Wing",
           "effective_tied_truth", "gyro_sensor", "identify_physical", "physical_lines",
           "physical_rows", "physical_summary", "physical_truth", "result_truth",
           "roll_matrices", "roll_model", "wing_geometry"]

FIT_FAILURES = (ValueError, ArithmeticError, np.linalg.LinAlgError)
"""What a fit the data refuse raises (a start they do not determine, a tied fit that ran off,
a singular matrix): :func:`physical_summary` turns it into a warning."""

UNITS = {"inertia_xx": "kg m^2", "hinge_inertia": "kg m^2", "hinge_stiffness": "N m/rad",
         "hinge_damping": "N m s/rad"}
"""Unit of each physical quantity (the last part of a parameter's name)."""

_PARTS = ("inertia", "stiffness", "damping")

_NOISE = (1, 0)
"""Noise model orders (nc, nd) of the grey-box fit: the gyro's filtered angle random walk
and quantisation are a short moving average in delta angle."""

_TOLERANCE = 1e-7
"""Relative cost decrease at which the grey-box searches stop."""

_WHITE = (np.array([1.0, 0.0]), np.ones(1))
"""The starting noise model ``C = 1``, ``D = 1`` of the tied fit that starts from the black
box's wing mode and of the per-wing fit straight from its wing zeros (:func:`_direct_split`):
plant and noise are then searched jointly from the start, in at most ``_JOINT_ITERATIONS``.
That start is near the minimum on most campaigns, where the output-error stage
:func:`identification.fit_greybox` makes first without a noise start (2-5 iterations) only
repeats what the joint search's first steps do.  A joint tied fit that ends flagged (not
converged, at a bound: B draw 26 of the physical benchmark ran 100 iterations into a local
minimum that the adequacy check then flagged) is made again with that stage, as is every
start from the geometry alone (no wing zero).  When the tied model is the answer and the black
box predicts better beyond the adequacy check's likelihood-ratio bound
(:func:`_against_black_box`: the joint minimum may be a local one), the identification is made
again from that stage and the unflagged result of lower loss kept; a direct per-wing fit
(:func:`_direct_split`) that the adequacy check flags is made again by the tied path, whose
result stands when it is not flagged (:func:`identify_physical`)."""

_JOINT_ITERATIONS = 30
"""Most iterations of a joint search from white noise: the tied fit's (4-6 on equal wings,
15-30 on spread ones, whose tied model does not hold) and the direct per-wing fit's (4-14 on
the physical benchmark's campaigns)."""

_SWAP_BOUND = float(stats.chi2.isf(0.05, 1))
"""Likelihood-ratio statistic below which swapped wing assignments fit equally well."""

_SPREAD = 0.05
"""Smallest relative half-difference of the wings' stiffness at the start of a per-wing fit
(an identified one)."""

_WIDE = (0.1, 0.2, 0.35)
"""Relative half-differences of the wings' stiffness whose prediction errors are compared
with the score's Gauss-Newton start: the per-wing fit starts from the lowest (the quadratic
expansion of the score does not see a large split)."""

_DAMPING_SPLIT = 0.8
"""Relative half-difference of the wings' dampings of the restarts of a flagged per-wing fit
of mirror-image wings (one wing at 0.2 times the mean damping, the other at 1.8)."""

_SCORE_STEP = (0.05, 0.5)
"""Relative half-differences of the wings' stiffness and damping at which the score
statistic's second differences are taken."""

_SCORE_ALPHA = 0.05
"""Significance of the score statistic below which the per-wing fit of mirror-image wings is
not tried (the likelihood-ratio test, at ``_SPLIT_ALPHA``, decides the rest)."""

_SCORE_BOUND = float(stats.chi2.isf(_SCORE_ALPHA, 3))

_ADEQUACY_ALPHA = 1e-3
"""Level of the check that the grey-box plant model holds (:func:`identify_physical`): the
family-wise test that its residuals are independent of the input, which alone bounds the
share of correct fits flagged, and the likelihood-ratio bound by which the black box must
predict better."""

_ADEQUACY_LAGS = 200
"""Most lags [samples] of the residual-input independence test (10 s at 20 Hz: a lightly
damped wing mode that the fit missed rings that long)."""

_SPLIT_ALPHA = 1e-4
"""Nominal significance of the likelihood-ratio test that prefers per-wing parameters to tied
ones.  Next to equal mirror-image wings the statistic is not chi-square (it averaged 6.4 for
two extra parameters over 22 default runs, the largest 13.9), so the nominal level is low:
equal wings passed the score test and reached 13.9, 14.5 and 16.9 in 3 of 70 default runs,
the smallest of about 150 dispersed draws that passed it 17.8 and 18.4."""

_DIRECT_FACTOR = 10.0
"""How many times the likelihood-ratio test's bound the Wald statistic of equal wings must
exceed for the per-wing fit made straight from the black box's zeros to stand without a tied
fit (:func:`_direct_split`).  Next to equal wings the Wald statistic is no more chi-square
than the likelihood ratio (the exchange symmetry): on equal default wings whose black box was
made to show two zeros 5 % either side of the one it found (the test suite's seeded
records of seeds 0-39, ARMAX(8) black boxes), 31 of 40 direct fits converged unflagged with
Wald statistics up to 25.9, 3 of them above the bound of 18.4 (seed 12: Wald 25.7,
likelihood ratio 7.7); the smallest of the dispersed campaigns that took the shortcut was
591 (A) and 717 (B)."""


@dataclass(frozen=True)
class Wing:
    """The known geometry of one wing: mass [kg], hinge offset d, centre distance r [m], side."""

    mass: float
    offset: float
    centre: float
    side: float


def wing_geometry(config: SpacecraftConfig) -> tuple[list[Wing], float]:
    """Each panel's known geometry and the spacecraft's total mass [kg].

    Raises ValueError for a panel whose hinge is not parallel to x at z = 0 (not modelled).

    Examples
    --------
    >>> wings, mass = wing_geometry(SpacecraftConfig())
    >>> [(w.side, round(w.offset, 5), w.centre) for w in wings], round(mass, 2)
    ([(1.0, 0.11315, 0.3), (-1.0, 0.11315, 0.3)], 22.72)
    """
    wings = []
    for index, panel in enumerate(config.panels):
        axis = np.asarray(panel.hinge_axis, dtype=float)
        if abs(abs(axis[0]) - np.linalg.norm(axis)) > 1e-9 or panel.hinge_position[2] != 0.0:
            raise ValueError(f"spacecraft.panels[{index}]: the physical model needs a hinge "
                             "axis along x at z = 0")
        wings.append(Wing(panel.mass, abs(panel.hinge_position[1]), panel.size[1] / 2.0,
                          panel.outward))
    return wings, float(tree_layout(config).masses.sum())


def roll_model(inertia: float, hinge: Sequence[tuple[float, float, float]],
               wings: Sequence[Wing], total_mass: float, *, tied: bool = False,
               sign: float = 1.0) -> control.StateSpace:
    """Wheel torque to bus x-rate of the hub with hinged wings (module docstring).

    Parameters
    ----------
    inertia : float
        ``J`` = inertia_xx [kg m^2].
    hinge : sequence of (I, k, c)
        Per wing: hinge inertia [kg m^2], stiffness [N m/rad], damping [N m s/rad]; with
        ``tied`` one triple, common to every wing.
    wings : sequence of Wing
    total_mass : float
    tied : bool
        All wings flap together (``phi_i = phi``): the model of identical wings, whose
        antisymmetric motion the roll rate does not see.
    sign : float
        Sign of the x wheel's axis along body x.

    Examples
    --------
    The default spacecraft: the zero at the clamped frequency, the pole above it.

    >>> from spacecraft import modes, analytic_model
    >>> from spacecraft.linear import inertia_tensor
    >>> config = SpacecraftConfig()
    >>> wings, mass = wing_geometry(config)
    >>> p = config.panels[0]
    >>> I = clamped_panel_inertia(p.mass, p.size)
    >>> model = roll_model(inertia_tensor(config)[0, 0], [(I, p.hinge_stiffness, p.hinge_damping)],
    ...                    wings, mass, tied=True)
    >>> [(m.kind, round(m.frequency_hz, 4)) for m in modes(model)]
    [('pole', 1.4376), ('zero', 0.8)]
    """
    return control.ss(*roll_matrices(inertia, hinge, wings, total_mass, tied=tied, sign=sign))


def roll_matrices(inertia: float, hinge: Sequence[tuple[float, float, float]],
                  wings: Sequence[Wing], total_mass: float, *, tied: bool = False,
                  sign: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of :func:`roll_model` (the arrays the grey-box fit evaluates)."""
    n = len(wings)
    values = [tuple(hinge[0])] * n if tied else [tuple(h) for h in hinge]
    moment = np.array([w.mass * w.side * w.centre for w in wings])  # m_i rho_i
    lever = sum(w.mass * w.side * (w.offset + w.centre) for w in wings)
    mass = np.zeros((n + 1, n + 1))
    mass[0, 0] = inertia
    for i, (w, (hinge_inertia, _, _)) in enumerate(zip(wings, values, strict=True)):
        mass[0, i + 1] = mass[i + 1, 0] = (hinge_inertia + w.mass * w.offset * w.centre
                                           - lever * moment[i] / total_mass)
        mass[i + 1, i + 1] = hinge_inertia
    mass[1:, 1:] -= np.outer(moment, moment) / total_mass
    stiffness = np.diag([0.0, *(v[1] for v in values)])
    damping = np.diag([0.0, *(v[2] for v in values)])
    if tied:  # phi_i = phi: project onto (theta, phi)
        project = np.zeros((n + 1, 2))
        project[0, 0] = 1.0
        project[1:, 1] = 1.0
        mass, stiffness, damping = (project.T @ m @ project for m in (mass, stiffness, damping))
    size = mass.shape[0]
    inverse = np.linalg.inv(mass)
    # States: flap angles, then all rates (the roll angle itself is not seen by a rate).
    a = np.zeros((2 * size - 1, 2 * size - 1))
    a[: size - 1, size:] = np.eye(size - 1)
    a[size - 1:, : size - 1] = -(inverse @ stiffness)[:, 1:]
    a[size - 1:, size - 1:] = -inverse @ damping
    b = np.zeros((2 * size - 1, 1))
    b[size - 1:, 0] = inverse[:, 0] * -sign
    c = np.zeros((1, 2 * size - 1))
    c[0, size - 1] = 1.0
    return a, b, c, np.zeros((1, 1))


def _field(index: int | str, part: str) -> str:
    return f"spacecraft.panels[{index}].hinge_{part}"


def _names(tied: bool, count: int, common: bool = False) -> list[str]:
    """Parameter names: tied (one ``*`` triple), per wing, or per wing with a ``common``
    hinge inertia (wings of one known mass and geometry)."""
    if tied:
        return ["inertia_xx"] + [_field("*", part) for part in _PARTS]
    shared = [_field("*", "inertia")] if common else []
    return ["inertia_xx", *shared] + [_field(i, part) for i in range(count) for part in _PARTS
                                      if not (common and part == "inertia")]


def _hinge_values(theta: dict[str, float], count: int, tied: bool
                  ) -> list[tuple[float, float, float]]:
    """Each wing's (I, k, c) from the named parameters (its own, or the common ``*`` ones)."""
    def value(index: int | str, part: str) -> float:
        own = _field(index, part)
        return theta[own] if own in theta else theta[_field("*", part)]

    return [tuple(value("*" if tied else i, part) for part in _PARTS)
            for i in range(1 if tied else count)]


def _model_function(wings: list[Wing], total_mass: float, tied: bool, sign: float):
    def model(theta: dict[str, float]) -> tuple[np.ndarray, ...]:
        return roll_matrices(theta["inertia_xx"], _hinge_values(theta, len(wings), tied),
                             wings, total_mass, tied=tied, sign=sign)

    return model


def gyro_sensor(gyro: GyroConfig, period: float) -> SampledSensor:
    """The gyro's filter and delta-angle accumulation as a sensor on the 2 kHz grid.

    Examples
    --------
    >>> gyro_sensor(GyroConfig(), 0.05).substeps
    100
    """
    return SampledSensor(delta_angle_weights(gyro), round(period * INTERNAL_RATE))


@dataclass(frozen=True)
class PhysicalResult:
    """The identified physical parameters: the fit, its parametrisation and the test that chose it.

    ``tied`` is True when the wings share one set of values (index ``*``); ``split_statistic``
    is the statistic of the per-wing fit against the tied one, of the test ``split_test``
    (``"likelihood-ratio"``, or ``"Wald"`` for a per-wing fit made straight from the black
    box's wing zeros, :func:`_direct_split`; both None when no per-wing fit was compared),
    compared with ``split_bound`` (the chi-square bound, ``_DIRECT_FACTOR`` times it for the
    Wald test).  ``order`` says what a
    per-wing index means: ``"panels"``, the study's panel of that index; ``"frequency"``, the
    wing of that rank in clamped frequency (``panels[0]`` the lowest), because the data do not
    tell the wings apart (mirror images in their known mass and geometry); ``"tied"``.
    ``score`` is the score statistic of splitting mirror-image wings (:func:`_split_score`;
    None when not computed), below ``_SCORE_BOUND`` of which the per-wing fit is not tried.
    """

    model: GreyboxModel
    tied: bool
    split_statistic: float | None
    split_bound: float
    notes: tuple[str, ...]
    order: str = "tied"
    score: float | None = None
    split_test: str | None = None


def _usable_modes(black_box: Any, band_hz: Sequence[float]) -> list[tuple[Any, bool]]:
    """The black box's in-band modes that may start a wing, each with whether the data resolve
    it: those :func:`identification.classify_modes` calls physical (True) or unresolved
    (False; a vague root is still the data's best guess), of damping ratio in (0, 0.3).
    Cancelling pairs, non-minimum-phase zeros and out-of-band modes are left out."""
    return [(c.mode, c.mode_class == "physical") for c in classify_modes(black_box, band_hz)
            if c.mode_class in ("physical", "spurious") and 0.0 < c.mode.damping < 0.3]


def _black_box_start(usable: Sequence[tuple[Any, bool]]) -> dict[str, Any] | None:
    """The tied fit's start from the black box's modes (:func:`_usable_modes`).

    Parameters
    ----------
    usable : sequence of (ModeEstimate, bool)
        The in-band modes and whether each is resolved.

    Returns
    -------
    dict or None
        ``zeros``, [(frequency [Hz], damping ratio)] by frequency from the lowest zero with a
        pole above it; ``pole_hz``, the lowest pole above that zero; ``resolved``, whether
        these are resolved modes (only then do they count as one zero per wing,
        :func:`_wing_zeros`).  Resolved modes are tried first, then all.  None without such
        a zero.

    Notes
    -----
    The classifier's cancelling rule (a pole and a zero within 3 sigma and each other's
    half-power width), not nearness in frequency alone, keeps the zeros of close wings: two
    clamped zeros a few per cent apart have the pole of their antisymmetric flap between
    them, which a 3 % frequency rule took for the cancelling partner of both (B draw 52 of
    the physical benchmark).  That pole is then ``pole_hz``: its small ratio to the zero
    gives no hinge inertia and the start rests on the plate's (:func:`_hinge_from_modes`).
    """
    for resolved in (True, False):
        modes = [m for m, sure in usable if sure or not resolved]
        poles = sorted((m for m in modes if m.kind == "pole"), key=lambda m: m.frequency_hz)
        zeros = sorted((m for m in modes if m.kind == "zero"), key=lambda m: m.frequency_hz)
        for index, zero in enumerate(zeros):
            above = [p for p in poles if p.frequency_hz > zero.frequency_hz]
            if above:
                return {"zeros": [(z.frequency_hz, z.damping) for z in zeros[index:]],
                        "pole_hz": above[0].frequency_hz, "resolved": resolved}
    return None


def _starting_inertia(black_box: Any, period: float, low_hz: float) -> float:
    """Rigid inertia from the low-frequency gain ``|G| = T / (J 2 pi f)`` of the black box."""
    gain = abs(black_box.frequency_response([low_hz])[0])
    return period / (2.0 * math.pi * low_hz * gain)


def _bounds(names: Sequence[str], wings: Sequence[Wing]) -> dict[str, tuple[float, float]]:
    """A wing's hinge inertia is at least its mass at its centre, ``m r^2`` (known geometry).

    This removes the second solution of one wing's bus response: ``(I + m d r)^2 / I`` and
    ``k / I``, ``c / I`` are the same for ``I`` and ``(m d r)^2 / I``, which is below
    ``m d^2 < m r^2``.
    """
    out = {}
    for name in names:
        if name.endswith("hinge_inertia"):
            index = name.split("[", 1)[1].split("]", 1)[0]
            wing = wings[0 if index == "*" else int(index)]
            out[name] = (wing.mass * wing.centre**2, math.inf)
    return out


def _nominal_hinge(spacecraft: SpacecraftConfig, index: int) -> float:
    """A uniform plate's inertia about its hinge line, from the panel's known mass and size."""
    panel = spacecraft.panels[index]
    return clamped_panel_inertia(panel.mass, panel.size)


def _hinge_from_modes(inertia: float, mode: dict[str, Any], wing: Wing, count: int,
                      nominal: float) -> tuple[float, float, float]:
    """(I, k, c) of identical wings from the clamped frequency and the pole/zero ratio.

    One wing's share of the coupling is ``(I + m d r)^2 / I = mu J / count`` with
    ``mu = 1 - (f_zero / f_pole)^2``; the larger root is the wing's inertia (the plate's
    ``nominal`` one when the modes give none).
    """
    zero_hz, zero_damping = mode["zeros"][0]
    mu = 1.0 - (zero_hz / mode["pole_hz"]) ** 2
    first = wing.mass * wing.offset * wing.centre
    half = mu * inertia / count - 2.0 * first
    discriminant = half * half - 4.0 * first * first
    hinge = 0.5 * (half + math.sqrt(discriminant)) if half > 0 and discriminant > 0 else nominal
    if hinge <= wing.mass * wing.centre**2:  # below the bound: not this wing's mode
        hinge = nominal
    omega = 2.0 * math.pi * zero_hz
    return hinge, hinge * omega**2, 2.0 * zero_damping * omega * hinge


def _start_without_zero(usable: Sequence[tuple[Any, bool]], band_hz: Sequence[float],
                        inertia: float, wing: Wing, count: int, nominal: float
                        ) -> tuple[float, float, float]:
    """(I, k, c) when the black box shows no in-band zero below a pole: the plate's inertia,
    the clamped frequency below the lowest usable pole (:func:`_usable_modes`) by the
    coupling that inertia and the known geometry give (``f_zero = f_pole sqrt(1 - mu)``), or
    the band's centre without one, and 1 % damping.  Nothing of the study's stiffness or
    damping is read."""
    poles = sorted(m.frequency_hz for m, _ in usable if m.kind == "pole")
    mu = min(count * (nominal + wing.mass * wing.offset * wing.centre) ** 2
             / (nominal * inertia), 0.9)
    zero_hz = poles[0] * math.sqrt(1.0 - mu) if poles else math.sqrt(band_hz[0] * band_hz[1])
    omega = 2.0 * math.pi * zero_hz
    return nominal, nominal * omega**2, 2.0 * 0.01 * omega * nominal


def identify_physical(experiments: Sequence[Experiment], black_box: Any,
                      spacecraft: SpacecraftConfig, gyro: GyroConfig,
                      band_hz: Sequence[float]) -> PhysicalResult:
    """Fit the x-axis physical parameters to the campaign's experiments (:func:`_identify`),
    checked against the black box: a grey-box fit that predicts the same data worse than
    the black box and whose residuals are correlated with the input is a local minimum or a
    model error, and its warnings say so (every row is then flagged).

    The check's level is that of the test that the grey-box residuals are independent of
    the input (:func:`identification.residual_tests`: the family-wise bound over lags
    0..``_ADEQUACY_LAGS`` at ``_ADEQUACY_ALPHA``, its variance from the residuals' own
    correlation): a correct plant model is flagged at most that often, whatever the colour
    of the residuals.  Whiteness is not tested: the gyro's slow noise leaves the MA(1)
    noise model's residuals coloured in some correct fits (Ljung-Box p down to 1e-20 in 5 of
    200 default runs of correct values, |z| < 1.5), which the coloured-noise covariance
    already accounts for.  The comparison with
    the black box, ``N log(V_grey / V_black)`` against the chi-square bound of the
    difference of their parameter counts (noise parameters included), is not a test at
    that level and is only the direction: the models are not nested (the ARMAX noise model
    shares the plant's poles) and the ARMAX loss leaves out each experiment's first ``n_a``
    samples, so on correct fits the statistic is mostly negative, and alone it flagged 5 of
    200 correct default fits at a nominal 1e-3.

    Parameters
    ----------
    experiments : sequence of Experiment
        The campaign's records (x-wheel torque -> gyro x delta angle).
    black_box : PolynomialModel
        The campaign's identified model (its classified modes and gain give the start; its
        loss on the same records is the yardstick).
    spacecraft : SpacecraftConfig
        The study's spacecraft: the wings' mass and geometry are taken as known; its
        stiffness, damping and inertias are not used (the start is from the black box).
    gyro : GyroConfig
        The gyro whose filter and accumulation are the known sensor.
    band_hz : (float, float)
        Band of interest [Hz] (where the black box's modes are trusted).

    Returns
    -------
    PhysicalResult

    Raises
    ------
    ValueError
        For a panel layout the model does not cover (named), or a tied fit that ran off to a
        point that is no wing (its values named: :func:`_tied_mode`).
    """
    def retried() -> PhysicalResult | None:
        """The identification from the output-error stage, by the tied path; None when it
        fails (the first result then stands)."""
        try:
            return _identify(experiments, black_box, spacecraft, gyro, band_hz, joint=False)
        except FIT_FAILURES:
            return None

    result = _identify(experiments, black_box, spacecraft, gyro, band_hz)
    statistic, bound = _against_black_box(result.model, black_box)
    if statistic > bound and result.tied:  # the joint tied minimum may be a local one
        again = retried()
        if again is not None and (bool(again.model.warnings), again.model.discrete.loss) < (
                bool(result.model.warnings), result.model.discrete.loss):
            result = again
    flag = _inadequacy(result.model, black_box, experiments)
    if flag and result.split_test == "Wald":  # the direct per-wing minimum may be a local one
        again = retried()
        if again is not None and not again.model.warnings and not _inadequacy(
                again.model, black_box, experiments):
            return again
    if flag is None:
        return result
    return dataclasses.replace(result, model=dataclasses.replace(
        result.model, warnings=(*result.model.warnings, flag)))


def _inadequacy(fit: GreyboxModel, black_box: Any, experiments: Sequence[Experiment]
                ) -> str | None:
    """The warning of a grey-box fit that predicts the data worse than the black box beyond
    the likelihood-ratio bound (:func:`_against_black_box`) and whose residuals are correlated
    with the input (:func:`identify_physical`); None when it is not both."""
    statistic, bound = _against_black_box(fit, black_box)
    if statistic <= bound:
        return None
    data = list(experiments)
    lags = min(_ADEQUACY_LAGS, min(len(e) for e in data) - fit.discrete.polynomials.start - 1)
    if residual_tests(fit.discrete, data, lags, _ADEQUACY_ALPHA).independence_passed:
        return None
    return (f"the grey-box model predicts the data worse than the black box "
            f"(likelihood-ratio statistic {statistic:.3g} > {bound:.3g}) and its residuals are "
            f"correlated with the input (beyond the {_ADEQUACY_ALPHA:g} family-wise bound over "
            f"lags 0..{lags}): a local minimum of the fit or a wing model that does not hold; "
            "its values are not estimates")


def _against_black_box(fit: GreyboxModel, black_box: Any) -> tuple[float, float]:
    """The likelihood-ratio statistic ``N log(V_grey / V_black)`` of a grey-box fit against
    the black box on the same data and its chi-square bound at ``_ADEQUACY_ALPHA`` for the
    difference of their parameter counts (noise parameters included); ``(-inf, inf)`` for a
    black box without a loss (:func:`identify_physical`: the direction of the adequacy
    check, not a test)."""
    loss = getattr(black_box, "loss", None)
    if not loss or not getattr(black_box, "n_samples", 0):
        return -math.inf, math.inf
    statistic = fit.discrete.n_samples * math.log(fit.discrete.loss / loss)
    noise = len(fit.discrete.c) + len(fit.discrete.d) - 2
    extra = black_box.parameter_covariance.shape[0] - (len(fit.names) - len(fit.fixed)) - noise
    return statistic, float(stats.chi2.isf(_ADEQUACY_ALPHA, max(extra, 1)))


def _identify(experiments: Sequence[Experiment], black_box: Any,
              spacecraft: SpacecraftConfig, gyro: GyroConfig,
              band_hz: Sequence[float], joint: bool = True) -> PhysicalResult:
    """With two or more wings that the black box resolves (one zero each) and ``joint``, the
    per-wing fit straight from them, when it converges unflagged and its Wald statistic of
    equal wings exceeds ``_DIRECT_FACTOR`` times the likelihood-ratio bound
    (:func:`_direct_split`).
    Otherwise the tied model first (``joint``: plant and noise searched together from the
    black box's wing mode, else the output-error stage first); with two or more wings, then
    the per-wing model (its start: the black box's wing zeros when it resolved one per wing,
    else from the score test of mirror-image wings or the tied fit's clamped frequency
    spread by ``_SPREAD``), kept when the likelihood-ratio test prefers it (module
    docstring).  A tied fit that ran off (:func:`_tied_mode`) raises ValueError: its values
    are not estimates, and no per-wing start can be taken from them."""
    period = spacecraft.control_period
    wings, total_mass = wing_geometry(spacecraft)
    sign = _torque_sign(spacecraft)
    sensor = gyro_sensor(gyro, period)
    inertia = _starting_inertia(black_box, period, band_hz[0])
    data = list(experiments)
    if not wings:
        fit = fit_greybox(data, lambda p: ([[0.0]], [[-sign / p["inertia_xx"]]], [[1.0]],
                                           [[0.0]]),
                          {"inertia_xx": inertia}, sensor=sensor, noise=_NOISE,
                          tolerance=_TOLERANCE)
        return PhysicalResult(fit, True, None, math.nan, ())
    usable = _usable_modes(black_box, band_hz)
    mode = _black_box_start(usable)
    notes = []
    nominal = _nominal_hinge(spacecraft, 0)
    if mode is None:
        notes.append("black-box model shows no in-band flexible zero/pole pair: the grey-box "
                     "fit starts from the wings' known geometry and the black box's poles")
        start_hinge = _start_without_zero(usable, band_hz, inertia, wings[0], len(wings),
                                          nominal)
    else:
        start_hinge = _hinge_from_modes(inertia, mode, wings[0], len(wings), nominal)
    common = _common_geometry(wings)
    extra = (2 if common else 3) * (len(wings) - 1)
    bound = float(stats.chi2.isf(_SPLIT_ALPHA, max(extra, 1)))
    if mode is not None and joint and len(wings) > 1:
        direct = _direct_split(data, inertia, mode, wings, total_mass, sign, sensor, common,
                               start_hinge[0])
        if direct is not None and direct[1] > _DIRECT_FACTOR * bound:
            return _per_wing(direct[0], common, len(wings), direct[1], _DIRECT_FACTOR * bound,
                             tuple(notes), None, "Wald")
    tied_names = _names(True, len(wings))
    tied_start = dict(zip(tied_names, (inertia, *start_hinge), strict=True))

    def tied(**search: Any) -> GreyboxModel:
        return fit_greybox(data, _model_function(wings, total_mass, True, sign), tied_start,
                           bounds=_bounds(tied_names, wings), sensor=sensor, noise=_NOISE,
                           tolerance=_TOLERANCE, **search)

    tied_fit, clamped = None, None
    if mode is not None and joint:
        try:
            tied_fit = tied(initial_noise=_WHITE, max_iterations=_JOINT_ITERATIONS)
        except FIT_FAILURES:  # a point of the joint search the model cannot be sampled at
            tied_fit = None
        if tied_fit is not None and not tied_fit.warnings:
            clamped = _tied_mode(tied_fit, band_hz[0], period)
    if clamped is None:  # the output-error stage first, as a fallback
        tied_fit = tied()
        clamped = _tied_mode(tied_fit, band_hz[0], period)
    if clamped is None:
        values = ", ".join(f"{part} {tied_fit.parameters[_field('*', part)]:.3g}"
                           for part in _PARTS)
        raise ValueError(f"the tied grey-box fit ran off to a hinge with no clamped mode "
                         f"between a tenth of the band's low edge and the Nyquist frequency "
                         f"({values}; SI units)")
    if len(wings) < 2:
        return PhysicalResult(tied_fit, True, None, bound, tuple(notes))
    score = None
    zeros = _wing_zeros(clamped[0], mode, len(wings))
    start = _start_from_modes(tied_fit.parameters["inertia_xx"],
                              tied_fit.parameters[_field("*", "inertia")],
                              _split_starts(clamped, zeros, len(wings)))
    if common and len(wings) == 2 and zeros is None:
        score, split_start = _split_score(data, tied_fit, wings, total_mass, sign, sensor)
        if score < _SCORE_BOUND:
            return PhysicalResult(tied_fit, True, None, bound, tuple(notes), score=score)
        start = split_start()
    split = _split_fit(data, (tied_fit.discrete.c, tied_fit.discrete.d), start, wings,
                       total_mass, sign, sensor, common)
    if split is None:
        return PhysicalResult(_unsettled(tied_fit, "failed"), True, None, bound,
                              tuple(notes), score=score)
    n = tied_fit.discrete.n_samples
    statistic = n * math.log(tied_fit.discrete.loss / split.discrete.loss)
    if statistic > bound and split.converged:
        return _per_wing(split, common, len(wings), statistic, bound, tuple(notes), score,
                         "likelihood-ratio")
    if statistic > bound:
        tied_fit = _unsettled(tied_fit, f"fits better (likelihood-ratio statistic "
                                        f"{statistic:.3g} > {bound:.3g}) but did not converge")
    return PhysicalResult(tied_fit, True, statistic, bound, tuple(notes), score=score,
                          split_test="likelihood-ratio")


def _per_wing(split: GreyboxModel, common: bool, count: int, statistic: float, bound: float,
              notes: tuple[str, ...], score: float | None, test: str) -> PhysicalResult:
    """The result of a per-wing fit that the ``test`` (its ``statistic`` above ``bound``)
    preferred to the tied model: mirror-image wings (``common``) renamed by clamped frequency
    and said so, others by panel."""
    if common:
        return PhysicalResult(_by_frequency(split, count), False, statistic, bound,
                              (*notes, _UNTOLD), "frequency", score, test)
    return PhysicalResult(split, False, statistic, bound, notes, "panels", score, test)


def _direct_split(data: list[Experiment], inertia: float, mode: dict[str, Any],
                  wings: list[Wing], total_mass: float, sign: float, sensor: SampledSensor,
                  common: bool, hinge: float) -> tuple[GreyboxModel, float] | None:
    """The per-wing fit made straight from the black box when it resolves one zero per wing
    (:func:`_wing_zeros`, within a factor 2 of its lowest), and its Wald statistic of equal
    wings (:func:`_equal_wings_wald`): plant and white noise searched jointly from those
    zeros, the rigid ``inertia`` of the low-frequency gain and the common ``hinge`` inertia
    of the tied start, in at most ``_JOINT_ITERATIONS``, with no restart.  None when the
    black box resolves fewer zeros, or the fit raises, does not converge or ends flagged.

    :func:`_identify` keeps it, without a tied fit, when the statistic exceeds
    ``_DIRECT_FACTOR`` times the likelihood-ratio test's bound.  On the campaigns of the
    physical benchmark whose black box resolved one zero per wing, the tied fit was never
    preferred when the per-wing fit succeeded (likelihood-ratio statistic 140 or more against
    a bound of 18.4), and it cost most of the time: 15-30 iterations of a model that does not
    hold, then 5 of the per-wing fit from it.  Otherwise the tied path decides (whose
    per-wing fit has the restarts this one leaves out).  The margin is there because near
    equal wings the Wald statistic is not chi-square either (``_DIRECT_FACTOR``).
    """
    zeros = _wing_zeros(2.0 * math.pi * mode["zeros"][0][0], mode, len(wings))
    if zeros is None:
        return None
    try:
        fit = _split_fit(data, _WHITE, _start_from_modes(inertia, hinge, zeros), wings,
                         total_mass, sign, sensor, common, _JOINT_ITERATIONS, restart=False)
    except FIT_FAILURES:  # a point of the joint search the model cannot be sampled at
        return None
    if fit is None or fit.warnings or not fit.converged:
        return None
    return fit, _equal_wings_wald(fit, len(wings))


def _equal_wings_wald(fit: GreyboxModel, count: int) -> float:
    """Wald statistic ``d' (R P R')^-1 d`` of a per-wing fit against the tied model: ``d = R
    theta`` each wing's own values less the first wing's (as many as the tied model has
    fewer parameters), ``P`` the fit's covariance; 0 when that of ``d`` is singular.

    Examples
    --------
    >>> import types
    >>> names = ["inertia_xx", "spacecraft.panels[*].hinge_inertia",
    ...          "spacecraft.panels[0].hinge_stiffness", "spacecraft.panels[0].hinge_damping",
    ...          "spacecraft.panels[1].hinge_stiffness", "spacecraft.panels[1].hinge_damping"]
    >>> fit = types.SimpleNamespace(names=names, values=np.array([1, 0.2, 3, 0.02, 3.3, 0.02]),
    ...                             covariance=np.diag([1e-4, 1e-6, 0.01, 1e-6, 0.01, 1e-6]))
    >>> round(_equal_wings_wald(fit, 2), 6)  # 0.3^2 / (0.01 + 0.01)
    4.5

    Wings of their own geometry differ in three values each; a singular covariance gives 0:

    >>> own = types.SimpleNamespace(names=["inertia_xx"] + [f"spacecraft.panels[{i}].hinge_{p}"
    ...     for i in range(2) for p in ("inertia", "stiffness", "damping")],
    ...     values=np.array([1, 0.2, 3, 0.02, 0.3, 3, 0.02]), covariance=np.eye(7) * 0.005)
    >>> round(_equal_wings_wald(own, 2), 6)  # 0.1^2 / 0.01
    1.0
    >>> _equal_wings_wald(types.SimpleNamespace(names=names, values=fit.values,
    ...                                         covariance=np.zeros((6, 6))), 2)
    0.0
    """
    names = list(fit.names)
    rows = []
    for part in _PARTS:
        first = _field(0, part)
        for i in range(1, count):
            if first in names:
                row = np.zeros(len(names))
                row[names.index(_field(i, part))], row[names.index(first)] = 1.0, -1.0
                rows.append(row)
    r = np.array(rows)
    d = r @ np.asarray(fit.values, dtype=float)
    try:
        return float(d @ np.linalg.solve(r @ fit.covariance @ r.T, d))
    except np.linalg.LinAlgError:
        return 0.0


def _unsettled(tied: GreyboxModel, why: str) -> GreyboxModel:
    """The tied fit with a warning that the per-wing fit, which the data ask for, ``why``."""
    return dataclasses.replace(tied, warnings=(
        *tied.warnings, f"the per-wing fit {why}: the wings may differ, and the common values "
        "then average them with intervals that do not hold"))


_UNTOLD = ("which wing is which is not determined by the data: the wings' known mass and "
           "geometry are mirror images, so exchanging their stiffness and damping leaves the "
           "roll rate unchanged; per-wing values are listed in order of clamped frequency "
           "(panels[0] the lowest), and so is their truth")
"""The note of a per-wing fit whose wing labels are a convention (clamped-frequency order)."""


def _common_geometry(wings: Sequence[Wing]) -> bool:
    """Whether every wing has the first's known mass, hinge offset and centre distance (mirror
    images when their sides differ): then one hinge inertia is theirs, and the roll rate does
    not tell them apart."""
    first = wings[0]
    return all(math.isclose(w.mass, first.mass, rel_tol=1e-9)
               and math.isclose(w.offset, first.offset, rel_tol=1e-9)
               and math.isclose(w.centre, first.centre, rel_tol=1e-9) for w in wings)


def _wing_zeros(clamped: float, mode: dict[str, Any] | None, count: int
                ) -> list[tuple[float, float]] | None:
    """The black box's lowest zeros, (angular frequency [rad/s], damping ratio), when it shows
    one resolved zero per wing within a factor 2 of the angular frequency ``clamped`` (the
    tied fit's clamped one, or the black box's lowest zero: a hub with n wings has n); None
    when it resolved fewer."""
    zeros = [] if mode is None or not mode["resolved"] else [
        (2.0 * math.pi * f, z) for f, z in mode["zeros"] if 0.5 < 2.0 * math.pi * f / clamped < 2.0]
    return zeros[:count] if len(zeros) >= count else None


def _tied_mode(tied: GreyboxModel, low_hz: float, period: float) -> tuple[float, float] | None:
    """The tied fit's clamped angular frequency [rad/s] and damping ratio; None when the fit
    ran off to a point that is no wing: an inertia or stiffness not finite and positive, a
    damping not finite, or a clamped frequency below a tenth of ``low_hz`` (the band's low
    edge) or above the Nyquist frequency of ``period`` (B draw 52 of the physical benchmark
    once ran off to a hinge inertia of 2e32 kg m^2 and a stiffness of 7e-213 N m/rad)."""
    inertia, stiffness, damping = (tied.parameters[_field("*", part)] for part in _PARTS)
    if not (0.0 < inertia < math.inf and 0.0 < stiffness < math.inf
            and 0.0 <= damping < math.inf):
        return None
    omega, product = math.sqrt(stiffness / inertia), stiffness * inertia
    if not (0.2 * math.pi * low_hz <= omega <= math.pi / period and 0.0 < product < math.inf):
        return None
    ratio = damping / (2.0 * math.sqrt(product))
    return (omega, ratio) if math.isfinite(ratio) else None


def _split_starts(clamped: tuple[float, float], zeros: list[tuple[float, float]] | None,
                  count: int) -> list[tuple[float, float]]:
    """Each wing's starting (clamped angular frequency [rad/s], damping ratio): the black
    box's wing ``zeros``, or without them the tied fit's ``clamped`` mode (frequency, damping
    ratio) spread by ``+- _SPREAD`` in frequency (the black box resolved one wing mode: the
    others hide next to it), each wing at the tied damping ratio."""
    if zeros is not None:
        return zeros
    omega, ratio = clamped
    return [(omega * (1.0 + _SPREAD * x), ratio) for x in np.linspace(-1.0, 1.0, count)]


def _split_score(data: list[Experiment], tied: GreyboxModel, wings: list[Wing],
                 total_mass: float, sign: float, sensor: SampledSensor
                 ) -> tuple[float, Callable[[], tuple[float, float, tuple[float, ...],
                                                     tuple[float, ...]]]]:
    """Score (Lagrange-multiplier) statistic of splitting two mirror-image wings of the tied
    fit, and the function that gives a per-wing start (J, I, (k_0, k_1), (c_0, c_1)): the
    Gauss-Newton step's split or a wider one (``_WIDE``), whichever predicts better (four
    more model evaluations, made only when the per-wing fit is tried).

    Exchanging two such wings leaves the roll rate unchanged, so the prediction errors depend
    on the wings' differences ``Dk``, ``Dc`` through ``Dk^2``, ``Dc^2`` and ``Dk Dc`` only,
    smoothly from the tied fit (``D = 0``).  Their three directions (second differences of the
    errors, the wings at ``k (1 +- _SCORE_STEP[0])``, ``c (1 +- _SCORE_STEP[1])``) are
    projected off the tied parameters' directions, and the statistic is ``e' P e /
    lambda`` with ``P`` the projector on what remains: asymptotically chi-square with three
    degrees of freedom or fewer (the differences' squares cannot be negative) when the wings
    are equal.  It costs eight model evaluations, where the per-wing fit of equal wings
    creeps along a valley that is flat to fourth order (35 iterations on the default run).
    """
    p = tied.parameters
    names = _names(True, len(wings))
    values = np.array([p[name] for name in names])
    dt = tied.dt
    noise = tied.discrete.polynomials

    def errors(inertia: float, hinge: float, stiffness: tuple[float, float],
               damping: tuple[float, float]) -> np.ndarray:
        matrices = roll_matrices(inertia, [(hinge, k, c) for k, c in zip(stiffness, damping,
                                                                          strict=True)],
                                 wings, total_mass, sign=sign)
        b, f = sampled_polynomials(matrices, dt, sensor)
        nonzero = np.flatnonzero(b)
        model = noise._replace(b=b, f=f, nk=int(nonzero[0]) if nonzero.size else 0)
        return np.concatenate([condition(model, e.y, e.u).e for e in data])

    def split(step_k: float, step_c: float, at: np.ndarray = values) -> np.ndarray:
        return errors(at[0], at[1], (at[2] * (1 + step_k), at[2] * (1 - step_k)),
                      (at[3] * (1 + step_c), at[3] * (1 - step_c)))

    base = split(0.0, 0.0)
    hk, hc = _SCORE_STEP
    along_k, along_c = split(hk, 0.0), split(0.0, hc)
    directions = np.column_stack([(along_k - base) / hk**2, (along_c - base) / hc**2,
                                  (split(hk, hc) - along_k - along_c + base) / (hk * hc)])
    nuisance = np.column_stack([(split(0.0, 0.0, values * (1 + 1e-6 * (np.arange(4) == j)))
                                 - base) / 1e-6 for j in range(4)])
    q, _ = np.linalg.qr(nuisance)
    remaining = directions - q @ (q.T @ directions)
    w, singular, _ = np.linalg.svd(remaining, full_matrices=False)
    w = w[:, singular > 1e-9 * singular[0]]
    projected = w.T @ base
    statistic = float(projected @ projected / tied.discrete.noise_variance)

    def start() -> tuple[float, float, tuple[float, ...], tuple[float, ...]]:
        # the Gauss-Newton step in (u_k, u_c, u_kc, nuisance) from the tied fit
        step = np.linalg.lstsq(np.hstack((directions, nuisance)), -base, rcond=None)[0]
        k_diff = min(max(math.sqrt(max(step[0], 0.0)), _SPREAD), 0.5)  # split, so identified
        c_diff = min(math.sqrt(max(step[1], 0.0)), 0.9)
        moved = values * (1.0 + step[3:])
        sign_c = math.copysign(1.0, step[2])
        starts = [(moved, k_diff, sign_c * c_diff)] + [(values, wide, 0.0) for wide in _WIDE]
        costs = []
        for at, k_half, c_half in starts:  # the local step, and wider splits it cannot see
            e = split(k_half, c_half, at)
            costs.append(float(e @ e))
        at, k_half, c_half = starts[int(np.argmin(costs))]
        return (at[0], at[1], (at[2] * (1 + k_half), at[2] * (1 - k_half)),
                (at[3] * (1 + c_half), at[3] * (1 - c_half)))

    return statistic, start


def _split_fit(data: list[Experiment], noise: tuple[np.ndarray, np.ndarray],
               start: tuple[float, float, Sequence[float], Sequence[float]],
               wings: list[Wing], total_mass: float, sign: float, sensor: SampledSensor,
               common: bool, max_iterations: int = 100, restart: bool = True
               ) -> GreyboxModel | None:
    """The per-wing fit from ``start`` = (J, I, each wing's k, each wing's c), warm-started
    at the ``noise`` model (c, d): the tied fit's, or white for the fit made straight from the
    black box's wing zeros (:func:`_direct_split`, which does not ``restart``), in at most
    ``max_iterations`` per search; the dampings searched in their own units (``linear``):
    two overlapping wing modes trade their dampings at a nearly constant sum, a valley
    straight in ``c`` and curved in ``log c``, along which the log search crept (13-73
    iterations on the dispersed campaigns of ARMAX order <= 8, 4-9 now) and on one campaign
    stalled with a damping driven to 0.

    Wings of one known geometry share one hinge inertia (``*``) and are exchangeable, so one
    assignment of the starts is fitted; when that fit ends flagged (a damping driven to 0,
    say), it is fitted again from the dampings split ``1 +- _DAMPING_SPLIT`` both ways (one
    light wing, one heavily damped: the start the score step cannot see) and the lowest loss
    kept.  Otherwise each wing has its own inertia, and with two wings both assignments are
    fitted and the lower loss kept; when the other is within the chi-square 95 % bound of one
    degree of freedom with different values, the fit's warnings say that the wings may be
    swapped.
    """
    count = len(wings)
    inertia, hinge, stiffness, damping = start
    names = _names(False, count, common)
    dampings = [name for name in names if name.endswith("hinge_damping")]

    def fit(pairs: Sequence[tuple[float, float]]) -> list[GreyboxModel]:
        values = {"inertia_xx": inertia, _field("*", "inertia"): hinge}
        for i, (k, c) in enumerate(pairs):
            values |= {_field(i, "inertia"): hinge, _field(i, "stiffness"): k,
                       _field(i, "damping"): c}
        try:
            return [fit_greybox(data, _model_function(wings, total_mass, False, sign),
                                {name: values[name] for name in names},
                                bounds=_bounds(names, wings), linear=dampings, sensor=sensor,
                                noise=_NOISE, tolerance=_TOLERANCE, initial_noise=noise,
                                max_iterations=max_iterations)]
        except ValueError:
            return []

    pairs = list(zip(stiffness, damping, strict=True))
    if common:
        fits = fit(pairs)
        if restart and (not fits or fits[0].warnings):
            mean = float(np.mean(damping))
            for way in (1.0, -1.0):
                fits += fit([(k, mean * (1.0 + way * _DAMPING_SPLIT * x))
                             for k, x in zip(stiffness, np.linspace(1.0, -1.0, count),
                                             strict=True)])
        return min(fits, key=lambda f: f.discrete.loss) if fits else None
    fits = fit(pairs) + (fit(pairs[::-1]) if count == 2 else [])
    if not fits:
        return None
    fits.sort(key=lambda f: f.discrete.loss)
    best = fits[0]
    if len(fits) > 1:
        statistic = best.discrete.n_samples * math.log(fits[1].discrete.loss / best.discrete.loss)
        if statistic < _SWAP_BOUND and not _same_wings(best, fits[1]):
            best = dataclasses.replace(best, warnings=(*best.warnings, (
                "which wing is which is not determined by the data: the fit with the wings' "
                f"modes swapped is as likely (likelihood-ratio statistic {statistic:.2g} < "
                f"{_SWAP_BOUND:.2f}), with per-wing values that differ beyond their sd")))
    return best


def _start_from_modes(inertia: float, hinge: float, starts: Sequence[tuple[float, float]]
                      ) -> tuple[float, float, list[float], list[float]]:
    """(J, I, k, c) of a per-wing start from the rigid ``inertia`` J, the common ``hinge``
    inertia I and each wing's (clamped angular frequency, damping ratio)."""
    return (inertia, hinge, [hinge * w**2 for w, _ in starts],
            [2.0 * z * w * hinge for w, z in starts])


def _wing_blocks(names: Sequence[str], count: int) -> list[list[int]]:
    """The indices of each wing's own parameters in ``names``."""
    return [[j for j, name in enumerate(names) if name.startswith(f"spacecraft.panels[{i}].")]
            for i in range(count)]


def _same_wings(one: GreyboxModel, other: GreyboxModel) -> bool:
    """Whether two per-wing fits found the same wings (in either order) within 3 sd."""
    count = sum(name.endswith("hinge_stiffness") for name in one.names)
    blocks = _wing_blocks(one.names, count)
    spread = np.sqrt(np.clip(np.diag(one.covariance), 0.0, None))
    flat = [j for block in blocks for j in block]
    for order in (blocks, blocks[::-1]):
        moved = [j for block in order for j in block]
        if np.all(np.abs(one.values[flat] - other.values[moved]) <= 3.0 * spread[flat] + 1e-12):
            return True
    return False


def _by_frequency(fit: GreyboxModel, count: int) -> GreyboxModel:
    """The per-wing fit with its wings renamed in order of their own clamped frequency
    (``panels[0]`` the lowest): a convention for exchangeable wings, read from the estimate."""
    p = fit.parameters

    def clamped(i: int) -> float:
        inertia = p.get(_field(i, "inertia"), p.get(_field("*", "inertia")))
        return p[_field(i, "stiffness")] / inertia

    blocks = _wing_blocks(fit.names, count)
    ranked = sorted(range(count), key=clamped)
    order = list(range(len(fit.names)))
    for target, source in zip(blocks, (blocks[i] for i in ranked), strict=True):
        for t, s_ in zip(target, source, strict=True):
            order[t] = s_
    return dataclasses.replace(fit, values=fit.values[order],
                               covariance=fit.covariance[np.ix_(order, order)])


def physical_truth(config: SpacecraftConfig, order: str = "panels") -> dict[str, float]:
    """The study's true value of every name the fit may report.

    Each panel's own values; with ``order = "frequency"`` the panels renamed by the rank of
    their clamped frequency ``sqrt(k / I)`` (``panels[0]`` the lowest), the convention of a
    per-wing fit of wings the data do not tell apart (:class:`PhysicalResult`), so a row's
    truth is that of the same wing whichever label the study gives it.  The ``*`` values are
    the wings' means: the common value of identical wings; for unequal wings a tied fit
    estimates something else (:func:`effective_tied_truth`, used by :func:`result_truth`).

    Examples
    --------
    >>> truth = physical_truth(SpacecraftConfig())
    >>> round(truth["inertia_xx"], 4), round(truth["spacecraft.panels[*].hinge_stiffness"], 4)
    (0.5722, 3.032)
    """
    from spacecraft.linear import inertia_tensor

    out = {"inertia_xx": float(inertia_tensor(config)[0, 0])}
    values = [{"inertia": clamped_panel_inertia(panel.mass, panel.size),
               "stiffness": panel.hinge_stiffness, "damping": panel.hinge_damping}
              for panel in config.panels]
    if order == "frequency":
        values.sort(key=lambda v: v["stiffness"] / v["inertia"])
    for index, panel_values in enumerate(values):
        for part, value in panel_values.items():
            out[_field(index, part)] = value
    if values:
        out |= {_field("*", part): float(np.mean([v[part] for v in values])) for part in _PARTS}
    return out


def effective_tied_truth(experiments: Sequence[Experiment], config: SpacecraftConfig,
                         gyro: GyroConfig, start: dict[str, float],
                         noise: tuple[np.ndarray, np.ndarray] = (np.ones(1), np.ones(1))
                         ) -> dict[str, float]:
    """What a tied fit of unequal wings estimates: its pseudo-true (effective) values.

    The tied model says the wings flap together; for wings that differ it is a wrong model,
    and its fit tends to the values that minimise the expected prediction errors, not to the
    wings' means.  Near the clamped resonance, where the data weigh most, two close wing
    modes are seen as one, whose damping depends on their spread and on the inputs.  The
    values returned are the tied model's fit to the truth's noise-free response
    (:func:`spacecraft.linear_model` read by the gyro) to the same inputs, weighted as the
    fit weighted its errors: inputs and outputs filtered by its inverse noise model ``D / C``
    (``noise = (C, D)``, the fit's :attr:`GreyboxModel.discrete` ``c`` and ``d``), searched
    from ``start`` (the fit's values, named as :func:`physical_truth`'s ``*`` rows).

    Examples
    --------
    Wings 2.7 and 3.3 N m/rad, 1 % and 4 % damping ratio: the effective damping is not
    their mean.

    >>> config = SpacecraftConfig()
    >>> config = dataclasses.replace(config, panels=tuple(
    ...     dataclasses.replace(p, hinge_stiffness=k, hinge_damping=c)
    ...     for p, k, c in zip(config.panels, (2.7, 3.3), (0.0045, 0.02))))
    >>> t = np.arange(4800) * config.control_period
    >>> u = 0.004 * np.sin(2 * np.pi * (0.05 + 0.0125 * t) * t)
    >>> data = [Experiment(u, u, config.control_period)]  # only the inputs are used
    >>> mean = physical_truth(config)
    >>> tied = {name: mean[name] for name in _names(True, 2)}
    >>> effective = effective_tied_truth(data, config, GyroConfig(), tied)
    >>> damping = "spacecraft.panels[*].hinge_damping"
    >>> round(effective[damping] / mean[damping], 2)
    1.06
    """
    plant = linear_model(config)
    period = config.control_period
    c, d = noise
    clean = [Experiment(signal.lfilter(d, c, e.u),
                        signal.lfilter(d, c, sampled_output(plant, gyro, period, e.u)), e.dt)
             for e in experiments]
    wings, total_mass = wing_geometry(config)
    sign = _torque_sign(config)
    fit = fit_greybox(clean, _model_function(wings, total_mass, True, sign), start,
                      sensor=gyro_sensor(gyro, period), noise=(0, 0), tolerance=1e-10)
    return fit.parameters


def _torque_sign(config: SpacecraftConfig) -> float:
    """+1 or -1: the sign of the x wheel's axis along the body x axis (the roll models'
    input sign)."""
    return math.copysign(1.0, config.wheels[0].axis[0])


def physical_rows(result: PhysicalResult, truth: dict[str, float] | None
                  ) -> tuple[list[dict[str, Any]], list[str]]:
    """``summary.json`` ``physical`` rows and the warnings that go with them.

    Every row is {name, value, sd, unit, truth}; a fit that did not converge or hit a bound
    adds its warnings (and each row's ``flag`` says so), so no value stands without them.
    A per-wing row whose index is a clamped-frequency rank (``result.order ==
    "frequency"``: the data do not tell the wings apart) also has ``"order": "clamped
    frequency"``, and ``truth`` must then come from ``physical_truth(config, "frequency")``.
    """
    fit = result.model
    flagged = bool(fit.warnings)
    rows = []
    for name, value in fit.parameters.items():
        unit = UNITS[name.rsplit(".", 1)[-1]] if name != "inertia_xx" else UNITS["inertia_xx"]
        rows.append({"name": name, "value": value, "sd": fit.sd[name], "unit": unit,
                     "truth": None if truth is None else truth.get(name),
                     "flag": "check" if flagged else "ok"})
        if result.order == "frequency" and "panels[" in name and "panels[*]" not in name:
            rows[-1]["order"] = "clamped frequency"
    warnings = [f"physical parameters: {w}" for w in fit.warnings]
    warnings += [f"physical parameters: {note}" for note in result.notes]
    return rows, warnings


@dataclass(frozen=True)
class PhysicalSummary:
    """What a run records of its physical parameters: rows, warnings and the fitted model."""

    rows: list[dict[str, Any]]
    warnings: list[str]
    model: GreyboxModel | None


def physical_summary(study: Any, experiments: Sequence[Experiment], black_box: Any,
                     truth: bool) -> PhysicalSummary:
    """The physical parameters of a spacecraft campaign (none for the testbed).

    A spacecraft the model does not cover, or a fit the data refuse, gives no rows and one
    warning saying why, never a silent gap.
    """
    if study.run.plant != "spacecraft":
        return PhysicalSummary([], [], None)
    try:
        result = identify_physical(experiments, black_box, study.spacecraft, study.gyro,
                                   study.identification.band_hz)
    except FIT_FAILURES as err:
        return PhysicalSummary([], [f"physical parameters: not identified ({err})"], None)
    notes = []
    reference = None
    if truth:
        try:
            reference = result_truth(result, experiments, study.spacecraft, study.gyro)
        except FIT_FAILURES as err:
            reference = physical_truth(study.spacecraft, result.order)
            notes.append(f"physical parameters: the truth of the common (*) rows is the "
                         f"wings' mean, not the tied fit's effective values, which could not "
                         f"be fitted ({err})")
    rows, warnings = physical_rows(result, reference)
    return PhysicalSummary(rows, [*warnings, *notes], result.model)


def result_truth(result: PhysicalResult, experiments: Sequence[Experiment],
                 config: SpacecraftConfig, gyro: GyroConfig) -> dict[str, float]:
    """The truth column of a result: :func:`physical_truth` in the result's order, with the
    ``*`` rows of a tied fit of wings that differ in the study replaced by the values that
    fit estimates (:func:`effective_tied_truth`; their mean is not one of them).  A flagged
    fit (its rows not estimates) keeps the study's values: the effective values are the
    tied model's fit started from the result's values, which are then no start."""
    truth = physical_truth(config, result.order)
    if result.model.warnings or not result.tied or len(
            {(p.hinge_stiffness, p.hinge_damping) for p in config.panels}) < 2:
        return truth  # a flagged fit's values are not estimates: there is nothing to match
    fit = result.model
    effective = effective_tied_truth(experiments, config, gyro, fit.parameters,
                                     (fit.discrete.c, fit.discrete.d))
    return truth | {name: value for name, value in effective.items() if "[*]" in name}


def physical_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Console lines: each physical parameter with its sd (and truth); a per-wing row ranked by
    clamped frequency says so.

    Examples
    --------
    >>> rows = [{"name": "inertia_xx", "value": 0.57232, "sd": 0.00017, "unit": "kg m^2",
    ...          "truth": 0.57218, "flag": "ok"}]
    >>> print("\\n".join(physical_lines(rows)))
    physical parameter                          value       ± sd     truth  unit
    inertia_xx                                0.57232    0.00017   0.57218  kg m^2
    """
    if not rows:
        return []
    lines = [f"{'physical parameter':<38} {'value':>10} {'± sd':>10} {'truth':>9}  unit"]
    for row in rows:
        truth = "-" if row.get("truth") is None else f"{row['truth']:.5g}"
        flag = "" if row.get("flag", "ok") == "ok" else "  (CHECK: see warnings)"
        rank = "  (ranked by clamped frequency)" if row.get("order") else ""
        lines.append(f"{row['name']:<38} {row['value']:>10.5g} {row['sd']:>10.2g} "
                     f"{truth:>9}  {row['unit']}{rank}{flag}")
    return lines
