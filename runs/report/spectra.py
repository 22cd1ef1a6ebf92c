"""The excitation: each experiment's input spectrum (every sample weighed equally) and its input.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from scipy import signal

from identification.data import Experiment
from identification.segments import record_segments
from runs.report.style import (
    GENERIC_SIGNALS,
    Signals,
    frequency_ticks,
    iteration_colours,
    scaled_unit,
    shade_band,
)

__all__ = ["excitation_figure", "record_psd", "welch_segment"]


_MAX_TIME_PANELS = 10


_LINE_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))


def welch_segment(experiments: Sequence[Experiment], band_hz: Sequence[float]) -> int:
    """Welch segment length giving about four bins below the band's lower edge.

    A power of two, at most the shortest experiment's length.

    Examples
    --------
    >>> e = Experiment(np.zeros(1200), np.zeros(1200), dt=0.05)
    >>> welch_segment([e], (0.2, 3.0))
    512
    """
    dt = experiments[0].dt
    wanted = 2 ** int(np.ceil(np.log2(4.0 / (band_hz[0] * dt))))
    return int(min(wanted, min(len(e) for e in experiments)))


def record_psd(u: np.ndarray, dt: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD of ``u`` [unit^2/Hz] in which every sample of the record counts equally.

    ``scipy.signal.welch`` steps its segments by ``nperseg / 2`` from the start and leaves out
    the samples after the last whole step: up to half a segment at the end (the top 2.7-5 Hz
    of a 4800-sample log chirp with 2048-sample segments), and its Hann taper weighs the first
    and last half segment down.  Here the record's mean is removed, it is padded with zeros,
    and periodic Hann segments of ``L`` samples (``nperseg`` rounded down to a multiple of 4,
    at most the record) start every ``L / 4`` samples from ``L / 4 - L`` until the record's
    end (:func:`identification.segments.record_segments`), so every sample lies in four
    segments whose squared windows sum to the same constant (3/2).  The ``K`` averaged
    periodograms (density scaling, as scipy's) are rescaled by ``K (L / 4) / N`` for the
    padding, so the PSD integrates to the record's mean square exactly (Parseval) and a
    band's power is the power the record puts there, wherever it lies.

    Examples
    --------
    Unit white noise: its PSD integrates to its mean square, and its level is 2 dt:

    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(4800)
    >>> f, psd = record_psd(u, 0.05, 512)
    >>> len(f), bool(np.isclose(np.sum(psd) * (f[1] - f[0]), np.var(u)))
    (257, True)
    >>> round(float(np.median(psd[1:-1])) / (2 * 0.05), 1)
    1.0
    """
    u = np.asarray(u, dtype=float)
    u = u - np.mean(u)
    length = 4 * max(1, min(int(nperseg), u.size) // 4)
    hop = length // 4
    segments = record_segments(u, length, hop)
    f, psd = signal.periodogram(segments, fs=1.0 / dt, window="hann", detrend=False, axis=-1)
    return f, psd.sum(axis=0) * (hop / u.size)


def excitation_figure(
    experiments: Sequence[Experiment],
    labels: Sequence[str],
    band_hz: Sequence[float],
    signals: Signals = GENERIC_SIGNALS,
) -> Figure:
    """Input power spectral density of each experiment (Welch), and each input over time.

    The left axis is the one-sided Welch PSD [input unit^2/Hz] of the whole record
    (:func:`record_psd`: Hann segments of the length of :func:`welch_segment`, every sample
    weighed equally), shown over 60 dB below the highest peak; experiments of the same kind
    (repeated dwell chirps over one band) are told apart by line style as well as colour.
    Small time-series panels of each input are added on the right when there
    are at most ten experiments, in the input's unit with an SI prefix chosen from the
    largest value (:func:`scaled_unit`).

    Parameters
    ----------
    experiments : sequence of Experiment
        The experiments, in iteration order.
    labels : sequence of str
        Legend text of each.
    band_hz : (float, float)
        Band of interest [Hz].
    signals : Signals
        Names and units of input and output.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> e = Experiment(rng.standard_normal(1024) * 1e-3, np.zeros(1024), dt=0.05)
    >>> fig = excitation_figure([e], ["1: white"], (0.2, 3.0), Signals("torque", "N m"))
    >>> fig.axes[0].get_ylabel(), fig.axes[1].get_title()
    ('input PSD [(N m)$^2$/Hz]', 'torque [mN m] over time [s]')
    """
    count = len(experiments)
    panels = count <= _MAX_TIME_PANELS
    fig = Figure(figsize=(11.0, max(5.0, 0.9 * count + 1.5)) if panels else (8.0, 5.0),
                 layout="constrained")
    grid = fig.add_gridspec(count if panels else 1, 2 if panels else 1,
                            width_ratios=[3, 2] if panels else None)
    ax = fig.add_subplot(grid[:, 0])
    shade_band(ax, band_hz)
    signals = signals.mathtext_safe()
    colours = iteration_colours(count)
    nperseg = welch_segment(experiments, band_hz)
    peak = 0.0
    for k, (experiment, label, colour) in enumerate(zip(experiments, labels, colours,
                                                        strict=True)):
        f, psd = record_psd(experiment.u, experiment.dt, nperseg)
        ax.loglog(f[1:], psd[1:], color=colour, lw=1.6 if k < 2 else 1.3,
                  ls=_LINE_STYLES[k % len(_LINE_STYLES)], label=label)
        peak = max(peak, float(np.max(psd[1:])))
    ax.set_ylim(peak * 1e-6, peak * 3.0)
    ax.set_xlim(band_hz[0] / 5.0, 0.5 / experiments[0].dt)
    frequency_ticks(ax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"input PSD [{signals.squared('input')}/Hz]")
    ax.set_title(f"Spectra of the {signals.input_name} (Welch over the whole record, "
                 f"{nperseg}-sample Hann segments)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center",
               ncol=min(count + 1, 5), fontsize=8, title="iteration: excitation",
               title_fontsize=8)
    if panels:
        _draw_inputs(fig, grid, experiments, labels, colours, signals)
    return fig


def _draw_inputs(fig: Figure, grid: Any, experiments: Sequence[Experiment],
                 labels: Sequence[str], colours: Sequence[Any], signals: Signals) -> None:
    peak = max(float(np.max(np.abs(e.u))) for e in experiments)
    scale, unit = scaled_unit(peak, signals.unit("input"))
    limit = 1.1 * scale * peak if peak > 0.0 else 1.0
    axes = []
    for row, (experiment, label, colour) in enumerate(zip(experiments, labels, colours,
                                                          strict=True)):
        ax = fig.add_subplot(grid[row, 1])
        ax.plot(experiment.t, scale * experiment.u, color=colour, lw=0.6)
        ax.set_ylim(-limit, limit)
        ax.set_xlim(0.0, experiment.duration)
        ax.text(0.01, 0.95, label, transform=ax.transAxes, fontsize=7, va="top",
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 1})
        ax.tick_params(labelsize=7)
        axes.append(ax)
    axes[0].set_title(f"{signals.input_name} [{unit}] over time [s]", fontsize=9)
    axes[-1].set_xlabel("time [s]", fontsize=8)
