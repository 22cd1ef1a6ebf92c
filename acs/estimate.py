"""Attitude determination over a whole record: the MEKF run on gyro data and star tracker fixes.

Examples
--------
>>> from acs.star_tracker import StarTrackerSamples

A perfect gyro turning at 0.01 rad/s about z for 10 s and no fixes: the estimate follows.

>>> delta = np.tile([0.0, 0.0, 0.0005], (200, 1))
>>> empty = StarTrackerSamples(np.zeros(0), np.zeros((0, 3, 3)), np.zeros((0, 3, 3)),
...                            np.zeros(0))
>>> estimate = estimate_attitude(delta, 0.05, empty, 1e-5, 1e-7, np.eye(3))
>>> round(float(estimate.t[-1]), 9), round(float(estimate.attitude[-1, 1, 0]), 9)
(10.0, 0.099833417)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from acs.mekf import Mekf

__all__ = ["AttitudeEstimate", "estimate_attitude"]


@dataclass(frozen=True, eq=False)
class AttitudeEstimate:
    """The filter's estimate at every gyro output time.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Gyro output times [s].
    attitude : ndarray, shape (N, 3, 3)
        Body-to-inertial attitude estimate at ``t``.
    bias : ndarray, shape (N, 3)
        Gyro bias estimate [rad/s].
    covariance : ndarray, shape (N, 6, 6)
        Error covariance (attitude ``dtheta`` [rad^2], bias [(rad/s)^2]).
    innovations : list of acs.mekf.Innovation
        One per fix used, in time-tag order.

    Examples
    --------
    >>> AttitudeEstimate(np.zeros(1), np.eye(3)[None], np.zeros((1, 3)), np.zeros((1, 6, 6)),
    ...                  []).attitude.shape
    (1, 3, 3)
    """

    t: np.ndarray
    attitude: np.ndarray
    bias: np.ndarray
    covariance: np.ndarray
    innovations: list


def estimate_attitude(delta_angle: np.ndarray, dt: float, samples: Any, arw: float, rrw: float,
                      initial_attitude: np.ndarray, initial_attitude_sigma: float = 0.01,
                      initial_bias_sigma: float = 1e-4, *, t0: float | None = None,
                      compensate_latency: bool = True) -> AttitudeEstimate:
    """Run the MEKF over a gyro record and the star tracker fixes that fall on it.

    Parameters
    ----------
    delta_angle : array_like, shape (N, 3)
        Gyro output (``DeltaAngles.delta_angle``) [rad]; output ``k`` is the angle turned over
        ``[t_k - dt, t_k]``, ``t_k = t0 + k dt``.
    dt : float
        Gyro output period [s].
    samples : StarTrackerSamples
        Fixes (``t`` time tags, ``attitude``, ``covariance``, and ``arrival`` if they come late;
        without it a fix is used at its time tag).  A fix is used at the first gyro time at or
        after its arrival, with its time tag (the filter compensates the latency).
    arw, rrw : float
        Gyro angle random walk [rad/sqrt(s)] and rate random walk [rad/s^1.5].
    initial_attitude : ndarray, shape (3, 3)
        Attitude estimate at ``t0 - dt``, the start of the first gyro period.
    initial_attitude_sigma, initial_bias_sigma : float
        Its 1-sigma errors per axis [rad] and the zero bias estimate's [rad/s].
    t0 : float, optional
        Time of the first gyro output (``DeltaAngles.t[0]``; default ``dt``, a record that
        starts at 0).
    compensate_latency : bool
        False uses each fix as if it had been taken when it arrived (to show what the
        compensation is worth).

    Returns
    -------
    AttitudeEstimate
        Estimate ``k`` is the attitude at ``t_k``, after the fixes that arrived by then.

    Raises
    ------
    ValueError
        For a delta-angle array that is not finite (N, 3), and whatever :class:`acs.Mekf`
        refuses (non-rotation fixes, bad covariances, fixes out of order).
    """
    delta = np.asarray(delta_angle, dtype=float)
    if delta.ndim != 2 or delta.shape[1] != 3 or not np.all(np.isfinite(delta)):
        raise ValueError(f"delta_angle must be a finite (N, 3) array [rad], got shape "
                         f"{delta.shape}")
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 [s], got {dt!r}")
    start = dt if t0 is None else float(t0)
    tags = np.asarray(samples.t, dtype=float)
    arrival = np.asarray(getattr(samples, "arrival", tags), dtype=float)
    latency = float(np.max(arrival - tags)) if len(tags) else 0.0
    mekf = Mekf(initial_attitude, arw, rrw, initial_attitude_sigma=initial_attitude_sigma,
                initial_bias_sigma=initial_bias_sigma, t0=start - dt,
                max_latency_s=latency + 2.0 * dt, record_covariance=True)
    count = len(delta)
    times = start + dt * np.arange(count)
    # fix j is used at the first gyro step k with t_k >= arrival_j
    due = np.searchsorted(times, arrival - 1e-9 * dt, side="left")
    order = np.argsort(due, kind="stable")
    attitude = np.zeros((count, 3, 3))
    bias = np.zeros((count, 3))
    innovations = []
    next_fix = 0
    rows = delta.tolist()
    for k in range(count):
        mekf.propagate(rows[k], dt)
        while next_fix < len(order) and due[order[next_fix]] <= k:
            j = order[next_fix]
            next_fix += 1
            if tags[j] < start - dt - 1e-9 * dt:
                continue  # taken before the record starts
            tag = float(tags[j]) if compensate_latency else mekf.t
            innovations.append(mekf.update(samples.attitude[j], samples.covariance[j], tag))
        attitude[k] = mekf.attitude
        bias[k] = mekf.bias
    return AttitudeEstimate(times, attitude, bias, mekf.covariance_record, innovations)
