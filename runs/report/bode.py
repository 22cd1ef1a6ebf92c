"""Frequency-domain figures of a model: Bode with its 95 % band, uncertainty, disturbance.

The Bode figure's band comes from the 2 x 2 covariance of ``(Re G, Im G)`` at each frequency
(:func:`polar_sigmas`); the uncertainty figure draws each iteration's band-weighted relative
uncertainty against the threshold; the disturbance figure the noise model's one-sided PSD.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator

from identification.etfe import EtfeResult
from identification.model import ArmaxModel
from runs.report.style import (
    COHERENCE_MIN,
    CONFIDENCE_Z,
    ETFE,
    GENERIC_SIGNALS,
    LOW_COHERENCE,
    MODEL,
    THRESHOLD,
    TRUTH,
    Signals,
    bode_grid,
    db,
    floats,
    frequency_ticks,
    iteration_colours,
    shade_band,
)

__all__ = ["bode_figure", "disturbance_figure", "polar_sigmas", "uncertainty_figure"]


def _align_phase(f_hz: np.ndarray, phase_deg: np.ndarray, ref_f: np.ndarray,
                 ref_phase_deg: np.ndarray, at_hz: float) -> np.ndarray:
    """Shift an unwrapped phase by a multiple of 360 deg to meet the reference at ``at_hz``."""
    mine = np.interp(np.log(at_hz), np.log(f_hz), phase_deg)
    theirs = np.interp(np.log(at_hz), np.log(ref_f), ref_phase_deg)
    return phase_deg + 360.0 * np.round((theirs - mine) / 360.0)


def polar_sigmas(model: ArmaxModel, f_hz: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``G`` and the radial and tangential standard deviations of ``G`` at ``f_hz``.

    With ``C`` the 2 x 2 covariance of ``(Re G, Im G)``, ``r = (Re G, Im G) / |G|`` and
    ``t = (-Im G, Re G) / |G|``: ``sigma_r = sqrt(r^T C r)`` is the first-order standard
    deviation of ``|G|`` and ``sigma_t / |G| = sqrt(t^T C t) / |G|`` that of ``arg G`` [rad].

    Examples
    --------
    A pure gain ``b0`` with variance 0.01 has all its uncertainty along the radius:

    >>> m = ArmaxModel.from_polynomials([1.0], [0.0, 2.0], [1.0], dt=1.0)
    >>> m = ArmaxModel(m.a, m.b, m.c, 1, 1.0, 1.0, np.array([[0.01]]), 1.0, 100)
    >>> G, radial, tangential = polar_sigmas(m, np.array([0.0]))
    >>> float(radial[0]), float(tangential[0])
    (0.1, 0.0)
    """
    G, cov = model.frequency_response_covariance(f_hz)
    magnitude = np.abs(G)
    radial = np.stack([G.real, G.imag], axis=-1) / magnitude[:, None]
    tangential = np.stack([-radial[:, 1], radial[:, 0]], axis=-1)
    sigma_r = np.sqrt(np.einsum("fi,fij,fj->f", radial, cov, radial))
    sigma_t = np.sqrt(np.einsum("fi,fij,fj->f", tangential, cov, tangential))
    return G, sigma_r, sigma_t


