"""Time-domain figures of a model: measured against simulated and predicted, and residual tests.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from identification.data import Experiment
from runs.report.style import (
    ETFE,
    GENERIC_SIGNALS,
    MODEL,
    THRESHOLD,
    Signals,
    floats,
    scaled_unit,
)

__all__ = ["compare_figure", "residuals_figure"]


def _fit_percent(y: np.ndarray, predicted: np.ndarray) -> float:
    with np.errstate(over="ignore", invalid="ignore"):
        miss = float(np.linalg.norm(y - predicted))
    return 100.0 * (1.0 - miss / float(np.linalg.norm(y - np.mean(y))))


def compare_figure(model: Any, experiments: Sequence[Experiment], labels: Sequence[str],
                   horizon: int = 10, signals: Signals = GENERIC_SIGNALS,
                   most: int = 3) -> Figure:
    """Measured output against the model's simulated and ``horizon``-step predicted output.

    Two panels per experiment (the last ``most`` of them), as MATLAB ``compare`` draws it:
    above, measured (wide grey under the others), simulated ``G u`` (blue) and the
    ``horizon``-step-ahead prediction (orange, dashed), each with its fit
    ``100 (1 - |y - y_hat| / |y - mean y|)`` [%] in the legend; below, what the model misses,
    ``y - y_hat`` of both, on its own scale (a good model's curves coincide above, so the
    residual is where they differ).  Predictions use the model's own predictor
    (:meth:`predict`), conditioned on each experiment's first samples.  The output is named
    and in its unit with an SI prefix chosen from the data.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> m = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.1], [1.0], dt=0.05)
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(400)
    >>> e = Experiment(u, m.simulate(u) + 1e-3 * rng.standard_normal(400), dt=0.05)
    >>> fig = compare_figure(m, [e], ["1: white"], signals=Signals("torque", "N m", "angle",
    ...                                                            "rad"))
    >>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    ['measured', 'simulated, fit 99.5 %', '10-step predicted, fit 99.5 %']
    >>> fig.axes[0].get_ylabel(), fig.axes[1].get_ylabel()
    ('angle\\n[mrad]', 'measured - model\\n[mrad]')
    """
    shown = list(zip(experiments, labels, strict=True))[-most:]
    signals = signals.mathtext_safe()
    peak = max(float(np.max(np.abs(e.y))) for e, _ in shown)
    scale, unit = scaled_unit(peak, signals.unit("output"))
    fig = Figure(figsize=(9.0, 3.0 * len(shown) + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(2 * len(shown), 1, height_ratios=[2.2, 1.2] * len(shown)))
    for k, (experiment, label) in enumerate(shown):
        ax, below = axes[2 * k], axes[2 * k + 1]
        simulated = model.predict(experiment, math.inf)
        predicted = model.predict(experiment, horizon)
        ax.plot(experiment.t, scale * experiment.y, color="0.55", lw=2.6, label="measured")
        ax.plot(experiment.t, scale * simulated, color=MODEL, lw=0.9,
                label=f"simulated, fit {_fit_percent(experiment.y, simulated):.1f} %")
        ax.plot(experiment.t, scale * predicted, color=ETFE, lw=0.9, ls="--",
                label=f"{horizon}-step predicted, fit "
                      f"{_fit_percent(experiment.y, predicted):.1f} %")
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + 0.3 * (high - low))  # headroom for the legend
        ax.set_ylabel(f"{signals.output_name}\n[{unit}]", fontsize=9)
        ax.set_title(f"experiment {label}", fontsize=9, loc="left")
        ax.legend(fontsize=8, loc="upper right", ncol=3, framealpha=0.9)
        _draw_misses(below, experiment, simulated, predicted, horizon, signals)
        for each in (ax, below):
            each.set_xlim(0.0, experiment.duration)
            each.grid(True, alpha=0.3)
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Measured and model {signals.output_name}, and what the model misses",
                 fontsize=11)
    return fig


def _draw_misses(ax: Any, experiment: Experiment, simulated: np.ndarray,
                 predicted: np.ndarray, horizon: int, signals: Signals) -> None:
    """``y - y_hat`` of the simulation and the prediction, with their RMS."""
    misses = experiment.y - simulated, experiment.y - predicted
    peak = max(float(np.nanmax(np.abs(m))) for m in misses)
    scale, unit = scaled_unit(peak, signals.unit("output"))
    for miss, colour, style, what in ((misses[0], MODEL, "-", "simulation"),
                                      (misses[1], ETFE, "--", f"{horizon}-step prediction")):
        rms = float(np.sqrt(np.nanmean(miss ** 2)))
        ax.plot(experiment.t, scale * miss, color=colour, lw=0.8, ls=style,
                label=f"{what}: RMS {scale * rms:.3g} {unit}")
    ax.axhline(0.0, color="0.3", lw=0.6)
    low, high = ax.get_ylim()
    ax.set_ylim(low, high + 0.45 * (high - low))
    ax.set_ylabel(f"measured - model\n[{unit}]", fontsize=9)
    ax.legend(fontsize=7.5, loc="upper right", ncol=2, framealpha=0.9)


def residuals_figure(tests: Mapping[str, Any], dt: float, advisory: bool = False) -> Figure:
    """Residual autocorrelation and residual-input cross-correlation with their bounds.

    The shaded strip is the pointwise ``1 - alpha`` bound (what MATLAB ``resid`` draws), the
    dashed lines the family-wise bound the verdicts use; titles give the verdicts.  The
    autocorrelation axis is scaled to the lags >= 1 (``r_e(0) = 1`` is off scale).

    Parameters
    ----------
    tests : mapping
        The ``residuals`` document of an iteration (fields of
        :class:`identification.residuals.ResidualTests` as plain values).
    dt : float
        Sample period [s], to state a lag in seconds.
    advisory : bool
        Whether whiteness was advisory for the model
        (:func:`identification.validity.whiteness_binds`): the titles say so.

    Examples
    --------
    >>> tests = {"auto_lags": [0, 1, 2], "autocorrelation": [1.0, 0.01, -0.02],
    ...          "cross_lags": [-2, -1, 0, 1, 2], "cross_correlation": [0.0, 0.01, 0.0, 0.02, 0.0],
    ...          "autocorrelation_bound": 0.05, "cross_correlation_bound": 0.05,
    ...          "autocorrelation_family_bound": 0.08, "cross_correlation_family_bound": 0.08,
    ...          "ljung_box": 1.0, "ljung_box_dof": 1, "ljung_box_p_value": 0.3,
    ...          "whiteness_passed": True, "autocorrelation_passed": True,
    ...          "independence_passed": True, "passed": True, "n_samples": 400, "alpha": 0.01}
    >>> residuals_figure(tests, 0.05).axes[1].get_xlabel()
    'lag [samples of 0.05 s]'
    """
    confidence = f"{100 * (1 - tests['alpha']):g} %"
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    ax_a, ax_c = fig.subplots(2, 1)
    panels = (
        (ax_a, "auto_lags", "autocorrelation", "autocorrelation_bound",
         "autocorrelation_family_bound", "r_e(k)"),
        (ax_c, "cross_lags", "cross_correlation", "cross_correlation_bound",
         "cross_correlation_family_bound", "r_eu(k)"),
    )
    for ax, lag_key, value_key, bound_key, family_key, name in panels:
        lags = np.asarray(tests[lag_key], dtype=float)
        values = floats(tests[value_key])
        bound, family = tests[bound_key], tests[family_key]
        ax.axhspan(-bound, bound, color=MODEL, alpha=0.15, lw=0,
                   label=f"pointwise {confidence} bound")
        for sign in (-1, 1):
            ax.axhline(sign * family, color=THRESHOLD, ls="--", lw=1.1,
                       label=f"family-wise {confidence} bound" if sign > 0 else None)
        ax.vlines(lags, 0.0, values, color=MODEL, lw=1.2)
        ax.plot(lags, values, "o", color=MODEL, ms=3.5, label=name)
        ax.axhline(0.0, color="0.3", lw=0.6)
        scale_values = values[lags >= 1] if value_key == "autocorrelation" else values
        limit = max(family, float(np.nanmax(np.abs(scale_values))))
        ax.set_ylim(-1.25 * limit, 1.75 * limit)  # headroom above for the legend
        ax.set_xlim(lags[0] - 0.5, lags[-1] + 0.5)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right", ncol=3, framealpha=0.9)
    ax_a.annotate("r_e(0) = 1 (off scale)", xy=(0, ax_a.get_ylim()[1]), xytext=(4, -12),
                  textcoords="offset points", fontsize=8, color="0.3")
    ax_a.set_title(
        f"Residual autocorrelation{' (advisory)' if advisory else ''}: Ljung-Box "
        f"{_verdict(tests['whiteness_passed'])} (Q = {tests['ljung_box']:.3g}, "
        f"{tests['ljung_box_dof']} dof, p = {tests['ljung_box_p_value']:.2g}); lags 1..M "
        f"within family bound: {_verdict(tests['autocorrelation_passed'])}", fontsize=9)
    ax_c.set_title(
        "Residual-input cross-correlation (k > 0: past inputs): lags 0..M within family "
        f"bound: {_verdict(tests['independence_passed'])}", fontsize=9)
    ax_a.set_ylabel("autocorrelation")
    ax_a.set_xlabel(f"lag [samples of {dt:g} s]")
    ax_c.set_ylabel("cross-correlation")
    ax_c.set_xlabel(f"lag [samples of {dt:g} s]")
    white = tests["whiteness_passed"] and tests["autocorrelation_passed"]
    outcome = ("PASS but for whiteness, which is advisory for this fit"
               if advisory and not white and tests["independence_passed"]
               else _verdict(tests["passed"]))
    fig.suptitle(f"Residual tests on {tests['n_samples']} prediction errors: {outcome}",
                 fontsize=11)
    return fig


def _verdict(passed: bool) -> str:
    return "PASS" if passed else "FAIL"
