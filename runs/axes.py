"""The axes of a campaign (``[run] axes``): each axis's wheel, folder and experiment lengths.

A study identifies its axes in turn, each with its own wheel (x: ``wheels[0]``, y: ``[1]``,
z: ``[2]``), the same validated stop and that wheel's limits.  Run-folder layout: the first
axis keeps the run folder's own files exactly as a one-axis run (``experiments/``,
``iterations/``, ``model.json``, ``truth.json``, ``summary.json``'s keys); every further axis
has the same files in ``axes/<name>/``.  A run of more than the x axis alone also keeps, per
experiment, the gyro's three axes and the three wheels' applied torques in ``rates/NN.npz``
of that axis's folder: the off-axis responses that carry the products of inertia
(:mod:`runs.inertia`).

A rigid axis (no wing couples to it, by the known geometry: the default panels hinge about
x, so y and z are rigid to first order) needs only short experiments and a small
model: every experiment lasts the shortest record the band allows (``MIN_PERIODS`` periods of
its lower edge) and the structure search starts at the order of the gyro's delta-angle span
(:func:`rigid_settings`).  Not at a fixed integrator: the other wheels' bias momentum ``h``
turns a rigid axis into a gyroscopic pair (with the x wheel's ``h_x``, y and z at ``h_x /
sqrt(J_yy J_zz)``, 0.0087 Hz on the default spacecraft: ``-P_yy s / (s^2 + w^2)`` from the y
torque, two poles and a zero at DC), and the G364's delta-angle noise is coloured (its paired
filter correlates neighbouring outputs by 0.40); one integrator with a first-order noise model
held neither and never passed the whiteness check.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gyro import GyroConfig
from gyro.config import INTERNAL_RATE
from gyro.response import delta_angle_weights
from identification import CampaignResult, CampaignSettings
from identification.excitation import MIN_PERIODS
from runs.inertia import ENTRIES, RigidRecord, estimate_inertia, noise_autocovariance
from runs.store import RunFolder, atomic_write
from runs.study import StudyConfig
from spacecraft import linear_model
from spacecraft.linear import AXES, inertia_tensor

__all__ = ["AxisPlan", "axis_plans", "inertia_rows", "is_rigid", "load_rates", "rigid_asymptote",
           "rigid_inertia_rows", "rigid_settings", "save_rates"]


_PLACEHOLDER_STIFFNESS = 1.0
_PLACEHOLDER_DAMPING = 0.01
"""Hinge stiffness [N m/rad] and damping [N m s/rad] that :func:`is_rigid` puts on every
panel: any positive values give the same coupling, which the geometry alone decides."""


@dataclass(frozen=True)
class AxisPlan:
    """One axis of a campaign.

    Attributes
    ----------
    name : str
        ``"x"``, ``"y"`` or ``"z"``.
    index : int
        Its wheel and gyro axis (0, 1, 2).
    folder : Path
        Where its records go: the run folder for the first axis, ``axes/<name>/`` otherwise.
    rigid : bool
        No wing couples to the axis (:func:`is_rigid`): short experiments, small model.
    settings : CampaignSettings
        The campaign's settings on this axis (``stop = "certified"`` is the x axis's: the
        controller synthesis is about x, so the other axes stop at the threshold).
    warnings : tuple of str
        What the axis does differently from the study's words (a rigid axis's ``max_order``
        lowered to what its short records support), one line each, for the run's log and
        ``summary.json`` ``warnings``.
    """

    name: str
    index: int
    folder: Path
    rigid: bool
    settings: CampaignSettings
    warnings: tuple[str, ...] = ()


def is_rigid(study: StudyConfig, axis: str) -> bool:
    """Whether no wing couples to rotation about ``axis``, whatever its hinge's stiffness.

    The decision reads only what a campaign knows before it has data: the spacecraft's
    geometry and masses (the hinge axes and positions, the panels' mass and size), never the
    hinge stiffness and damping, which the campaign is there to identify (in a dispersion
    trade they are the drawn truth).  It is the order of the axis's minimal linear model
    with every hinge set to a placeholder stiffness and damping: one state (the rigid body's
    rate) when no flap is controllable and observable from that axis's wheel and gyro.  An
    axis a wing couples to is flexible even if that wing's mode turned out to lie out of the
    band: the campaign then only runs longer experiments than needed.

    Examples
    --------
    >>> study = StudyConfig()
    >>> [is_rigid(study, axis) for axis in ("x", "y", "z")]
    [False, True, True]
    """
    if study.run.plant != "spacecraft":
        return False
    config = study.spacecraft
    placeholder = replace(config, panels=tuple(
        replace(panel, hinge_stiffness=_PLACEHOLDER_STIFFNESS,
                hinge_damping=_PLACEHOLDER_DAMPING) for panel in config.panels))
    return linear_model(placeholder, axis=axis).nstates == 1


def rigid_settings(settings: CampaignSettings, gyro: GyroConfig) -> CampaignSettings:
    """The settings of a rigid axis: shortest experiments, the structure search started small.

    Every experiment lasts ``MIN_PERIODS`` periods of the band's lower edge (dwells too: the
    flexible axis's ``adaptive_duration`` sizing is off, a rigid body's few parameters
    settle on short records; with it, 4 % of the rigid experiments of the physical
    benchmark's draws ran 63-600 s).  The orders are
    chosen by the BIC structure search (:func:`identification.search_structure`) of the
    study's structures, started at the control periods the gyro's delta-angle weights span
    plus the hold's one (the numerator a rigid body needs) and growing only while the
    validation gate fails; whatever orders the study fixes are the flexible axis's.  The
    study's ``max_order`` is kept up to the automatic limit (``max_order = 0``: what the short
    record supports, at most ``AUTO_MAX_ORDER``), so one the record cannot support is lowered,
    not refused (:func:`axis_plans` says so in the axis's :attr:`AxisPlan.warnings`).

    Examples
    --------
    >>> s = rigid_settings(StudyConfig().campaign_settings("y"), GyroConfig())
    >>> s.order_selection, s.start_order(), s.white_noise_duration, s.experiment_duration
    ('auto', 4, 60.0, 60.0)
    >>> s.adaptive_duration
    False
    """
    shortest = MIN_PERIODS / settings.band_hz[0]
    steps = round(settings.dt * INTERNAL_RATE)
    span = math.ceil(len(delta_angle_weights(gyro)) / steps) + 1
    short = replace(settings, order_selection="auto", criterion="bic", max_order=0,
                    na=span, nb=span, nc=span, nd=span, nf=span,
                    white_noise_duration=shortest, chirp_duration=shortest,
                    experiment_duration=shortest, adaptive_duration=False,
                    max_experiment_duration=max(shortest, settings.max_experiment_duration))
    if settings.max_order:
        short = replace(short, max_order=min(settings.max_order, short.largest_order()))
    return short


def axis_plans(study: StudyConfig, out: str | Path) -> list[AxisPlan]:
    """The study's axes in order, each with its folder, rigidity and settings.

    Examples
    --------
    >>> study = StudyConfig.from_dict({"run": {"axes": ["x", "z"]}})
    >>> [(p.name, p.index, str(p.folder), p.rigid) for p in axis_plans(study, "run")]
    [('x', 0, 'run', False), ('z', 2, 'run/axes/z', True)]
    """
    plans = []
    for number, name in enumerate(study.run.axes):
        rigid = is_rigid(study, name)
        settings = study.campaign_settings(name)
        if name != "x":  # the certified stop synthesises the x-axis controller
            settings = replace(settings, stop="threshold")
        used = rigid_settings(settings, study.gyro) if rigid else settings
        warnings = ()
        if rigid and settings.max_order > used.max_order:
            warnings = (f"identification.max_order = {settings.max_order} is more than axis "
                        f"{name}'s rigid-axis records of {used.experiment_duration:g} s "
                        f"support: max_order = {used.max_order} is used on that axis",)
        plans.append(AxisPlan(
            name=name, index=AXES.index(name), rigid=rigid,
            folder=Path(out) if number == 0 else Path(out) / "axes" / name,
            settings=used, warnings=warnings))
    return plans


def save_rates(folder: RunFolder, index: int, record: dict[str, np.ndarray]) -> None:
    """Store an experiment's three gyro axes, wheel torques and momenta as ``rates/NN.npz``.

    Examples
    --------
    >>> import tempfile
    >>> folder = RunFolder(tempfile.mkdtemp())
    >>> zeros = np.zeros((2, 3))
    >>> save_rates(folder, 1, {"delta_angle": zeros, "applied_torque": zeros,
    ...                        "wheel_momentum": zeros})
    >>> [r.delta_angle.shape for r in load_rates(folder)]
    [(2, 3)]
    """
    buffer = io.BytesIO()
    np.savez(buffer, **{name: record[name] for name in ("delta_angle", "applied_torque",
                                                        "wheel_momentum")})
    atomic_write(folder.path / "rates" / f"{index:02d}.npz", buffer.getvalue())


def load_rates(folder: RunFolder) -> list[RigidRecord]:
    """The stored three-axis records of a folder's experiments 1, 2, ... (to the first gap)."""
    found = []
    for index in range(1, 1000):
        path = folder.path / "rates" / f"{index:02d}.npz"
        if not path.exists():
            break
        with np.load(path) as data:
            found.append(RigidRecord(data["delta_angle"], data["applied_torque"],
                                     data["wheel_momentum"]))
    return found


def inertia_rows(study: StudyConfig, plans: list[AxisPlan], results: list[CampaignResult],
                 truth: bool, known: Sequence[dict[str, Any]] = ()
                 ) -> tuple[list[dict[str, Any]], list[str]]:
    """``summary.json`` ``physical`` rows of the inertia from the rigid axes, and the rigid
    axes' warnings.

    The stored three-axis records of every rigid axis's folder (:func:`load_rates`) go to
    :func:`rigid_inertia_rows`, with the x axis's campaign model, when x was identified, as
    the fallback for ``P_xx``; the warnings are each rigid axis's own (:attr:`AxisPlan.
    warnings`: a ``max_order`` lowered) and the fit's.

    Examples
    --------
    >>> rows, notes = inertia_rows(StudyConfig(), [], [], truth=True)
    >>> rows, notes
    ([], [])
    """
    rigid = [plan for plan in plans if plan.rigid]
    if not rigid:
        return [], []
    records = [record for plan in rigid for record in load_rates(RunFolder(plan.folder))]
    x_model = next((result.model for plan, result in zip(plans, results, strict=True)
                    if plan.name == "x"), None)
    rows, notes = rigid_inertia_rows(study, records, {plan.index for plan in rigid}, truth,
                                     known, x_model)
    return rows, [*(warning for plan in rigid for warning in plan.warnings), *notes]


def rigid_inertia_rows(study: StudyConfig, records: Sequence[RigidRecord], excited: set[int],
                       truth: bool, known: Sequence[dict[str, Any]] = (),
                       x_model: Any = None) -> tuple[list[dict[str, Any]], list[str]]:
    """The inertia rows of rigid-axis records (:func:`runs.inertia.estimate_inertia`), and
    warnings.

    With rigid y and z axes (``excited`` holds 1 and 2; and x rigid too, or identified for
    its own inertia) the whole tensor is resolved: ``inertia_yy``, ``inertia_zz``, the
    products ``inertia_xy``, ``inertia_xz``, ``inertia_yz`` (and ``inertia_xx`` when x is
    rigid), with ``P_xx = 1 / J_xx`` of a flexible x axis held at the x axis's own estimate:
    its grey-box ``inertia_xx`` among the ``known`` rows (so a run has one estimator of
    ``J_xx``), or, when the grey-box fit gave none, the x campaign's model ``x_model`` at the
    band's lower edge (:func:`rigid_asymptote`).  ``P_xx`` enters the products to first order
    and the diagonal only through the products; a flagged ``inertia_xx`` flags every row.
    With fewer rigid axes only their diagonal entries ``1 / P_aa`` are reported, the products
    left unresolved (a warning says so).

    Examples
    --------
    Two noiseless 60 s records of a rigid body, its y and z wheels driven in turn, ``P_xx``
    held at a known ``inertia_xx`` (the nominal one; the rows' truth is the study's):

    >>> from runs.experimenters.truth import sampled_output
    >>> study = StudyConfig.from_dict({"gyro": {"preset": "ideal"}})
    >>> J = inertia_tensor(study.spacecraft)
    >>> body = linear_model(study.spacecraft, axis="y")  # -1 / (J_yy s): scaled per entry
    >>> rng = np.random.default_rng(0)
    >>> records = []
    >>> for axis in (1, 2):
    ...     u = np.zeros((1200, 3))
    ...     u[:, axis] = 1e-4 * rng.standard_normal(1200)
    ...     unit = [sampled_output(body, study.gyro, 0.05, u[:, j]) * J[1, 1] for j in range(3)]
    ...     y = np.column_stack([sum(np.linalg.inv(J)[i, j] * unit[j] for j in range(3))
    ...                          for i in range(3)])
    ...     records.append(RigidRecord(y + 1e-12 * rng.standard_normal(y.shape), u,
    ...                                np.zeros((1200, 3))))
    >>> known = [{"name": "inertia_xx", "value": J[0, 0], "sd": 1e-4, "flag": "ok"}]
    >>> rows, notes = rigid_inertia_rows(study, records, {1, 2}, True, known)
    >>> [(r["name"], round(r["value"] / r["truth"], 6)) for r in rows[:2]], notes
    ([('inertia_yy', 1.0), ('inertia_zz', 1.0)], [])
    """
    nominal = np.linalg.inv(inertia_tensor(study.spacecraft))
    fixed = {f"{AXES[i]}{AXES[j]}": (float(nominal[i, j]), 0.0) for i, j in ENTRIES
             if i not in excited and j not in excited}
    notes, inherited = [], False
    grey = next((row for row in known if row["name"] == "inertia_xx"), None)
    if "xx" in fixed and grey is not None:
        inertia, sd = grey["value"], grey["sd"]
        fixed["xx"] = (1.0 / inertia, sd / inertia**2)
        inherited = grey.get("flag", "ok") != "ok"
    elif "xx" in fixed and x_model is not None:
        inertia, sd = rigid_asymptote(x_model, study.identification.band_hz[0])
        fixed["xx"] = (1.0 / inertia, sd / inertia**2)
    elif "xx" in fixed:
        notes.append("inertia: x not identified; P_xx held at the study's nominal "
                     f"1 / {1.0 / fixed['xx'][0]:.4g} kg m^2")
    fit = estimate_inertia(records, study.gyro, study.control_period, fixed)
    if inherited:
        notes.append("inertia: P_xx is held at the x axis's flagged grey-box inertia_xx "
                     "(see its warnings)")
    if not fit.converged:
        notes.append("inertia: the fit did not converge; its values are not reliable")
    if noise_autocovariance(study.gyro, 1)[0] > 0 and not 0.5 < fit.noise_scale < 2.0:
        notes.append(f"inertia: the residuals' variance is {fit.noise_scale:.3g} times the "
                     "configured gyro's noise: check [gyro] (the sd is scaled by it)")
    exact = inertia_tensor(study.spacecraft) if truth else None
    whole = {1, 2} <= excited
    # never a value without its fit's flag; a P_xx held at the study's value (in a trade, the
    # drawn truth) flags the rows too
    flag = "ok" if not notes else "check"
    rows = []
    for k, (i, j) in enumerate(ENTRIES):
        name = f"{AXES[i]}{AXES[j]}"
        if whole and name in fit.identified:
            value, sd = fit.tensor[i, j], fit.sd[k]
        elif not whole and i == j and i in excited:
            p, p_sd = fit.inverse[i, i], math.sqrt(fit.inverse_covariance[k, k])
            value, sd = 1.0 / p, p_sd / p**2
        else:
            continue
        rows.append({"name": f"inertia_{name}", "value": float(value), "sd": float(sd),
                     "unit": "kg m^2", "flag": flag,
                     "truth": None if exact is None else float(exact[i, j])})
    if not whole:
        notes.append("inertia: products of inertia need rigid y and z axes ([run] axes = "
                     "['x', 'y', 'z']); the diagonal entries given are 1 / (J^-1)_aa")
    return rows, notes


def rigid_asymptote(model: Any, f_hz: float) -> tuple[float, float]:
    """Rigid-body inertia [kg m^2] and its sd from a delta-angle model's low-frequency gain.

    At low frequency the held torque to delta-angle response is ``T / (J j 2 pi f)`` in
    magnitude, so ``J = T / (2 pi f |G|)``; its sd follows from ``sigma_G / |G|``.  Below a
    flexible axis's modes this is the rigid inertia to ``(f / f_mode)^2``.

    Examples
    --------
    >>> from identification import ArmaxModel
    >>> body = ArmaxModel.from_polynomials([1.0, -1.0], [0.0, 0.05 * 0.05 / 0.5], [1.0], 0.05)
    >>> round(rigid_asymptote(body, 0.001)[0], 4)
    0.5
    """
    g, sigma = model.frequency_response_uncertainty([f_hz])
    inertia = model.dt / (2.0 * math.pi * f_hz * abs(g[0]))
    return float(inertia), float(inertia * sigma[0] / abs(g[0]))