def bode_figure(
    model: ArmaxModel,
    band_hz: Sequence[float],
    truth: tuple[np.ndarray, np.ndarray] | None = None,
    measured: EtfeResult | None = None,
    measured_label: str = "ETFE",
    f_hz: np.ndarray | None = None,
    signals: Signals = GENERIC_SIGNALS,
) -> Figure:
    """Bode magnitude and phase of ``model`` with its 95 % band, the truth and the ETFE.

    The band comes from the 2 x 2 covariance ``C`` of ``(Re G, Im G)`` at each frequency
    (first-order propagation of the parameter covariance).  With ``r = (Re G, Im G) / |G|`` the
    radial and ``t = (-Im G, Re G) / |G|`` the tangential unit vector, ``sigma_r^2 = r^T C r``
    is the standard deviation of ``|G|`` and ``sigma_t^2 = t^T C t`` that of ``|G|`` times the
    phase, so the magnitude band is ``|G| +- 1.96 sigma_r`` (in dB; the lower edge is dropped to
    the axis where it would reach zero) and the phase band ``arg G +- 1.96 sigma_t / |G|``
    (at most +-180 deg).  The third axis compares the 95 % bound of the complex error,
    ``1.96 sigma_G / |G|`` with ``sigma_G^2 = trace C`` (dash-dotted), with the actual error
    against the truth when a truth is given (dotted; the truth itself is dashed).  With an
    ETFE a fourth axis shows its coherence; ETFE points where the input put no power
    (below 1e-4 of its median spectrum) are left out.  The truth's unwrapped phase is
    shifted by a multiple of 360 deg to meet the model's at the band centre; each ETFE phase
    is wrapped to within 180 deg of the model's.  ETFE points with coherence below
    :data:`COHERENCE_MIN` are drawn small and grey.

    Parameters
    ----------
    model : ArmaxModel
        The identified model (plant ``B/A``).
    band_hz : (float, float)
        Band of interest [Hz], shaded.
    truth : (ndarray, ndarray), optional
        Truth frequencies [Hz] and complex response, same units as the model.
    measured : EtfeResult, optional
        An empirical estimate drawn as points, greyed where coherence is low.
    measured_label : str
        Legend text of ``measured``.
    f_hz : ndarray, optional
        Grid of the model curves [Hz]; default log-spaced from a tenth of the band's lower
        edge to the Nyquist frequency.
    signals : Signals
        Names and units of input and output (magnitude label and legend title).

    Returns
    -------
    Figure

    Examples
    --------
    >>> m = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.1], [1.0], dt=0.05)
    >>> fig = bode_figure(m, (0.2, 3.0), signals=Signals("torque", "N m", "angle", "rad"))
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['magnitude [dB re 1 rad/(N m)]', 'phase [deg]', 'relative error [dB]']
    >>> fig.axes[0].get_legend().get_title().get_text()
    'torque [N m] to angle [rad]'
    >>> bode_figure(m, (0.2, 3.0)).axes[0].get_ylabel()
    'magnitude [dB re 1 output units/(input units)]'

    With an ETFE, a coherence panel is added at the bottom:

    >>> from identification.data import Experiment
    >>> from identification.etfe import etfe
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(2048)
    >>> data = Experiment(u, m.simulate(u) + 1e-3 * rng.standard_normal(2048), dt=0.05)
    >>> fig = bode_figure(m, (0.2, 3.0), measured=etfe(data, nperseg=256))
    >>> fig.axes[3].get_ylabel()
    'coherence'
    """
    f = bode_grid(band_hz, model.dt) if f_hz is None else np.asarray(f_hz, dtype=float)
    G, sigma_r, sigma_t = polar_sigmas(model, f)
    points = _truth_on(truth, f) if truth is not None else None
    rows = 4 if measured is not None else 3
    fig = Figure(figsize=(8.0, 9.6 if measured is not None else 8.2), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, height_ratios=[3, 2, 1.6, 1.1][:rows])
    ax_mag, ax_phase, ax_rel = axes[:3]
    for ax in axes:
        shade_band(ax, band_hz, label=ax is ax_mag)
        ax.grid(True, which="both", alpha=0.3)
    signals = signals.mathtext_safe()
    _draw_magnitude(ax_mag, f, G, sigma_r, points)
    ax_mag.set_ylabel(f"magnitude [dB re 1 {signals.response_unit}]")
    phase = _draw_phase(ax_phase, f, G, sigma_t, points, band_hz)
    if measured is not None:
        _draw_etfe(ax_mag, ax_phase, measured, measured_label, f, phase)
        _draw_coherence(axes[3], measured, f)
    _draw_relative_error(ax_rel, model, f, G, np.hypot(sigma_r, sigma_t), points)
    ax_mag.set_xlim(f[0], f[-1])
    frequency_ticks(axes[-1])
    axes[-1].set_xlabel("frequency [Hz]")
    handles, labels = ax_mag.get_legend_handles_labels()
    more_handles, more_labels = ax_rel.get_legend_handles_labels()
    ax_mag.legend(handles + more_handles, labels + more_labels, loc="lower center",
                  bbox_to_anchor=(0.5, 1.02), ncol=_legend_columns(labels + more_labels),
                  fontsize=8, borderaxespad=0.0,
                  title=signals.direction, title_fontsize=9)
    return fig


