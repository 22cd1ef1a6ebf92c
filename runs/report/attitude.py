"""The report's attitude determination figure and pointing table (closed-loop runs).

Read from the run folder's ``attitude/NN.npz`` flight records (one per closed-loop experiment,
:func:`runs.experimenters.closed_loop.flight_arrays`), laid end to end on a campaign time axis.

Pointing figures (ECSS-E-ST-60-10C style, per body axis, over the whole campaign after the
first ``SETTLE_S`` of each experiment): absolute pointing error (APE), the 99.73 % quantile of
``|e(t)|`` with ``e`` the rotation vector from the true to the target attitude; relative pointing
error (RPE) over a window of ``RPE_WINDOW_S``, the 99.73 % quantile of ``|e(t) - mean of e over
the window holding t|``; knowledge error, the 99.73 % quantile of the estimate's error against
truth; peak wheel torque and momentum during the campaign.

Examples
--------
>>> t = np.arange(0.0, 60.0, 0.05)
>>> record = {"t": t, "pointing_error": np.outer(np.sin(t), [1e-5, 0, 0]),
...           "knowledge_error": np.zeros((len(t), 3)), "applied_torque": np.zeros((len(t), 3)),
...           "wheel_momentum": np.zeros((len(t), 3))}
>>> rows = pointing_rows({1: record})
>>> rows[0][0], rows[0][1]
('APE (99.73 %)', '2.06')
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["CAPTION", "POINTING_NOTE", "QUANTILE", "RPE_WINDOW_S", "SETTLE_S", "attitude_figure",
           "pointing_rows"]

ARCSEC = np.pi / 180.0 / 3600.0
DEG_PER_HOUR = np.pi / 180.0 / 3600.0
QUANTILE = 0.9973
RPE_WINDOW_S = 10.0
SETTLE_S = 10.0
_AXES = ("x", "y", "z")

CAPTION = ("Attitude determination in the closed loop: the MEKF's knowledge error per body axis "
           "(the rotation vector dtheta with R_true = R_est expm([dtheta x])) with the filter's "
           "own 3 sigma bound, and its gyro bias estimate against the simulated bias (constant "
           "bias, bias instability and rate random walk, averaged over each gyro period); "
           "experiments end to end.")
POINTING_NOTE = (f"Per body axis over every closed-loop experiment after its first {SETTLE_S:g} s "
                 f"(the filter's start from a rough fix): APE and knowledge error are "
                 f"{100 * QUANTILE:g} % quantiles of |error|, RPE of the error less its mean over "
                 f"consecutive {RPE_WINDOW_S:g} s windows; the pointing error is the rotation from "
                 "the true to the target attitude and includes the motion the excitation causes.")


def _joined(flights: dict[int, dict[str, np.ndarray]], name: str,
            settled: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Campaign time and the values of ``name``, experiments end to end."""
    times, values, offset = [], [], 0.0
    for index in sorted(flights):
        record = flights[index]
        t = record["t"]
        keep = t >= SETTLE_S if settled else np.ones(len(t), dtype=bool)
        times.append(t[keep] + offset)
        values.append(record[name][keep])
        offset += t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0)
    return np.concatenate(times), np.concatenate(values)


def _rpe(flights: dict[int, dict[str, np.ndarray]]) -> np.ndarray:
    deviations = []
    for index in sorted(flights):
        record = flights[index]
        t, error = record["t"], record["pointing_error"]
        window = np.floor(t / RPE_WINDOW_S).astype(int)
        keep = t >= SETTLE_S
        for w in np.unique(window[keep]):
            rows = keep & (window == w)
            deviations.append(error[rows] - error[rows].mean(axis=0))
    return np.concatenate(deviations) if deviations else np.zeros((0, 3))


