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
with the index ``*``.  Different wings show two modes and are fitted each; whether the data
support that is decided by a likelihood-ratio test of the per-wing against the tied fit.  The
x-rate cannot tell mirror-image wings apart, so per-wing results are assigned to the study's
panels in the order of their clamped frequencies.

Start: the black-box model's lowest in-band zero pair (the clamped frequency and damping) and
the pole pair above it (the coupling), the rigid inertia from its low-frequency gain; then
:func:`identification.fit_greybox` refines on all experiments jointly with the gyro's filter and
delta-angle accumulation as the known sensor.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from scipy import stats

from gyro import GyroConfig
from gyro.config import INTERNAL_RATE
from gyro.response import delta_angle_weights
from identification import Experiment, GreyboxModel, SampledSensor, fit_greybox
from spacecraft import SpacecraftConfig
from spacecraft.config import clamped_panel_inertia
from spacecraft.tree import tree_layout

__all__ = ["UNITS", "PhysicalResult", "PhysicalSummary", "Wing", "gyro_sensor",
           "identify_physical", "physical_lines", "physical_rows", "physical_summary",
           "physical_truth", "roll_model", "wing_geometry"]

UNITS = {"inertia_xx": "kg m^2", "hinge_inertia": "kg m^2", "hinge_stiffness": "N m/rad",
         "hinge_damping": "N m s/rad"}
"""Unit of each physical quantity (the last part of a parameter's name)."""

_NOISE = (2, 2)
"""Noise model orders (nc, nd) of the grey-box fit: the gyro's filtered angle random walk
and quantisation are a short moving average in delta angle."""

_CANCEL = 0.03
"""A black-box zero within this relative distance of a pole cancels it: no wing mode."""

_SWAP_BOUND = float(stats.chi2.isf(0.05, 1))
"""Likelihood-ratio statistic below which swapped wing assignments fit equally well."""

_SPLIT_ALPHA = 1e-3
"""Significance of the likelihood-ratio test that prefers per-wing parameters to tied ones."""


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
    return control.ss(a, b, c, 0.0)


def _names(tied: bool, count: int) -> list[str]:
    indices = ["*"] if tied else [str(i) for i in range(count)]
    return ["inertia_xx"] + [f"spacecraft.panels[{i}].hinge_{part}" for i in indices
                             for part in ("inertia", "stiffness", "damping")]


