"""Report figure of a designed campaign: predicted against achieved uncertainty per experiment.

With ``design = "optimal"`` every iteration that designs the next experiment records the
weighted uncertainty predicted after it (``predicted_weighted_db``) and its predicted duration
(``next_duration``); the next iteration's document holds what was achieved.  The figure shows
both curves per designed experiment and, below, the in-band maxima, so a design can be trusted
or its error seen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import pairwise
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from runs.report.style import THRESHOLD, floats, frequency_ticks, iteration_colours, shade_band

__all__ = ["designed_pairs", "prediction_figure"]


def designed_pairs(iterations: Sequence[Mapping[str, Any]]
                   ) -> list[tuple[Mapping[str, Any], Mapping[str, Any]]]:
    """(designing iteration, achieving iteration) for every experiment with a prediction.

    Examples
    --------
    >>> docs = [{"index": 1}, {"index": 2, "predicted_weighted_db": [0.0]}, {"index": 3}]
    >>> [(a["index"], b["index"]) for a, b in designed_pairs(docs)]
    [(2, 3)]
    """
    return [(before, after) for before, after in pairwise(iterations)
            if before.get("predicted_weighted_db") is not None]


def prediction_figure(
    iterations: Sequence[Mapping[str, Any]],
    band_hz: Sequence[float],
    threshold_db: float,
) -> Figure:
    """Predicted (dashed) and achieved (solid) weighted uncertainty of each designed experiment.

    Top: the curves over frequency, one colour per designed experiment.  Bottom: their in-band
    maxima per experiment, predicted (open) and achieved (filled), against the threshold, with
    the designed duration as label.

    Parameters
    ----------
    iterations : sequence of mapping
        Iteration documents of a run folder; those with ``predicted_weighted_db`` designed the
        next experiment.
    band_hz : (float, float)
        Band of interest [Hz].
    threshold_db : float
        Stop threshold [dB].

    Examples
    --------
    >>> f = [0.1, 1.0, 10.0]
    >>> docs = [{"index": 2, "f_hz": f, "weighted_db": [-50.0, -8.0, -50.0],
    ...          "predicted_weighted_db": [-55.0, -21.0, -55.0], "next_duration": 300.0},
    ...         {"index": 3, "f_hz": f, "weighted_db": [-54.0, -19.5, -54.0]}]
    >>> prediction_figure(docs, (0.5, 2.0), -20.0).axes[1].get_ylabel()
    'in-band maximum [dB]'
    """
    pairs = designed_pairs(iterations)
    if not pairs:
        raise ValueError("no iteration holds a predicted uncertainty (design = 'optimal')")
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, height_ratios=(3, 2))
    shade_band(top, band_hz)
    colours = iteration_colours(len(pairs))
    in_band, maxima = [], []
    for (before, after), colour in zip(pairs, colours, strict=True):
        f = floats(after["f_hz"])
        inside = (f >= band_hz[0]) & (f <= band_hz[1])
        predicted = floats(before["predicted_weighted_db"])
        achieved = floats(after["weighted_db"])
        label = f"experiment {after['index']}"
        top.semilogx(f, predicted, color=colour, ls="--", lw=1.3)
        top.semilogx(f, achieved, color=colour, lw=1.6, label=label)
        in_band += [predicted[inside], achieved[inside]]
        maxima.append((after["index"], float(np.max(predicted[inside])),
                       float(np.max(achieved[inside])), float(before.get("next_duration", 0.0))))
    top.axhline(threshold_db, color=THRESHOLD, ls="--", lw=1.2,
                label=f"threshold {threshold_db:g} dB")
    top.plot([], [], color="0.3", ls="--", label="predicted (dashed)")
    values = np.concatenate(in_band)
    top.set_ylim(min(threshold_db, float(np.min(values))) - 10.0,
                 max(threshold_db, float(np.max(values))) + 5.0)
    top.set_xlim(f[0], f[-1])
    frequency_ticks(top)
    top.set_xlabel("frequency [Hz]")
    top.set_ylabel("weighted relative uncertainty [dB]")
    top.set_title("Designed experiments: predicted (dashed) and achieved (solid) uncertainty")
    top.grid(True, which="both", alpha=0.3)
    top.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    index = np.array([m[0] for m in maxima])
    bottom.plot(index, [m[1] for m in maxima], "o", mfc="none", color="C0", ms=8,
                label="predicted")
    bottom.plot(index, [m[2] for m in maxima], "o", color="C1", label="achieved")
    for number, predicted, achieved, planned in maxima:
        bottom.annotate(f"{planned:.0f} s", (number, max(predicted, achieved)),
                        textcoords="offset points", xytext=(0, 7), ha="center", fontsize=8)
    bottom.axhline(threshold_db, color=THRESHOLD, ls="--", lw=1.2)
    bottom.set_xticks(index)
    bottom.set_xlabel("experiment (label: designed duration)")
    bottom.set_ylabel("in-band maximum [dB]")
    bottom.margins(x=0.15, y=0.25)
    bottom.grid(True, alpha=0.3)
    bottom.legend(fontsize=8)
    return fig
