"""The star tracker: noisy, time-tagged, latent attitude fixes at its update rate.

A fix taken at ``t`` is ``R_meas = R_true(t) expm([v x])``, ``v = F (n + b)``: ``F`` the sensor
frame (third column the boresight), ``n`` white (cross, cross, about the boresight), ``b`` an
optional Gauss-Markov bias; the reported covariance is that of ``F n``.  Fixes are scheduled
every ``1 / update_rate_hz``, tagged with the time they were taken, and arrive ``latency_s``
later; outages give no fix but draw their noise, so they change no other fix.
:meth:`StarTracker.measure` continues between calls.

Notes
-----
The error convention: docs/conventions.md#attitude; the model: docs/attitude.md.

Examples
--------
>>> tracker = StarTracker(StarTrackerConfig(), np.random.default_rng(0))
>>> t = np.arange(0.0, 1.0, 0.05)
>>> fixes = tracker.measure(t, np.repeat(np.eye(3)[None], len(t), axis=0))
>>> fixes.t.round(9).tolist(), fixes.arrival.round(9).tolist()[0]
([0.0, 0.2, 0.4, 0.6, 0.8], 0.1)
>>> (np.sqrt(np.diag(fixes.covariance[0])) / ARCSEC).round(6).tolist()
[10.0, 10.0, 70.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from acs.rotations import (
    matrix_from_quaternion,
    multiply,
    quaternion_from_rows,
    quaternion_from_vector,
)
from tomlconfig import ConfigError, TomlConfig, check_fields, setting

__all__ = ["ARCSEC", "Fix", "StarTracker", "StarTrackerConfig", "StarTrackerSamples",
           "sensor_frame"]

ARCSEC = math.pi / 180.0 / 3600.0
"""One arcsecond [rad]."""

_SLOT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class StarTrackerConfig(TomlConfig):
    """The ``[star_tracker]`` study table (1-sigma noise in arcsec, times in s, rate in Hz).

    Examples
    --------
    >>> StarTrackerConfig().update_rate_hz, StarTrackerConfig().boresight
    (5.0, (0.0, 0.0, 1.0))
    >>> StarTrackerConfig(boresight=(0.0, 1.0, 1.0))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: boresight must be a unit vector, got length 1.41421
    >>> StarTrackerConfig(outages=((10.0, 20.0), (15.0, 30.0)))
    Traceback (most recent call last):
    ...
    tomlconfig.errors.ConfigError: outages[1] must start at or after the end of outages[0] \
(20), got 15.0
    """

    cross_boresight_arcsec: float = setting(10.0, gt=0, doc="noise across the boresight, "
                                            "1 sigma per axis [arcsec]")
    about_boresight_arcsec: float = setting(70.0, gt=0, doc="noise about the boresight, "
                                            "1 sigma [arcsec]")
    boresight: tuple[float, ...] = setting((0.0, 0.0, 1.0), length=3,
                                           doc="boresight, a unit vector in body axes")
    update_rate_hz: float = setting(5.0, gt=0, doc="fixes per second [Hz]")
    latency_s: float = setting(0.1, ge=0, doc="time from exposure to delivery [s] "
                               "(fixes are time-tagged)")
    bias_arcsec: float = setting(0.0, ge=0, doc="slowly varying bias, stationary 1 sigma "
                                 "per sensor axis [arcsec] (0 = off)")
    bias_time_constant_s: float = setting(1000.0, gt=0, doc="correlation time of the bias [s]")
    outages: tuple[tuple[float, ...], ...] = setting(
        (), ge=0, doc="blinding windows [[start, end], ...] [s]: no fixes inside")

    def __post_init__(self) -> None:
        check_fields(self)
        length = math.sqrt(sum(b * b for b in self.boresight))
        if abs(length - 1.0) > 1e-6:
            raise ConfigError("boresight", f"must be a unit vector, got length {length:g}")
        end = -math.inf
        for index, window in enumerate(self.outages):
            name = f"outages[{index}]"
            if len(window) != 2:
                raise ConfigError(name, f"must be [start, end], got {list(window)}")
            if not window[1] > window[0]:
                raise ConfigError(name, f"must end after it starts, got {list(window)}")
            if window[0] < end:
                raise ConfigError(name, f"must start at or after the end of "
                                  f"outages[{index - 1}] ({end:g}), got {window[0]!r}")
            end = window[1]

    @property
    def noise_covariance(self) -> np.ndarray:
        """Covariance (3, 3) of the white error of one fix in body axes [rad^2].

        Examples
        --------
        >>> bool(np.allclose(StarTrackerConfig().noise_covariance, np.diag([10.0, 10, 70]) ** 2
        ...                  * ARCSEC**2))
        True
        """
        frame = sensor_frame(self.boresight)
        sd = np.array([self.cross_boresight_arcsec, self.cross_boresight_arcsec,
                       self.about_boresight_arcsec]) * ARCSEC
        return (frame * sd**2) @ frame.T


def sensor_frame(boresight: tuple[float, ...]) -> np.ndarray:
    """Orthonormal sensor frame (columns in body axes) whose third axis is the boresight.

    Examples
    --------
    >>> sensor_frame((0.0, 0.0, 1.0)).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    axis = np.asarray(boresight, dtype=float)
    axis = axis / np.linalg.norm(axis)
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))] if abs(axis[2]) < 0.9 else np.eye(3)[0]
    first = helper - axis * (helper @ axis)
    first /= np.linalg.norm(first)
    return np.column_stack([first, np.cross(axis, first), axis])