def pointing_rows(flights: dict[int, dict[str, np.ndarray]]) -> list[list[str]]:
    """The pointing table: one row per figure, one column per body axis (text cells).

    Parameters
    ----------
    flights : dict of int to dict
        Flight records by experiment index (``RunFolder.flights()``).

    Returns
    -------
    list of list of str
        ``[name, x, y, z, unit]`` rows; empty without flight records.
    """
    if not flights:
        return []

    def quantile(values: np.ndarray) -> np.ndarray:
        return np.quantile(np.abs(values), QUANTILE, axis=0)

    _, pointing = _joined(flights, "pointing_error", settled=True)
    _, knowledge = _joined(flights, "knowledge_error", settled=True)
    _, torque = _joined(flights, "applied_torque")
    _, momentum = _joined(flights, "wheel_momentum")
    figures = [
        (f"APE ({100 * QUANTILE:g} %)", quantile(pointing) / ARCSEC, "arcsec", "{:.2f}"),
        (f"RPE over {RPE_WINDOW_S:g} s ({100 * QUANTILE:g} %)", quantile(_rpe(flights)) / ARCSEC,
         "arcsec", "{:.2f}"),
        (f"knowledge error ({100 * QUANTILE:g} %)", quantile(knowledge) / ARCSEC, "arcsec",
         "{:.2f}"),
        ("peak wheel torque", np.max(np.abs(torque), axis=0) * 1e3, "mN m", "{:.3f}"),
        ("peak wheel momentum", np.max(np.abs(momentum), axis=0) * 1e3, "mN m s", "{:.3f}"),
    ]
    return [[name, *(form.format(v) for v in values), unit]
            for name, values, unit, form in figures]


def attitude_figure(flights: dict[int, dict[str, np.ndarray]]) -> Figure:
    """Knowledge error per axis with the filter's 3 sigma, and bias estimate against truth.

    Parameters
    ----------
    flights : dict of int to dict
        Flight records by experiment index, at least one.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> t = np.arange(0.0, 20.0, 0.05)
    >>> zeros = np.zeros((len(t), 3))
    >>> record = {"t": t, "knowledge_error": zeros, "attitude_sigma": zeros + 1e-5,
    ...           "bias_estimate": zeros, "true_bias": zeros, "bias_sigma": zeros + 1e-6}
    >>> len(attitude_figure({1: record}).axes)
    4
    """
    fig = Figure(figsize=(8.0, 8.6), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    t, error = _joined(flights, "knowledge_error")
    _, sigma = _joined(flights, "attitude_sigma")
    for axis, ax in enumerate(axes[:3]):
        bound = 3 * sigma[:, axis] / ARCSEC
        ax.fill_between(t, -bound, bound, color="tab:blue", alpha=0.18, lw=0,
                        label="filter 3 sigma")
        ax.plot(t, error[:, axis] / ARCSEC, color="tab:blue", lw=0.6,
                label="estimate error (truth - estimate)")
        inside = np.mean(np.abs(error[:, axis]) <= 3 * sigma[:, axis])
        ax.set_ylabel(f"{_AXES[axis]} error [arcsec]")
        ax.text(0.99, 0.95, f"inside 3 sigma: {100 * inside:.1f} %", transform=ax.transAxes,
                ha="right", va="top", fontsize=8)
        settled = sigma[:, axis] < 10 * np.median(sigma[:, axis])
        limit = 1.3 * max(np.max(bound[settled]), np.max(np.abs(error[settled, axis]))
                          / ARCSEC)
        ax.set_ylim(-limit, limit)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    _, estimate = _joined(flights, "bias_estimate")
    _, true = _joined(flights, "true_bias")
    _, bias_sigma = _joined(flights, "bias_sigma")
    ax = axes[3]
    colours = ("tab:red", "tab:green", "tab:purple")
    for axis in range(3):
        ax.plot(t, estimate[:, axis] / DEG_PER_HOUR, color=colours[axis], lw=0.9,
                label=f"{_AXES[axis]} estimate")
        ax.plot(t, true[:, axis] / DEG_PER_HOUR, color=colours[axis], lw=0.8, ls="--",
                label=f"{_AXES[axis]} simulated")
    spread = 3 * np.median(bias_sigma[len(bias_sigma) // 2:], axis=0) / DEG_PER_HOUR
    ax.set_title(f"gyro bias (filter 3 sigma at the end: {', '.join(f'{s:.2g}' for s in spread)}"
                 " deg/h)", fontsize=9)
    ax.set_ylabel("bias [deg/h]")
    ax.set_xlabel("campaign time [s] (experiments end to end; each starts from a rough fix)")
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    fig.suptitle("Attitude determination: MEKF knowledge error and gyro bias", fontsize=11)
    return fig
