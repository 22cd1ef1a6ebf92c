"""``compare.html``: several run folders side by side (two seeds, open against closed loop, ...).

Each run is read as its report is (:func:`runs.report.page.read_run`); the page overlays the
final models' Bode diagrams with their 95 % bands and their weighted uncertainty against each
run's threshold, and tabulates each run's outcome and identified modes (one row per mode,
one column per run: :func:`mode_table`).  Like the report it is
self-contained (figures embedded, also written to ``figures/`` beside the page) and written
atomically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from runs.console import recorded_verdict, whiteness_excused
from runs.report import style
from runs.report.bode import polar_sigmas
from runs.report.html import PAGE_CSS, embedded_png, escape, html_table, number_text, save_png
from runs.report.page import RunContents, read_run
from runs.store import atomic_write

__all__ = ["MATCH", "bode_overlay_figure", "mode_table", "uncertainty_overlay_figure",
           "write_compare"]


def _colours(count: int) -> list[tuple[float, float, float, float]]:
    cmap = colormaps["tab10"]
    return [cmap(k % 10) for k in range(count)]


def _names(runs: Sequence[RunContents]) -> list[str]:
    """Each run's folder name, made unique with its parent when two share a name."""
    names = [run.folder.path.name for run in runs]
    return [f"{run.folder.path.parent.name}/{name}" if names.count(name) > 1 else name
            for run, name in zip(runs, names, strict=True)]


def bode_overlay_figure(runs: Sequence[RunContents], names: Sequence[str]) -> Figure:
    """Magnitude and phase of every run's final model with its 95 % band, one colour each.

    The grid spans a tenth of the lowest band edge to the lowest Nyquist frequency; the band
    of interest of the first run is shaded.

    Examples
    --------
    See :func:`write_compare`.
    """
    low = min(run.band_hz[0] for run in runs) / 10.0
    high = 0.999 * 0.5 / max(run.model.dt for run in runs)
    f = np.geomspace(low, high, 800)
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax_mag, ax_phase = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    for ax in (ax_mag, ax_phase):
        style.shade_band(ax, runs[0].band_hz, label=ax is ax_mag)
        ax.grid(True, which="both", alpha=0.3)
    bottoms = []
    for run, name, colour in zip(runs, names, _colours(len(runs)), strict=True):
        G, sigma_r, sigma_t = polar_sigmas(run.model, f)
        magnitude = np.abs(G)
        upper = style.db(magnitude + style.CONFIDENCE_Z * sigma_r)
        lower = style.db(np.maximum(magnitude - style.CONFIDENCE_Z * sigma_r, 1e-300))
        ax_mag.fill_between(f, np.maximum(lower, style.db(magnitude) - 60.0), upper,
                            color=colour, alpha=0.2, lw=0)
        ax_mag.semilogx(f, style.db(magnitude), color=colour, lw=1.5, label=name)
        phase = np.degrees(np.unwrap(np.angle(G)))
        half = np.degrees(np.minimum(style.CONFIDENCE_Z * sigma_t / magnitude, np.pi))
        ax_phase.fill_between(f, phase - half, phase + half, color=colour, alpha=0.2, lw=0)
        ax_phase.semilogx(f, phase, color=colour, lw=1.5)
        bottoms.append(float(np.nanmin(style.db(magnitude))))
    ax_mag.set_ylim(bottom=min(bottoms) - 10.0)
    ax_mag.set_xlim(f[0], f[-1])
    signals = runs[0].signals.mathtext_safe()
    ax_mag.set_ylabel(f"magnitude [dB re 1 {signals.response_unit}]")
    ax_phase.set_ylabel("phase [deg]")
    style.frequency_ticks(ax_phase)
    ax_phase.set_xlabel("frequency [Hz]")
    ax_mag.legend(fontsize=8, loc="lower left", title="run (shaded: 95 % confidence)",
                  title_fontsize=8)
    ax_mag.set_title(f"Final models, {signals.direction}", fontsize=10)
    return fig


