"""The report's controller-synthesis section, drawn from ``controller.json`` and ``synthesis.npz``.

Six figures (model blue, truth black, requirements and limits red, as in
:mod:`runs.report.style`): the open-loop Bode diagram of ``L = z^-1 C P`` with the margins
marked; the controller ``C(z)``'s own Bode diagram with the crossover marked; the Nyquist
diagram of ``L`` with the 95 % uncertainty discs (radius ``|L| k sigma_G / |G|``) around
``-1``; the robust index ``|T| k sigma_G / |G|`` against 1; ``|S|`` and ``|T|`` with the
peak-sensitivity requirement; the nonlinear slew with the torque command and the wheel
momentum against the wheel's limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from runs.report.style import BAND, MODEL, THRESHOLD, TRUTH
from runs.store import RunFolder

__all__ = ["figure_plan", "section_rows"]

DISCS = 40
_LABELS = {"gain_margin_db": "gain margin [dB]", "phase_margin_deg": "phase margin [deg]",
           "delay_margin_s": "delay margin [s]", "peak_sensitivity_db": "peak |S| [dB]",
           "crossover_hz": "crossover [Hz]",
           "flex_attenuation_db": "|L| over the flexible mode [dB]"}


def figure_plan(folder: RunFolder) -> list[tuple[str, Callable[[], Figure], str]]:
    """The synthesis figures of a run folder (empty when it holds no ``controller.json``).

    Examples
    --------
    >>> import tempfile
    >>> figure_plan(RunFolder(tempfile.mkdtemp()))
    []
    """
    if not (folder.path / "controller.json").is_file():
        return []
    document = folder.read_json("controller.json")
    with np.load(folder.path / "synthesis.npz") as archive:
        data = {name: archive[name] for name in archive.files}
    verdict = "certified" if document["certified"] else "NOT certified"
    m = document["margins"]
    return [
        ("synthesis_bode", lambda: bode_figure(data, document),
         f"Open loop L = z^-1 C P of the synthesised controller ({document['structure']}, "
         f"{verdict}) on the identified model (blue) and on the truth (black): crossover "
         f"{m['crossover_hz']:.3g} Hz, gain margin {m['gain_margin_db']:.1f} dB, phase margin "
         f"{m['phase_margin_deg']:.1f} deg (marked)."),
        ("synthesis_controller", lambda: controller_figure(data, document),
         f"The synthesised controller C(z) itself ({document['structure']}; attitude error "
         "[rad] to torque command [N m], without the computational delay): magnitude and "
         f"phase, crossover of the loop {m['crossover_hz']:.3g} Hz marked."),
        ("synthesis_nyquist", lambda: nyquist_figure(data),
         "Nyquist diagram of L near -1 with the 95 % uncertainty discs of the identified "
         "model (radius |L| k sigma_G/|G|, k = 2.45), evenly spaced along the curve; right: "
         "zoom on the disc that comes closest to -1. The loop is robustly stable when no disc "
         "reaches -1 while |L| > 0, which is the robust index below 1."),
        ("synthesis_robust", lambda: robust_figure(data),
         f"Robust stability index |T| k sigma_G/|G| against 1: maximum "
         f"{document['robust_stability_index']:.3g}."),
        ("synthesis_sensitivity", lambda: sensitivity_figure(data, document),
         f"Sensitivity |S| and complementary sensitivity |T| on the identified model and the "
         f"truth; requirement |S| <= peak {m['peak_sensitivity_db']:.1f} dB."),
        ("synthesis_slew", lambda: slew_figure(data, document),
         _slew_caption(document)),
    ]


def section_rows(folder: RunFolder) -> list[list[Any]]:
    """Rows (quantity, identified model, truth) of the margins table; empty without a design."""
    if not (folder.path / "controller.json").is_file():
        return []
    document = folder.read_json("controller.json")
    model, truth = document["margins"], document["validation"]["truth_margins"]
    rows = [[_LABELS.get(name, name), _text(model[name]), _text(truth[name])] for name in model]
    rows.append(["robust stability index", _text(document["robust_stability_index"]), ""])
    rows.append(["certified", "yes" if document["certified"] else
                 "no: " + "; ".join(document["failures"]), ""])
    return rows


def _text(value: Any) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _slew_caption(document: dict[str, Any]) -> str:
    slew = document["validation"]["slew"]
    return (f"Nonlinear Exudyn plant, gyro and {slew['attitude_determination']} attitude in the "
            f"loop: step of the target by the design slew about x, then hold. Settling (2 %) "
            f"{slew['settling_s']:.1f} s, overshoot {slew['overshoot_percent']:.0f} %, peak "
            f"torque {1e3 * slew['peak_torque']:.2f} mN m (limit "
            f"{1e3 * slew['torque_limit']:.1f}), peak momentum "
            f"{1e3 * slew['peak_momentum']:.2f} mN m s (capacity "
            f"{1e3 * slew['momentum_capacity']:.0f}), APE {1e6 * slew['ape_rad']:.0f} µrad and "
            f"RPE (1 s) {1e6 * slew['rpe_rad']:.0f} µrad over the steady hold (after settling "
            f"and after half the run).")


def _db(x: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(x), 1e-300))


def bode_figure(data: dict[str, np.ndarray], document: dict[str, Any]) -> Figure:
    """Magnitude and phase of ``L`` (model and truth) with the crossover and margins marked."""
    f, loop, truth = data["f_hz"], data["loop"], data["truth_loop"]
    m = document["margins"]
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    mag, phase = fig.subplots(2, 1, sharex=True)
    mag.semilogx(f, _db(loop), color=MODEL, label="identified model")
    mag.semilogx(f, _db(truth), color=TRUTH, ls="--", lw=1.0, label="truth")
    mag.axhline(0.0, color="0.6", lw=0.8)
    phase_deg = np.degrees(np.unwrap(np.angle(loop)))
    phase_deg -= 360.0 * np.round((phase_deg[0] + 180.0) / 360.0)
    truth_deg = np.degrees(np.unwrap(np.angle(truth)))
    truth_deg -= 360.0 * np.round((truth_deg[0] - phase_deg[0]) / 360.0)
    phase.semilogx(f, phase_deg, color=MODEL)
    phase.semilogx(f, truth_deg, color=TRUTH, ls="--", lw=1.0)
    phase.axhline(-180.0, color="0.6", lw=0.8)
    fc = m["crossover_hz"]
    if fc is not None and math.isfinite(fc):
        for ax in (mag, phase):
            ax.axvline(fc, color=BAND, lw=0.8, ls=":")
        at = float(np.interp(math.log(fc), np.log(f), phase_deg))
        phase.annotate("", xy=(fc, -180.0), xytext=(fc, at),
                       arrowprops={"arrowstyle": "<->", "color": THRESHOLD})
        phase.text(fc * 1.1, (at - 180.0) / 2.0, f"PM {m['phase_margin_deg']:.1f} deg",
                   color=THRESHOLD, va="center")
        mag.text(fc * 1.1, 8.0, f"crossover {fc:.3g} Hz", color=BAND)
    gm = m["gain_margin_db"]
    if gm is not None and math.isfinite(gm):
        cross = np.flatnonzero(np.diff(np.sign(np.imag(loop))) != 0)
        negative = [i for i in cross if loop[i].real < 0]
        f180 = f[negative[np.argmin(np.abs(_db(loop[negative]) + gm))]] if negative else f[-1]
        mag.annotate("", xy=(f180, 0.0), xytext=(f180, -gm),
                     arrowprops={"arrowstyle": "<->", "color": THRESHOLD})
        mag.text(f180 * 1.1, -gm - 8.0, f"GM {gm:.1f} dB", color=THRESHOLD, va="top")
    if document["margins"].get("flex_attenuation_db") is not None:
        mag.text(0.01, 0.03, f"|L| over the flexible mode: "
                 f"{document['margins']['flex_attenuation_db']:.1f} dB",
                 transform=mag.transAxes, fontsize=8)
    mag.set_ylabel("|L| [dB]")
    phase.set_ylabel("phase of L [deg]")
    phase.set_xlabel("frequency [Hz]")
    mag.legend(loc="upper right")
    for ax in (mag, phase):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Open loop L = z^-1 C P")
    return fig


def nyquist_figure(data: dict[str, np.ndarray]) -> Figure:
    """``L`` near ``-1`` with 95 % discs of the identified model's uncertainty, and a zoom.

    Left: the view ``[-3.5, 1.5] x [-2.5, 2.5]`` with :data:`DISCS` discs evenly spaced along
    the curve's length in view (outlined, so a small one still shows).  Right: the
    neighbourhood of the disc that comes closest to ``-1`` (smallest ``|L + 1| - radius``),
    with the discs there and an arrow towards ``-1``.
    """
    loop, truth = data["loop"], data["truth_loop"]
    radius = np.abs(loop) * data["sigma_ratio"]
    fig = Figure(figsize=(11.0, 6.0), layout="constrained")
    ax, zoom = fig.subplots(1, 2)
    view = (np.abs(loop.real + 1.0) < 2.5) & (np.abs(loop.imag) < 2.5)
    gap = np.abs(loop + 1.0) - radius
    closest = int(np.argmin(np.where(np.abs(loop) > 0.05, gap, np.inf)))
    half = max(6.0 * float(radius[closest]), 0.25 * float(np.abs(loop[closest] + 1.0)), 0.05)
    centre = loop[closest]
    local = (np.abs(loop.real - centre.real) < half) & (np.abs(loop.imag - centre.imag) < half)
    for axis, shown in ((ax, view), (zoom, local)):
        for i in _spaced(loop, shown, DISCS):
            axis.add_patch(_circle(loop[i], radius[i]))
        axis.plot(loop.real, loop.imag, color=MODEL, lw=1.2, label="identified model")
        axis.plot(truth.real, truth.imag, color=TRUTH, ls="--", lw=1.0, label="truth")
        axis.plot([-1.0], [0.0], marker="+", color=THRESHOLD, ms=14, mew=2, ls="none",
                  label="-1")
        axis.set_aspect("equal")
        axis.set_xlabel("Re L")
        axis.grid(True, alpha=0.3)
    unit = np.exp(1j * np.linspace(0, 2 * np.pi, 200)) - 1.0
    ax.plot(unit.real, unit.imag, color="0.7", lw=0.6)
    ax.add_patch(Rectangle((centre.real - half, centre.imag - half), 2 * half, 2 * half,
                           fill=False, edgecolor="0.3", lw=0.8, ls=":"))
    ax.set_xlim(-3.5, 1.5)
    ax.set_ylim(-2.5, 2.5)
    ax.set_ylabel("Im L")
    ax.legend(loc="upper right", fontsize=8)
    f = data["f_hz"][closest]
    ax.set_title(f"Nyquist of L with 95 % uncertainty discs\n(radius {radius[view].min():.2g} "
                 f"to {radius[view].max():.2g} in view)", fontsize=10)
    towards = -(centre + 1.0) / abs(centre + 1.0) * 0.8 * half  # -1 lies this way
    zoom.annotate("", xy=(centre.real + towards.real, centre.imag + towards.imag),
                  xytext=(centre.real, centre.imag),
                  arrowprops={"arrowstyle": "->", "color": THRESHOLD})
    zoom.text(centre.real + towards.real, centre.imag + towards.imag, " towards -1",
              color=THRESHOLD, fontsize=9, va="center")
    zoom.set_xlim(centre.real - half, centre.real + half)
    zoom.set_ylim(centre.imag - half, centre.imag + half)
    zoom.set_title(f"the disc closest to -1 (dotted box on the left)\nat {f:.3g} Hz: |L + 1| = "
                   f"{abs(centre + 1.0):.3g}, radius {radius[closest]:.2g}", fontsize=10)
    return fig


def _spaced(loop: np.ndarray, shown: np.ndarray, count: int) -> list[int]:
    """Indices of about ``count`` points evenly spaced along the curve's length where shown."""
    index = np.flatnonzero(shown)
    if index.size == 0:
        return []
    steps = np.abs(np.diff(loop[index], prepend=loop[index[0]]))
    steps[1:][np.diff(index) > 1] = 0.0  # no length across a gap where the curve left view
    length = np.cumsum(steps)
    targets = np.linspace(0.0, length[-1], count)
    return sorted(set(index[np.searchsorted(length, targets).clip(0, index.size - 1)].tolist()))


