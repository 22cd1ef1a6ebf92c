"""The campaign report's figures: one function per figure, each returning a matplotlib Figure.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot, no global state),
so they render with the Agg canvas whatever backend the process has, and never pile up in a
figure manager.  Colours are shared by every figure: the model is blue, the truth black, the
ETFE orange, the threshold red, the band of interest a light green shade, and iteration ``k``
(and experiment ``k``, which iteration ``k`` added) has the ``k``-th colour of a viridis map.

Frequencies are in Hz on log axes, labelled in plain numbers.  The names and units of the
input and output come from a :class:`Signals` (a run folder's ``summary.json`` ``signals``);
the default claims no unit, so labels then say "input units" and "output units" where a unit
is needed.  Frequency responses are in output unit per input unit, spectra in unit^2/Hz, and
time series and RMS values are shown with an SI prefix chosen from the data
(:func:`scaled_unit`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np
from matplotlib import colormaps, rcParams
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter
from scipy import signal

from identification.data import Experiment
from identification.etfe import EtfeResult
from identification.model import ArmaxModel
from identification.segments import record_segments

__all__ = [
    "COHERENCE_MIN",
    "CONFIDENCE_Z",
    "GENERIC_SIGNALS",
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

CONFIDENCE_Z = 1.959963984540054  # two-sided 95 % quantile of the standard normal
COHERENCE_MIN = 0.5  # ETFE points below this coherence are drawn grey and small

MODEL = "#1f5fa8"
TRUTH = "#111111"
ETFE = "#e07b00"
LOW_COHERENCE = "#b0b0b0"
THRESHOLD = "#c62828"
BAND = "#2e7d32"
BAND_ALPHA = 0.10
_MAX_TIME_PANELS = 10
_LINE_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))

_SI_PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G"}
_PREFIXABLE = re.compile(r"(?:N|m|s|rad|V|A|W|J|Pa|Hz|T|K)(?=$|[ /^*])")  # bare SI symbol
_Which = Literal["input", "output"]


@dataclass(frozen=True)
class Signals:
    """Names and units of the identified system's input and output, for every label.

    An empty unit means "not recorded": names and directions then carry no unit, and compound
    units (responses, spectra) say ``input units`` / ``output units``.  The default is that
    generic pair, which claims no unit.

    Examples
    --------
    >>> s = Signals("wheel speed command", "rad/s", "gyro integrated angle", "rad")
    >>> s.direction, s.response_unit
    ('wheel speed command [rad/s] to gyro integrated angle [rad]', 'rad/(rad/s)')
    >>> Signals().direction, Signals().response_unit, Signals().squared("input")
    ('input to output', 'output units/(input units)', '(input units)$^2$')
    """

    input_name: str = "input"
    input_unit: str = ""
    output_name: str = "output"
    output_unit: str = ""

    def unit(self, which: _Which) -> str:
        """The unit of the input or output, or ``"input units"`` / ``"output units"``."""
        return getattr(self, f"{which}_unit") or f"{which} units"

    def described(self, which: _Which) -> str:
        """``name [unit]``, or the bare name when the unit is not recorded."""
        name, unit = getattr(self, f"{which}_name"), getattr(self, f"{which}_unit")
        return f"{name} [{unit}]" if unit else name

    @property
    def direction(self) -> str:
        """``input [unit] to output [unit]``."""
        return f"{self.described('input')} to {self.described('output')}"

    @property
    def response_unit(self) -> str:
        """Unit of a frequency response, output per input: ``rad/(N m)``."""
        return f"{self.unit('output')}/{_grouped(self.unit('input'))}"

    def squared(self, which: _Which) -> str:
        """Squared unit in matplotlib mathtext, for power spectral densities: ``(N m)$^2$``."""
        return f"{_grouped(self.unit(which))}$^2$"

    def mathtext_safe(self) -> Signals:
        """A copy whose ``$`` are escaped, so matplotlib draws them instead of parsing math."""
        return replace(self, **{f.name: getattr(self, f.name).replace("$", r"\$")
                                for f in fields(self)})


GENERIC_SIGNALS = Signals()
"""The fallback when a run folder records no signals: "input" and "output", no unit."""


def _grouped(unit: str) -> str:
    """Parenthesise a compound unit (``N m``, ``rad/s``) where it is divided or squared."""
    return f"({unit})" if any(c in unit for c in " /*^") else unit


def scaled_unit(peak: float, unit: str) -> tuple[float, str]:
    """Factor and SI-prefixed unit that show values up to ``peak`` between 1 and 1000.

    Only a unit starting with a bare SI symbol (N, m, s, rad, V, A, W, J, Pa, Hz, T, K) gets a
    prefix (on that symbol); any other unit, and a zero or non-finite peak, keep factor 1.

    Examples
    --------
    >>> scaled_unit(6.9e-3, "N m"), scaled_unit(14.0, "rad/s"), scaled_unit(4.2e-6, "rad")
    ((1000.0, 'mN m'), (1.0, 'rad/s'), (1000000.0, 'µrad'))
    >>> scaled_unit(0.02, "counts"), scaled_unit(0.0, "V")
    ((1.0, 'counts'), (1.0, 'V'))
    """
    if not (np.isfinite(peak) and peak > 0.0) or not _PREFIXABLE.match(unit):
        return 1.0, unit
    exponent = int(np.clip(3 * np.floor(np.log10(peak) / 3), -12, 9))
    return 10.0 ** -exponent, _SI_PREFIXES[exponent] + unit


def _frequency_ticks(ax: Any) -> None:
    """Plain-number frequency ticks (0.1, 1, 10); also 2 and 5 when under three decades show."""
    low, high = ax.get_xlim()
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    if np.log10(high / low) < 3.0:
        ax.xaxis.set_minor_formatter(FuncFormatter(_two_and_five))
        lift = rcParams["xtick.major.size"] - rcParams["xtick.minor.size"]
        ax.tick_params(axis="x", which="minor", pad=rcParams["xtick.major.pad"] + lift)
    else:
        ax.xaxis.set_minor_formatter(NullFormatter())


def _two_and_five(x: float, _: int) -> str:
    mantissa = x / 10.0 ** np.floor(np.log10(x) + 1e-9)
    return f"{x:g}" if np.isclose(mantissa, 2.0) or np.isclose(mantissa, 5.0) else ""


def iteration_colours(count: int) -> list[tuple[float, float, float, float]]:
    """Return the colours of iterations 1..count (viridis, dark to light, last one yellow-green).

    Examples
    --------
    >>> len(iteration_colours(3)), iteration_colours(1) == iteration_colours(1)
    (3, True)
    """
    cmap = colormaps["viridis"]
    if count == 1:
        return [cmap(0.0)]
    return [cmap(0.9 * k / (count - 1)) for k in range(count)]


def _shade_band(ax: Any, band_hz: Sequence[float], label: bool = True) -> None:
    low, high = band_hz
    ax.axvspan(low, high, color=BAND, alpha=BAND_ALPHA, lw=0,
               label=f"band of interest {low:.3g}-{high:.3g} Hz" if label else None)


def _bode_grid(band_hz: Sequence[float], dt: float) -> np.ndarray:
    return np.geomspace(band_hz[0] / 10.0, 0.999 * 0.5 / dt, 800)


def _db(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(x)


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

    >>> from identification.etfe import etfe
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(2048)
    >>> data = Experiment(u, m.simulate(u) + 1e-3 * rng.standard_normal(2048), dt=0.05)
    >>> fig = bode_figure(m, (0.2, 3.0), measured=etfe(data, nperseg=256))
    >>> fig.axes[3].get_ylabel()
    'coherence'
    """
    f = _bode_grid(band_hz, model.dt) if f_hz is None else np.asarray(f_hz, dtype=float)
    G, sigma_r, sigma_t = polar_sigmas(model, f)
    points = _truth_on(truth, f) if truth is not None else None
    rows = 4 if measured is not None else 3
    fig = Figure(figsize=(8.0, 9.6 if measured is not None else 8.2), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, height_ratios=[3, 2, 1.6, 1.1][:rows])
    ax_mag, ax_phase, ax_rel = axes[:3]
    for ax in axes:
        _shade_band(ax, band_hz, label=ax is ax_mag)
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
    _frequency_ticks(axes[-1])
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
    lows = [_db(magnitude)]
    if truth is not None:
        ax.semilogx(truth[0], _db(np.abs(truth[1])), color=TRUTH, lw=1.2, ls="--",
                    label="truth", zorder=4)
        lows.append(_db(np.abs(truth[1])))
    bottom = float(np.nanmin(np.concatenate(lows))) - 10.0
    upper = _db(magnitude + CONFIDENCE_Z * sigma_r)
    lower = np.maximum(_db(np.maximum(magnitude - CONFIDENCE_Z * sigma_r, 0.0)), bottom)
    ax.fill_between(f, lower, upper, color=MODEL, alpha=0.25, lw=0,
                    label="model 95 % confidence", zorder=2)
    ax.semilogx(f, _db(magnitude), color=MODEL, lw=1.6, label="identified model", zorder=3)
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
    bound_db = _db(CONFIDENCE_Z * sigma_g / np.abs(G))
    finite = bound_db[np.isfinite(bound_db)]
    floor = float(np.min(finite)) - 20.0 if finite.size else -100.0
    tops = [finite, np.zeros(1)]
    if truth is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            error_db = _db(np.abs(model.frequency_response(truth[0]) - truth[1])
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
            ax_mag.scatter(f[mask], _db(np.abs(g[mask])), s=size, color=colour, label=text,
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
    _shade_band(ax, band_hz)
    colours = iteration_colours(len(iterations))
    in_band_values = []
    for doc, colour in zip(iterations, colours, strict=True):
        f = _floats(doc["f_hz"])
        weighted = _floats(doc["weighted_db"])
        inside = (f >= band_hz[0]) & (f <= band_hz[1])
        ax.semilogx(f, np.where(inside, weighted, np.nan), color=colour, lw=1.5,
                    label=f"{doc['index']}: {doc['excitation']['kind']}")
        for side in (f <= band_hz[0], f >= band_hz[1]):  # out of band: faint, not judged
            ax.semilogx(f[side], weighted[side], color=colour, lw=0.9, alpha=0.3)
        ax.plot(doc["worst_frequency_hz"], doc["max_weighted_db"], marker="v", color=colour,
                ms=7, ls="none")
        in_band_values.append(weighted[inside & np.isfinite(weighted)])
    last = iterations[-1]
    ax.semilogx(_floats(last["f_hz"]), _floats(last["relative_db"]), color="0.45", lw=1.0,
                ls=":", label=f"{last['index']}: unweighted")
    ax.axhline(threshold_db, color=THRESHOLD, ls="--", lw=1.3,
               label=f"threshold {threshold_db:g} dB")
    values = np.concatenate(in_band_values)
    low = min(threshold_db, float(np.min(values))) - 15.0
    high = max(threshold_db, float(np.max(values))) + 5.0
    ax.set_ylim(low, high)
    ax.set_xlim(_floats(last["f_hz"])[0], _floats(last["f_hz"])[-1])
    _frequency_ticks(ax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("weighted relative uncertainty [dB]")
    ax.set_title("20 log10(sigma_G / |G|) + band weighting per iteration\n(v: in-band maximum; "
                 "faint: outside the band, not judged)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="iteration: excitation", fontsize=8, title_fontsize=8,
              loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


def convergence_figure(
    iterations: Sequence[Mapping[str, Any]],
    threshold_db: float,
    experiment_seconds: Sequence[float],
    signals: Signals = GENERIC_SIGNALS,
) -> Figure:
    """Max weighted uncertainty and RMS one-step prediction error against iteration number.

    The lower axis shows the RMS error on all data so far (line) and on each experiment
    (markers in that experiment's colour, side by side in experiment order: experiment ``j``
    is the one iteration ``j`` added).
    The top axis gives the cumulative experiment time after each iteration.  Errors are in the
    output's unit with an SI prefix chosen from the largest (:func:`scaled_unit`).

    Parameters
    ----------
    iterations : sequence of mapping
        Iteration documents (keys ``index``, ``max_weighted_db``, ``rms_error_all``,
        ``rms_errors``).
    threshold_db : float
        Stop threshold [dB].
    experiment_seconds : sequence of float
        Duration [s] of each iteration's experiment.
    signals : Signals
        Names and units of input and output (the error is in the output's unit).

    Examples
    --------
    >>> docs = [{"index": k, "max_weighted_db": -10.0 * k, "rms_error_all": 1e-6,
    ...          "rms_errors": [1e-6] * k} for k in (1, 2)]
    >>> fig = convergence_figure(docs, -20.0, [60.0, 90.0], Signals(output_unit="rad"))
    >>> fig.axes[1].get_xlabel(), fig.axes[1].get_ylabel()
    ('iteration', 'RMS one-step prediction error [µrad]')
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
    ax_e.set_xticks(index)
    ax_e.set_xlim(index[0] - 0.5, index[-1] + 0.5)
    top = ax_u.twiny()
    top.set_xlim(ax_e.get_xlim())
    top.set_xticks(index, [f"{s:g}" for s in cumulative])
    top.set_xlabel("cumulative experiment time [s]")
    return fig


def _fit_percent(y: np.ndarray, predicted: np.ndarray) -> float:
    with np.errstate(over="ignore", invalid="ignore"):
        miss = float(np.linalg.norm(y - predicted))
    return 100.0 * (1.0 - miss / float(np.linalg.norm(y - np.mean(y))))


def compare_figure(model: Any, experiments: Sequence[Experiment], labels: Sequence[str],
                   horizon: int = 10, signals: Signals = GENERIC_SIGNALS,
                   most: int = 3) -> Figure:
    """Measured output against the model's simulated and ``horizon``-step predicted output.

    One panel per experiment (the last ``most`` of them), as MATLAB ``compare`` draws it:
    measured (black), simulated ``G u`` (blue) and the ``horizon``-step-ahead prediction
    (orange, dashed), each with its fit ``100 (1 - |y - y_hat| / |y - mean y|)`` [%] in the
    legend.  Predictions use the model's own predictor (:meth:`predict`), conditioned on each
    experiment's first samples.  Outputs are in the output's unit with an SI prefix.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> m = ArmaxModel.from_polynomials([1.0, -0.9], [0.0, 0.1], [1.0], dt=0.05)
    >>> u = np.random.default_rng(0).standard_normal(400)
    >>> e = Experiment(u, m.simulate(u), dt=0.05)
    >>> fig = compare_figure(m, [e], ["1: white"], signals=Signals(output_unit="rad"))
    >>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    ['measured', 'simulated, fit 100.0 %', '10-step predicted, fit 100.0 %']
    """
    shown = list(zip(experiments, labels, strict=True))[-most:]
    signals = signals.mathtext_safe()
    peak = max(float(np.max(np.abs(e.y))) for e, _ in shown)
    scale, unit = scaled_unit(peak, signals.unit("output"))
    fig = Figure(figsize=(9.0, 2.4 * len(shown) + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(shown), 1))
    for ax, (experiment, label) in zip(axes, shown, strict=True):
        simulated = model.predict(experiment, math.inf)
        predicted = model.predict(experiment, horizon)
        ax.plot(experiment.t, scale * experiment.y, color=TRUTH, lw=1.0, label="measured")
        ax.plot(experiment.t, scale * simulated, color=MODEL, lw=1.0,
                label=f"simulated, fit {_fit_percent(experiment.y, simulated):.1f} %")
        ax.plot(experiment.t, scale * predicted, color=ETFE, lw=1.0, ls="--",
                label=f"{horizon}-step predicted, fit "
                      f"{_fit_percent(experiment.y, predicted):.1f} %")
        ax.set_xlim(0.0, experiment.duration)
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + 0.3 * (high - low))  # headroom for the legend
        ax.set_ylabel(f"[{unit}]")
        ax.set_title(f"experiment {label}", fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right", ncol=3, framealpha=0.9)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Measured and model {signals.described('output')}", fontsize=11)
    return fig


CHI2_2_95 = 5.991464547107979  # 95 % quantile of chi-square with 2 degrees of freedom


def root_covariances(model: Any, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Plant poles (``"pole"``) or zeros (``"zero"``) in z and the 2 x 2 covariance of each.

    First order: with ``dr/dtheta`` the root sensitivity (``-r^(n-i) / p'(r)``, as the modes
    table uses) and ``J = [Re dr/dtheta; Im dr/dtheta]``, ``cov(Re r, Im r) = J P J^T`` with
    ``P`` the parameter covariance.  The 95 % region of a root is the ellipse
    ``d^T C^-1 d <= chi2_2(0.95)``.

    Examples
    --------
    A first-order pole ``z = 0.5`` (``a_1 = -0.5``) with var(a_1) = 0.01 moves along the real
    axis with sd 0.1:

    >>> from identification.model import ArmaxModel
    >>> m = ArmaxModel.from_polynomials([1.0, -0.5], [0.0, 1.0], [1.0], dt=1.0)
    >>> m = ArmaxModel(m.a, m.b, m.c, 1, 1.0, 1.0, np.diag([0.01, 0.0]), 1.0, 100)
    >>> roots, cov = root_covariances(m, "pole")
    >>> roots.real.tolist(), np.round(cov, 6).tolist()
    ([0.5], [[[0.01, 0.0], [0.0, 0.0]]])
    """
    from identification.uncertainty import _roots_with_gradient

    names = ("a", "f") if kind == "pole" else ("b",)
    roots, grad = _roots_with_gradient(model.polynomials, names)
    if roots.size == 0:
        return roots, np.zeros((0, 2, 2))
    jacobian = np.stack([grad.real, grad.imag], axis=1)  # (roots, 2, parameters)
    covariance = np.einsum("rip,pq,rjq->rij", jacobian, model.parameter_covariance, jacobian)
    return roots, covariance


def _ellipse(centre: complex, covariance: np.ndarray, points: int = 60) -> np.ndarray:
    values, vectors = np.linalg.eigh(covariance)
    angle = np.linspace(0.0, 2.0 * np.pi, points)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    shape = vectors @ (np.sqrt(np.clip(values, 0.0, None) * CHI2_2_95)[:, None] * circle)
    return centre + shape[0] + 1j * shape[1]


def poles_figure(model: Any, band_hz: Sequence[float]) -> Figure:
    """Pole-zero map in z of the plant with each root's 95 % region, whole and in band.

    Left: the unit disc with every pole (x) and zero (o).  Right: a zoom on the roots in the
    upper half plane whose angle ``2 pi f dt`` lies in the band of interest and whose radius
    exceeds 0.8 (the lightly damped modes, near the unit circle); a region smaller than its
    marker is hidden under it (its size is in the modes table).  The green arc marks the band
    of interest on the unit circle.

    Examples
    --------
    >>> from identification.model import ArmaxModel
    >>> m = ArmaxModel.from_polynomials([1.0, -1.8, 0.95], [0.0, 0.1, 0.05], [1.0], dt=0.05)
    >>> [ax.get_xlabel() for ax in poles_figure(m, (0.2, 3.0)).axes]
    ['Re z', 'Re z']
    """
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    axes = fig.subplots(1, 2)
    circle = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 400))
    arc = np.exp(1j * 2.0 * np.pi * np.geomspace(band_hz[0], band_hz[1], 200) * model.dt)
    inside = []
    for ax in axes:
        ax.plot(circle.real, circle.imag, color="0.5", lw=0.8)
        ax.plot(arc.real, arc.imag, color=BAND, lw=3.0, alpha=0.5,
                label="band of interest" if ax is axes[0] else None)
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.axvline(0.0, color="0.7", lw=0.6)
    for kind, marker, colour in (("pole", "x", MODEL), ("zero", "o", ETFE)):
        roots, covariance = root_covariances(model, kind)
        for k, (root, cov) in enumerate(zip(roots, covariance, strict=True)):
            region = _ellipse(root, cov)
            for ax in axes:
                ax.fill(region.real, region.imag, color=colour, alpha=0.3, lw=0.8,
                        label="95 % regions" if (ax is axes[0] and k == 0
                                                 and kind == "pole") else None)
                ax.plot(root.real, root.imag, marker=marker, color=colour, ms=7,
                        mfc="none" if marker == "o" else colour, ls="none",
                        label=f"{kind}s" if ax is axes[0] and k == 0 else None)
            frequency = abs(np.angle(root)) / (2.0 * np.pi * model.dt)
            if band_hz[0] <= frequency <= band_hz[1] and abs(root) > 0.8 and root.imag >= 0:
                inside.append(region)
    axes[0].set_xlim(-1.1, 1.1)
    axes[0].set_ylim(-1.1, 1.1)
    axes[0].set_title("plant poles and zeros in z", fontsize=10)
    axes[0].legend(fontsize=8, loc="lower left")
    if inside:
        points = np.concatenate(inside)
        half = 0.5 * max(float(np.ptp(points.real)), float(np.ptp(points.imag))) + 0.02
        middle = 0.5 * (points.real.min() + points.real.max()), 0.5 * (
            points.imag.min() + points.imag.max())
        axes[1].set_xlim(middle[0] - 1.2 * half, middle[0] + 1.2 * half)
        axes[1].set_ylim(middle[1] - 1.2 * half, middle[1] + 1.2 * half)
    axes[1].set_title("in-band roots (zoom)" if inside else "no root in the band", fontsize=10)
    for ax in axes:
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("Re z")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("Im z")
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
    fresh_error = _floats([doc.get("fresh_rms_error") for doc in iterations])
    fresh_fit = _floats([doc.get("fresh_fit_percent") for doc in iterations])
    inside_error = _floats([doc["rms_error_all"] for doc in iterations])
    inside_fit = _floats([doc["model"].get("fit_percent") for doc in iterations])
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


def residuals_figure(tests: Mapping[str, Any], dt: float) -> Figure:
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
        values = _floats(tests[value_key])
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
        f"Residual autocorrelation: Ljung-Box {_verdict(tests['whiteness_passed'])} "
        f"(Q = {tests['ljung_box']:.3g}, {tests['ljung_box_dof']} dof, "
        f"p = {tests['ljung_box_p_value']:.2g}); lags 1..M within family bound: "
        f"{_verdict(tests['autocorrelation_passed'])}", fontsize=9)
    ax_c.set_title(
        "Residual-input cross-correlation (k > 0: past inputs): lags 0..M within family "
        f"bound: {_verdict(tests['independence_passed'])}", fontsize=9)
    ax_a.set_ylabel("autocorrelation")
    ax_a.set_xlabel(f"lag [samples of {dt:g} s]")
    ax_c.set_ylabel("cross-correlation")
    ax_c.set_xlabel(f"lag [samples of {dt:g} s]")
    fig.suptitle(f"Residual tests on {tests['n_samples']} prediction errors: "
                 f"{_verdict(tests['passed'])}", fontsize=11)
    return fig


def _verdict(passed: bool) -> str:
    return "PASS" if passed else "FAIL"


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
    _shade_band(ax, band_hz)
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
    _frequency_ticks(ax)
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
    f = _bode_grid(band_hz, model.dt) if f_hz is None else np.asarray(f_hz, dtype=float)
    phi, sd = model.disturbance_spectrum_uncertainty(f)
    scale = 2.0 * model.dt
    psd, half = scale * phi, scale * CONFIDENCE_Z * sd
    signals = signals.mathtext_safe()
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.subplots()
    _shade_band(ax, band_hz)
    floor = float(np.min(psd)) / 10.0
    ax.fill_between(f, np.maximum(psd - half, floor), psd + half, color=MODEL, alpha=0.25,
                    lw=0, label="95 % confidence")
    ax.loglog(f, psd, color=MODEL, lw=1.6, label="identified disturbance model")
    ax.set_ylim(floor, float(np.max(psd + half)) * 3.0)
    ax.set_xlim(f[0], f[-1])
    _frequency_ticks(ax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"disturbance PSD [{signals.squared('output')}/Hz]")
    ax.set_title(f"Output disturbance v = ({model.noise_text}) e on the {signals.output_name}, "
                 "one-sided\n"
                 f"innovation variance lambda = {model.noise_variance:.3g} "
                 f"{signals.squared('output')}", fontsize=11)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    return fig


def _floats(values: Sequence[float | None]) -> np.ndarray:
    """JSON lists hold ``null`` where a value was not finite; read those as NaN."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)