def uncertainty_overlay_figure(runs: Sequence[RunContents], names: Sequence[str]) -> Figure:
    """The final weighted relative uncertainty of every run against its threshold.

    Examples
    --------
    See :func:`write_compare`.
    """
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.subplots()
    style.shade_band(ax, runs[0].band_hz)
    for run, name, colour in zip(runs, names, _colours(len(runs)), strict=True):
        last = run.iterations[-1]
        ax.semilogx(style.floats(last["f_hz"]), style.floats(last["weighted_db"]),
                    color=colour, lw=1.5, label=f"{name}: {last['max_weighted_db']:.1f} dB")
        ax.axhline(run.threshold_db, color=colour, ls="--", lw=0.9)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("weighted relative uncertainty [dB]")
    ax.set_title("Final weighted uncertainty (dashed: each run's threshold)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    style.frequency_ticks(ax)
    ax.legend(fontsize=8, loc="best")
    return fig


def _outcome_rows(runs: Sequence[RunContents], names: Sequence[str]
                  ) -> list[list[str | tuple[str, str]]]:
    rows: list[list[str | tuple[str, str]]] = []
    for run, name in zip(runs, names, strict=True):
        summary = run.summary or {}
        last = run.iterations[-1]
        tests = summary.get("residual_tests", {})
        rows.append([
            name, _verdict_cell(summary), str(len(run.iterations)),
            f"{sum(run.experiment_seconds):g}",
            number_text(last["max_weighted_db"], ".2f"), f"{run.threshold_db:g}",
            "yes" if summary.get("reached_threshold", last["max_weighted_db"]
                                 <= run.threshold_db) else "no",
            number_text(summary.get("fit_percent"), ".1f"),
            _residual_cell(tests),
            getattr(run.model, "label", "model"),
        ])
    return rows


def _verdict_cell(summary: dict) -> tuple[str, str]:
    """``ACCEPT`` or ``CHECK: <reasons>`` of a run (its report's header), coloured."""
    found = recorded_verdict(summary)
    if found is None:
        return "not recorded", "fail"
    status = str(found.get("status"))
    reasons = found.get("reasons") if isinstance(found.get("reasons"), list) else []
    text = status if status == "ACCEPT" else f"{status}: {'; '.join(map(str, reasons))}"
    return text, "pass" if status == "ACCEPT" else "fail"


MATCH = 0.1
"""Modes of two runs share a row when their frequencies are within this fraction."""


def mode_table(runs: Sequence[RunContents], names: Sequence[str]
               ) -> tuple[list[str], list[list[str]]]:
    """The wide modes table: one row per mode, one column per run.

    A mode of a run joins the row of the same kind whose first frequency is nearest, within
    :data:`MATCH` (10 %) of it and not yet holding a mode of that run; otherwise it starts a
    row.  Rows are ordered by kind and frequency; a cell is ``f +- sd Hz, damping +- sd``
    (and the mode's class where the summary gives one), ``-`` where the run has no such mode.

    Examples
    --------
    See :func:`write_compare`.
    """
    rows: list[dict] = []
    for column, run in enumerate(runs):
        modes = ((run.summary or {}).get("modes") or [vars(m) for m in run.model.modes()])
        for mode in sorted(modes, key=lambda m: (m["kind"], m["frequency_hz"])):
            f = float(mode["frequency_hz"])
            near = [r for r in rows if r["kind"] == mode["kind"] and column not in r["cells"]
                    and abs(f - r["f"]) <= MATCH * max(r["f"], 1e-300)]
            row = min(near, key=lambda r: abs(f - r["f"])) if near else None
            if row is None:
                row = {"kind": mode["kind"], "f": f, "cells": {}}
                rows.append(row)
            row["cells"][column] = mode
    rows.sort(key=lambda r: (r["kind"], r["f"]))
    body = [[f"{r['kind']} near {r['f']:.3g} Hz",
             *(_mode_cell(r["cells"].get(k)) for k in range(len(runs)))] for r in rows]
    return ["mode", *names], body


def _mode_cell(mode: dict | None) -> str:
    if mode is None:
        return "-"
    f, f_sd = (number_text(mode["frequency_hz"], ".4f"),
               number_text(mode.get("frequency_sd_hz"), ".2g"))
    zeta, zeta_sd = number_text(mode["damping"], ".4f"), number_text(mode.get("damping_sd"), ".2g")
    text = f"{f} ± {f_sd} Hz, ζ {zeta} ± {zeta_sd}"
    return f"{text} ({mode['class']})" if mode.get("class") else text


def write_compare(run_dirs: Sequence[str | Path], out: str | Path) -> Path:
    """Write ``out/compare.html`` (and its figures in ``out/figures/``); return the page.

    Every run folder is read before anything is written.

    Raises
    ------
    FileNotFoundError, ValueError
        For a folder that is not a run folder or holds no iteration (naming it).

    Examples
    --------
    >>> import tempfile
    >>> write_compare([tempfile.mkdtemp()], tempfile.mkdtemp())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: ... is not a run folder (no study.toml)
    """
    runs = [read_run(path) for path in run_dirs]
    names = _names(runs)
    out = Path(out)
    shown = []
    for stem, build, caption in (
            ("compare_bode", lambda: bode_overlay_figure(runs, names),
             "Bode diagrams of the final models with their 95 % confidence bands (radial and "
             "tangential sigma of G, as in each run's report), one colour per run."),
            ("compare_uncertainty", lambda: uncertainty_overlay_figure(runs, names),
             "Final band-weighted relative uncertainty 20 log10(sigma_G/|G|) of each run "
             "against its threshold (dashed).")):
        png = save_png(build(), out / "figures" / f"{stem}.png")
        shown.append((stem, caption, png))
    title = f"satid comparison of {len(runs)} runs"
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{escape(title)}</title>", f"<style>{PAGE_CSS}</style></head><body>",
             f"<h1>{escape(title)}</h1>",
             f'<p class="sub">{escape(", ".join(str(run.folder.path) for run in runs))}</p>',
             "<h2>Outcome</h2>",
             html_table(["run", "verdict", "iterations", "experiment time [s]",
                     "max weighted unc. [dB]", "threshold [dB]", "threshold reached", "fit [%]",
                     "residual tests", "model"], _outcome_rows(runs, names), text_columns=2),
             "<h2>Identified modes</h2>",
             '<p class="sub">One row per mode, one column per run: frequency ± 1 sd and '
             f"damping ratio ζ ± 1 sd; modes within {100 * MATCH:g} % in frequency share a "
             "row.</p>",
             html_table(*mode_table(runs, names), text_columns=1 + len(runs)),
             "<h2>Figures</h2>"]
    for number, (stem, caption, png) in enumerate(shown, start=1):
        parts.append(f'<figure id="{stem}"><img src="{embedded_png(png)}" alt="{stem}">'
                     f"<figcaption><b>Figure {number}.</b> {escape(caption)}</figcaption></figure>")
    parts.append("</body></html>")
    page = out / "compare.html"
    atomic_write(page, ("\n".join(parts) + "\n").encode("utf-8"))
    return page


def _residual_cell(tests: Mapping[str, object]) -> str:
    """The residual tests' outcome: pass, fail, "fail (advisory)" where only a whiteness that
    does not bind failed (``whiteness_binds``), or "-" for a run without them.

    Examples
    --------
    >>> failed = {"passed": False, "whiteness_passed": False, "autocorrelation_passed": True,
    ...           "independence_passed": True}
    >>> _residual_cell(failed | {"whiteness_binds": False})
    'fail (advisory)'
    >>> _residual_cell(failed), _residual_cell({})
    ('fail', '-')
    """
    if not tests:
        return "-"
    if tests.get("passed"):
        return "pass"
    advisory = whiteness_excused(tests) and tests.get("independence_passed")
    return "fail (advisory)" if advisory else "fail"
