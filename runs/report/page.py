"""The campaign report: ``figures/*.png`` and ``report.html``, rebuilt from a run folder alone.

Everything is read from the folder (``study.toml``, ``experiments/``, ``iterations/`` and, when
present, ``summary.json`` and ``truth.json``), so a report can be rebuilt at any time, also of
an interrupted campaign.  Without ``truth.json`` (identification from measured data) the truth
curve and the truth columns are left out; without ``summary.json`` the summary is taken from
the iteration documents and the band and threshold from ``study.toml``.

Signal names and units (every label, caption and table that names a signal or unit) come
from ``summary.json``'s ``signals`` (``input_name``, ``input_unit``, ``output_name``,
``output_unit``); without them the report says "input" and "output" and claims no unit
(:data:`runs.report.figures.GENERIC_SIGNALS`).  The ETFE points of the Bode diagram are estimated
from all experiments together (their spectra pooled), left out when the folder holds none.

The page is self-contained, so it can be mailed or attached to a review on its own: inline CSS,
figures embedded as base64 PNG ``data:`` URIs (the same PNGs are also in ``figures/``), no
scripts, every text escaped.  Every file is written atomically (:func:`runs.store.atomic_write`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from identification.data import Experiment
from identification.etfe import EtfeResult, etfe
from identification.model import PolynomialModel
from identification.modes import MODE_CLASS_LABELS, classify_modes
from identification.settings import CampaignSettings
from runs.console import recorded_verdict
from runs.report import attitude, design, figures, physical, synthesis
from runs.report.figures import GENERIC_SIGNALS, Signals
from runs.report.html import (
    PAGE_CSS,
    Cell,
    embedded_png,
    escape,
    html_table,
    number_text,
    save_png,
)
from runs.report.iterations import drawn_for
from runs.store import RunFolder, atomic_write
from runs.study import folder_study

__all__ = ["ONE_ITERATION_NOTE", "RunContents", "figure_plan", "provenance_block", "read_run",
           "render_html", "verdict_block", "write_report"]

@dataclass(frozen=True, eq=False)
class RunContents:
    """What a report is built from, as read from a run folder.

    Attributes
    ----------
    folder : RunFolder
    study_text : str
        The resolved study (``study.toml``).
    iterations : list of dict
        Iteration documents, in order (at least one).
    experiments : list of Experiment
        The experiments of those iterations, in order (may be empty).
    kinds : list of dict
        Their stored excitation facts (``kind``, ``band_hz``, ...).
    summary, truth : dict or None
        ``summary.json`` and ``truth.json``, when present.
    band_hz : (float, float)
        Band of interest [Hz].
    threshold_db : float
        Stop threshold [dB].
    model : PolynomialModel
        The final iteration's model.
    signals : Signals
        Names and units of input and output (generic when ``summary.json`` records none).

    Examples
    --------
    >>> import dataclasses
    >>> [f.name for f in dataclasses.fields(RunContents)][:3]
    ['folder', 'study_text', 'iterations']
    """

    folder: RunFolder
    study_text: str
    iterations: list[dict[str, Any]]
    experiments: list[Experiment]
    kinds: list[dict[str, Any]]
    summary: dict[str, Any] | None
    truth: dict[str, Any] | None
    band_hz: tuple[float, float]
    threshold_db: float
    model: PolynomialModel
    signals: Signals

    @property
    def experiment_seconds(self) -> list[float]:
        """Duration [s] of each iteration's experiment."""
        return [float(doc["excitation"]["duration"]) for doc in self.iterations]


def read_run(run_dir: str | Path) -> RunContents:
    """Read everything the report needs from a run folder.

    Raises
    ------
    FileNotFoundError
        If ``run_dir`` is not a run folder (no ``study.toml``).
    ValueError
        If it holds no iteration yet, ``study.toml`` is not valid TOML, or ``summary.json``
        has a ``signals`` entry that is not four strings (:func:`_signals`).

    Examples
    --------
    >>> import tempfile
    >>> read_run(tempfile.mkdtemp())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: ... is not a run folder (no study.toml)
    """
    folder = RunFolder(run_dir)
    study_text = folder.study_text()
    folder_study(study_text, folder.path / "study.toml")
    iterations = folder.iterations()
    if not iterations:
        raise ValueError(f"run folder {folder.path} holds no iteration yet; nothing to report")
    summary = _optional_json(folder, "summary.json")
    band_hz, threshold_db = _band_and_threshold(summary, study_text)
    experiments = folder.experiments()[: len(iterations)]
    return RunContents(
        folder=folder,
        study_text=study_text,
        iterations=iterations,
        experiments=experiments,
        kinds=folder.experiment_kinds()[: len(experiments)],
        summary=summary,
        truth=_optional_json(folder, "truth.json"),
        band_hz=band_hz,
        threshold_db=threshold_db,
        model=PolynomialModel.from_json(json.dumps(iterations[-1]["model"])),
        signals=_signals(summary),
    )