def _model_function(wings: list[Wing], total_mass: float, tied: bool, sign: float):
    names = _names(tied, len(wings))

    def model(theta: dict[str, float]) -> control.StateSpace:
        values = [theta[name] for name in names]
        hinge = [tuple(values[1 + 3 * i: 4 + 3 * i]) for i in range((len(values) - 1) // 3)]
        return roll_model(values[0], hinge, wings, total_mass, tied=tied, sign=sign)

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
    is the likelihood-ratio statistic of the per-wing fit against the tied one (None when not
    tried), compared with the chi-square bound ``split_bound``.
    """

    model: GreyboxModel
    tied: bool
    split_statistic: float | None
    split_bound: float
    notes: tuple[str, ...]


def _black_box_start(black_box: Any, band_hz: Sequence[float]) -> dict[str, Any] | None:
    """The black box's in-band flexible zeros (not cancelled by a pole) and the pole above the
    lowest: ``zeros`` [(frequency [Hz], damping)] by frequency and ``pole_hz``."""
    modes = [m for m in black_box.modes()
             if band_hz[0] <= m.frequency_hz <= band_hz[1] and 0.0 < m.damping < 0.3]
    poles = sorted((m for m in modes if m.kind == "pole"), key=lambda m: m.frequency_hz)
    zeros = sorted((m for m in modes if m.kind == "zero"
                    and not any(abs(math.log(p.frequency_hz / m.frequency_hz)) < _CANCEL
                                for p in poles)), key=lambda m: m.frequency_hz)
    for zero in zeros:
        above = [p for p in poles if p.frequency_hz > zero.frequency_hz]
        if above:
            chosen = zeros[zeros.index(zero):]
            return {"zeros": [(z.frequency_hz, z.damping) for z in chosen],
                    "pole_hz": above[0].frequency_hz}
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


def identify_physical(experiments: Sequence[Experiment], black_box: Any,
                      spacecraft: SpacecraftConfig, gyro: GyroConfig,
                      band_hz: Sequence[float]) -> PhysicalResult:
    """Fit the x-axis physical parameters to the campaign's experiments.

    Parameters
    ----------
    experiments : sequence of Experiment
        The campaign's records (x-wheel torque -> gyro x delta angle).
    black_box : model
        The campaign's identified model (its modes and gain give the start).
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
        For a panel layout the model does not cover (named).
    """
    period = spacecraft.control_period
    wings, total_mass = wing_geometry(spacecraft)
    sign = math.copysign(1.0, spacecraft.wheels[0].axis[0])
    sensor = gyro_sensor(gyro, period)
    inertia = _starting_inertia(black_box, period, band_hz[0])
    data = list(experiments)
    if not wings:
        fit = fit_greybox(data, lambda p: control.ss([[0.0]], [[-sign / p["inertia_xx"]]],
                                                      [[1.0]], 0.0),
                          {"inertia_xx": inertia}, sensor=sensor, noise=_NOISE)
        return PhysicalResult(fit, True, None, math.nan, ())
    mode = _black_box_start(black_box, band_hz)
    notes = []
    nominal = _nominal_hinge(spacecraft, 0)
    if mode is None:
        notes.append("black-box model shows no in-band flexible zero/pole pair: the grey-box "
                     "fit starts from the study's nominal panel values")
        panel = spacecraft.panels[0]
        start_hinge = (nominal, panel.hinge_stiffness, max(panel.hinge_damping, 1e-6))
    else:
        start_hinge = _hinge_from_modes(inertia, mode, wings[0], len(wings), nominal)
    tied_names = _names(True, len(wings))
    tied_fit = fit_greybox(data, _model_function(wings, total_mass, True, sign),
                           dict(zip(tied_names, (inertia, *start_hinge), strict=True)),
                           bounds=_bounds(tied_names, wings), sensor=sensor, noise=_NOISE)
    bound = float(stats.chi2.isf(_SPLIT_ALPHA, 3 * (len(wings) - 1)))
    if len(wings) < 2 or mode is None or len(mode["zeros"]) < len(wings):
        return PhysicalResult(tied_fit, True, None, bound, tuple(notes))
    split = _split_fit(data, tied_fit, mode, spacecraft, wings, total_mass, sign, sensor)
    if split is None:
        return PhysicalResult(tied_fit, True, None, bound, tuple(notes))
    n = tied_fit.discrete.n_samples
    statistic = n * math.log(tied_fit.discrete.loss / split.discrete.loss)
    if statistic > bound and split.converged:
        return PhysicalResult(_ordered(split, len(wings), spacecraft), False, statistic, bound,
                              tuple(notes))
    return PhysicalResult(tied_fit, True, statistic, bound, tuple(notes))


def _split_fit(data: list[Experiment], tied: GreyboxModel, mode: dict[str, Any],
               spacecraft: SpacecraftConfig, wings: list[Wing], total_mass: float,
               sign: float, sensor: SampledSensor) -> GreyboxModel | None:
    """The per-wing fit, each wing's clamped frequency and damping started at one of the black
    box's lowest zeros (a hub with n wings has n), its hinge inertia at the plate's.

    Mirror-image wings differ in the bus rate only through their (slightly different) known
    masses and sizes, so which wing has which zero is nearly invisible: both assignments are
    fitted and the lower loss kept; when the other is within the chi-square 95 % bound of
    one degree of freedom, the fit's warnings say that the wings may be swapped.
    """
    fits = []
    for zeros in (mode["zeros"][: len(wings)], mode["zeros"][: len(wings)][::-1]):
        start = {"inertia_xx": tied.parameters["inertia_xx"]}
        for i, (frequency, damping) in enumerate(zeros):
            hinge, omega = _nominal_hinge(spacecraft, i), 2.0 * math.pi * frequency
            start |= {f"spacecraft.panels[{i}].hinge_inertia": hinge,
                      f"spacecraft.panels[{i}].hinge_stiffness": hinge * omega**2,
                      f"spacecraft.panels[{i}].hinge_damping": 2.0 * damping * omega * hinge}
        try:
            fits.append(fit_greybox(data, _model_function(wings, total_mass, False, sign),
                                    start, bounds=_bounds(list(start), wings), sensor=sensor,
                                    noise=_NOISE))
        except ValueError:
            continue
    if not fits:
        return None
    fits.sort(key=lambda fit: fit.discrete.loss)
    best = fits[0]
    if len(fits) > 1:
        statistic = best.discrete.n_samples * math.log(fits[1].discrete.loss / best.discrete.loss)
        if statistic < _SWAP_BOUND and not _same_wings(best, fits[1]):
            best = dataclasses.replace(best, warnings=(*best.warnings, (
                "which wing is which is not determined by the data: the fit with the wings' "
                f"modes swapped is as likely (likelihood-ratio statistic {statistic:.2g} < "
                f"{_SWAP_BOUND:.2f}), with per-wing values that differ beyond their sd")))
    return best


def _same_wings(one: GreyboxModel, other: GreyboxModel) -> bool:
    """Whether two per-wing fits found the same wings (in either order) within 3 sd."""
    def wings(fit: GreyboxModel) -> list[np.ndarray]:
        names = [n for n in fit.names if n != "inertia_xx"]
        return [np.array([fit.parameters[n] for n in names[i: i + 3]])
                for i in range(0, len(names), 3)]

    spread = np.concatenate([np.array([one.sd[n] for n in one.names if n != "inertia_xx"])])
    a, b = wings(one), wings(other)
    flat = np.concatenate
    return any(bool(np.all(np.abs(flat(a) - flat(order)) <= 3.0 * spread + 1e-12))
               for order in (b, b[::-1]))


def _ordered(fit: GreyboxModel, count: int, spacecraft: SpacecraftConfig) -> GreyboxModel:
    """The per-wing fit with wings renamed so their clamped-frequency order is the study's."""
    p = fit.parameters

    def clamped(values: dict[str, float], i: int) -> float:
        return (values[f"spacecraft.panels[{i}].hinge_stiffness"]
                / values[f"spacecraft.panels[{i}].hinge_inertia"])

    found = sorted(range(count), key=lambda i: clamped(p, i))
    nominal = sorted(range(count), key=lambda i: spacecraft.panels[i].hinge_stiffness
                     / (spacecraft.panels[i].mass * spacecraft.panels[i].size[1] ** 2))
    target = dict(zip(nominal, found, strict=True))  # study panel -> fitted wing
    order = [0] + [1 + 3 * target[i] + j for i in range(count) for j in range(3)]
    names = tuple(_names(False, count))
    return GreyboxModel(names, fit.values[order], fit.covariance[np.ix_(order, order)],
                        fit.fixed, fit.discrete, fit.continuous_matrices, fit.converged,
                        fit.warnings)


def physical_truth(config: SpacecraftConfig) -> dict[str, float]:
    """The study's true value of every name the fit may report (the ``*`` ones: panel 0's).

    Examples
    --------
    >>> truth = physical_truth(SpacecraftConfig())
    >>> round(truth["inertia_xx"], 4), round(truth["spacecraft.panels[*].hinge_stiffness"], 4)
    (0.5722, 3.032)
    """
    from spacecraft.linear import inertia_tensor

    out = {"inertia_xx": float(inertia_tensor(config)[0, 0])}
    for index, panel in enumerate(config.panels):
        values = {"inertia": clamped_panel_inertia(panel.mass, panel.size),
                  "stiffness": panel.hinge_stiffness, "damping": panel.hinge_damping}
        for part, value in values.items():
            out[f"spacecraft.panels[{index}].hinge_{part}"] = value
            if index == 0 or _identical(config):
                out.setdefault(f"spacecraft.panels[*].hinge_{part}", value)
    if config.panels and not _identical(config):
        for part in ("inertia", "stiffness", "damping"):
            out.pop(f"spacecraft.panels[*].hinge_{part}", None)
    return out


def _identical(config: SpacecraftConfig) -> bool:
    first = config.panels[0]
    return all((p.mass, p.size, p.hinge_stiffness, p.hinge_damping)
               == (first.mass, first.size, first.hinge_stiffness, first.hinge_damping)
               for p in config.panels)


def physical_rows(result: PhysicalResult, truth: dict[str, float] | None
                  ) -> tuple[list[dict[str, Any]], list[str]]:
    """``summary.json`` ``physical`` rows and the warnings that go with them.

    Every row is {name, value, sd, unit, truth}; a fit that did not converge or hit a bound
    adds its warnings (and each row's ``flag`` says so), so no value stands without them.
    """
    fit = result.model
    flagged = bool(fit.warnings)
    rows = []
    for name, value in fit.parameters.items():
        unit = UNITS[name.rsplit(".", 1)[-1]] if name != "inertia_xx" else UNITS["inertia_xx"]
        rows.append({"name": name, "value": value, "sd": fit.sd[name], "unit": unit,
                     "truth": None if truth is None else truth.get(name),
                     "flag": "check" if flagged else "ok"})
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
    except (ValueError, np.linalg.LinAlgError) as err:
        return PhysicalSummary([], [f"physical parameters: not identified ({err})"], None)
    rows, warnings = physical_rows(result, physical_truth(study.spacecraft) if truth else None)
    return PhysicalSummary(rows, warnings, result.model)


def physical_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Console lines: each physical parameter with its sd and 95 % interval (and truth).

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
        lines.append(f"{row['name']:<38} {row['value']:>10.5g} {row['sd']:>10.2g} "
                     f"{truth:>9}  {row['unit']}{flag}")
    return lines