def _circle(centre: complex, radius: float) -> Any:
    return Circle((centre.real, centre.imag), radius, facecolor=MODEL, alpha=0.25,
                  edgecolor=MODEL, lw=0.6)


def controller_figure(data: dict[str, np.ndarray], document: dict[str, Any]) -> Figure:
    """Magnitude and phase of ``C(z)`` on the design grid, with the loop's crossover marked.

    Examples
    --------
    >>> f = np.geomspace(1e-3, 9.9, 50)
    >>> document = {"num": [2.0, -1.8], "den": [1.0, -0.5], "dt": 0.05, "structure": "PD",
    ...             "margins": {"crossover_hz": 0.1}}
    >>> fig = controller_figure({"f_hz": f}, document)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['|C| [dB re 1 N m/rad]', 'phase of C [deg]']
    """
    f = data["f_hz"]
    zinv = np.exp(-2j * np.pi * f * document["dt"])
    num, den = np.asarray(document["num"]), np.asarray(document["den"])
    c = np.polyval(num[::-1], zinv) / np.polyval(den[::-1], zinv)
    fig = Figure(figsize=(8.0, 5.6), layout="constrained")
    mag, phase = fig.subplots(2, 1, sharex=True)
    magnitude_db, phase_deg = _db(c), np.degrees(np.unwrap(np.angle(c)))
    mag.semilogx(f, magnitude_db, color=MODEL)
    phase.semilogx(f, phase_deg, color=MODEL)
    top = float(np.max(magnitude_db))
    mag.set_ylim(max(float(np.min(magnitude_db)), top - 60.0) - 5.0, top + 10.0)
    fc = document["margins"]["crossover_hz"]
    if fc is not None and math.isfinite(fc):
        at = complex(np.polyval(num[::-1], np.exp(-2j * np.pi * fc * document["dt"]))
                     / np.polyval(den[::-1], np.exp(-2j * np.pi * fc * document["dt"])))
        for ax in (mag, phase):
            ax.axvline(fc, color=BAND, lw=0.9, ls=":")
        mag.plot(fc, _db(at), "o", color=BAND)
        mag.annotate(f"loop crossover {fc:.3g} Hz: |C| {_db(at):.1f} dB "
                     f"({abs(at):.3g} N m/rad)", (fc, float(_db(at))),
                     textcoords="offset points", xytext=(8, -14), color=BAND, fontsize=9)
        at_deg = float(np.interp(math.log(fc), np.log(f), phase_deg))
        phase.annotate(f"lead at crossover: {at_deg - phase_deg[0]:+.0f} deg over the "
                       "low-frequency phase", (fc, at_deg), textcoords="offset points",
                       xytext=(8, -16), color=BAND, fontsize=9)
    mag.set_ylabel("|C| [dB re 1 N m/rad]")
    phase.set_ylabel("phase of C [deg]")
    phase.set_xlabel("frequency [Hz]")
    for ax in (mag, phase):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Controller C(z), {document['structure']}: attitude error [rad] to torque "
                 "command [N m]\n(sign included: the wheel's torque acts on the bus reversed, "
                 "so the phase starts near -180 deg)", fontsize=11)
    return fig


