"""Run a study's automated campaign into a run folder, resumably, and summarise it.

``run_study`` is what ``satid run`` does: claim the run folder for the resolved study, replay
the experiments already in it, run the rest on the simulated spacecraft, store every experiment
and iteration as it completes, then write ``truth.json``, ``summary.json`` and the report.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from acs import certifier
from acs.attitude_hold import AttitudeHold
from identification import (
    CampaignResult,
    Experimenter,
    IterationRecord,
    ModeEstimate,
    run_campaign,
)
from identification.campaign_design import crossing_warning
from identification.loop import confirmation_warning
from identification.modes import classify_modes, mode_warnings
from identification.residuals import ResidualTests
from runs.axes import AxisPlan, axis_plans, inertia_rows, save_rates
from runs.console import verdict
from runs.experimenters.closed_loop import flight_arrays
from runs.experimenters.simulated import SimulatedSpacecraft
from runs.experimenters.testbed import (
    SimulatedTestbed,
    testbed_truth_document,
    testbed_truth_response,
)
from runs.experimenters.truth import sampled_response
from runs.physical import physical_summary
from runs.plausibility import plausibility_warnings
from runs.progress import Watched
from runs.provenance import process_seconds, provenance
from runs.report.page import write_report
from runs.store import RunFolder, exclusive
from runs.study import StudyConfig
from runs.validation import CampaignValidator, save_synthesis
from spacecraft import linear_model, modes
from spacecraft.linear import AXES, inertia_tensor

__all__ = ["RUN_SPECIFIC", "axes_verdict", "finish_summary", "logged_warnings", "match_modes",
           "nominal_response", "residual_verdicts", "run_study", "signals",
           "simulated_experimenter", "summarise", "synthesis_warnings", "timing",
           "truth_document", "without_run_specific", "zero_speed_warnings"]

RUN_SPECIFIC = ("wall_seconds", "resume_wall_seconds", "process_seconds", "provenance")
"""``summary.json`` keys that differ between two runs of the same study (times, when, how)."""


def without_run_specific(document: Any) -> Any:
    """A copy of a JSON document without its :data:`RUN_SPECIFIC` keys, at every depth.

    A multi-axis summary nests each axis's summary (with its own ``wall_seconds``) under
    ``axes``; two runs of the same study are equal once these are gone.

    Examples
    --------
    >>> without_run_specific({"iterations": 2, "wall_seconds": 1.5,
    ...                       "axes": {"y": {"iterations": 1, "wall_seconds": 0.3}},
    ...                       "rows": [{"provenance": {}, "dB": -21.0}]})
    {'iterations': 2, 'axes': {'y': {'iterations': 1}}, 'rows': [{'dB': -21.0}]}
    """
    if isinstance(document, dict):
        return {key: without_run_specific(value) for key, value in document.items()
                if key not in RUN_SPECIFIC}
    if isinstance(document, list):
        return [without_run_specific(value) for value in document]
    return document


def run_study(
    study: StudyConfig,
    out: str | Path,
    *,
    experimenter: Experimenter | None = None,
    truth: bool = True,
    log: Callable[[str], None] | None = None,
    report: bool = True,
    discard_from: int | None = None,
) -> tuple[CampaignResult, dict[str, Any]]:
    """Run (or resume) the study's campaign in the run folder ``out``.

    Parameters
    ----------
    study : StudyConfig
    out : str or Path
        Run folder; if it already holds this study's experiments they are replayed, so a
        stopped campaign finishes with the same result as an uninterrupted one.  The folder is
        held for the whole run (:func:`runs.store.exclusive`): a second process is refused.
    experimenter : Experimenter, optional
        Defaults to the study's simulated plant (``run.plant``) read by its gyro; real
        hardware is driven by a :class:`runs.experimenters.hardware.FileExperimenter`.
    truth : bool
        Score the model against the study's linear truth model (``truth.json``, truth modes).
        Off for real hardware, whose truth nobody knows.
    log : callable, optional
        Called with one line per campaign state transition, and every
        :data:`runs.progress.HEARTBEAT_SECONDS` while an experiment runs
        (:class:`runs.progress.Watched`).
    report : bool
        Write figures and ``report.html`` at the end.
    discard_from : int, optional
        First stored experiment to drop (with its iteration and every later one) before
        resuming, so that it is measured again (:meth:`runs.store.RunFolder.discard_from`).

    Returns
    -------
    (CampaignResult, dict)
        The campaign and its summary (also written to ``summary.json``).

    Examples
    --------
    One short white-noise experiment (60 s simulated) and its model:

    >>> import tempfile
    >>> study = StudyConfig.from_dict(
    ...     {"identification": {"white_noise_duration": 60.0, "max_iterations": 1}})
    >>> out = Path(tempfile.mkdtemp())
    >>> result, summary = run_study(study, out, report=False)
    >>> summary["iterations"], summary["stop_reason"], summary["experiment_seconds"]
    (1, 'iteration limit', 60.0)
    >>> [row["kind"] for row in summary["mode_errors"]]
    ['pole', 'zero']
    >>> sorted(p.name for p in out.iterdir())  # doctest: +NORMALIZE_WHITESPACE
    ['.satid.lock', 'experiments', 'iterations', 'model.json', 'physical_model.json',
     'study.toml', 'summary.json', 'truth.json']
    """
    # one BLAS thread, as a trade's workers: the same study gives the same bits whoever runs
    # it, and two threads cost 1.6x the CPU for no wall time at these sizes
    with threadpool_limits(limits=1):
        return _run_study(study, out, experimenter, truth, log, report, discard_from)


def _run_study(study: StudyConfig, out: str | Path, experimenter: Experimenter | None,
               truth: bool, log: Callable[[str], None] | None, report: bool,
               discard_from: int | None) -> tuple[CampaignResult, dict[str, Any]]:
    started = time.perf_counter()
    # the truth is checked first: a plant whose linear model is not finite is refused in its
    # own words before anything (the axes' rigidity included) is derived from it
    references = [_checked_truth(study, axis) if truth else None for axis in study.run.axes]
    plans = axis_plans(study, out)
    if experimenter is not None and len(plans) > 1:
        raise ValueError(f"run.axes: a given experimenter (hardware) drives one axis, got "
                         f"{list(study.run.axes)}; identify one axis per run")
    drivers = [experimenter if experimenter is not None else
               simulated_experimenter(study, plan.name) for plan in plans]
    if log is not None:
        drivers = [Watched(driver, log) for driver in drivers]
    folder = RunFolder(out)
    with exclusive(folder.path):
        folder.claim(study.to_toml())
        for warning in plausibility_warnings(study) if log is not None else ():
            log(f"WARNING: {warning}")  # the input is valid: the run goes on, warned
        outcomes = []
        for number, (plan, driver, reference) in enumerate(zip(plans, drivers, references,
                                                               strict=True)):
            if log is not None and len(plans) > 1:
                log(f"axis {plan.name} (wheel {plan.index}"
                    f"{', rigid: short experiments' if plan.rigid else ''})")
            for warning in plan.warnings if log is not None else ():
                log(f"WARNING: {warning}")  # also in summary.json warnings (inertia_rows)
            outcomes.append(_run_axis(study, plan, driver, reference, log, discard_from,
                                      keep_axes=study.run.axes != ("x",),
                                      started=started if number == 0 else None))
            if plan.folder != folder.path:
                RunFolder(plan.folder).write_json("summary.json", outcomes[-1][1])
        result, summary = outcomes[0]
        if len(plans) > 1:
            summary = {**summary, "axes": {plan.name: axis_summary for plan, (_, axis_summary)
                                           in zip(plans, outcomes, strict=True)}}
        if study.run.axes != ("x",):
            known = summary.get("physical", [])  # the x axis's own fit gives inertia_xx
            rows, notes = inertia_rows(study, plans, [r for r, _ in outcomes], truth, known)
            names = {row["name"] for row in known}
            summary["physical"] = [*known, *(row for row in rows if row["name"] not in names)]
            summary["warnings"] = [*summary["warnings"], *notes]
            summary["verdict"] = axes_verdict(verdict(summary), plans[0].name,
                                              summary.get("axes", {}))
        finish_summary(folder, summary, report)
    return result, summary


def axes_verdict(first: dict[str, Any], name: str, axes: dict[str, dict[str, Any]]
                 ) -> dict[str, Any]:
    """The run's verdict: the first axis's, and CHECK if any other axis's campaign is CHECK.

    Examples
    --------
    >>> ok = {"status": "ACCEPT", "reasons": ["threshold reached"]}
    >>> axes_verdict(ok, "x", {"x": {"verdict": ok},
    ...                        "y": {"verdict": {"status": "CHECK", "reasons": ["fit 5 %"]}}})
    {'status': 'CHECK', 'reasons': ['axis y: fit 5 %']}
    >>> axes_verdict(ok, "x", {"x": {"verdict": ok}, "y": {"verdict": ok}})["status"]
    'ACCEPT'
    """
    problems = [] if first["status"] == "ACCEPT" else [f"axis {name}: {r}"
                                                       for r in first["reasons"]]
    for other, axis_summary in axes.items():
        found = axis_summary.get("verdict", {"status": "CHECK", "reasons": ["no verdict"]})
        if other != name and found["status"] != "ACCEPT":
            problems += [f"axis {other}: {reason}" for reason in found["reasons"]]
    return {"status": "CHECK", "reasons": problems} if problems else first


def _run_axis(study: StudyConfig, plan: AxisPlan, experimenter: Experimenter,
              reference: dict[str, Any] | None, log: Callable[[str], None] | None,
              discard_from: int | None, keep_axes: bool, started: float | None
              ) -> tuple[CampaignResult, dict[str, Any]]:
    """One axis's campaign in its folder (resumed from its stored experiments) and summary.

    ``started`` is when the run began (the first axis's time includes the set-up), or None
    for now.
    """
    started = time.perf_counter() if started is None else started
    folder = RunFolder(plan.folder)
    folder.claim(study.to_toml())
    if discard_from is not None:
        folder.discard_from(discard_from)
    certify = validator = None
    if plan.name == "x" and (study.control.synthesize
                             or study.identification.stop == "certified"):
        certify = certifier(study.requirements(), band_hz=plan.settings.band_hz)
    if plan.name == "x" and study.control.synthesize:
        validator = CampaignValidator(study, certify)
    previous = None if discard_from is not None else _optional_summary(folder)
    recorded = folder.experiments()
    result = run_campaign(
        experimenter,
        plan.settings,
        recorded=recorded,
        on_experiment=_saver(folder, experimenter, keep_axes),
        on_iteration=folder.save_iteration,
        log=log,
        certifier=certify,
        validator=validator,
    )
    if validator is not None and validator.result is not None:
        save_synthesis(folder, validator.result, validator.validation)
    folder.save_model(result.model)
    if reference is not None:
        folder.write_json("truth.json", reference)
    compute = time.perf_counter() - started
    summary = summarise(result, reference, wall_seconds=compute)
    summary["signals"] = signals(study, plan.name)
    summary["warnings"] = [*plausibility_warnings(study), *logged_warnings(result),
                           *summary.get("warnings", []), *synthesis_warnings(result)]
    if validator is not None and validator.validation is not None:
        found = validator.validation
        summary["warnings"] += [*found.failures, *(f"truth validation: {line}"
                                                   for line in found.disagreements)]
    if plan.name == "x":
        physical = physical_summary(study, result.experiments, result.model,
                                    reference is not None)
        summary["physical"] = physical.rows
        summary["warnings"] += physical.warnings
        if physical.model is not None:
            folder.write_json("physical_model.json", json.loads(physical.model.to_json()))
    summary.update(timing(compute, previous, resumed=bool(recorded)))
    summary["verdict"] = verdict(summary)
    summary["provenance"] = provenance()
    return result, summary


def finish_summary(folder: RunFolder, summary: dict[str, Any], report: bool) -> None:
    """Write ``summary.json``, the report when asked, then ``process_seconds`` into the summary.

    ``summary.json`` is complete before the report is drawn (the report reads it) and is
    written again, atomically, with the process's time including the report.
    """
    folder.write_json("summary.json", summary)
    if report:
        write_report(folder.path)
    summary["process_seconds"] = process_seconds()
    folder.write_json("summary.json", summary)


def timing(compute_seconds: float, previous: dict[str, Any] | None, resumed: bool
           ) -> dict[str, float | None]:
    """The wall-time keys of ``summary.json`` (all in seconds).

    ``wall_seconds``
        Computing the campaign: from claiming the run folder to the summary, without the
        interpreter's start-up, imports and the report.  A rerun into a folder whose campaign
        had finished (it only replays) keeps the time of the run that finished it.
    ``resume_wall_seconds``
        The same span of this process when it resumed or replayed a folder that held
        experiments, else ``None``.
    ``process_seconds``
        The whole process up to the end of the report (start-up and imports included); set by
        :func:`finish_summary`, ``None`` until then.

    Examples
    --------
    >>> timing(12.0, None, resumed=False)
    {'wall_seconds': 12.0, 'resume_wall_seconds': None, 'process_seconds': None}
    >>> timing(0.2, {"wall_seconds": 12.0}, resumed=True)
    {'wall_seconds': 12.0, 'resume_wall_seconds': 0.2, 'process_seconds': None}
    """
    first = (previous or {}).get("wall_seconds")
    kept = first if resumed and isinstance(first, int | float) else compute_seconds
    return {"wall_seconds": float(kept),
            "resume_wall_seconds": compute_seconds if resumed else None, "process_seconds": None}


def _optional_summary(folder: RunFolder) -> dict[str, Any] | None:
    """The folder's ``summary.json`` (of a campaign that finished before), if it can be read."""
    try:
        found = folder.read_json("summary.json")
    except (OSError, ValueError):
        return None
    return found if isinstance(found, dict) else None


def _saver(folder: RunFolder, experimenter: Experimenter, keep_axes: bool
           ) -> Callable[[int, Any, Any], None]:
    """Store each new experiment, its flight record when the plant flew a closed loop, and
    (``keep_axes``) its three gyro axes and wheel torques, those before the experiment so that
    a stored experiment always has them."""
    def save(index: int, excitation: Any, experiment: Any) -> None:
        record = getattr(experimenter, "last_axes", None)
        if keep_axes and record is not None:
            save_rates(folder, index, record)
        folder.save_experiment(index, excitation, experiment)
        flight = getattr(experimenter, "last_flight", None)
        if flight is not None:
            folder.save_flight(index, flight_arrays(flight))
    return save


def logged_warnings(result: CampaignResult) -> list[str]:
    """The log's WARNING lines about the experiments: a designed one that takes the wheel
    across zero speed, named by its iteration (the final model's warnings are the summary's
    own; an earlier model's, superseded, stay in its ``iterations/NN.json``).

    Examples
    --------
    >>> from identification import CampaignSettings, Excitation, Experiment
    >>> from identification.campaign_fit import evaluate_iteration
    >>> from dataclasses import replace
    >>> u = np.random.default_rng(1).standard_normal(400)
    >>> y = np.concatenate([[0.0], u[:-1]])
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, band_hz=(0.5, 5.0), max_iterations=1)
    >>> record = evaluate_iteration(1, Excitation(u, 0.05, "white", (0.5, 5.0)),
    ...                             [Experiment(u, y, 0.05)], settings)
    >>> crossed = replace(record, design_crosses_zero=True)
    >>> logged_warnings(CampaignResult(settings, (crossed,), False, "iteration limit", ()))
    ... # doctest: +ELLIPSIS
    ['iteration 1: the designed white takes the wheel across zero speed (bias momentum ...']
    """
    return [f"iteration {record.index}: "
            f"{crossing_warning(record.excitation.kind, result.settings.bias_momentum)}"
            for record in result.iterations if record.design_crosses_zero]


def synthesis_warnings(result: CampaignResult) -> list[str]:
    """``summary.json`` warnings of a campaign whose final controller is not certified.

    Examples
    --------
    >>> synthesis_warnings(CampaignResult(None, (), False, "iteration limit", ()))
    []
    """
    certification = result.certification
    if certification is None or certification.certified:
        return []
    return [f"controller not certified: {reason}" for reason in certification.reasons]


def _checked_truth(study: StudyConfig, axis: str = "x") -> dict[str, Any]:
    """The truth document, computed before anything runs; a plant it fails on is refused."""
    try:
        with np.errstate(all="ignore"):
            reference = truth_document(study, axis=axis)
        finite = all(np.all(np.isfinite(np.asarray(reference[key], dtype=float)))
                     for key in ("f_hz", "re", "im"))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
        finite, reason = False, f" ({err})"
    else:
        reason = ""
    if not finite:
        raise ValueError(f"{study.run.plant}: the linearised model of this plant is not finite"
                         f"{reason}: check its masses, sizes, stiffness and damping for extreme "
                         f"values (e.g. {study.run.plant}.bus.mass)"
                         if study.run.plant == "spacecraft" else
                         f"testbed: the linearised model of this plant is not finite{reason}: "
                         "check its masses, sizes, stiffness and damping for extreme values")
    return reference


def signals(study: StudyConfig, axis: str = "x") -> dict[str, str]:
    """Names and units of the campaign's input and output, for tables and figure labels.

    Examples
    --------
    >>> signals(StudyConfig())["input_unit"]
    'N m'
    >>> signals(StudyConfig(), "y")["output_name"]
    'gyro y delta angle'
    """
    if study.run.plant == "testbed":
        return {"input_name": "wheel speed command", "input_unit": "rad/s",
                "output_name": "gyro integrated angle", "output_unit": "rad"}
    return {"input_name": f"{axis}-wheel torque command", "input_unit": "N m",
            "output_name": f"gyro {axis} delta angle", "output_unit": "rad"}


def simulated_experimenter(study: StudyConfig, axis: str = "x") -> Experimenter:
    """The study's simulated plant (``run.plant``) read by its gyro, seeded by ``run.seed``.

    On the spacecraft, ``axis``'s wheel carries the excitation; in closed loop the three-axis
    attitude hold (:class:`acs.AttitudeHold`, each axis's gain from its inertia) flies it.

    Examples
    --------
    >>> type(simulated_experimenter(StudyConfig())).__name__
    'SimulatedSpacecraft'
    >>> testbed = StudyConfig.from_dict({"run": {"plant": "testbed"}, "gyro": {"output_rate": 20}})
    >>> type(simulated_experimenter(testbed)).__name__
    'SimulatedTestbed'
    """
    if study.run.plant == "testbed":
        return SimulatedTestbed(study.testbed, study.gyro, study.run.seed)
    controller = None
    if study.run.closed_loop:
        inertia = np.diag(inertia_tensor(study.spacecraft))
        controller = AttitudeHold(tuple(float(j) for j in inertia),
                                  study.run.controller_bandwidth_hz, study.run.controller_damping)
    return SimulatedSpacecraft(study.spacecraft, study.gyro, study.run.seed,
                               axis=AXES.index(axis), controller=controller,
                               star_tracker=study.star_tracker,
                               attitude_determination=study.run.attitude_determination,
                               disturbances=study.disturbances)


def truth_document(study: StudyConfig, points: int = 600, axis: str = "x") -> dict[str, Any]:
    """The truth for the report: plant linear model x gyro, sampled, and its flexible modes.

    On the spacecraft, about ``axis`` (its wheel's torque to the bus rate about it).

    Examples
    --------
    >>> doc = truth_document(StudyConfig(), points=4)
    >>> sorted(doc), len(doc["f_hz"])
    (['description', 'f_hz', 'im', 'modes', 're'], 4)
    >>> [(m["kind"], round(m["frequency_hz"], 2)) for m in doc["modes"]]
    [('pole', 1.44), ('zero', 0.8)]
    """
    if study.run.plant == "testbed":
        return testbed_truth_document(study.testbed, study.gyro, study.identification.band_hz,
                                      points)
    period = study.spacecraft.control_period
    f_hz = np.geomspace(study.identification.band_hz[0] / 5.0, 0.99 * 0.5 / period, points)
    plant = linear_model(study.spacecraft, axis=axis)
    response = _spacecraft_response(study, plant)(f_hz)
    return {
        "description": f"Exudyn model linearised about rest ({axis}-wheel torque to bus "
                       f"{axis}-rate), sampled through the gyro's filter and delta-angle "
                       "accumulation",
        "f_hz": f_hz,
        "re": response.real,
        "im": response.imag,
        "modes": [{"kind": m.kind, "frequency_hz": m.frequency_hz, "damping": m.damping,
                   "frequency_sd_hz": 0.0, "damping_sd": 0.0} for m in modes(plant)],
    }


def nominal_response(study: StudyConfig) -> Callable[[np.ndarray], np.ndarray]:
    """The response the study's linear plant model predicts from ``u`` to the campaign's ``y``.

    ``response(f_hz)`` gives the complex response at frequencies 0 < f < 1 / (2 T): the
    spacecraft's held torque to gyro delta angle (:func:`runs.experimenters.truth.
    sampled_response`), or the testbed's speed command to gyro angle
    (:func:`runs.experimenters.testbed.testbed_truth_response`).  A hardware reply is checked
    against it (:mod:`runs.experimenters.plausibility`).

    Examples
    --------
    >>> response = nominal_response(StudyConfig())
    >>> f = np.array([0.01])  # the rigid body: -T / (J s) per sample
    >>> g = response(f)[0]
    >>> bool(abs(abs(g) * 0.5722 * 2 * np.pi * 0.01 / 0.05 - 1) < 0.01)
    True
    """
    if study.run.plant == "testbed":
        return lambda f_hz: testbed_truth_response(study.testbed, study.gyro, f_hz)
    return _spacecraft_response(study, linear_model(study.spacecraft))


def _spacecraft_response(study: StudyConfig, plant: Any) -> Callable[[np.ndarray], np.ndarray]:
    period = study.spacecraft.control_period
    return lambda f_hz: sampled_response(plant, study.gyro, period, f_hz)


def match_modes(identified: list[ModeEstimate], truth: list[dict[str, Any]]
                ) -> list[dict[str, Any]]:
    """Pair each truth mode with the identified mode of the same kind nearest in log frequency.

    Examples
    --------
    >>> found = [ModeEstimate("pole", 1.01, 0.02, 0.001, 0.001),
    ...          ModeEstimate("pole", 7.0, 0.3, 0.1, 0.1)]
    >>> match_modes(found, [{"kind": "pole", "frequency_hz": 1.0, "damping": 0.01}])[0][
    ...     "error_percent"]
    1.0
    """
    rows = []
    for mode in truth:
        candidates = [m for m in identified if m.kind == mode["kind"]]
        if not candidates:
            rows.append({"kind": mode["kind"], "truth_hz": mode["frequency_hz"],
                         "identified_hz": None, "error_percent": None,
                         "truth_damping": mode["damping"], "identified_damping": None})
            continue
        best = min(candidates,
                   key=lambda m: abs(math.log(m.frequency_hz / mode["frequency_hz"])))
        rows.append({
            "kind": mode["kind"],
            "truth_hz": mode["frequency_hz"],
            "identified_hz": best.frequency_hz,
            "identified_sd_hz": best.frequency_sd_hz,
            "error_percent": round(100.0 * (best.frequency_hz / mode["frequency_hz"] - 1.0), 6),
            "truth_damping": mode["damping"],
            "identified_damping": best.damping,
            "identified_damping_sd": best.damping_sd,
        })
    return rows


def summarise(result: CampaignResult, truth: dict[str, Any] | None, wall_seconds: float
              ) -> dict[str, Any]:
    """The ``summary.json`` document of a campaign (its keys: docs/formats.md#summaryjson).

    Examples
    --------
    The summary of one iteration on a hand-made first-order record (no truth to score):

    >>> from identification import CampaignSettings, Excitation, Experiment
    >>> from identification.campaign_fit import evaluate_iteration
    >>> rng = np.random.default_rng(1)
    >>> u = rng.standard_normal(500)
    >>> y = np.zeros(500)
    >>> for k in range(1, 500):
    ...     y[k] = 0.9 * y[k - 1] + u[k - 1]
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, nk=1, band_hz=(0.5, 5.0), dt=0.05,
    ...                             max_iterations=1, order_selection="fixed")
    >>> excitation = Excitation(u, 0.05, "white", (0.5, 5.0))
    >>> record = evaluate_iteration(1, excitation, [Experiment(u, y, 0.05)], settings)
    >>> result = CampaignResult(settings, (record,), False, "iteration limit", ())
    >>> summary = summarise(result, None, wall_seconds=1.0)
    >>> summary["iterations"], summary["experiment_seconds"], summary["orders"]
    (1, 25.0, {'na': 1, 'nb': 1, 'nc': 0, 'nk': 1})
    >>> summary["modes"], summary["mode_errors"], summary["per_iteration"][0]["kind"]
    ([], [], 'white')
    >>> summary["structure"], summary["real_poles"][0]["kind"], summary["warnings"]
    ('armax', 'real', [])
    """
    final = result.iterations[-1]
    classified = classify_modes(result.model, result.settings.band_hz)
    physical = [c.mode for c in classified if c.mode_class == "physical"]
    truth_modes = truth["modes"] if truth else []
    return {
        "iterations": len(result.iterations),
        "experiment_seconds": result.experiment_seconds,
        "reached_threshold": result.reached_threshold,
        "stop_reason": result.stop_reason,
        "max_weighted_uncertainty_db": final.max_weighted_db,
        "worst_frequency_hz": final.worst_frequency_hz,
        "threshold_db": result.settings.threshold_db,
        "band_hz": list(result.settings.band_hz),
        "structure": result.model.STRUCTURE,
        "noise_integrator": result.model.integrator,
        "orders": result.model.orders,
        "stable": result.model.is_stable,
        "converged": result.model.converged,
        "real_poles": [vars(p) for p in result.model.real_poles()],
        "warnings": [*final.warnings, *zero_speed_warnings(result),
                     *mode_warnings(classified),
                     *filter(None, [confirmation_warning(result)])],
        "modes": [c.summary_entry() for c in classified],  # each with its class
        "truth_modes": truth_modes,
        "mode_errors": match_modes(physical, truth_modes),  # the physical modes scored
        "per_iteration": [{"index": r.index, "kind": r.excitation.kind,
                           "band_hz": list(r.excitation.band_hz),
                           "duration": r.excitation.duration,
                           "max_weighted_db": r.max_weighted_db,
                           "rms_error_all": r.rms_error_all} for r in result.iterations],
        "reduced_order": result.reduced.order if result.reduced is not None else None,
        "fit_percent": result.model.fit_percent,
        "residual_tests": residual_verdicts(final.residuals, _whiteness_binds(final)),
        "certification": None if result.certification is None else {
            "certified": result.certification.certified,
            "robust_stability_index": result.certification.robust_index,
            "reasons": list(result.certification.reasons)},
        "wall_seconds": wall_seconds,
    }


def zero_speed_warnings(result: CampaignResult) -> list[str]:
    """One warning per experiment whose excited wheel crossed zero speed (friction distorts it).

    Read from the simulated experimenter's ``wheel_zero_crossings`` (records without it, from
    hardware or older run folders, give none).

    Examples
    --------
    >>> from identification import CampaignSettings, Excitation, Experiment
    >>> from identification.campaign_fit import evaluate_iteration
    >>> u = np.random.default_rng(1).standard_normal(400)
    >>> y = np.concatenate([[0.0], u[:-1]])
    >>> settings = CampaignSettings(na=1, nb=1, nc=0, band_hz=(0.5, 5.0), max_iterations=1)
    >>> crossing = Experiment(u, y, 0.05, metadata={"wheel_zero_crossings": 3})
    >>> record = evaluate_iteration(1, Excitation(u, 0.05, "white", (0.5, 5.0)), [crossing],
    ...                             settings)
    >>> zero_speed_warnings(CampaignResult(settings, (record,), False, "iteration limit", ()))
    ['wheel 0 crosses zero speed in experiment 1 (3 times): friction is nonlinear there; \
set spacecraft.wheels[0].initial_speed (a bias speed)']
    """
    warnings = []
    for number, experiment in enumerate(result.experiments, start=1):
        count = int(experiment.metadata.get("wheel_zero_crossings", 0))
        if count:
            warnings.append(f"wheel 0 crosses zero speed in experiment {number} ({count} "
                            "times): friction is nonlinear there; set "
                            "spacecraft.wheels[0].initial_speed (a bias speed)")
    return warnings


def _whiteness_binds(record: IterationRecord) -> bool:
    """Whether the record's whiteness check bound its model (not advisory,
    :func:`identification.validity.whiteness_binds`); a record without a gate: yes."""
    checks = record.validation.checks if record.validation is not None else ()
    return not any(c.name == "whiteness" and c.advisory for c in checks)


def residual_verdicts(tests: ResidualTests, binds: bool = True) -> dict[str, Any]:
    """The verdicts of the final residual tests, for ``summary.json`` and the console;
    ``whiteness_binds`` is ``binds``, whether failing whiteness fails the model
    (:func:`identification.validity.whiteness_binds`).

    Examples
    --------
    >>> from identification.residuals import residual_tests
    >>> from identification import ArmaxModel, Experiment
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(2000), rng.standard_normal(2000)
    >>> model = ArmaxModel.from_polynomials([1.0], [0.0, 1.0], [1.0], dt=1.0)
    >>> y = np.concatenate([[0.0], u[:-1]]) + e
    >>> verdicts = residual_verdicts(residual_tests(model, [Experiment(u, y, 1.0)]))
    >>> verdicts["passed"], sorted(verdicts)  # doctest: +NORMALIZE_WHITESPACE
    (True, ['alpha', 'autocorrelation_passed', 'independence_passed', 'ljung_box_p_value',
            'passed', 'whiteness_binds', 'whiteness_passed'])
    """
    return {"passed": bool(tests.passed), "whiteness_passed": bool(tests.whiteness_passed),
            "whiteness_binds": bool(binds),
            "autocorrelation_passed": bool(tests.autocorrelation_passed),
            "independence_passed": bool(tests.independence_passed),
            "ljung_box_p_value": float(tests.ljung_box_p_value), "alpha": float(tests.alpha)}
