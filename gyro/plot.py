"""Allan deviation figure: the curves, their confidence band and the fitted slope lines."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from gyro.allan import NoiseCoefficients, allan_relative_error
from gyro.noise import FLICKER_FACTOR

__all__ = ["plot_allan"]

_AXES = ("x", "y", "z")


def plot_allan(path: str | Path, taus: np.ndarray, adev: np.ndarray,
               coefficients: NoiseCoefficients, record_length: float,
               title: str = "", datasheet: Mapping[str, float] | None = None) -> Path:
    """Write a log-log Allan deviation plot (deg/h against tau) as PNG.

    Parameters
    ----------
    path : str or Path
        PNG file to write.
    taus : numpy.ndarray
        (n,) averaging times [s].
    adev : numpy.ndarray
        (n,) or (n, k) Allan deviation [rad/s] (k <= 3 axes, labelled x, y, z).
    coefficients : NoiseCoefficients
        Fitted on the first axis; drawn as the -1/2 (ARW), 0 (bias instability) and +1/2
        (rate random walk) lines.
    record_length : float
        Record length [s], for the confidence band (from the number of clusters).
    title : str
    datasheet : mapping, optional
        The preset's datasheet values (``arw`` [deg/sqrt(h)], ``bias_instability`` [deg/h],
        ``rate_random_walk`` [deg/h/sqrt(h)]), drawn in red over the fitted lines (a zero
        value is not drawn).  A rate random walk that the record only bounds from above
        (:attr:`Coefficient.upper_bound`) is drawn as a bound: its line with the region
        below it hatched.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile
    >>> from gyro.allan import noise_coefficients
    >>> from gyro.noise import DEG
    >>> taus = np.logspace(-1, 2, 31)
    >>> adev = (0.1 * DEG / 60) / np.sqrt(taus) + 1e-6
    >>> c = noise_coefficients(taus, adev, 1e3)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     plot_allan(Path(folder) / "a.png", taus, adev, c, 1e3).stat().st_size > 1000
    True
    >>> sheet = {"arw": 0.1, "bias_instability": 2.2, "rate_random_walk": 0.0}
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     plain = plot_allan(Path(folder) / "a.png", taus, adev, c, 1e3).stat().st_size
    ...     both = plot_allan(Path(folder) / "b.png", taus, adev, c, 1e3,
    ...                       datasheet=sheet).stat().st_size
    >>> both > plain  # the datasheet lines are drawn
    True
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    to_deg_h = 180.0 / math.pi * 3600.0
    curves = np.asarray(adev, dtype=float).reshape(len(taus), -1) * to_deg_h
    spread = np.minimum(allan_relative_error(taus, record_length), 0.99)
    figure, axes = plt.subplots(figsize=(11, 5.5), dpi=110, layout="constrained")
    for index in range(curves.shape[1]):
        line, = axes.loglog(taus, curves[:, index], lw=1.6, label=f"{_AXES[index]} axis")
        axes.fill_between(taus, curves[:, index] * (1 - spread), curves[:, index] * (1 + spread),
                          color=line.get_color(), alpha=0.15, lw=0)
    _slope_lines(axes, np.asarray(taus, dtype=float), coefficients)
    if datasheet is not None:
        _datasheet_lines(axes, np.asarray(taus, dtype=float), datasheet)
    axes.axvline(record_length / 10, color="grey", lw=0.8,
                 label=f"record / 10 = {record_length / 10:.4g} s (plateau search limit)")
    axes.set_xlabel("averaging time tau [s]")
    axes.set_ylabel("Allan deviation [deg/h]")
    axes.set_ylim(curves.min() / 3, curves.max() * 3)
    if coefficients.rate_random_walk.upper_bound:  # the bound: the curve lies below the line
        walk = coefficients.rate_random_walk.value / 60.0 * np.sqrt(np.asarray(taus) / 3.0)
        axes.fill_between(taus, curves.min() / 3, walk, facecolor="none", edgecolor="0.8",
                          hatch="//", lw=0, zorder=0)
    axes.grid(True, which="both", alpha=0.3)
    axes.set_title(title or "Gyro Allan deviation (band: 68 % from the number of clusters)")
    figure.legend(loc="outside right upper", fontsize=8)  # beside: it hides no long-tau data
    target = Path(path)
    figure.savefig(target)
    plt.close(figure)
    return target


def _datasheet_lines(axes, taus: np.ndarray, values: Mapping[str, float]) -> None:
    """The preset's datasheet ARW, bias instability and rate random walk, in red."""
    colour = "#c62828"
    if values.get("arw", 0.0) > 0.0:
        axes.loglog(taus, values["arw"] * 60.0 / np.sqrt(taus), color=colour, ls="--", lw=0.9,
                    alpha=0.8, label=f"datasheet ARW {values['arw']:.3g} deg/sqrt(h)")
    if values.get("bias_instability", 0.0) > 0.0:
        axes.axhline(FLICKER_FACTOR * values["bias_instability"], color=colour, ls=":", lw=0.9,
                     alpha=0.8,
                     label=f"datasheet 0.664 B: B = {values['bias_instability']:.3g} deg/h")
    if values.get("rate_random_walk", 0.0) > 0.0:
        axes.loglog(taus, values["rate_random_walk"] / 60.0 * np.sqrt(taus / 3.0), color=colour,
                    ls="-.", lw=0.9, alpha=0.8,
                    label=f"datasheet RRW {values['rate_random_walk']:.3g} deg/h/sqrt(h)")


def _slope_lines(axes, taus: np.ndarray, c: NoiseCoefficients) -> None:
    arw = c.arw.value * 60.0  # deg/h * sqrt(s)
    axes.loglog(taus, arw / np.sqrt(taus), "k--", lw=1,
                label=f"ARW (slope -1/2): {c.arw.value:.3g} deg/sqrt(h)")
    level = FLICKER_FACTOR * c.bias_instability.value
    axes.axhline(level, color="k", ls=":", lw=1,
                 label=f"0.664 B (slope 0): B = {c.bias_instability.value:.3g} deg/h")
    walk = c.rate_random_walk.value / 60.0  # deg/h/sqrt(s)
    value = f"{c.rate_random_walk.value:.3g} deg/h/sqrt(h)"
    axes.loglog(taus, walk * np.sqrt(taus / 3.0), "k-.", lw=1,
                label=(f"RRW not resolved: < {value} (the curve stays below the hatched edge)"
                       if c.rate_random_walk.upper_bound else f"RRW (slope +1/2): {value}"))
