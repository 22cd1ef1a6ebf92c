"""The MEKF's state and steps in plain floats: what :class:`acs.mekf.Mekf` runs.

:class:`acs.mekf.Mekf` checks its inputs and keeps the public interface; the filter itself,
its estimate, covariance (21 packed floats, :mod:`acs.packed_covariance`), the stored gyro
periods for late fixes and the deferred covariance steps, is a ``Core``: the compiled
:class:`acs._packed.Core` where ``pip install`` built it, else :class:`PythonCore`, the same
algorithm in Python.  The C code does the same operations in the same order (no floating-point
contraction), so the two give the same bits (``tests/test_acs_mekf.py``).

Examples
--------
>>> core = PythonCore(0.0, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1e-6,) * 21, 1e-5, 1e-7,
...                   1.0, False)
>>> core.propagate(0.001, 0.0, 0.0, 0.05)
>>> round(core.t, 12), [round(v, 12) for v in core.q]
(0.05, [0.000499999979, 0.0, 0.0, 0.999999875])
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import NamedTuple

from acs.packed_covariance import (
    Packed,
    attitude_block,
    carry_cross,
    cross_columns,
    joseph,
    symmetric_inverse,
    transition_rows,
)
from acs.packed_covariance import propagate as propagate_packed
from acs.rotations import Quaternion, multiply, rotation_vector, turned

__all__ = ["TIME_TOLERANCE", "Core", "PythonCore", "noise_terms"]

TIME_TOLERANCE = 1e-9  # s: times closer than this are the same (stored periods, fix tags)


def noise_terms(arw: float, rrw: float, dt: float) -> tuple[float, float, float]:
    """``Q``'s attitude, attitude-bias and bias diagonal entries over ``dt`` (Farrenkopf; each
    block of ``Q`` is that times I).

    Examples
    --------
    >>> noise_terms(1.0, 0.0, 0.5)
    (0.5, -0.0, 0.0)
    """
    v2, u2 = arw * arw, rrw * rrw
    return v2 * dt + u2 * dt**3 / 3.0, -u2 * dt**2 / 2.0, u2 * dt


class _Step(NamedTuple):
    """One stored gyro period: the estimate at its start and the step taken from there
    (``phi``: the turn, ``rows``: the transition's top rows, :func:`transition_rows`).
    ``P`` and ``rows`` are None while the covariance step is deferred (:meth:`PythonCore.catch_up`).
    """

    t: float
    q: Quaternion
    bias: tuple[float, float, float]
    P: Packed | None
    delta: tuple[float, float, float]
    dt: float
    rows: Sequence[float] | None
    phi: tuple[float, float, float]


class _Correction(NamedTuple):
    """A fix's correction of the stored states it has not been applied to yet (see
    :meth:`PythonCore.settle`): those starting in ``[tag, until)``."""

    tag: float
    until: float
    top: Packed
    bottom: Packed
    S: tuple[float, ...]
    S_inverse: tuple[float, ...]
    residual: tuple[float, float, float]


class PythonCore:
    """The filter's state and steps (see the module docstring); inputs are not checked here.

    Parameters
    ----------
    t0 : float
    q : Quaternion
    bias : (float, float, float)
    P : Packed
        Initial time [s], attitude, bias [rad/s] and covariance.
    arw, rrw : float
        Gyro noise [rad/sqrt(s)], [rad/s^1.5].
    max_latency : float
        How long gyro periods are kept for late fixes [s].
    record : bool
        Keep the covariance at the start of every step (:meth:`record`).
    """

    def __init__(self, t0: float, q: Quaternion, bias: Sequence[float], P: Packed, arw: float,
                 rrw: float, max_latency: float, record: bool):
        self.t = float(t0)
        self.q = tuple(q)
        self.bias = tuple(bias)
        self._P = tuple(P)
        self.arw, self.rrw, self.max_latency_s = arw, rrw, max_latency
        self._history: deque[_Step] = deque()
        self._noise: dict[float, tuple[float, float, float]] = {}
        self._pending: list[_Correction] = []
        self._deferred = 0  # the last history steps whose covariance step is still to do
        self._record: list[Packed] | None = [] if record else None

    def covariance(self) -> Packed:
        """The current covariance (the deferred steps done)."""
        self.catch_up()
        return self._P

    def record(self) -> list[Packed]:
        """The covariance at the start of every step so far (the deferred steps done)."""
        self.catch_up()
        return list(self._record or [])

    def oldest(self) -> float | None:
        """Start of the oldest stored gyro period [s] (None: nothing stored)."""
        return self._history[0].t if self._history else None

    def propagate(self, dx: float, dy: float, dz: float, dt: float) -> None:
        """One gyro period: the delta angle ``(dx, dy, dz)`` [rad] over ``dt`` [s]."""
        bx, by, bz = self.bias
        phi = (dx - bx * dt, dy - by * dt, dz - bz * dt)
        history = self._history
        history.append(_Step(self.t, self.q, self.bias, None, (dx, dy, dz), dt, None, phi))
        self._deferred += 1
        self.t += dt
        self.q = turned(self.q, phi)
        cutoff = self.t - self.max_latency_s - TIME_TOLERANCE
        while history[0].t < cutoff and len(history) > 1:
            if history[0].P is None:
                self.catch_up()
            history.popleft()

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
                 else self._step_at(tag))
        return self._delayed_update(first, fix, noise)

    def catch_up(self) -> None:
        """Do the deferred covariance steps, oldest first.

        The covariance does not feed the estimate between fixes, so :meth:`propagate` only
        turns the quaternion and stores the step; ``P <- Phi P Phi^T + Q`` for the steps since
        then is done here, when a fix, a reader or the history's end needs it (in a flight
        loop: once per fix for four gyro periods, where the code is warm).  The arithmetic is
        the same whenever it runs.
        """
        count = self._deferred
        if not count:
            return
        history = self._history
        P = self._P
        record = self._record
        for i in range(len(history) - count, len(history)):
            step = history[i]
            if record is not None:
                record.append(P)
            rows = transition_rows(step.phi, step.dt)
            history[i] = _Step(step.t, step.q, step.bias, P, step.delta, step.dt, rows, step.phi)
            P = propagate_packed(P, rows, self._process_noise(step.dt))
        self._P = P
        self._deferred = 0

    def _process_noise(self, dt: float) -> tuple[float, float, float]:
        """Q's terms for ``dt``, from a cache of the last few (the gyro period and the split of
        a period at a fix's tag, which in a loop is the same every time)."""
        noise = self._noise.get(dt)
        if noise is None:
            if len(self._noise) >= 4:
                self._noise.clear()
            noise = self._noise[dt] = noise_terms(self.arw, self.rrw, dt)
        return noise

    def settle(self, tag: float) -> None:
        """Bring the stored states from ``tag`` on up to date with the earlier fixes.

        A fix corrects the stored states between its tag and the time it arrived only when a
        later fix is tagged in that span (a latency longer than the update interval): until
        then the correction waits in ``_pending``.  Fixes come in tag order, so one whose span
        ends before ``tag`` is never needed again; the others are applied now, in order, with
        the same arithmetic they would have had at once.
        """
        waiting = [c for c in self._pending if c.until > tag + TIME_TOLERANCE]
        self._pending = []
        for correction in waiting:
            self._correct_history(correction)

    def _correct_history(self, c: _Correction) -> None:
        """Apply fix ``c`` to the stored states that start in ``[c.tag, c.until)``."""
        history = self._history
        top = c.top
        for i in range(len(history)):
            step = history[i]
            if not c.tag - TIME_TOLERANCE <= step.t < c.until - TIME_TOLERANCE:
                continue
            posterior, correction = joseph(step.P, top, c.bottom, c.S, c.S_inverse, c.residual)
            q, bias = self._corrected(step.q, step.bias, correction)
            history[i] = _Step(step.t, q, bias, posterior, step.delta, step.dt, step.rows,
                               step.phi)
            top = carry_cross(top, c.bottom, step.rows)

    def _step_at(self, tag: float) -> int:
        """Index of the stored period that starts at ``tag`` (splitting the one it falls in)."""
        history = self._history
        index = len(history) - 1
        while index >= 0 and history[index].t > tag + TIME_TOLERANCE:
            index -= 1
        if index < 0:
            raise LookupError(tag)
        step = history[index]
        before = tag - step.t
        if before <= TIME_TOLERANCE:
            return index
        after = step.dt - before
        share = before / step.dt
        dx, dy, dz = step.delta
        part = (dx * share, dy * share, dz * share)
        rest = (dx - part[0], dy - part[1], dz - part[2])
        bx, by, bz = step.bias
        phi = (part[0] - bx * before, part[1] - by * before, part[2] - bz * before)
        turn = (rest[0] - bx * after, rest[1] - by * after, rest[2] - bz * after)
        head = transition_rows(phi, before)
        at_tag = _Step(tag, turned(step.q, phi), step.bias, propagate_packed(
            step.P, head, self._process_noise(before)), rest, after,
            transition_rows(turn, after), turn)
        history[index] = _Step(step.t, step.q, step.bias, step.P, part, before, head, phi)
        history.insert(index + 1, at_tag)
        return index + 1

    def _delayed_update(self, first: int, fix: Quaternion, noise: Sequence[float]
                        ) -> tuple[tuple[float, float, float], tuple[float, ...]]:
        """Apply a fix taken at the start of stored period ``first`` (``len(history)``: now)."""
        history = self._history
        later = [history[i] for i in range(first, len(history))]
        at_tag = later[0] if later else None
        q, P = (at_tag.q, at_tag.P) if at_tag else (self.q, self._P)
        qx, qy, qz, qw = q
        residual = rotation_vector(multiply((-qx, -qy, -qz, qw), fix))
        r00, r01, r02, r11, r12, r22 = noise
        p00, p01, p02, p11, p12, p22 = attitude_block(P)
        S = (p00 + r00, p01 + r01, p02 + r02, p11 + r11, p12 + r12, p22 + r22)
        S_inverse = symmetric_inverse(S)
        top, bottom = cross_columns(P)  # cov(e_s, e_s) H^T
        if later:
            self._pending.append(_Correction(at_tag.t, self.t, top, bottom, S, S_inverse,
                                             residual))
        for step in later:  # ... carried to now
            top = carry_cross(top, bottom, step.rows)
        self._P, correction = joseph(self._P, top, bottom, S, S_inverse, residual)
        self.q, self.bias = self._corrected(self.q, self.bias, correction)
        return residual, S

    @staticmethod
    def _corrected(q: Quaternion, bias: tuple[float, float, float], correction: Sequence[float]
                   ) -> tuple[Quaternion, tuple[float, float, float]]:
        """The reset: ``q * exp(dtheta)``, ``b + db``."""
        return turned(q, correction[:3]), (bias[0] + correction[3], bias[1] + correction[4],
                                            bias[2] + correction[5])


try:  # the same core compiled (acs/_packed.c), built by pip where there is a C compiler
    from acs._packed import Core
except ImportError:
    Core = PythonCore