def write_report(run_dir: str | Path) -> Path:
    """Write ``figures/*.png`` and ``report.html`` into a run folder; return the page's path.

    Parameters
    ----------
    run_dir : str or Path
        A run folder with ``study.toml`` and at least one iteration.

    Returns
    -------
    Path
        ``run_dir / "report.html"``.

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`read_run`.

    Examples
    --------
    >>> import tempfile
    >>> write_report(tempfile.mkdtemp())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: ... is not a run folder (no study.toml)
    """
    run = read_run(run_dir)
    shown = []
    for name, build, caption in figure_plan(run):
        figure = build()
        png = save_png(figure, run.folder.figures / f"{name}.png")
        shown.append((name, caption, png))
    page = run.folder.path / "report.html"
    atomic_write(page, render_html(run, shown).encode("utf-8"))
    return page


def figure_plan(run: RunContents) -> list[tuple[str, Callable[[], Figure], str]]:
    """The report's figures of ``run``: each one's file stem, how to draw it, and its caption.

    Nothing is drawn until a figure's builder is called, so one figure can be drawn (or
    tested) alone; :func:`write_report` draws them all, in this order.

    Parameters
    ----------
    run : RunContents
        As :func:`read_run` gives it.

    Returns
    -------
    list of (str, callable, str)
        ``(stem, build, caption)``: ``build()`` returns the matplotlib Figure saved as
        ``figures/<stem>.png``; the caption is plain text.

    Examples
    --------
    A one-iteration folder (``satid identify`` on a simulated record) has no iteration
    figures:

    >>> import tempfile
    >>> from identification import Experiment, write_csv
    >>> from runs.measured import identify_file
    >>> folder = Path(tempfile.mkdtemp())
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(800)
    >>> y = np.convolve(u, [0.0, 0.5, 0.3])[:800] + 0.01 * rng.standard_normal(800)
    >>> write_csv(Experiment(u, y, 0.1), folder / "data.csv")
    >>> _ = identify_file(folder / "data.csv", folder / "run", orders=(1, 2, 1, 1),
    ...                   band_hz=(0.1, 2.0), report=False)
    >>> [stem for stem, _, _ in figure_plan(read_run(folder / "run"))]
    ['bode', 'uncertainty', 'compare', 'poles', 'residuals', 'excitation', 'disturbance']
    """
    band = f"{run.band_hz[0]:g}-{run.band_hz[1]:g} Hz"
    last = run.iterations[-1]
    model = run.model
    signals = run.signals
    truth = _truth_curve(run.truth)
    measured = _etfe(run.experiments, run.band_hz) if run.experiments else None
    count = len(run.experiments)
    etfe_label = f"ETFE, all {count} experiments" if count > 1 else "ETFE"
    plan: list[tuple[str, Callable[[], Figure], str]] = [
        ("bode", lambda: figures.bode_figure(
            model, run.band_hz, truth=truth, measured=measured, measured_label=etfe_label,
            signals=signals),
         _bode_caption(run, measured)),
        ("uncertainty", lambda: figures.uncertainty_figure(
            run.iterations, run.band_hz, run.threshold_db),
         f"Weighted relative uncertainty 20 log10(sigma_G/|G|) + band weighting after every "
         f"iteration (colour by iteration), its in-band maximum (triangles), the final "
         f"unweighted curve (dotted) and the threshold {run.threshold_db:g} dB; shaded: band "
         f"of interest {band}."),
        *_iteration_plan(run, "convergence"),
        *_design_plan(run),
        *_compare_plan(run),
        ("poles", lambda: figures.poles_figure(model, run.band_hz),
         "Pole-zero map of the final model's plant in z (x poles, o zeros) with each root's "
         "95 % region (first-order covariance of Re/Im from the parameter covariance, "
         "chi-square 2 dof); right: zoom on the roots in the band of interest (green arc)."),
        *_iteration_plan(run, "validation"),
        ("residuals", lambda: figures.residuals_figure(last["residuals"], model.dt,
                                                       _whiteness_advisory(last)),
         f"Residual tests of the final model on all data: autocorrelation of the one-step "
         f"prediction errors and their cross-correlation with the input, with pointwise "
         f"(shaded) and family-wise (dashed) {100 * (1 - last['residuals']['alpha']):g} % "
         f"bounds."
         + (" Whiteness is advisory for this open-loop fit, whose plant is apart from its "
            "noise model and whose covariance is the sandwich form "
            "(docs/identification.md)." if _whiteness_advisory(last) else "")),
    ]
    if run.experiments:
        labels = [f"{k + 1}: {kind['kind']}" for k, kind in enumerate(run.kinds)]
        plan.append(("excitation", lambda: figures.excitation_figure(
            run.experiments, labels, run.band_hz, signals),
            f"Excitation: Welch power spectral density of each experiment's input, the "
            f"{signals.described('input')}, and the inputs over time; shaded: band of "
            f"interest {band}."))
    plan.append(("disturbance", lambda: figures.disturbance_figure(
        model, run.band_hz, signals=signals),
        "One-sided power spectral density of the final model's output disturbance "
        f"v = ({run.model.noise_text}) e on the {signals.described('output')}, with its 95 % "
        f"confidence band; shaded: band of interest {band}."))
    plan += synthesis.figure_plan(run.folder)
    plan += physical.figure_plan(run.summary)
    flights = run.folder.flights()
    if any(np.any(record["attitude_sigma"] > 0) for record in flights.values()):
        plan.append(("attitude", lambda: attitude.attitude_figure(flights), attitude.CAPTION))
    return plan


