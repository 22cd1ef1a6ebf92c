"""Six-state multiplicative extended Kalman filter: gyro delta angles plus star tracker fixes.

Formulation (Markley & Crassidis, *Fundamentals of Spacecraft Attitude Determination and
Control*, ch. 6, in the conventions of docs/conventions.md#attitude):

* Reference: the unit quaternion ``q`` of the body-to-inertial attitude, and the gyro bias
  ``b`` (``measured rate = true rate + b + noise``).  States: the body-axis attitude error
  ``dtheta`` (``R_true = R_est expm([dtheta x])``) and the bias error ``db = b_true - b``.
* Propagation over a gyro period ``dt`` with delta angle ``dA``: ``phi = dA - b dt``,
  ``q <- q * exp(phi)``; error transition for the constant rate ``w = phi / dt`` over the step,
  exactly: ``Phi11 = expm(-[phi x])``, ``Phi12 = -int_0^dt expm(-[w x] s) ds``; discrete
  noise for angle random walk ``sigma_v`` [rad/sqrt(s)] and rate random walk ``sigma_u``
  [rad/s^1.5] (Farrenkopf's form): ``Q11 = (sigma_v^2 dt + sigma_u^2 dt^3 / 3) I``,
  ``Q12 = -sigma_u^2 dt^2 / 2 I``, ``Q22 = sigma_u^2 dt I``.
* Update with a fix ``R_m`` of covariance ``Rm``: residual ``z = log(R_est^T R_m)``, ``H = [I 0]``,
  Joseph-form covariance update, then the reset ``q <- q * exp(dtheta)``, ``b <- b + db``.
* Latency by the time tag, with the delayed-state (stochastic-cloning) update: the filter keeps,
  for the last ``max_latency_s``, every gyro period's starting estimate, covariance ``P_k`` and
  transition ``Phi_k``.  A fix tagged ``t_s`` in the past is compared with the estimate at
  ``t_s`` (the stored one, carried over the part of its gyro period at that period's constant
  rate, which splits the stored period there): residual ``z``, ``S = P_s[:3, :3] + Rm``.  The
  error now is correlated with the error at the tag by ``cov(e_now, e_s) = Phi(now, t_s) P_s``
  (the product of the stored transitions; the process noise after ``t_s`` is independent of
  ``e_s``), so with ``A = Phi(now, t_s) P_s H^T`` the fix corrects the current state by
  ``K z``, ``K = A S^-1``, and its covariance by the Joseph form of the update of the state
  augmented by a clone of the state at ``t_s``, restricted to the current state:
  ``P <- P - K A^T - A K^T + K S K^T`` (positive semidefinite for any gain).  The stored
  estimates after ``t_s`` are corrected the same way (a fixed-lag smoother over the history),
  so a fix tagged before the previous one arrived (latency longer than the update interval)
  meets the state the on-time filter had at its tag; that correction is made when such a fix
  comes (until then it waits, with the same arithmetic), so a loop whose latency is shorter
  than its update interval never pays for it.  For the linearised filter this is exactly the
  filter that had the fix at ``t_s``; the extended filter differs by the second-order terms of
  linearising the steps after ``t_s`` about the uncorrected estimate
  (``tests/test_acs_mekf.py`` bounds them).  Cost per fix: one 6 x 3 product per stored gyro
  period after the tag (3 at 0.13 s latency and 20 Hz) and one Joseph update.  Fixes must come
  in time-tag order.

The filter's state and steps are a :class:`acs.filter_core.DelayedStateFilter`, on numpy
arrays (:mod:`acs.mekf_algebra`), or its compiled form (``acs/_mekf.c``) where it was built
(:mod:`acs.kernels` chooses; ``SATID_PURE_PYTHON=1`` takes the Python form); between fixes only
the quaternion turns, the covariance steps are done at the next fix or read.  In a flight loop,
between two Exudyn integrations, the compiled filter is a small share of a control period
(``benchmarks/mekf_speed.py``).  :class:`Mekf` checks the inputs; it copies and pickles with
either form (its state is plain floats in one layout).

Examples
--------
A still spacecraft, a perfect gyro and one fix 0.001 rad off about x: the estimate moves by
the Kalman gain's share of it.

>>> f = Mekf(np.eye(3), arw=1e-5, rrw=1e-7, initial_attitude_sigma=1e-3,
...          initial_bias_sigma=1e-5)
>>> f.propagate((0.0, 0.0, 0.0), 0.05)
>>> c, s = math.cos(1e-3), math.sin(1e-3)
>>> fix = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
>>> innovation = f.update(fix, np.eye(3) * 1e-6, f.t)
>>> from acs.rotations import rotation_vector
>>> round(float(rotation_vector(f.quaternion)[0] / 1e-3), 4), f.covariance.shape
(0.5, (6, 6))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acs import kernels
from acs.filter_core import TIME_TOLERANCE
from acs.mekf_algebra import (
    joseph_update,
    pack,
    process_noise,
    propagate_covariance,
    transition,
    transitions,
    unpack,
)
from acs.rotations import (
    Quaternion,
    matrix_from_quaternion,
    quaternion_from_rows,
    rotation_rows,
)

__all__ = ["Innovation", "Mekf", "joseph_update", "process_noise", "propagate_covariance",
           "transition", "transitions"]

_LARGEST_TURN = 1e3  # rad in one gyro period: far beyond any gyro, well inside float range
_LONGEST_STEP = 1e6  # s


@dataclass(frozen=True)
class Innovation:
    """What one fix told the filter.

    Attributes
    ----------
    residual : ndarray, shape (3,)
        ``log(R_est^T R_meas)`` at the fix's time tag, before the update [rad].
    covariance : ndarray, shape (3, 3)
        Its predicted covariance ``H P H^T + Rm`` [rad^2].

    Examples
    --------
    >>> Innovation(np.zeros(3), np.eye(3)).normalized().tolist()
    [0.0, 0.0, 0.0]
    """

    residual: np.ndarray
    covariance: np.ndarray

    def normalized(self) -> np.ndarray:
        """The residual whitened by the Cholesky factor of its covariance (unit covariance)."""
        return np.linalg.solve(np.linalg.cholesky(self.covariance), self.residual)


class Mekf:
    """The six-state MEKF (attitude error, gyro bias), stepped by gyro and star tracker data.

    Parameters
    ----------
    initial_attitude : ndarray, shape (3, 3)
        Body-to-inertial attitude estimate at ``t0``.
    arw : float
        Gyro angle random walk [rad/sqrt(s)], >= 0.
    rrw : float
        Gyro rate random walk (bias drift) [rad/s^1.5], >= 0.
    initial_attitude_sigma : float
        1-sigma error of ``initial_attitude`` per axis [rad], > 0.
    initial_bias_sigma : float
        1-sigma error of ``initial_bias`` per axis [rad/s], > 0.
    initial_bias : sequence of 3 floats
        Bias estimate at ``t0`` [rad/s].
    t0 : float
        Time of the initial estimate [s].
    max_latency_s : float
        How far back a fix's time tag may lie [s] (the history kept for delayed fixes).
    record_covariance : bool
        Keep the covariance after every step (:attr:`covariance_record`).

    Examples
    --------
    >>> f = Mekf(np.eye(3), arw=2.6e-5, rrw=1e-7)
    >>> for _ in range(20):
    ...     f.propagate((0.001, 0.0, 0.0), 0.05)
    >>> from acs.rotations import rotation_vector
    >>> round(f.t, 12), [round(v, 12) for v in rotation_vector(f.quaternion)]
    (1.0, [0.02, 0.0, 0.0])
    """

    def __init__(self, initial_attitude: np.ndarray, arw: float, rrw: float, *,
                 initial_attitude_sigma: float = 0.01, initial_bias_sigma: float = 1e-4,
                 initial_bias: Sequence[float] = (0.0, 0.0, 0.0), t0: float = 0.0,
                 max_latency_s: float = 1.0, record_covariance: bool = False):
        for name, value in (("arw", arw), ("rrw", rrw), ("max_latency_s", max_latency_s)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        for name, value in (("initial_attitude_sigma", initial_attitude_sigma),
                            ("initial_bias_sigma", initial_bias_sigma)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        bias = np.asarray(initial_bias, dtype=float)
        if bias.shape != (3,) or not np.all(np.isfinite(bias)):
            raise ValueError(f"initial_bias must be 3 finite numbers [rad/s], got {initial_bias!r}")
        if not (isinstance(t0, int | float) and math.isfinite(t0)):
            raise ValueError(f"t0 must be a finite time [s], got {t0!r}")
        self.arw = float(arw)
        self.rrw = float(rrw)
        self.max_latency_s = float(max_latency_s)
        self._recording = bool(record_covariance)
        self._last_fix = -math.inf
        self._filter = self._new_filter(
            float(t0), quaternion_from_rows(rotation_rows(initial_attitude, "initial_attitude")),
            tuple(bias.tolist()),
            pack(np.diag([initial_attitude_sigma**2] * 3 + [initial_bias_sigma**2] * 3)))

    def _new_filter(self, t0: float, q: Quaternion, bias: tuple[float, ...],
                    P: tuple[float, ...]) -> kernels.DelayedStateFilter:
        return kernels.DelayedStateFilter(t0=t0, q=q, bias=bias, P=P, arw=self.arw,
                                          rrw=self.rrw, max_latency=self.max_latency_s,
                                          record=self._recording)

    # -- copy and pickle: the filter's state as plain floats, the same layout in both forms ----
    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items() if k != "_filter"}
        state["_filter_state"] = self._filter.state()
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        # "_core_state": the same layout, as a Mekf pickled before the holder's rename wrote it
        filter_state = state.pop("_filter_state") if "_filter_state" in state else state.pop(
            "_core_state")
        self.__dict__.update(state)
        self._filter = self._new_filter(0.0, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0,) * 21)
        self._filter.restore(filter_state)

    # -- estimates --------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Time of the current estimate [s]."""
        return self._filter.t

    @property
    def quaternion(self) -> Quaternion:
        """Body-to-inertial attitude estimate as a unit quaternion ``(x, y, z, w)``."""
        return self._filter.q

    @property
    def estimate(self) -> tuple[Quaternion, tuple[float, float, float]]:
        """:attr:`quaternion` and :attr:`bias` as plain floats (what a loop reads each step)."""
        delayed = self._filter
        return delayed.q, delayed.bias

    @property
    def attitude(self) -> np.ndarray:
        """Body-to-inertial attitude estimate (3, 3)."""
        return matrix_from_quaternion(self._filter.q)

    @property
    def bias(self) -> np.ndarray:
        """Gyro bias estimate (3,) [rad/s]."""
        return np.array(self._filter.bias)

    @property
    def covariance(self) -> np.ndarray:
        """Error covariance (6, 6): attitude ``dtheta`` [rad^2], then bias [(rad/s)^2]."""
        return unpack(self._filter.covariance())

    @property
    def covariance_record(self) -> np.ndarray:
        """The covariance after each :meth:`propagate` so far, with the fixes given before the
        next one (N, 6, 6), when built with ``record_covariance=True``.

        Examples
        --------
        >>> f = Mekf(np.eye(3), 1e-3, 0.0, initial_attitude_sigma=1e-3, initial_bias_sigma=1e-9,
        ...          record_covariance=True)
        >>> for _ in range(3):
        ...     f.propagate((0.0, 0.0, 0.0), 1.0)
        >>> (f.covariance_record[:, 0, 0] / 1e-6).round(9).tolist()
        [2.0, 3.0, 4.0]
        """
        if not self._recording:
            raise ValueError("covariance_record needs Mekf(..., record_covariance=True)")
        starts = self._filter.record()
        kept = [*starts[1:], self._filter.covariance()] if starts else []
        return unpack(np.array(kept).reshape(-1, 21))

    # -- propagation ------------------------------------------------------------------------
    def propagate(self, delta_angle: Sequence[float], dt: float) -> None:
        """Advance by one gyro period: ``delta_angle`` [rad] turned over the last ``dt`` [s].

        Raises
        ------
        ValueError
            For a non-finite delta angle or a ``dt`` that is not a finite number > 0.
        """
        try:
            dx, dy, dz = delta_angle
            dx, dy, dz = float(dx), float(dy), float(dz)
            finite = (abs(dx) + abs(dy) + abs(dz) <= _LARGEST_TURN
                      and 0 < dt <= _LONGEST_STEP)  # NaN fails too
        except (TypeError, ValueError):
            finite = False
        if not finite:
            raise ValueError(f"delta_angle must be 3 finite numbers [rad] (|sum| <= "
                             f"{_LARGEST_TURN:g}) and dt a number in (0, {_LONGEST_STEP:g}] "
                             f"[s], got {delta_angle!r}, {dt!r}")
        self._filter.propagate(dx, dy, dz, dt)

    # -- update -----------------------------------------------------------------------------
    def update(self, measured_attitude: np.ndarray, covariance: np.ndarray,
               t_meas: float | None = None) -> Innovation:
        """Correct the estimate with a star tracker fix exposed at ``t_meas``.

        Parameters
        ----------
        measured_attitude : ndarray, shape (3, 3)
            Measured body-to-inertial attitude.
        covariance : ndarray, shape (3, 3)
            Covariance of the fix's error ``dtheta`` in body axes [rad^2], positive definite.
        t_meas : float, optional
            The fix's time tag [s], at most ``max_latency_s`` before :attr:`t` and not after
            it (default :attr:`t`: no latency).

        Returns
        -------
        Innovation
            The residual at ``t_meas`` and its predicted covariance.

        Raises
        ------
        ValueError
            For a non-rotation or non-finite fix, a covariance that is not symmetric positive
            definite, or a time tag outside the history or before the previous fix's.
        """
        fix = rotation_rows(measured_attitude, "measured_attitude")
        noise = _checked_covariance(covariance)
        delayed = self._filter
        now = delayed.t
        tag = now if t_meas is None else t_meas
        if not (isinstance(tag, int | float) and math.isfinite(tag)):
            raise ValueError(f"t_meas must be a finite time [s], got {t_meas!r}")
        if tag > now + TIME_TOLERANCE:
            raise ValueError(f"t_meas {tag!r} s is after the filter's time {now!r} s")
        if tag < self._last_fix - TIME_TOLERANCE:
            raise ValueError(f"t_meas {tag!r} s is before the previous fix's {self._last_fix!r}"
                             " s (fixes must come in time-tag order)")
        try:  # the filter only does its pending steps before it finds the tag too old
            residual, S = delayed.update(quaternion_from_rows(fix), noise, float(tag))
        except LookupError:
            oldest = delayed.oldest()
            raise ValueError(f"t_meas {tag!r} s is older than the filter's history (from "
                             f"{now if oldest is None else oldest!r} s; max_latency_s = "
                             f"{self.max_latency_s:g})") from None
        self._last_fix = tag
        a, b, c, e, f, i = S
        return Innovation(np.array(residual), np.array([[a, b, c], [b, e, f], [c, f, i]]))


def _checked_covariance(covariance: np.ndarray) -> tuple[float, ...]:
    """The upper triangle (00 01 02 11 12 22) of a fix's covariance, or ValueError."""
    array = np.asarray(covariance, dtype=float)
    if array.shape != (3, 3):
        raise ValueError(f"covariance must be a finite 3 x 3 matrix [rad^2], got shape "
                         f"{array.shape}")
    (a, b, c), (d, e, f), (g, h, i) = array.tolist()
    if not math.isfinite(a + b + c + d + e + f + g + h + i):
        raise ValueError("covariance must be a finite 3 x 3 matrix [rad^2]")
    scale = max(abs(a), abs(e), abs(i))
    determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if max(abs(b - d), abs(c - g), abs(f - h)) > 1e-9 * scale or not (
            a > 0 and a * e - b * d > 0 and determinant > 0):
        raise ValueError("covariance must be symmetric positive definite")
    return a, b, c, e, f, i