class Fix(NamedTuple):
    """One star tracker fix: time tag [s], measured attitude (3, 3), its covariance (3, 3)
    [rad^2] (shared, read-only) and arrival time [s]."""

    t: float
    attitude: np.ndarray
    covariance: np.ndarray
    arrival: float


@dataclass(frozen=True, eq=False)
class StarTrackerSamples:
    """Star tracker fixes.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Time tags: when each fix was exposed [s].
    attitude : ndarray, shape (M, 3, 3)
        Measured body-to-inertial attitude.
    covariance : ndarray, shape (M, 3, 3)
        Covariance of each fix's error ``dtheta`` in body axes [rad^2].
    arrival : ndarray, shape (M,)
        When each fix reaches the flight software, ``t + latency`` [s].

    Examples
    --------
    >>> empty = StarTrackerSamples(np.zeros(0), np.zeros((0, 3, 3)), np.zeros((0, 3, 3)),
    ...                            np.zeros(0))
    >>> len(empty)
    0
    """

    t: np.ndarray
    attitude: np.ndarray
    covariance: np.ndarray
    arrival: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


class StarTracker:
    """A star tracker taking fixes of a true attitude record (continues between calls).

    Parameters
    ----------
    config : StarTrackerConfig
    rng : numpy.random.Generator
        Source of the noise; the same seed gives the same fixes.

    Examples
    --------
    >>> tracker = StarTracker(StarTrackerConfig(outages=((0.1, 0.3),)),
    ...                       np.random.default_rng(1))
    >>> t = np.arange(0.0, 0.65, 0.05)
    >>> tracker.measure(t, np.repeat(np.eye(3)[None], len(t), axis=0)).t.round(9).tolist()
    [0.0, 0.4, 0.6]
    """

    def __init__(self, config: StarTrackerConfig, rng: np.random.Generator):
        if not isinstance(config, StarTrackerConfig):
            raise TypeError(f"config must be a StarTrackerConfig, got {type(config).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.config = config
        self.rng = rng
        self._frame_rows = sensor_frame(config.boresight).tolist()
        cross = config.cross_boresight_arcsec * ARCSEC
        self._sd = (cross, cross, config.about_boresight_arcsec * ARCSEC)
        self._covariance = config.noise_covariance
        self._covariance.flags.writeable = False  # shared by every fix
        self._interval = 1.0 / config.update_rate_hz
        self._slot = 0
        self._last_time: float | None = None
        self._bias = [0.0, 0.0, 0.0]
        self._bias_time: float | None = None
        self._previous_truth = -math.inf

    @property
    def next_time(self) -> float:
        """The time of the next scheduled fix [s] (a fix is taken at the first truth time
        at or after it)."""
        return self._slot * self._interval

    def measure(self, t: np.ndarray, attitude: np.ndarray) -> StarTrackerSamples:
        """Take the fixes that fall on this piece of a true attitude record.

        Parameters
        ----------
        t : array_like, shape (N,)
            Truth times [s], increasing (and after those of earlier calls).
        attitude : array_like, shape (N, 3, 3)
            True body-to-inertial attitude at ``t``.

        Returns
        -------
        StarTrackerSamples

        Raises
        ------
        ValueError
            For times that are not finite and increasing, or attitudes of the wrong shape.
        """
        times = np.asarray(t, dtype=float)
        rotations = np.asarray(attitude, dtype=float)
        if times.ndim != 1 or rotations.shape != (len(times), 3, 3):
            raise ValueError(f"t must be (N,) and attitude (N, 3, 3), got {times.shape} and "
                             f"{rotations.shape}")
        stamps = times.tolist()
        if not (all(map(math.isfinite, stamps)) and np.isfinite(rotations).all()):
            raise ValueError("t and attitude must be finite")
        if stamps and any(b <= a for a, b in zip([self._previous_truth, *stamps[:-1]], stamps,
                                                 strict=True)):
            raise ValueError("t must increase, also from one call to the next")
        taken = [fix for fix in (self._take(time, rotations[index])
                                 for index, time in enumerate(stamps)) if fix is not None]
        if stamps:
            self._previous_truth = stamps[-1]
        tags = np.array([fix.t for fix in taken])
        return StarTrackerSamples(tags, np.array([fix.attitude for fix in taken]).reshape(
            len(taken), 3, 3), np.repeat(self._covariance[None], len(taken), axis=0),
            tags + self.config.latency_s)

    def take(self, t: float, attitude: np.ndarray) -> Fix | None:
        """:meth:`measure` for one truth sample (a loop stepping the tracker): its fix or None.

        Examples
        --------
        >>> tracker = StarTracker(StarTrackerConfig(), np.random.default_rng(0))
        >>> tracker.take(0.0, np.eye(3)).arrival, tracker.take(0.05, np.eye(3))
        (0.1, None)

        Raises
        ------
        ValueError
            As :meth:`measure`.
        """
        time = float(t)
        rotation = np.asarray(attitude, dtype=float)
        if rotation.shape != (3, 3):
            raise ValueError(f"attitude must be (3, 3), got {rotation.shape}")
        rows = rotation.tolist()
        if not (math.isfinite(time) and math.isfinite(sum(rows[0]) + sum(rows[1]) + sum(rows[2]))):
            raise ValueError("t and attitude must be finite")
        if time <= self._previous_truth:
            raise ValueError("t must increase, also from one call to the next")
        self._previous_truth = time
        return self._take(time, rows)

    def _take(self, time: float, rotation: np.ndarray | list[list[float]]) -> Fix | None:
        """The fix of the slot due at ``time``, if one is (and not blinded)."""
        if time < self.next_time - _SLOT_TOLERANCE:
            return None
        # the slots passed up to this time are used by this one fix
        self._slot = math.floor((time + _SLOT_TOLERANCE) / self._interval) + 1
        rows = rotation if isinstance(rotation, list) else rotation.tolist()
        fix = self._fix(time, rows, self.rng.standard_normal(6).tolist())
        return None if fix is None else Fix(time, fix, self._covariance,
                                            time + self.config.latency_s)

    def _fix(self, time: float, rotation: list[list[float]], draw: list[float]
             ) -> np.ndarray | None:
        """The fix of a slot taken at ``time`` from six standard normal draws (white noise,
        then the bias's shocks), or None in an outage (the draws are used all the same)."""
        s0, s1, s2 = self._sd
        e0, e1, e2 = draw[0] * s0, draw[1] * s1, draw[2] * s2
        if self.config.bias_arcsec > 0:
            b0, b1, b2 = self._bias_step(time, draw[3:])
            e0, e1, e2 = e0 + b0, e1 + b1, e2 + b2
        if self._blinded(time):
            return None
        (f00, f01, f02), (f10, f11, f12), (f20, f21, f22) = self._frame_rows
        vector = (f00 * e0 + f01 * e1 + f02 * e2, f10 * e0 + f11 * e1 + f12 * e2,
                  f20 * e0 + f21 * e1 + f22 * e2)
        return matrix_from_quaternion(multiply(quaternion_from_rows(rotation),
                                               quaternion_from_vector(vector)))

    def _bias_step(self, time: float, shocks: list[float]) -> list[float]:
        """Advance the Gauss-Markov bias to ``time`` (exact discretisation) [rad]."""
        sd = self.config.bias_arcsec * ARCSEC
        if self._bias_time is None:
            self._bias = [sd * w for w in shocks]
        else:
            pole = math.exp(-(time - self._bias_time) / self.config.bias_time_constant_s)
            kick = sd * math.sqrt(1.0 - pole * pole)
            self._bias = [pole * b + kick * w for b, w in zip(self._bias, shocks, strict=True)]
        self._bias_time = time
        return self._bias

    def _blinded(self, time: float) -> bool:
        outages = self.config.outages
        return bool(outages) and any(start <= time < end for start, end in outages)