def _iteration_plan(run: RunContents, which: str
                    ) -> list[tuple[str, Callable[[], Figure], str]]:
    """The convergence or validation figure, which compare iterations: none for one."""
    if not drawn_for(run.iterations):
        return []
    output = run.signals.described("output")
    if which == "convergence":
        return [("convergence", lambda: figures.convergence_figure(
            run.iterations, run.threshold_db, run.experiment_seconds, run.signals,
            run.band_hz),
            "Convergence: largest weighted uncertainty in band per iteration against the "
            f"threshold (top) and RMS one-step prediction error of the {output} on all data "
            "so far and on each experiment (bottom); the top axis gives the cumulative "
            "experiment time. Shaded: a whole confirmation dwell; hatched: an iteration whose "
            "designed experiment dwelt over every physical in-band mode of the model fitted "
            "after it, a model that passed the validation gate (the confirmation a model below "
            "the threshold needs to stop).")]
    return [("validation", lambda: figures.validation_figure(run.iterations, run.signals),
             "Validation on fresh data: at iteration k the model of iteration k-1 predicts "
             f"experiment k before it is fitted (one-step RMS error of the {output} and "
             "simulation fit, dashed), beside model k on all data so far (in sample, solid).")]


ONE_ITERATION_NOTE = (
    "One iteration: no convergence or fresh-data validation figure (both compare "
    "iterations, and no earlier model predicted this data before it was fitted); the one "
    "model's fit and residuals are in the time-domain and residual figures.")
"""What the report says in place of the iteration figures of a one-iteration folder."""


def _design_plan(run: RunContents) -> list[tuple[str, Callable[[], Figure], str]]:
    """The predicted-against-achieved figure when experiments were designed (else nothing)."""
    if not design.designed_pairs(run.iterations):
        return []
    return [("design", lambda: design.prediction_figure(
        run.iterations, run.band_hz, run.threshold_db),
        "Designed experiments (design = \"optimal\"): the weighted uncertainty predicted "
        "after each designed experiment from its realised input (dashed) and what the refit "
        "achieved (solid, same colour); below, the in-band maxima per experiment with the "
        "designed duration.")]


