"""Figures across the iterations of a campaign: convergence and validation on fresh data.

Both compare iterations, so a folder with one iteration (``satid identify``, or a campaign
that stopped at its first model) has nothing to draw: the report leaves them out
(:func:`drawn_for`).  The convergence figure marks the iterations whose experiment confirmed
its model's modes: a whole confirmation dwell (an excitation whose ``metadata["purpose"]`` is
:data:`identification.loop.CONFIRMATION`), or a designed experiment whose dwell part
(``metadata["confirm_bands"]``: the iteration-2 log chirp's last quarter, half of every later
heuristic dwell) covered every physical in-band mode of the model fitted after it, the test
the stop rule makes (:func:`identification.campaign_design.confirms`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from identification.campaign_design import dwelt_over
from identification.loop import CONFIRMATION
from identification.model import PolynomialModel
from runs.report.style import (
    BAND,
    BAND_ALPHA,
    GENERIC_SIGNALS,
    MODEL,
    THRESHOLD,
    TRUTH,
    Signals,
    floats,
    iteration_colours,
    scaled_unit,
)

__all__ = ["confirmation_indices", "confirmed_indices", "convergence_figure", "drawn_for",
           "validation_figure"]


def drawn_for(iterations: Sequence[Mapping[str, Any]]) -> bool:
    """Whether the iteration figures have anything to show: two iterations or more.

    Examples
    --------
    >>> drawn_for([{"index": 1}]), drawn_for([{"index": 1}, {"index": 2}])
    (False, True)
    """
    return len(iterations) > 1


def confirmation_indices(iterations: Sequence[Mapping[str, Any]]) -> list[int]:
    """The iterations whose experiment was a confirmation dwell over the model's modes.

    Read from each iteration document's ``excitation.metadata.purpose`` (absent in folders
    written before confirmations existed: none).

    Examples
    --------
    >>> dwell = {"metadata": {"purpose": "confirmation"}}
    >>> confirmation_indices([{"index": 1, "excitation": {"metadata": {}}},
    ...                       {"index": 2, "excitation": dwell}])
    [2]
    """
    return [doc["index"] for doc in iterations
            if doc.get("excitation", {}).get("metadata", {}).get("purpose") == CONFIRMATION]


def confirmed_indices(iterations: Sequence[Mapping[str, Any]], band_hz: tuple[float, float]
                      ) -> list[int]:
    """The iterations whose valid model had every mode covered by its experiment's dwell.

    An iteration counts when its excitation's ``metadata["confirm_bands"]`` (the bands a
    designed experiment dwelt over: the designing model's modes +- 10 %) hold each physical
    mode in ``band_hz`` of the model fitted after it, +- 5 %: the confirmation the stop rule
    asks of a model below the threshold (:func:`identification.campaign_design.dwelt_over`,
    applied to the stored documents), and the model passed the validation gate (which holds
    the stop's ``dwell`` check, :func:`identification.validity.dwell_check`, where it was
    made): a model the data refute confirms nothing. Experiments without such bands (white
    noise, a plain log chirp, older folders) count as not confirming.

    Examples
    --------
    A model with a 1 Hz resonance, after experiments that dwelt at 0.91-1.1 Hz and at
    1.2-1.4 Hz:

    >>> from identification.model import ArmaxModel
    >>> root = np.exp(2 * np.pi * 0.05 * (-0.02 + 1j))
    >>> m = ArmaxModel.from_polynomials(np.real(np.poly([root, np.conj(root)])), [0.0, 1.0],
    ...                                 [1.0], dt=0.05)
    >>> model = json.loads(m.to_json()) | {"parameter_covariance": (1e-12 * np.eye(3)).tolist()}
    >>> docs = [{"index": k, "model": model, "excitation": {"metadata": {"confirm_bands": b}}}
    ...         for k, b in ((1, []), (2, [[0.91, 1.1]]), (3, [[1.2, 1.4]]))]
    >>> confirmed_indices(docs, (0.05, 5.0)), confirmed_indices(docs, (0.002, 5.0))
    ([2], [2])

    A model that failed the gate, here its dwell check, confirms nothing:

    >>> docs[1]["validation"] = {"passed": False, "checks": [{"name": "dwell", "passed": False}]}
    >>> confirmed_indices(docs, (0.05, 5.0))
    []
    """
    found = []
    for doc in iterations:
        bands = doc.get("excitation", {}).get("metadata", {}).get("confirm_bands")
        if not bands or (doc.get("validation") or {}).get("passed") is False:
            continue
        model = PolynomialModel.from_json(json.dumps(doc["model"]))
        if dwelt_over(model, [tuple(band) for band in bands], tuple(band_hz), model.dt):
            found.append(doc["index"])
    return found


def convergence_figure(
    iterations: Sequence[Mapping[str, Any]],
    threshold_db: float,
    experiment_seconds: Sequence[float],
    signals: Signals = GENERIC_SIGNALS,
    band_hz: tuple[float, float] | None = None,
) -> Figure:
    """Max weighted uncertainty and RMS one-step prediction error against iteration number.

    The lower axis shows the RMS error on all data so far (line) and on each experiment
    (markers in that experiment's colour, side by side in experiment order: experiment ``j``
    is the one iteration ``j`` added).
    The top axis gives the cumulative experiment time after each iteration.  Errors are in the
    output's unit with an SI prefix chosen from the largest (:func:`scaled_unit`).  A
    confirmation dwell's iteration (:func:`confirmation_indices`) is shaded on both axes and
    its tick reads "confirmation"; with ``band_hz``, an iteration whose designed experiment
    dwelt over its valid model's modes (:func:`confirmed_indices`) is hatched and its tick reads
    "confirmed", so the figure shows both conditions of a stop: below the threshold (top)
    and confirmed.

    Parameters
    ----------
    iterations : sequence of mapping
        Iteration documents (keys ``index``, ``max_weighted_db``, ``rms_error_all``,
        ``rms_errors``, and ``excitation.metadata.purpose`` where recorded).
    threshold_db : float
        Stop threshold [dB].
    experiment_seconds : sequence of float
        Duration [s] of each iteration's experiment.
    signals : Signals
        Names and units of input and output (the error is in the output's unit).
    band_hz : (float, float), optional
        Band of interest [Hz]: mark the iterations whose experiment's dwell part confirmed
        their model (the documents then need ``model``); None marks whole dwells only.

    Examples
    --------
    >>> docs = [{"index": k, "max_weighted_db": -10.0 * k, "rms_error_all": 1e-6,
    ...          "rms_errors": [1e-6] * k} for k in (1, 2)]
    >>> fig = convergence_figure(docs, -20.0, [60.0, 90.0], Signals(output_unit="rad"))
    >>> fig.axes[1].get_xlabel(), fig.axes[1].get_ylabel()
    ('iteration', 'RMS one-step prediction error [µrad]')
    >>> docs[1]["excitation"] = {"metadata": {"purpose": "confirmation"}}
    >>> fig = convergence_figure(docs, -20.0, [60.0, 90.0], Signals(output_unit="rad"))
    >>> [t.get_text() for t in fig.axes[1].get_xticklabels()]
    ['1', '2\\nconfirmation']
    """
    index = np.array([doc["index"] for doc in iterations])
    cumulative = np.cumsum(np.asarray(experiment_seconds, dtype=float))
    colours = iteration_colours(len(iterations))
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    ax_u, ax_e = fig.subplots(2, 1, sharex=True)
    ax_u.plot(index, [doc["max_weighted_db"] for doc in iterations], color=MODEL, marker="o",
              lw=1.6, label="max weighted uncertainty in band")
    ax_u.axhline(threshold_db, color=THRESHOLD, ls="--", lw=1.3,
                 label=f"threshold {threshold_db:g} dB")
    confirming = confirmation_indices(iterations)
    confirmed = [k for k in (confirmed_indices(iterations, band_hz) if band_hz else ())
                 if k not in confirming]
    for k in confirming:
        for ax in (ax_u, ax_e):
            ax.axvspan(k - 0.4, k + 0.4, color=BAND, alpha=BAND_ALPHA, lw=0,
                       label="confirmation dwell over the model's modes"
                       if ax is ax_u and k == confirming[0] else None)
    for k in confirmed:
        for ax in (ax_u, ax_e):
            ax.axvspan(k - 0.4, k + 0.4, facecolor="none", edgecolor=to_rgba(BAND, 0.35),
                       hatch="/", lw=0,
                       label="its experiment dwelt over the model's modes (confirmed)"
                       if ax is ax_u and k == confirmed[0] else None)
    ax_u.set_ylabel("max weighted uncertainty [dB]")
    ax_u.legend(fontsize=8, loc="upper right")
    ax_u.grid(True, alpha=0.3)
    signals = signals.mathtext_safe()
    peak = max(max([doc["rms_error_all"], *doc["rms_errors"]]) for doc in iterations)
    scale, unit = scaled_unit(peak, signals.unit("output"))
    ax_e.plot(index, [scale * doc["rms_error_all"] for doc in iterations], color=TRUTH, lw=1.6,
              marker="s", ms=5, label="all data so far", zorder=3)
    spread = 0.3 / max(len(iterations), 1)  # experiments side by side at each iteration
    for j, colour in enumerate(colours):
        offset = spread * (j - (len(iterations) - 1) / 2)
        ks = [doc["index"] + offset for doc in iterations if len(doc["rms_errors"]) > j]
        values = [scale * doc["rms_errors"][j] for doc in iterations
                  if len(doc["rms_errors"]) > j]
        ax_e.plot(ks, values, color=colour, marker="o", ms=6, ls="none",
                  label=f"experiment {j + 1}", zorder=4)
    ax_e.set_ylabel(f"RMS one-step prediction error [{unit}]")
    ax_e.set_xlabel("iteration")
    ax_e.grid(True, alpha=0.3)
    low, high = ax_e.get_ylim()
    ax_e.set_ylim(low, high + 0.35 * (high - low))
    ax_e.legend(fontsize=8, loc="upper center", ncol=min(4, len(iterations) + 1))
    ax_e.set_xticks(index, [f"{k}\nconfirmation" if k in confirming
                            else f"{k}\nconfirmed" if k in confirmed else f"{k}"
                            for k in index])
    ax_e.set_xlim(index[0] - 0.5, index[-1] + 0.5)
    top = ax_u.twiny()
    top.set_xlim(ax_e.get_xlim())
    top.set_xticks(index, [f"{s:g}" for s in cumulative])
    top.set_xlabel("cumulative experiment time [s]")
    return fig


def validation_figure(iterations: Sequence[Mapping[str, Any]],
                      signals: Signals = GENERIC_SIGNALS) -> Figure:
    """Validation on fresh data (the paper's Figure 8) next to the in-sample errors.

    At iteration ``k`` the model of iteration ``k - 1`` predicts experiment ``k`` before that
    experiment is fitted (``fresh_rms_error`` and ``fresh_fit_percent`` of the iteration
    documents): the top axis shows that one-step RMS error beside the in-sample error of
    model ``k`` on all data so far; the bottom axis the simulation fit of both.  Iteration 1
    has no earlier model; run folders written before this validation existed have no fresh
    values and show the in-sample curves only.

    Parameters
    ----------
    iterations : sequence of mapping
        Iteration documents (``index``, ``rms_error_all``, ``model.fit_percent`` and, when
        recorded, ``fresh_rms_error`` / ``fresh_fit_percent``).
    signals : Signals
        Names and units of input and output (the errors are in the output's unit).

    Examples
    --------
    >>> docs = [{"index": 1, "rms_error_all": 1.0e-6, "model": {"fit_percent": 95.0}},
    ...         {"index": 2, "rms_error_all": 1.1e-6, "model": {"fit_percent": 96.0},
    ...          "fresh_rms_error": 1.4e-6, "fresh_fit_percent": 93.0}]
    >>> fig = validation_figure(docs, Signals(output_unit="rad"))
    >>> fig.axes[0].get_ylabel(), fig.axes[1].get_ylabel()
    ('RMS one-step prediction error [µrad]', 'simulation fit [%]')
    >>> [line.get_label() for line in fig.axes[0].get_lines()]
    ['in sample: model k on all data so far', 'fresh: model k-1 on experiment k (not yet fitted)']
    """
    index = np.array([doc["index"] for doc in iterations], dtype=float)
    fresh_error = floats([doc.get("fresh_rms_error") for doc in iterations])
    fresh_fit = floats([doc.get("fresh_fit_percent") for doc in iterations])
    inside_error = floats([doc["rms_error_all"] for doc in iterations])
    inside_fit = floats([doc["model"].get("fit_percent") for doc in iterations])
    signals = signals.mathtext_safe()
    peak = float(np.nanmax(np.concatenate([inside_error, fresh_error])))
    scale, unit = scaled_unit(peak, signals.unit("output"))
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax_e, ax_f = fig.subplots(2, 1, sharex=True)
    for ax, inside, fresh in ((ax_e, scale * inside_error, scale * fresh_error),
                              (ax_f, inside_fit, fresh_fit)):
        ax.plot(index, inside, color=MODEL, marker="s", ms=5, lw=1.4,
                label="in sample: model k on all data so far")
        ax.plot(index, fresh, color=THRESHOLD, marker="D", ms=6, lw=1.4, ls="--",
                label="fresh: model k-1 on experiment k (not yet fitted)")
        ax.grid(True, alpha=0.3)
    ax_e.set_ylabel(f"RMS one-step prediction error [{unit}]")
    ax_e.set_ylim(0.0, 1.35 * scale * peak if np.isfinite(peak) and peak > 0 else 1.0)
    finite_fit = np.concatenate([inside_fit, fresh_fit])
    finite_fit = finite_fit[np.isfinite(finite_fit)]
    if finite_fit.size:
        ax_f.set_ylim(max(float(np.min(finite_fit)) - 5.0, -100.0), 101.0)
    ax_f.set_ylabel("simulation fit [%]")
    ax_f.set_xlabel("iteration k")
    ax_f.set_xticks(index)
    ax_f.set_xlim(index[0] - 0.5, index[-1] + 0.5)
    ax_e.legend(fontsize=8, loc="upper center", ncol=2)
    note = ("iteration 1 has no earlier model to validate" if np.isfinite(fresh_error).any()
            else "no fresh-data validation recorded: one iteration, or an older run folder")
    ax_e.set_title(f"Validation on fresh data, {signals.described('output')}\n({note})",
                   fontsize=10)
    return fig