def _legend_columns(labels: Sequence[str], width_chars: int = 110) -> int:
    """Most columns (at most 3) whose longest labels fit ``width_chars`` side by side.

    Legends fill column by column, so column ``j`` holds labels ``j * rows ...``.  About 110
    characters of 8-point text fit across the Bode figure, each column's handle and padding
    taking about six of them.
    """
    for columns in (3, 2):
        rows = -(-len(labels) // columns)
        widest = [max(len(label) for label in labels[j:j + rows])
                  for j in range(0, len(labels), rows)]
        if sum(widest) + 6 * len(widest) <= width_chars:
            return columns
    return 1


def _draw_magnitude(ax: Any, f: np.ndarray, G: np.ndarray, sigma_r: np.ndarray,
                    truth: tuple[np.ndarray, np.ndarray] | None) -> None:
    magnitude = np.abs(G)
    lows = [db(magnitude)]
    if truth is not None:
        ax.semilogx(truth[0], db(np.abs(truth[1])), color=TRUTH, lw=1.2, ls="--",
                    label="truth", zorder=4)
        lows.append(db(np.abs(truth[1])))
    bottom = float(np.nanmin(np.concatenate(lows))) - 10.0
    upper = db(magnitude + CONFIDENCE_Z * sigma_r)
    lower = np.maximum(db(np.maximum(magnitude - CONFIDENCE_Z * sigma_r, 0.0)), bottom)
    ax.fill_between(f, lower, upper, color=MODEL, alpha=0.25, lw=0,
                    label="model 95 % confidence", zorder=2)
    ax.semilogx(f, db(magnitude), color=MODEL, lw=1.6, label="identified model", zorder=3)
    ax.set_ylim(bottom, max(float(np.nanmax(upper)) + 5.0, bottom + 20.0))


def _draw_phase(ax: Any, f: np.ndarray, G: np.ndarray, sigma_t: np.ndarray,
                truth: tuple[np.ndarray, np.ndarray] | None, band_hz: Sequence[float]
                ) -> np.ndarray:
    """Draw the phase with its band (and the truth's); return the model's unwrapped phase.

    The axis spans the model's phase from a third of the band's lower edge to 1.5 times its
    upper edge; further out an over-parameterised model's phase may wander by turns.
    """
    centre_hz = float(np.sqrt(band_hz[0] * band_hz[1]))
    phase = np.degrees(np.unwrap(np.angle(G)))
    half = np.degrees(np.minimum(CONFIDENCE_Z * sigma_t / np.abs(G), np.pi))
    if truth is not None:
        unwrapped = np.degrees(np.unwrap(np.angle(truth[1])))
        ax.semilogx(truth[0], _align_phase(truth[0], unwrapped, f, phase, centre_hz),
                    color=TRUTH, lw=1.2, ls="--", zorder=4)
    ax.fill_between(f, phase - half, phase + half, color=MODEL, alpha=0.25, lw=0, zorder=2)
    ax.semilogx(f, phase, color=MODEL, lw=1.6, zorder=3)
    near = (f >= band_hz[0] / 3.0) & (f <= band_hz[1] * 1.5)  # far out of band may wander
    near = near if near.any() else np.ones_like(near)
    low = 45.0 * np.floor(np.nanmin(phase[near]) / 45.0) - 45.0
    high = 45.0 * np.ceil(np.nanmax(phase[near]) / 45.0) + 45.0
    ax.set_ylim(low, high)
    step = 90.0 if high - low <= 720.0 else 180.0  # at most about ten labelled ticks
    ax.yaxis.set_major_locator(FixedLocator(np.arange(-3600.0, 3601.0, step)))
    ax.set_ylabel("phase [deg]")
    return phase


def _draw_relative_error(ax: Any, model: ArmaxModel, f: np.ndarray, G: np.ndarray,
                         sigma_g: np.ndarray, truth: tuple[np.ndarray, np.ndarray] | None
                         ) -> None:
    bound_db = db(CONFIDENCE_Z * sigma_g / np.abs(G))
    finite = bound_db[np.isfinite(bound_db)]
    floor = float(np.min(finite)) - 20.0 if finite.size else -100.0
    tops = [finite, np.zeros(1)]
    if truth is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            error_db = db(np.abs(model.frequency_response(truth[0]) - truth[1])
                           / np.abs(truth[1]))
        ax.semilogx(truth[0], error_db, color=TRUTH, lw=1.5, ls=":",
                    label="model error |G - G_truth| / |G_truth|")
        tops.append(error_db[np.isfinite(error_db)])
    ax.fill_between(f, floor, np.maximum(bound_db, floor), color=MODEL, alpha=0.12, lw=0)
    ax.semilogx(f, bound_db, color=MODEL, lw=1.3, ls="-.",
                label="95 % error bound 1.96 sigma_G / |G|")
    ax.set_ylim(floor, min(float(np.max(np.concatenate(tops))), 20.0) + 5.0)
    ax.set_ylabel("relative error [dB]")


def _truth_on(truth: tuple[np.ndarray, np.ndarray], f: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """The truth points inside the model grid's span."""
    tf, tg = np.asarray(truth[0], dtype=float), np.asarray(truth[1])
    shown = (tf >= f[0]) & (tf <= f[-1])
    return tf[shown], tg[shown]


def _excited(measured: EtfeResult, f_model: np.ndarray) -> np.ndarray:
    """ETFE bins inside the model grid where the input has power (>= 1e-4 of its median).

    Where the input put no power the ratio of spectra is noise over nothing: such points
    carry no information and would scatter off the axes.
    """
    inside = (measured.f_hz >= f_model[0]) & (measured.f_hz <= f_model[-1])
    inside &= np.isfinite(measured.response)
    power = measured.input_spectrum
    return inside & (power >= 1e-4 * np.median(power[inside])) if inside.any() else inside


def _draw_coherence(ax: Any, measured: EtfeResult, f_model: np.ndarray) -> None:
    """Magnitude-squared coherence of the ETFE's data, with the :data:`COHERENCE_MIN` line."""
    shown = _excited(measured, f_model)
    coherence = np.nan_to_num(measured.coherence[shown])
    good = coherence >= COHERENCE_MIN
    ax.scatter(measured.f_hz[shown][good], coherence[good], s=6, color=ETFE, lw=0, zorder=5)
    ax.scatter(measured.f_hz[shown][~good], coherence[~good], s=4, color=LOW_COHERENCE, lw=0,
               zorder=5)
    ax.axhline(COHERENCE_MIN, color=THRESHOLD, ls=":", lw=1.0)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("coherence")


def _draw_etfe(ax_mag: Any, ax_phase: Any, measured: EtfeResult, label: str,
               f_model: np.ndarray, phase_model: np.ndarray) -> None:
    inside = _excited(measured, f_model)
    f = measured.f_hz[inside]
    g = measured.response[inside]
    reference = np.interp(np.log(f), np.log(f_model), phase_model)
    phase = np.degrees(np.angle(g))
    phase = phase + 360.0 * np.round((reference - phase) / 360.0)
    good = np.nan_to_num(measured.coherence[inside]) >= COHERENCE_MIN
    for mask, colour, size, text in (
        (good, ETFE, 9, f"{label}, coherence >= {COHERENCE_MIN:g}"),
        (~good, LOW_COHERENCE, 4, f"{label}, coherence < {COHERENCE_MIN:g}"),
    ):
        if mask.any():
            ax_mag.scatter(f[mask], db(np.abs(g[mask])), s=size, color=colour, label=text,
                           zorder=5, lw=0)
            ax_phase.scatter(f[mask], phase[mask], s=size, color=colour, zorder=5, lw=0)


def uncertainty_figure(
    iterations: Sequence[Mapping[str, Any]],
    band_hz: Sequence[float],
    threshold_db: float,
) -> Figure:
    """Weighted relative uncertainty [dB] of every iteration, the threshold and the band.

    Each iteration is drawn in its own colour (viridis, by iteration) with a triangle at its
    worst in-band frequency; outside the band of interest, where the threshold does not
    apply, the curves are drawn faint and thin; the final iteration's unweighted relative
    uncertainty is dashed grey, so the effect of the band weighting outside the band is visible.

    Parameters
    ----------
    iterations : sequence of mapping
        Iteration documents of a run folder (keys ``index``, ``excitation.kind``, ``f_hz``,
        ``relative_db``, ``weighted_db``, ``max_weighted_db``, ``worst_frequency_hz``).
    band_hz : (float, float)
        Band of interest [Hz].
    threshold_db : float
        Stop threshold [dB].

    Examples
    --------
    >>> doc = {"index": 1, "excitation": {"kind": "white"}, "f_hz": [0.1, 1.0, 10.0],
    ...        "relative_db": [-5.0, -10.0, -5.0], "weighted_db": [-50.0, -10.0, -50.0],
    ...        "max_weighted_db": -10.0, "worst_frequency_hz": 1.0}
    >>> uncertainty_figure([doc], (0.5, 2.0), -20.0).axes[0].get_ylabel()
    'weighted relative uncertainty [dB]'
    """
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    ax = fig.subplots()
    shade_band(ax, band_hz)
    colours = iteration_colours(len(iterations))
    in_band_values = []
    for doc, colour in zip(iterations, colours, strict=True):
        f = floats(doc["f_hz"])
        weighted = floats(doc["weighted_db"])
        inside = (f >= band_hz[0]) & (f <= band_hz[1])
        ax.semilogx(f, np.where(inside, weighted, np.nan), color=colour, lw=1.5,
                    label=f"{doc['index']}: {doc['excitation']['kind']}")
        for side in (f <= band_hz[0], f >= band_hz[1]):  # out of band: faint, not judged
            ax.semilogx(f[side], weighted[side], color=colour, lw=0.9, alpha=0.3)
        ax.plot(doc["worst_frequency_hz"], doc["max_weighted_db"], marker="v", color=colour,
                ms=7, ls="none")
        in_band_values.append(weighted[inside & np.isfinite(weighted)])
    last = iterations[-1]
    ax.semilogx(floats(last["f_hz"]), floats(last["relative_db"]), color="0.45", lw=1.0,
                ls=":", label=f"{last['index']}: unweighted")
    ax.axhline(threshold_db, color=THRESHOLD, ls="--", lw=1.3,
               label=f"threshold {threshold_db:g} dB")
    values = np.concatenate(in_band_values)
    low = min(threshold_db, float(np.min(values))) - 15.0
    high = max(threshold_db, float(np.max(values))) + 5.0
    ax.set_ylim(low, high)
    ax.set_xlim(floats(last["f_hz"])[0], floats(last["f_hz"])[-1])
    frequency_ticks(ax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("weighted relative uncertainty [dB]")
    ax.set_title("20 log10(sigma_G / |G|) + band weighting per iteration\n(v: in-band maximum; "
                 "faint: outside the band, not judged)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="iteration: excitation", fontsize=8, title_fontsize=8,
              loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


def disturbance_figure(
    model: ArmaxModel,
    band_hz: Sequence[float],
    f_hz: np.ndarray | None = None,
    signals: Signals = GENERIC_SIGNALS,
) -> Figure:
    """One-sided disturbance PSD ``2 dt lambda |C/A|^2`` [output unit^2/Hz] with its 95 % band.

    The band is ``+- 1.96`` first-order standard deviations (from the parameter covariance
    and ``var(lambda) = 2 lambda^2 / N``); its lower edge is dropped to the axis where it
    would reach zero.

    Parameters
    ----------
    model : ArmaxModel
        The identified model (noise model ``C/A``).
    band_hz : (float, float)
        Band of interest [Hz], shaded.
    f_hz : ndarray, optional
        Frequency grid [Hz]; default as :func:`bode_figure`.
    signals : Signals
        Names and units of input and output (the disturbance is in the output's unit).

    Examples
    --------
    >>> m = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.1], [1.0], dt=0.05,
    ...                                 noise_variance=1e-12)
    >>> disturbance_figure(m, (0.2, 3.0), signals=Signals(output_unit="rad")
    ...                    ).axes[0].get_ylabel()
    'disturbance PSD [rad$^2$/Hz]'
    """
    f = bode_grid(band_hz, model.dt) if f_hz is None else np.asarray(f_hz, dtype=float)
    phi, sd = model.disturbance_spectrum_uncertainty(f)
    scale = 2.0 * model.dt
    psd, half = scale * phi, scale * CONFIDENCE_Z * sd
    signals = signals.mathtext_safe()
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.subplots()
    shade_band(ax, band_hz)
    floor = float(np.min(psd)) / 10.0
    ax.fill_between(f, np.maximum(psd - half, floor), psd + half, color=MODEL, alpha=0.25,
                    lw=0, label="95 % confidence")
    ax.loglog(f, psd, color=MODEL, lw=1.6, label="identified disturbance model")
    ax.set_ylim(floor, float(np.max(psd + half)) * 3.0)
    ax.set_xlim(f[0], f[-1])
    frequency_ticks(ax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"disturbance PSD [{signals.squared('output')}/Hz]")
    ax.set_title(f"Output disturbance v = ({model.noise_text}) e on the {signals.output_name}, "
                 "one-sided\n"
                 f"innovation variance lambda = {model.noise_variance:.3g} "
                 f"{signals.squared('output')}", fontsize=11)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    return fig
