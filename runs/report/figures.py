"""The campaign report's figures: one function per figure, each returning a matplotlib Figure.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot, no global state),
so they render with the Agg canvas whatever backend the process has, and never pile up in a
figure manager.  They live in modules named for what they draw, all re-exported here:

- :mod:`runs.report.style`: colours, :class:`Signals` (names and units), axis helpers;
- :mod:`runs.report.bode`: Bode with the 95 % band, weighted uncertainty, disturbance PSD;
- :mod:`runs.report.iterations`: convergence and validation on fresh data;
- :mod:`runs.report.timedomain`: measured against model output, residual tests;
- :mod:`runs.report.roots`: the pole-zero map with each root's 95 % region;
- :mod:`runs.report.spectra`: the excitation spectra and inputs.

Examples
--------
>>> from runs.report import figures
>>> figures.bode_figure is __import__("runs.report.bode", fromlist=["x"]).bode_figure
True
"""

from __future__ import annotations

from runs.report.bode import bode_figure, disturbance_figure, polar_sigmas, uncertainty_figure
from runs.report.iterations import convergence_figure, validation_figure
from runs.report.roots import CHI2_2_95, poles_figure, root_covariances
from runs.report.spectra import excitation_figure, record_psd, welch_segment
from runs.report.style import (
    BAND,
    BAND_ALPHA,
    COHERENCE_MIN,
    CONFIDENCE_Z,
    ETFE,
    GENERIC_SIGNALS,
    LOW_COHERENCE,
    MODEL,
    THRESHOLD,
    TRUTH,
    Signals,
    iteration_colours,
    scaled_unit,
)
from runs.report.timedomain import compare_figure, residuals_figure

__all__ = [
    "BAND",
    "BAND_ALPHA",
    "CHI2_2_95",
    "COHERENCE_MIN",
    "CONFIDENCE_Z",
    "ETFE",
    "GENERIC_SIGNALS",
    "LOW_COHERENCE",
    "MODEL",
    "THRESHOLD",
    "TRUTH",
    "Signals",
    "bode_figure",
    "compare_figure",
    "convergence_figure",
    "disturbance_figure",
    "excitation_figure",
    "iteration_colours",
    "polar_sigmas",
    "poles_figure",
    "record_psd",
    "residuals_figure",
    "root_covariances",
    "scaled_unit",
    "uncertainty_figure",
    "validation_figure",
    "welch_segment",
]