def _compare_plan(run: RunContents) -> list[tuple[str, Callable[[], Figure], str]]:
    """The time-domain compare figure when the folder holds experiments (else nothing)."""
    if not run.experiments:
        return []
    labels = [f"{k + 1}: {kind['kind']}" for k, kind in enumerate(run.kinds)]
    return [("compare", lambda: figures.compare_figure(run.model, run.experiments, labels,
                                                       signals=run.signals),
             "Time domain: the measured output of the last experiments (at most three) "
             "against the final model's simulated output and its 10-step-ahead prediction, "
             "with their fits 100 (1 - |y - y_hat| / |y - mean y|); below each, the residual "
             "y - y_hat of both on its own scale (for a good model, the sensor noise).")]


def _bode_caption(run: RunContents, measured: EtfeResult | None) -> str:
    model = run.model
    caption = (
        f"Bode diagram of the final model (iteration {run.iterations[-1]['index']}, "
        f"{model.label}) from "
        f"{run.signals.direction} (magnitude in dB re 1 {run.signals.response_unit}), with its "
        "95 % confidence band (|G| +- 1.96 sigma along the radial direction of the Re/Im "
        "covariance, phase +- 1.96 tangential sigma / |G|). ")
    if run.truth is not None:
        caption += f"Truth: {run.truth.get('description', 'truth.json')}. "
    else:
        caption += "No truth.json in the folder: no truth curve. "
    if measured is not None:
        caption += (
            f"Points: ETFE pooled over all {len(run.experiments)} experiments (cross and input "
            f"spectra averaged over {measured.n_averages} Welch segments of {measured.nperseg} "
            f"samples); grey where coherence < {figures.COHERENCE_MIN:g}, left out where the "
            "inputs put no power. ")
    return caption + (
        "Third axis: the 95 % bound of the complex error 1.96 sigma_G/|G| (dash-dotted) and, "
        "with a truth, the model's actual error (dotted)"
        + ("; bottom: the ETFE's coherence" if measured is not None else "")
        + f". Shaded: band of interest {run.band_hz[0]:g}-{run.band_hz[1]:g} Hz.")


def _etfe(experiments: Sequence[Experiment], band_hz: tuple[float, float]) -> EtfeResult:
    """ETFE of all experiments, segments fine enough for the band's lower edge, >= ~7 averages.

    Segments are at most the shortest experiment (``etfe`` pools segments of one length);
    white noise excites the whole band, chirps and dwells add where they put power.
    """
    shortest = min(len(e) for e in experiments)
    coarse = 2 ** int(np.floor(np.log2(max(shortest / 4, 16))))
    return etfe(list(experiments),
                nperseg=min(figures.welch_segment(experiments, band_hz), coarse))


def _truth_curve(truth: dict[str, Any] | None) -> tuple[np.ndarray, np.ndarray] | None:
    if truth is None:
        return None
    f = np.asarray(truth["f_hz"], dtype=float)
    return f, np.asarray(truth["re"], dtype=float) + 1j * np.asarray(truth["im"], dtype=float)


def _optional_json(folder: RunFolder, name: str) -> dict[str, Any] | None:
    return folder.read_json(name) if (folder.path / name).exists() else None


def _signals(summary: dict[str, Any] | None) -> Signals:
    """The ``signals`` of summary.json, or the generic ones when there is no such entry."""
    if summary is None or "signals" not in summary:
        return GENERIC_SIGNALS
    given = summary["signals"]
    names = [f.name for f in dataclasses.fields(Signals)]
    if not isinstance(given, dict):
        raise ValueError(f"summary.json signals must be a table with the keys {names}, "
                         f"got {given!r}")
    for name in names:
        if not isinstance(given.get(name), str):
            raise ValueError(f"summary.json signals.{name} must be a string, got "
                             f"{given.get(name)!r}")
    return Signals(**{name: given[name] for name in names})


def _band_and_threshold(summary: dict[str, Any] | None, study_text: str
                        ) -> tuple[tuple[float, float], float]:
    """From summary.json, else the study's ``[identification]`` table, else the defaults."""
    try:
        table = tomllib.loads(study_text).get("identification", {})
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"study.toml of the run folder is not valid TOML: {err}") from None
    defaults = CampaignSettings()
    summary = summary or {}
    band = summary.get("band_hz", table.get("band_hz", defaults.band_hz))
    threshold = summary.get("threshold_db", table.get("threshold_db", defaults.threshold_db))
    return (float(band[0]), float(band[1])), float(threshold)


# ----- HTML ------------------------------------------------------------------------------------



