"""The MEKF's state and steps on numpy arrays: the readable form of what :class:`acs.Mekf` runs.

A :class:`DelayedStateFilter` holds the estimate (quaternion, bias), its 6 x 6 covariance and,
for the last ``max_latency`` seconds, every gyro period's starting estimate, covariance and
transition, so that a late fix is applied at its time tag (the delayed-state update described
in :mod:`acs.mekf`).  Between fixes only the quaternion turns; the covariance steps of those
periods are done when a fix or a reader needs them (:meth:`DelayedStateFilter.catch_up`).

:class:`acs.Mekf` checks the inputs and runs the filter :mod:`acs.kernels` chose: the compiled
one (``acs/_mekf.c``, the same algorithm on plain doubles) where it was built, else this one.
Both take and give plain floats (covariances as :func:`acs.mekf_algebra.pack`'s 21 entries) and
exchange their whole state (:meth:`DelayedStateFilter.state`), so a filter can be copied,
pickled and moved between the two forms.

Examples
--------
>>> core = DelayedStateFilter(t0=0.0, q=(0.0, 0.0, 0.0, 1.0), bias=(0.0, 0.0, 0.0),
...                           P=(1e-6,) * 21, arw=1e-5, rrw=1e-7, max_latency=1.0, record=False)
>>> core.propagate(0.001, 0.0, 0.0, 0.05)
>>> round(core.t, 12), [round(v, 12) for v in core.q]
(0.05, [0.000499999979, 0.0, 0.0, 0.999999875])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acs.mekf_algebra import (
    joseph_update,
    pack,
    process_noise,
    propagate_covariance,
    transition,
    unpack,
)
from acs.rotations import Quaternion, multiply, rotated_by, rotation_vector

__all__ = ["CORRECTION_SIZE", "STEP_SIZE", "TIME_TOLERANCE", "DelayedStateFilter", "State"]

TIME_TOLERANCE = 1e-9  # s: times closer than this are the same (stored periods, fix tags)

STEP_SIZE = 55
"""Floats per stored period in :meth:`DelayedStateFilter.state`: start time, quaternion (4),
bias (3), packed covariance (21), delta angle (3), period, the transition's top rows (3 x 6),
turn (3), and 1.0 where the covariance step is done (else 0.0, the covariance and rows 0)."""

CORRECTION_SIZE = 29
"""Floats per waiting correction: tag, until, cross-covariance (6 x 3), ``S`` (upper
triangle, 6), residual (3)."""

State = tuple
"""``(t, q, bias, P, deferred, steps, corrections, record)``: :meth:`DelayedStateFilter.state`."""

_S_UPPER = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])


@dataclass
class _Period:
    """One stored gyro period: the estimate at its start and the step taken from there.
    ``P`` (its starting covariance) and ``Phi`` are None while the covariance step waits."""

    t: float
    q: Quaternion
    bias: np.ndarray
    delta: np.ndarray
    dt: float
    phi: np.ndarray
    P: np.ndarray | None = None
    Phi: np.ndarray | None = None


@dataclass
class _Correction:
    """A fix's correction of the stored periods that start in ``[tag, until)``, not yet
    applied to them (:meth:`DelayedStateFilter.settle`)."""

    tag: float
    until: float
    cross: np.ndarray
    S: np.ndarray
    residual: np.ndarray


class DelayedStateFilter:
    """The filter's state and steps (see the module docstring); inputs are not checked here.

    Parameters
    ----------
    t0 : float
    q : Quaternion
    bias : (float, float, float)
    P : sequence of 21 floats
        Initial time [s], attitude, bias [rad/s] and covariance (packed).
    arw, rrw : float
        Gyro noise [rad/sqrt(s)], [rad/s^1.5].
    max_latency : float
        How long gyro periods are kept for late fixes [s].
    record : bool
        Keep the covariance at the start of every step (:meth:`record`).
    """

    def __init__(self, *, t0: float, q: Quaternion, bias: Sequence[float], P: Sequence[float],
                 arw: float, rrw: float, max_latency: float, record: bool):
        self.t = float(t0)
        self.q = tuple(q)
        self._bias = np.array(bias, dtype=float)
        self._P = unpack(P)
        self.arw, self.rrw, self.max_latency = arw, rrw, max_latency
        self._history: list[_Period] = []
        self._pending: list[_Correction] = []
        self._deferred = 0  # the last stored periods whose covariance step is still to do
        self._record: list[np.ndarray] | None = [] if record else None

    @property
    def bias(self) -> tuple[float, float, float]:
        """The bias estimate [rad/s]."""
        return tuple(self._bias.tolist())

    def covariance(self) -> tuple[float, ...]:
        """The current covariance, packed (the deferred steps done)."""
        self.catch_up()
        return pack(self._P)

    def record(self) -> list[tuple[float, ...]]:
        """The covariance at the start of every step so far, packed."""
        self.catch_up()
        return [pack(P) for P in self._record or []]

    def oldest(self) -> float | None:
        """Start of the oldest stored gyro period [s] (None: nothing stored)."""
        return self._history[0].t if self._history else None

    def propagate(self, dx: float, dy: float, dz: float, dt: float) -> None:
        """One gyro period: the delta angle ``(dx, dy, dz)`` [rad] over ``dt`` [s]."""
        delta = np.array([dx, dy, dz])
        phi = delta - self._bias * dt
        q = rotated_by(self.q, phi.tolist())  # first: nothing changes if this raises
        self._history.append(_Period(self.t, self.q, self._bias, delta, dt, phi))
        self._deferred += 1
        self.t += dt
        self.q = q
        cutoff = self.t - self.max_latency - TIME_TOLERANCE
        while self._history[0].t < cutoff and len(self._history) > 1:
            if self._history[0].P is None:
                self.catch_up()
            self._history.pop(0)

    def catch_up(self) -> None:
        """Do the deferred covariance steps ``P <- Phi P Phi^T + Q``, oldest first."""
        history = self._history
        for period in history[len(history) - self._deferred:]:
            if self._record is not None:
                self._record.append(self._P)
            period.P, period.Phi = self._P, transition(period.phi, period.dt)
            self._P = propagate_covariance(self._P, period.Phi,
                                           process_noise(self.arw, self.rrw, period.dt))
        self._deferred = 0

    def update(self, fix: Quaternion, noise: Sequence[float], tag: float
               ) -> tuple[tuple[float, float, float], tuple[float, ...]]:
        """A fix ``fix`` (unit quaternion) of covariance ``noise`` (upper triangle) tagged
        ``tag``: the residual and its covariance ``S`` (upper triangle).

        Raises
        ------
        LookupError
            If ``tag`` is older than the stored periods.
        """
        self.catch_up()
        self.settle(tag)
        first = (len(self._history) if tag >= self.t - TIME_TOLERANCE
                 else self._period_at(tag))
        later = self._history[first:]
        q_tag, P_tag = (later[0].q, later[0].P) if later else (self.q, self._P)
        qx, qy, qz, qw = q_tag
        residual = np.array(rotation_vector(multiply((-qx, -qy, -qz, qw), fix)))
        S = P_tag[:3, :3] + _symmetric3(noise)
        cross = P_tag[:, :3]  # cov(e_tag, e_tag) H^T ...
        if later:
            self._pending.append(_Correction(later[0].t, self.t, cross, S, residual))
        for period in later:  # ... carried to now
            cross = period.Phi @ cross
        gain, self._P = joseph_update(self._P, S, cross)
        self.q, self._bias = _reset(self.q, self._bias, gain @ residual)
        return tuple(residual.tolist()), tuple(S[_S_UPPER].tolist())

    def settle(self, tag: float) -> None:
        """Bring the stored periods from ``tag`` on up to date with the earlier fixes.

        A fix corrects the stored periods between its tag and the time it arrived only when a
        later fix is tagged in that span (a latency longer than the update interval): until
        then the correction waits.  Fixes come in tag order, so one whose span ends before
        ``tag`` is never needed again; the others are applied now, in order.
        """
        waiting = [c for c in self._pending if c.until > tag + TIME_TOLERANCE]
        self._pending = []
        for correction in waiting:
            cross = correction.cross
            for period in self._history:
                if (correction.tag - TIME_TOLERANCE <= period.t
                        < correction.until - TIME_TOLERANCE):
                    gain, period.P = joseph_update(period.P, correction.S, cross)
                    period.q, period.bias = _reset(period.q, period.bias,
                                                   gain @ correction.residual)
                    cross = period.Phi @ cross

    def _period_at(self, tag: float) -> int:
        """Index of the stored period that starts at ``tag`` (splitting the one it falls in)."""
        history = self._history
        index = len(history) - 1
        while index >= 0 and history[index].t > tag + TIME_TOLERANCE:
            index -= 1
        if index < 0:
            raise LookupError(tag)
        period = history[index]
        before = tag - period.t
        if before <= TIME_TOLERANCE:
            return index
        after = period.dt - before
        head = period.delta * (before / period.dt)
        rest = period.delta - head
        phi = head - period.bias * before
        turn = rest - period.bias * after
        Phi = transition(phi, before)
        at_tag = _Period(tag, rotated_by(period.q, phi.tolist()), period.bias, rest, after,
                         turn, propagate_covariance(period.P, Phi, process_noise(
                             self.arw, self.rrw, before)), transition(turn, after))
        history[index] = _Period(period.t, period.q, period.bias, head, before, phi, period.P,
                                 Phi)
        history.insert(index + 1, at_tag)
        return index + 1

    # -- the whole state, in the layout both forms share ------------------------------------
    def state(self) -> State:
        """Everything the filter holds as plain floats (see :data:`STEP_SIZE`)."""
        steps: list[float] = []
        for period in self._history:
            ready = period.P is not None
            steps += [period.t, *period.q, *period.bias.tolist(),
                      *(pack(period.P) if ready else (0.0,) * 21), *period.delta.tolist(),
                      period.dt, *(period.Phi[:3].ravel().tolist() if ready else (0.0,) * 18),
                      *period.phi.tolist(), float(ready)]
        corrections: list[float] = []
        for c in self._pending:
            corrections += [c.tag, c.until, *c.cross.ravel().tolist(),
                            *c.S[_S_UPPER].tolist(), *c.residual.tolist()]
        record = None if self._record is None else [pack(P) for P in self._record]
        return (self.t, self.q, self.bias, pack(self._P), self._deferred, tuple(steps),
                tuple(corrections), record)

    def restore(self, state: State) -> None:
        """Take the whole state of a filter of either form (:meth:`state`)."""
        t, q, bias, P, deferred, steps, corrections, record = state
        self.t, self.q, self._bias, self._P = float(t), tuple(q), np.array(bias), unpack(P)
        self._deferred = int(deferred)
        self._history = [_period(v) for v in np.reshape(steps, (-1, STEP_SIZE))]
        self._pending = [_Correction(v[0], v[1], v[2:20].reshape(6, 3), _symmetric3(v[20:26]),
                                     v[26:29].copy())
                         for v in np.reshape(corrections, (-1, CORRECTION_SIZE))]
        self._record = None if record is None else [unpack(P) for P in record]


def _period(v: np.ndarray) -> _Period:
    """A stored period from its :data:`STEP_SIZE` floats."""
    ready = v[54] != 0.0
    Phi = np.vstack([v[33:51].reshape(3, 6), np.hstack([np.zeros((3, 3)), np.eye(3)])])
    return _Period(float(v[0]), tuple(v[1:5].tolist()), v[5:8].copy(), v[29:32].copy(),
                   float(v[32]), v[51:54].copy(), unpack(v[8:29]) if ready else None,
                   Phi if ready else None)


def _symmetric3(upper: Sequence[float]) -> np.ndarray:
    """The symmetric 3 x 3 array of its upper triangle ``00 01 02 11 12 22``."""
    a, b, c, e, f, i = upper
    return np.array([[a, b, c], [b, e, f], [c, f, i]], dtype=float)


def _reset(q: Quaternion, bias: np.ndarray, correction: np.ndarray
           ) -> tuple[Quaternion, np.ndarray]:
    """The MEKF's reset: ``q * exp(dtheta)``, ``b + db``."""
    return rotated_by(q, correction[:3].tolist()), bias + correction[3:]