def robust_figure(data: dict[str, np.ndarray]) -> Figure:
    """The robust index ``|T| k sigma_G / |G|`` against 1."""
    f, index = data["f_hz"], data["index"]
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.subplots()
    ax.loglog(f, index, color=MODEL, label="|T| k sigma_G / |G|")
    ax.axhline(1.0, color=THRESHOLD, label="robust stability limit")
    worst = int(np.argmax(index))
    ax.plot(f[worst], index[worst], "o", color=MODEL)
    ax.annotate(f"max {index[worst]:.3g} at {f[worst]:.3g} Hz", (f[worst], index[worst]),
                textcoords="offset points", xytext=(8, 8))
    ax.set_ylim(max(1e-4, float(np.min(index)) / 2), max(3.0, 2 * float(index[worst])))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("robust index")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left")
    return fig


def sensitivity_figure(data: dict[str, np.ndarray], document: dict[str, Any]) -> Figure:
    """``|S|`` and ``|T|`` of model and truth, with the peak-sensitivity requirement."""
    f = data["f_hz"]
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.subplots()
    for loop, style, who in ((data["loop"], "-", "model"), (data["truth_loop"], "--", "truth")):
        ax.semilogx(f, _db(1.0 / (1.0 + loop)), color=MODEL, ls=style, label=f"|S| {who}")
        ax.semilogx(f, _db(loop / (1.0 + loop)), color=BAND, ls=style, label=f"|T| {who}")
    limit = _requirement(document, "peak_sensitivity_db", 6.0)
    ax.axhline(limit, color=THRESHOLD, lw=1.0, label=f"|S| requirement {limit:g} dB")
    ax.set_ylim(-60.0, 15.0)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|S|, |T| [dB]")
    ax.set_title("Sensitivity S = 1 / (1 + L) (disturbance to pointing error) and "
                 "complementary sensitivity T = L / (1 + L)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", ncol=3, fontsize=8)
    return fig