def render_html(run: RunContents, shown: Sequence[tuple[str, str, bytes]]) -> str:
    """The report page of ``run`` (self-contained HTML) with the figures ``shown``.

    Parameters
    ----------
    run : RunContents
        As :func:`read_run` gives it.
    shown : sequence of (str, str, bytes)
        ``(stem, caption, PNG)`` of each figure, numbered in this order (:func:`write_report`
        passes every figure of :func:`figure_plan`; any subset renders).

    Returns
    -------
    str
        The page; every text escaped, the PNGs embedded as ``data:`` URIs.

    Examples
    --------
    >>> import tempfile
    >>> from identification import Experiment, write_csv
    >>> from runs.measured import identify_file
    >>> folder = Path(tempfile.mkdtemp())
    >>> u = np.random.default_rng(0).standard_normal(800)
    >>> write_csv(Experiment(u, np.convolve(u, [0.0, 0.5, 0.3])[:800] + 0.01 * u[::-1], 0.1),
    ...           folder / "data.csv")
    >>> _ = identify_file(folder / "data.csv", folder / "run", orders=(1, 2, 1, 1),
    ...                   band_hz=(0.1, 2.0), report=False)
    >>> page = render_html(read_run(folder / "run"), [])
    >>> page.startswith("<!DOCTYPE html>"), "<h2>Identified and truth modes</h2>" in page
    (True, True)
    """
    title = f"satid campaign report: {run.folder.path.name}"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{escape(title)}</title>",
        f"<style>{PAGE_CSS}</style></head><body>",
        f"<h1>{escape(title)}</h1>",
        f'<p class="sub">Rebuilt from the run folder alone: {escape(_sources(run))}</p>',
        *verdict_block(run.summary),
        *provenance_block(run.summary),
        "<h2>Study summary</h2>",
        html_table(["quantity", "value"], _summary_rows(run), text_columns=2),
        "<h2>Identified and truth modes</h2>",
        _modes_section(run),
        *_physical_section(run.summary),
        *_axes_section(run.summary),
        *_synthesis_section(run.folder),
    ]
    pointing = attitude.pointing_rows(run.folder.flights())
    if pointing:
        parts += ["<h2>Pointing</h2>", f'<p class="sub">{escape(attitude.POINTING_NOTE)}</p>',
                  html_table(["figure", "x", "y", "z", "unit"], pointing)]
    parts.append("<h2>Figures</h2>")
    if not drawn_for(run.iterations):
        parts.append(f'<p class="sub">{escape(ONE_ITERATION_NOTE)}</p>')
    for number, (name, caption, png) in enumerate(shown, start=1):
        parts.append(
            f'<figure id="{escape(name)}"><img src="{embedded_png(png)}" '
            f'alt="{escape(name)} figure"><figcaption><b>Figure {number}.</b> {escape(caption)}'
            "</figcaption></figure>")
    parts += [
        "<h2>Iterations</h2>",
        _iterations_table(run),
        "<h2>Final model</h2>",
        f"<pre>{escape(run.model.present())}</pre>",
        "<details><summary>Resolved study (study.toml)</summary>",
        f"<pre>{escape(run.study_text)}</pre></details>",
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"


def verdict_block(summary: dict[str, Any] | None) -> list[str]:
    """The page's header: the verdict the console printed (``ACCEPT`` / ``CHECK``) and why.

    Examples
    --------
    >>> print("\\n".join(verdict_block({"verdict": {"status": "CHECK",
    ...                                           "reasons": ["fit -45.1 % < 0"]}})))
    <div class="verdict check"><b>Verdict: CHECK</b><ul><li>fit -45.1 % &lt; 0</li></ul></div>
    >>> verdict_block(None)
    ['<div class="verdict check"><b>Verdict: not recorded</b> (no summary.json)</div>']
    """
    found = recorded_verdict(summary)
    if found is None:
        return ['<div class="verdict check"><b>Verdict: not recorded</b> (no summary.json)</div>']
    status = str(found.get("status", "not recorded"))
    reasons = found.get("reasons")
    reasons = reasons if isinstance(reasons, list) else []
    css = "accept" if status == "ACCEPT" else "check"
    items = "".join(f"<li>{escape(str(reason))}</li>" for reason in reasons)
    return [f'<div class="verdict {css}"><b>Verdict: {escape(status)}</b><ul>{items}</ul></div>']


def provenance_block(summary: dict[str, Any] | None) -> list[str]:
    """Where the results came from (``summary.json`` ``provenance``), as one small table.

    Examples
    --------
    >>> block = provenance_block({"provenance": {"satid_version": "0.1.0", "git_commit": None,
    ...     "created_utc": "2026-12-21T00:00:00Z", "command": ["satid", "run"],
    ...     "python": "3.11.7", "platform": "Linux", "packages": {"numpy": "2.1.0"}}})
    >>> "satid run" in block[1], "not a git checkout" in block[1]
    (True, True)
    """
    found = (summary or {}).get("provenance")
    if not isinstance(found, dict):
        return ['<p class="sub">Provenance: not recorded (summary.json has none).</p>']
    command = found.get("command")
    packages = found.get("packages")
    rows = [
        ["satid", f"{found.get('satid_version')}, commit "
                  f"{found.get('git_commit') or 'unknown (not a git checkout)'}"],
        ["created (UTC)", str(found.get("created_utc"))],
        ["command", " ".join(map(str, command)) if isinstance(command, list) else str(command)],
        ["Python, platform", f"{found.get('python')}, {found.get('platform')}"],
        ["packages", ", ".join(f"{name} {version}" for name, version in packages.items())
         if isinstance(packages, dict) else str(packages)],
    ]
    return ["<details open><summary>Provenance</summary>",
            html_table(["recorded", "value"], rows, text_columns=2), "</details>"]


def _physical_section(summary: dict[str, Any] | None) -> list[str]:
    """The physical-parameter table (grey-box fit), or nothing without one."""
    rows = physical.section_rows(summary)
    if not rows:
        return []
    return ["<h2>Physical parameters</h2>", html_table(physical.HEADERS, rows, text_columns=1)]


def _axes_section(summary: dict[str, Any] | None) -> list[str]:
    """Each axis's outcome and the inertia identified from the rigid axes (``[run] axes``);
    nothing for a one-axis run.  The page above is the first axis's; the others' records are
    in ``axes/<name>/``."""
    axes = (summary or {}).get("axes")
    if not axes:
        return []
    rows = [[name, str(axis["iterations"]), number_text(axis["experiment_seconds"], ".0f"),
             number_text(axis["max_weighted_uncertainty_db"], ".1f"),
             "yes" if axis["reached_threshold"] else "no"] for name, axis in axes.items()]
    parts = ["<h2>Axes</h2>",
             html_table(["axis", "iterations", "experiment [s]", "max weighted [dB]", "reached"],
                    rows)]
    inertia = [row for row in summary.get("physical", []) if row["name"].startswith("inertia_")]
    if inertia:
        parts.append(html_table(["parameter", "value", "sd", "truth", "unit"], [
            [row["name"], number_text(row["value"], ".5f"), number_text(row["sd"], ".5f"),
             number_text(row["truth"], ".5f"), row["unit"]] for row in inertia]))
    return parts


def _synthesis_section(folder: RunFolder) -> list[str]:
    """The controller-synthesis table (``satid synthesize``), or nothing without a design."""
    rows = synthesis.section_rows(folder)
    if not rows:
        return []
    return ["<h2>Controller synthesis</h2>",
            html_table(["quantity", "identified model", "truth"], rows, text_columns=1)]


def _sources(run: RunContents) -> str:
    found = ["study.toml", f"{len(run.experiments)} experiments",
             f"{len(run.iterations)} iterations"]
    found += [name for name, doc in (("summary.json", run.summary), ("truth.json", run.truth))
              if doc is not None]
    return ", ".join(found) + "."


def _verdict(passed: bool, advisory: bool = False) -> Cell:
    """A pass/fail cell; a failure of an advisory check is plain text."""
    return ("pass", "pass") if passed else "fail (advisory)" if advisory else ("fail", "fail")


def _whiteness_advisory(doc: dict[str, Any]) -> bool:
    """Whether an iteration record's whiteness check was advisory
    (:func:`identification.validity.whiteness_binds`; older records: no).

    Examples
    --------
    >>> _whiteness_advisory({"validation": {"checks": [{"name": "whiteness", "advisory": True}]}})
    True
    >>> _whiteness_advisory({"validation": None})
    False
    """
    checks = (doc.get("validation") or {}).get("checks", [])
    return any(c["name"] == "whiteness" and c.get("advisory", False) for c in checks)


def _summary_rows(run: RunContents) -> list[list[Cell]]:
    summary = run.summary or {}
    last = run.iterations[-1]
    recorded = "" if run.summary is not None else " (no summary.json: from the iterations)"
    seconds = summary.get("experiment_seconds", sum(run.experiment_seconds))
    final_db = summary.get("max_weighted_uncertainty_db", last["max_weighted_db"])
    reached = summary.get("reached_threshold", final_db <= run.threshold_db)
    if "wall_seconds" in summary:
        wall = _wall_text(summary)
    else:
        processing = sum(doc.get("wall_seconds", 0.0) for doc in run.iterations)
        wall = f"not recorded (model processing {processing:.1f} s)"
    truth = ("truth.json: " + str(run.truth.get("description", "")) if run.truth is not None
             else "no truth.json (no truth curve or truth modes)")
    signals = (run.signals.direction if "signals" in summary
               else f"{run.signals.direction} (no signals in summary.json: units not recorded)")
    return [
        ["iterations", f"{summary.get('iterations', len(run.iterations))}{recorded}"],
        ["signals", signals],
        ["experiment time", f"{seconds:g} s"],
        ["band of interest", f"{run.band_hz[0]:g}-{run.band_hz[1]:g} Hz"],
        ["final max weighted uncertainty",
         f"{number_text(final_db, '.2f')} dB (threshold {run.threshold_db:g} dB)"],
        ["uncertainty threshold reached (one check of the verdict)",
         ("yes", "pass") if reached else ("no", "fail")],
        ["stop reason", str(summary.get("stop_reason", "not recorded"))],
        ["wall time", wall],
        ["final model", f"{run.model.label}, fit {number_text(run.model.fit_percent, '.2f')} %"],
        ["truth", truth],
    ] + ([["reduced plant order", str(summary["reduced_order"])]]
         if summary.get("reduced_order") is not None else []) + [
        ["warning", (warning, "fail")] for warning in summary.get("warnings", [])]


def _wall_text(summary: dict[str, Any]) -> str:
    """The wall-time keys of ``summary.json`` (see :func:`runs.campaign.timing`) in words."""
    text = (f"{number_text(summary['wall_seconds'], '.1f')} s computing the campaign (without "
            "start-up and report)")
    if summary.get("resume_wall_seconds") is not None:
        text += f"; its last resume {number_text(summary['resume_wall_seconds'], '.1f')} s"
    return text


def _modes_section(run: RunContents) -> str:
    """Identified modes with their class, each with the truth modes summary.json pairs it
    with (if any: the physical modes are the ones paired).

    An identified mode paired with two truth modes gets a row for each; an identified mode
    paired with none has empty truth columns; a truth mode with no identified partner is
    listed as not identified.
    """
    if run.summary is not None and "modes" in run.summary:
        modes = run.summary["modes"]
        source = "Identified modes from summary.json"
    else:
        modes = [c.summary_entry() for c in classify_modes(run.model, run.band_hz)]
        source = "Identified modes of the final model (no summary.json)"
    errors = (run.summary or {}).get("mode_errors", [])
    headers = ["kind", "identified f [Hz]", "+- sd [Hz]", "identified damping", "+- sd",
               "in band", "class", "truth f [Hz]", "truth damping", "error [%]"]
    rows: list[list[Cell]] = []
    for mode in sorted(modes, key=lambda m: (m["frequency_hz"], m["kind"])):
        paired = [e for e in errors if _pairs(e, mode)] or [{}]
        rows += [_mode_cells(run, mode, truth) for truth in paired]
    rows += _real_pole_rows(run)
    for error in errors:
        if error.get("identified_hz") is None:
            rows.append([error["kind"], ("not identified", "fail"), "-", "-", "-",
                         _in_band(run, error["truth_hz"]), "-",
                         number_text(error["truth_hz"], ".4f"),
                         number_text(error.get("truth_damping"), ".4f"), "-"])
    note = (" Truth columns from summary.json mode_errors (error = identified / truth - 1)."
            if errors else " No truth modes recorded.")
    return f"<p>{escape(source + '.' + note + _CLASS_NOTE)}</p>\n" + html_table(headers, rows)


def _real_pole_rows(run: RunContents) -> list[list[Cell]]:
    """Real poles and integrators: ``s = ln(z) / dt``, f = |s| / 2 pi, damping +-1."""
    poles = ((run.summary or {}).get("real_poles")
             or [vars(p) for p in run.model.real_poles()])
    rows: list[list[Cell]] = []
    for pole in poles:
        z, sd, dt = pole["z"], pole["z_sd"], run.model.dt
        name = {"integrator": "integrator", "unstable": "UNSTABLE real pole"}.get(
            pole["kind"], "real pole")
        text = f"{name}, z = {z:.6g} +- {sd:.2g}"
        kind: Cell = (text, "fail") if pole["kind"] == "unstable" else text
        f_hz = 0.0 if pole["kind"] == "integrator" else abs(math.log(abs(z))) / (2 * math.pi * dt)
        damping = "-" if pole["kind"] == "integrator" else number_text(
            math.copysign(1.0, 1.0 - abs(z)), ".0f")
        rows.append([kind, number_text(f_hz, ".4f"),
                     number_text(sd / (abs(z) * 2 * math.pi * dt), ".2g"), damping, "-",
                     _in_band(run, f_hz), "-", "-", "-", "-"])
    return rows


def _pairs(error: dict[str, Any], mode: dict[str, Any]) -> bool:
    identified = error.get("identified_hz")
    return (identified is not None and error["kind"] == mode["kind"]
            and math.isclose(identified, mode["frequency_hz"], rel_tol=1e-9))


def _in_band(run: RunContents, f_hz: float) -> str:
    return "yes" if run.band_hz[0] <= f_hz <= run.band_hz[1] else "no"


_CLASS_NOTE = (" Class: physical (in band, resolved by the data, no cancelling partner: the "
               "modes synthesis, trades and truth scores use), out of band, cancelling (a pole "
               "and a zero within 3 sigma of each other, each inside the other's half-power "
               "width), non-minimum phase (a zero outside the unit circle) or spurious (not "
               "resolved: 3 sd of its frequency at least its half-power half-width |zeta| f, "
               "or 3 sd of its damping at least |zeta|).")


def _mode_class(mode: dict[str, Any]) -> Cell:
    """The class cell: the three that raise a warning in red (older summaries: ``-``)."""
    name = mode.get("class")
    if name is None:
        return "-"
    text = MODE_CLASS_LABELS.get(name, name)
    return text if name in ("physical", "out_of_band") else (text, "fail")


def _mode_cells(run: RunContents, mode: dict[str, Any], truth: dict[str, Any]) -> list[Cell]:
    return [
        mode["kind"], number_text(mode["frequency_hz"], ".4f"),
        number_text(mode.get("frequency_sd_hz"), ".2g"), number_text(mode["damping"], ".4f"),
        number_text(mode.get("damping_sd"), ".2g"), _in_band(run, mode["frequency_hz"]),
        _mode_class(mode), number_text(truth.get("truth_hz"), ".4f"),
        number_text(truth.get("truth_damping"), ".4f"),
        number_text(truth.get("error_percent"), "+.3f"),
    ]


def _iterations_table(run: RunContents) -> str:
    headers = ["iteration", "excitation", "band [Hz]", "duration [s]",
               "max weighted uncertainty [dB]", "at [Hz]",
               f"RMS error, all data [{run.signals.unit('output')}]",
               "Ljung-Box", "autocorrelation", "independence", "next dwell bands [Hz]"]
    rows: list[list[Cell]] = []
    for doc in run.iterations:
        excitation = doc["excitation"]
        tests = doc["residuals"]
        advisory = _whiteness_advisory(doc)
        bands = ", ".join(f"{lo:.3g}-{hi:.3g}" for lo, hi in doc.get("next_bands", [])) or "-"
        rows.append([
            str(doc["index"]), excitation["kind"],
            f"{excitation['band_hz'][0]:.3g}-{excitation['band_hz'][1]:.3g}",
            f"{excitation['duration']:g}", number_text(doc["max_weighted_db"], ".2f"),
            number_text(doc["worst_frequency_hz"], ".3g"), number_text(doc["rms_error_all"], ".3e"),
            _verdict(tests["whiteness_passed"], advisory),
            _verdict(tests["autocorrelation_passed"], advisory),
            _verdict(tests["independence_passed"]), bands,
        ])
    return html_table(headers, rows, text_columns=2)