def _requirement(document: dict[str, Any], name: str, default: float) -> float:
    return float(document.get("requirements", {}).get(name, default))


def slew_figure(data: dict[str, np.ndarray], document: dict[str, Any]) -> Figure:
    """Attitude error, torque command and wheel momentum of the nonlinear slew."""
    slew = document["validation"]["slew"]
    t = data["t"]
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    angle, torque, momentum = fig.subplots(3, 1, sharex=True)
    error = data["error"]
    angle.plot(t, np.degrees(error[:, 0]), color=MODEL, label="x pointing error")
    angle.plot(t, np.degrees(np.linalg.norm(error[:, 1:], axis=1)), color="0.5", lw=0.8,
               label="y, z pointing error (norm)")
    start = abs(float(np.degrees(error[0, 0]))) or 1.0
    for level in (-0.02 * start, 0.02 * start):
        angle.axhline(level, color=BAND, lw=0.6, ls=":")
    if math.isfinite(slew["settling_s"]):
        angle.axvline(slew["settling_s"], color=BAND, lw=0.8, ls="--",
                      label=f"settled (2 %) {slew['settling_s']:.1f} s")
    arcsec = math.degrees(1.0) * 3600.0
    angle.text(0.98, 0.45, f"steady hold: APE {slew['ape_rad'] * arcsec:.1f} arcsec, "
               f"RPE (1 s) {slew['rpe_rad'] * arcsec:.1f} arcsec", transform=angle.transAxes,
               ha="right", fontsize=9)
    angle.set_ylabel("error [deg]")
    angle.legend(loc="upper right", fontsize=8)
    limit = slew["torque_limit"]
    torque.plot(t, 1e3 * data["torque"], color=MODEL)
    for sign in (-1, 1):
        torque.axhline(sign * 1e3 * limit, color=THRESHOLD, lw=1.0)
    torque.set_ylabel("torque [mN m]")
    torque.set_ylim(-1.3e3 * limit, 1.3e3 * limit)
    capacity = slew["momentum_capacity"]
    momentum.plot(t, 1e3 * data["momentum"], color=MODEL)
    for sign in (-1, 1):
        momentum.axhline(sign * 1e3 * capacity, color=THRESHOLD, lw=1.0)
    peak = max(float(np.max(np.abs(data["momentum"]))), 1e-12)
    momentum.set_ylim(-1.3e3 * max(peak, 0.2 * capacity), 1.3e3 * max(peak, 0.2 * capacity))
    momentum.text(0.99, 0.05, f"capacity ±{1e3 * capacity:.0f} mN m s", ha="right",
                  transform=momentum.transAxes, color=THRESHOLD, fontsize=8)
    momentum.set_ylabel("wheel momentum [mN m s]")
    momentum.set_xlabel("time [s]")
    for ax in (angle, torque, momentum):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Nonlinear slew and hold")
    return fig
