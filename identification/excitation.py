"""Excitation signals that keep a reaction wheel linear: white noise, log chirp, dwell chirp.

The input is the commanded wheel torque [N m] (or, for a speed-commanded wheel, a wheel speed
[rad/s]) held over each control period.  Every signal is shaped by the amplitude the wheel's
torque, momentum (and optionally attitude) limits allow at each frequency
(:func:`amplitude_limit`, :class:`SpeedLimits`), tapered to start and end at zero, freed of net
momentum and drift, and rescaled once so the realised held sequence just reaches the binding
limit.

Notes
-----
The limits and why the amplitude falls at low (torque) or high (speed) frequency:
docs/identification.md#excitation-identificationexcitationpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from identification.arguments import finite, frequency_array, number_pair, positive
from identification.data import SampledRecord

__all__ = [
    "KINDS",
    "MIN_PERIODS",
    "SHORTEST_TAPER",
    "ActuatorLimits",
    "Excitation",
    "SpeedLimits",
    "amplitude_limit",
    "crosses_zero",
    "dwell_chirp",
    "log_chirp",
    "taper_window",
    "white_noise",
    "within_limits",
]

KINDS = ("white", "log_chirp", "dwell_chirp", "stepped_dwell")
"""Signal kinds an :class:`Excitation` can carry."""

MIN_PERIODS = 3.0
"""A signal must last at least this many periods of the lowest frequency of its band."""

SHORTEST_TAPER = 2.0
"""The shortest raised-cosine taper [s] a signal gets (unless it is shorter than 4 of them)."""

_TAPER_PERIODS = 2.0
_MAX_DRIFT_TERMS = 32
# The final rescale aims this far below the binding limit so that rounding cannot cross it.
_HEADROOM = 1e-9


@dataclass(frozen=True)
class ActuatorLimits:
    """Limits that keep the wheel, and optionally the attitude, in the linear range.

    Parameters
    ----------
    torque_limit : float
        Largest commanded torque magnitude [N m], > 0.
    momentum_capacity : float
        Wheel momentum at its speed limit [N m s], > 0.
    margin : float
        Fraction of the capacity the momentum excursion may use, in (0, 1].
    angle_limit : float or None
        Largest attitude excursion [rad], > 0, or None for no attitude limit.
    inertia : float or None
        Rigid-body inertia about the wheel axis [kg m^2] (bus plus panels), > 0; required with
        ``angle_limit``.
    bias_momentum : float
        Wheel momentum at rest, its bias speed times its inertia [N m s], within
        ``+-momentum_capacity``.  With a bias the excursion also keeps the wheel
        ``zero_margin * momentum_capacity`` away from zero speed and from the speed limit, so
        that it never crosses zero (where friction is nonlinear); with no bias every excitation
        crosses zero (:func:`crosses_zero`).
    zero_margin : float
        Share of the capacity kept between the wheel and zero speed (and the speed limit), in
        [0, 0.5).

    Raises
    ------
    ValueError
        Naming the field and what is allowed.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> limits.momentum_limit
    0.025
    >>> round(ActuatorLimits(0.007, 0.05, bias_momentum=0.025).momentum_limit, 12)  # 0.45 H
    0.0225
    >>> ActuatorLimits(0.007, 0.05, margin=1.5)
    Traceback (most recent call last):
    ...
    ValueError: margin must be in (0, 1], got 1.5
    """

    torque_limit: float
    momentum_capacity: float
    margin: float = 0.5
    angle_limit: float | None = None
    inertia: float | None = None
    bias_momentum: float = 0.0
    zero_margin: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque_limit", positive("torque_limit", self.torque_limit))
        zero_margin = finite("zero_margin", self.zero_margin)
        if not 0.0 <= zero_margin < 0.5:
            raise ValueError(f"zero_margin must be in [0, 0.5), got {self.zero_margin!r}")
        bias = finite("bias_momentum", self.bias_momentum)
        if abs(bias) > self.momentum_capacity:
            raise ValueError(f"bias_momentum must be within +-momentum_capacity "
                             f"({self.momentum_capacity:g} N m s), got {bias!r}")
        object.__setattr__(self, "bias_momentum", bias)
        object.__setattr__(
            self, "momentum_capacity", positive("momentum_capacity", self.momentum_capacity)
        )
        margin = finite("margin", self.margin)
        if not 0.0 < margin <= 1.0:
            raise ValueError(f"margin must be in (0, 1], got {self.margin!r}")
        object.__setattr__(self, "margin", margin)
        for name in ("angle_limit", "inertia"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, positive(name, value))
        if self.angle_limit is not None and self.inertia is None:
            raise ValueError("inertia must be given (> 0 kg m^2) when angle_limit is set")

        if self.momentum_limit <= 0.0:
            raise ValueError(f"bias_momentum {bias:g} N m s leaves no room for an excitation "
                             f"{self.zero_margin:g} of the capacity away from zero speed and "
                             "the speed limit; bias the wheel nearer half its capacity")

    @property
    def momentum_limit(self) -> float:
        """Allowed momentum excursion [N m s]: ``margin * momentum_capacity``, and with a bias
        at most ``|bias| - zero_margin H`` and ``(1 - zero_margin) H - |bias|``."""
        limit = self.margin * self.momentum_capacity
        if self.bias_momentum:
            bias, room = abs(self.bias_momentum), self.zero_margin * self.momentum_capacity
            limit = min(limit, bias - room, self.momentum_capacity - room - bias)
        return limit


def crosses_zero(momentum: np.ndarray, bias_momentum: float) -> bool:
    """Whether a wheel with this bias reaches zero speed under an excitation's momentum.

    Parameters
    ----------
    momentum : ndarray
        Momentum put into the wheel, :meth:`Excitation.momentum` [N m s].
    bias_momentum : float
        The wheel's momentum at rest [N m s].

    Examples
    --------
    >>> h = np.array([0.0, 0.01, -0.02])
    >>> crosses_zero(h, 0.025), crosses_zero(h, 0.015), crosses_zero(h, 0.0)
    (False, True, True)
    """
    total = bias_momentum + np.asarray(momentum, dtype=float)
    if bias_momentum == 0.0:
        return bool(np.any(total != 0.0))
    return bool(np.any(np.sign(total) != np.sign(bias_momentum)))


@dataclass(frozen=True)
class SpeedLimits:
    """Limits that keep a speed-commanded wheel, and its speed loop, in the linear range.

    Parameters
    ----------
    torque_limit : float
        Largest motor torque of the wheel's speed loop [N m], > 0.
    speed_limit : float
        Wheel speed limit [rad/s], > 0.
    wheel_inertia : float
        Rotor spin inertia [kg m^2], > 0.
    margin : float
        Fraction of the speed limit the command may use, in (0, 1].

    Raises
    ------
    ValueError
        Naming the field and what is allowed.

    Examples
    --------
    >>> limits = SpeedLimits(torque_limit=0.007, speed_limit=628.0, wheel_inertia=7.96e-5)
    >>> limits.speed_amplitude
    314.0
    >>> SpeedLimits(0.007, 628.0, wheel_inertia=0.0)
    Traceback (most recent call last):
    ...
    ValueError: wheel_inertia must be > 0, got 0.0
    """

    torque_limit: float
    speed_limit: float
    wheel_inertia: float
    margin: float = 0.5

    def __post_init__(self) -> None:
        for name in ("torque_limit", "speed_limit", "wheel_inertia"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        margin = finite("margin", self.margin)
        if not 0.0 < margin <= 1.0:
            raise ValueError(f"margin must be in (0, 1], got {self.margin!r}")
        object.__setattr__(self, "margin", margin)

    @property
    def speed_amplitude(self) -> float:
        """Allowed speed command magnitude ``margin * speed_limit`` [rad/s]."""
        return self.margin * self.speed_limit


def amplitude_limit(f_hz: Any, limits: ActuatorLimits | SpeedLimits) -> np.ndarray:
    """Amplitude a sinusoid at each frequency may have within ``limits``.

    For :class:`ActuatorLimits`, a torque [N m]:
    ``min(torque_limit, momentum_limit * 2 pi f, angle_limit * J * (2 pi f)^2)``, the last term
    only when an angle limit is set.  For :class:`SpeedLimits`, a wheel speed [rad/s]:
    ``min(margin * speed_limit, torque_limit / (wheel_inertia * 2 pi f))``.

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz], finite and > 0.
    limits : ActuatorLimits or SpeedLimits

    Returns
    -------
    ndarray
        Allowed amplitude, same shape as ``f_hz``.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> np.round(amplitude_limit([0.01, 0.1, 1.0], limits), 5)
    array([0.00157, 0.007  , 0.007  ])
    >>> speed = SpeedLimits(torque_limit=0.007, speed_limit=628.0, wheel_inertia=7.96e-5)
    >>> np.round(amplitude_limit([0.01, 1.0, 5.0], speed), 2)
    array([314. ,  14. ,   2.8])
    """
    omega = 2.0 * np.pi * frequency_array(f_hz)
    if isinstance(limits, SpeedLimits):
        return np.minimum(limits.speed_amplitude,
                          limits.torque_limit / (limits.wheel_inertia * omega))
    amplitude = np.minimum(limits.torque_limit, limits.momentum_limit * omega)
    if limits.angle_limit is not None:
        amplitude = np.minimum(amplitude, limits.angle_limit * limits.inertia * omega**2)
    return amplitude


@dataclass(frozen=True, eq=False)
class Excitation(SampledRecord):
    """A designed torque sequence, held over each period ``[k dt, (k+1) dt)``.

    Parameters
    ----------
    u : array_like, shape (N,)
        Commanded torque [N m], finite.
    dt : float
        Hold (control) period [s], > 0.
    kind : str
        One of :data:`KINDS`.
    band_hz : tuple of float
        ``(f_lo, f_hi)`` [Hz] the signal was designed for, 0 < f_lo < f_hi.
    metadata : mapping
        Plain JSON-able facts: limits, realised peaks, the rescale factor, seed, ...

    Examples
    --------
    >>> e = Excitation([0.0, 1.0, -1.0, 0.0], dt=0.5, kind="white", band_hz=(0.1, 0.5))
    >>> e.duration, e.momentum()
    (2.0, array([0. , 0.5, 0. , 0. ]))
    """

    u: np.ndarray
    dt: float
    kind: str
    band_hz: tuple[float, float]
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        u = np.array(self.u, dtype=float)
        if u.ndim != 1 or u.size == 0:
            raise ValueError(f"u must be a non-empty 1-D array of torques, got shape {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("u must hold finite torques only")
        u.setflags(write=False)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "dt", positive("dt", self.dt))
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        f_lo, f_hi = number_pair("band_hz", self.band_hz)
        if not 0.0 < f_lo < f_hi:
            raise ValueError(f"band_hz must satisfy 0 < f_lo < f_hi, got {self.band_hz!r}")
        object.__setattr__(self, "band_hz", (f_lo, f_hi))
        object.__setattr__(self, "metadata", dict(self.metadata))

    def momentum(self) -> np.ndarray:
        """Momentum excursion [N m s] at the end of each period: ``h[k] = dt * sum(u[:k+1])``.

        Exact for the held torque; the momentum is linear within each period, so its peak
        magnitude over continuous time is ``max(abs(h))``.

        Examples
        --------
        >>> Excitation([1.0, 1.0, -2.0], 0.1, "white", (0.5, 1.0)).momentum()
        array([0.1, 0.2, 0. ])
        """
        return self.dt * np.cumsum(self.u)

    def angle(self, inertia: float) -> np.ndarray:
        """Rigid-body angle excursion [rad] at the end of each period, for inertia [kg m^2].

        The integral of the piecewise-linear momentum divided by ``inertia`` (exact trapezoid).

        Examples
        --------
        >>> Excitation([1.0, -1.0], 1.0, "white", (0.1, 0.2)).angle(inertia=2.0)
        array([0.25, 0.5 ])
        """
        inertia = positive("inertia", inertia)
        h = np.concatenate(([0.0], self.momentum()))
        return self.dt * np.cumsum(0.5 * (h[:-1] + h[1:])) / inertia


def white_noise(
    band_hz: tuple[float, float],
    duration: float,
    dt: float,
    limits: ActuatorLimits | SpeedLimits,
    rng: np.random.Generator,
    *,
    taper_seconds: float | None = None,
) -> Excitation:
    """Band-limited random torque with no energy below the band.

    The spectrum is built on the FFT grid of the record: every bin inside ``band_hz`` gets an
    independent complex Gaussian coefficient scaled by :func:`amplitude_limit` at its frequency
    (so the torque is white where the torque limit binds and the momentum is white where the
    momentum limit binds); bins outside the band, DC included, are zero, so the momentum is not a
    random walk. The sequence is then tapered, its slow drift removed, and rescaled by one
    factor so that the realised peaks of torque, momentum (and angle) are within ``limits`` with
    the binding one just reached (see the module notes).

    Parameters
    ----------
    band_hz : tuple of float
        ``(f_lo, f_hi)`` [Hz], 0 < f_lo < f_hi < 1 / (2 dt).
    duration : float
        Length [s], at least :data:`MIN_PERIODS` / f_lo; rounded to whole periods ``dt``.
    dt : float
        Hold period [s], > 0.
    limits : ActuatorLimits
    rng : numpy.random.Generator
        Source of the random coefficients; the same generator state gives the same bits.
    taper_seconds : float or None
        Length of the raised-cosine taper at each end [s], > 0 and <= duration / 4. The default,
        ``max(2 s, 2 / f_lo)`` capped at duration / 4, spans two periods of the lowest
        frequency, which (with the cosine start phase of the chirps) leaves almost no momentum
        or angle offset; a taper short against that period leaves offsets of about
        ``pi f_lo taper`` of the amplitude, which the final rescale then pays for.

    Returns
    -------
    Excitation
        ``kind="white"``.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> e = white_noise((0.05, 5.0), 100.0, 0.05, limits, np.random.default_rng(1))
    >>> len(e), bool(e.u[0] == e.u[-1] == 0.0), bool(np.max(np.abs(e.u)) <= 0.007)
    (2000, True, True)
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    f_lo, f_hi, n, taper = _check_design(band_hz, duration, dt, taper_seconds)
    freqs = np.fft.rfftfreq(n, dt)
    in_band = np.flatnonzero((freqs >= f_lo) & (freqs <= f_hi))
    if in_band.size == 0:
        raise ValueError(f"band_hz {band_hz!r} holds no FFT bin of a {n * dt} s record")
    coefficients = rng.standard_normal((2, in_band.size))
    spectrum = np.zeros(freqs.size, dtype=complex)
    spectrum[in_band] = amplitude_limit(freqs[in_band], limits) * (
        coefficients[0] + 1j * coefficients[1]
    )
    u = np.fft.irfft(spectrum, n=n) * taper_window(n, dt, taper)
    return within_limits(u, dt, "white", (f_lo, f_hi), limits, {"taper_seconds": taper})


def log_chirp(
    band_hz: tuple[float, float],
    duration: float,
    dt: float,
    limits: ActuatorLimits | SpeedLimits,
    *,
    taper_seconds: float | None = None,
) -> Excitation:
    """Logarithmic sweep from ``f_lo`` to ``f_hi`` at the largest amplitude the limits allow.

    ``u(t) = a(f(t)) w(t) cos(phi(t))`` with instantaneous frequency
    ``f(t) = f_lo (f_hi / f_lo)^(t / T)``, amplitude ``a`` from :func:`amplitude_limit` and
    raised-cosine tapers ``w`` (two periods of ``f_lo`` at the start, two of ``f_hi`` at the
    end, so the top of the band keeps its energy). The cosine phase puts the start at a torque
    crest (brought to zero by the taper), which makes the momentum ``~ a sin(phi) / (2 pi f)``
    oscillate about zero: a sine phase would leave a momentum offset of a full amplitude, i.e.
    a wheel-speed drift.
    The realised sequence is then checked and rescaled as in :func:`white_noise`.

    Parameters
    ----------
    band_hz, duration, dt, limits, taper_seconds
        As for :func:`white_noise`.

    Returns
    -------
    Excitation
        ``kind="log_chirp"``.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> e = log_chirp((0.05, 5.0), 200.0, 0.05, limits)
    >>> float(e.u[0]), float(e.u[-1]), round(e.metadata["torque_peak"], 6)
    (0.0, 0.0, 0.007)
    """
    f_lo, f_hi, n, taper = _check_design(band_hz, duration, dt, taper_seconds)
    t = np.arange(n) * dt
    sweep = t[-1]
    rate = math.log(f_hi / f_lo) / sweep
    frequency = f_lo * np.exp(rate * t)
    phase = 2.0 * np.pi * f_lo * np.expm1(rate * t) / rate
    # The sweep ends at f_hi: a ramp of two periods of f_lo there would silence the top of the
    # band, so the end ramp spans two periods of f_hi (an explicit taper_seconds sets both).
    end = taper if taper_seconds is not None else min(taper, max(SHORTEST_TAPER,
                                                                 _TAPER_PERIODS / f_hi))
    u = amplitude_limit(frequency, limits) * taper_window(n, dt, taper, end) * np.cos(phase)
    return within_limits(u, dt, "log_chirp", (f_lo, f_hi), limits,
                         {"taper_seconds": taper, "end_taper_seconds": end})


def dwell_chirp(
    band_hz: tuple[float, float],
    duration: float,
    dt: float,
    limits: ActuatorLimits | SpeedLimits,
    *,
    cycles: int = 1,
    taper_seconds: float | None = None,
) -> Excitation:
    """Linear chirp sweeping a narrow band up and down ``cycles`` times.

    The instantaneous frequency is a triangle wave: it rises linearly from ``f_lo`` to ``f_hi``
    and falls back to ``f_lo`` in each of ``cycles`` equal parts of the record, so the phase is
    continuous and the energy stays between the band edges (plus a transition of about the sweep
    rate's square root and the inverse taper length). Amplitude, cosine phase, tapers and the final
    rescale are as for :func:`log_chirp`.

    Parameters
    ----------
    band_hz, duration, dt, limits, taper_seconds
        As for :func:`white_noise`.
    cycles : int
        Number of up-and-down sweeps, >= 1.

    Returns
    -------
    Excitation
        ``kind="dwell_chirp"``.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.007, momentum_capacity=0.05)
    >>> e = dwell_chirp((0.7, 0.9), 100.0, 0.05, limits, cycles=2)
    >>> float(e.u[0]), float(e.u[-1]), e.metadata["cycles"]
    (0.0, 0.0, 2)
    """
    if isinstance(cycles, bool) or not isinstance(cycles, int | np.integer) or cycles < 1:
        raise ValueError(f"cycles must be an integer >= 1, got {cycles!r}")
    f_lo, f_hi, n, taper = _check_design(band_hz, duration, dt, taper_seconds)
    t = np.arange(n) * dt
    period = t[-1] / cycles
    whole, position = np.divmod(t / period, 1.0)
    # Integral of the unit triangle wave over [0, position] of one cycle, in cycles.
    partial = np.where(position < 0.5, position**2, 2.0 * position - position**2 - 0.5)
    triangle = 1.0 - np.abs(2.0 * position - 1.0)
    frequency = f_lo + (f_hi - f_lo) * triangle
    phase = 2.0 * np.pi * (f_lo * t + (f_hi - f_lo) * period * (0.5 * whole + partial))
    u = amplitude_limit(frequency, limits) * taper_window(n, dt, taper) * np.cos(phase)
    extra = {"taper_seconds": taper, "cycles": int(cycles)}
    return within_limits(u, dt, "dwell_chirp", (f_lo, f_hi), limits, extra)


def within_limits(
    u: np.ndarray,
    dt: float,
    kind: str,
    band: tuple[float, float],
    limits: ActuatorLimits | SpeedLimits,
    extra: dict[str, Any],
) -> Excitation:
    """Remove the slow drift, rescale the realised sequence into the limits, wrap it up.

    The sequence ``u`` (held over periods ``dt``) loses the slow sines that carry net momentum
    and attitude drift, then is scaled once so that its binding peak (torque, momentum or
    angle; speed or the torque to follow it for :class:`SpeedLimits`) just stays inside the
    limits.  The metadata records the limits, the scale, the realised peaks and ``extra``.

    Examples
    --------
    >>> limits = ActuatorLimits(torque_limit=0.01, momentum_capacity=1.0)
    >>> t = np.arange(400) * 0.05
    >>> raw = np.sin(2 * np.pi * 1.0 * t) * taper_window(400, 0.05, 2.0)
    >>> shaped = within_limits(raw, 0.05, "dwell_chirp", (0.9, 1.1), limits, {"cycles": 20})
    >>> bool(np.max(np.abs(shaped.u)) <= 0.01), round(float(np.max(np.abs(shaped.u))), 6)
    (True, 0.01)
    >>> shaped.kind, shaped.metadata["cycles"]
    ('dwell_chirp', 20)
    """
    u = _remove_drift(u, dt, band[0])
    if isinstance(limits, SpeedLimits):
        peaks = _speed_peaks(u, dt, limits.wheel_inertia)
        ratios = [limits.speed_amplitude / peaks["speed_peak"],
                  limits.torque_limit / peaks["torque_peak"]]
        facts = {"input": "speed", "speed_limit": limits.speed_amplitude,
                 "torque_limit": limits.torque_limit, "wheel_inertia": limits.wheel_inertia}
    else:
        peaks = _peaks(u, dt, limits.inertia)
        ratios = [
            limits.torque_limit / peaks["torque_peak"],
            limits.momentum_limit / peaks["momentum_peak"],
        ]
        if limits.angle_limit is not None:
            ratios.append(limits.angle_limit / peaks["angle_peak"])
        facts = {"torque_limit": limits.torque_limit, "momentum_limit": limits.momentum_limit,
                 "angle_limit": limits.angle_limit, "inertia": limits.inertia}
    scale = min(ratios) * (1.0 - _HEADROOM)
    u = u * scale
    metadata: dict[str, Any] = {
        "kind": kind,
        "band_hz": [band[0], band[1]],
        **facts,
        "scale": float(scale),
        **{name: value * scale for name, value in peaks.items() if value is not None},
        **extra,
    }
    return Excitation(u, dt, kind, band, metadata)


def _speed_peaks(u: np.ndarray, dt: float, wheel_inertia: float) -> dict[str, float | None]:
    """Peak speed command and the peak torque ``J_w |dw| / dt`` needed to follow it from rest."""
    steps = np.diff(np.concatenate(([0.0], u, [0.0])))
    return {"speed_peak": float(np.max(np.abs(u))),
            "torque_peak": wheel_inertia * float(np.max(np.abs(steps))) / dt}


def _remove_drift(u: np.ndarray, dt: float, f_lo: float) -> np.ndarray:
    """Subtract slow sines (below f_lo / 4) that zero the net momentum and least-squares the angle.

    Tapers and amplitude shaping leave a little energy below the band; its double integral is a
    slow attitude drift and its integral a net momentum. The correction is a sum of
    ``sin(pi j k / (N - 1))``, zero at both ends, chosen to minimise the sum of squared angles
    subject to zero momentum at the end; it removes the drift and leaves in-band content alone.
    """
    n = u.size
    count = int(np.clip(n * dt * f_lo // 2, 1, _MAX_DRIFT_TERMS))
    basis = np.sin(np.pi * np.outer(np.arange(1, count + 1), np.arange(n) / (n - 1)))
    basis[:, [0, -1]] = 0.0
    basis_angle = np.cumsum(np.cumsum(basis, axis=1), axis=1)
    angle = np.cumsum(np.cumsum(u))
    # Equality-constrained least squares through its KKT system.
    system = np.zeros((count + 1, count + 1))
    system[:count, :count] = basis_angle @ basis_angle.T
    system[:count, count] = system[count, :count] = basis.sum(axis=1)
    rhs = np.concatenate((basis_angle @ angle, [u.sum()]))
    weights = np.linalg.solve(system, rhs)[:count]
    return u - weights @ basis


def _peaks(u: np.ndarray, dt: float, inertia: float | None) -> dict[str, float | None]:
    """Peak magnitudes over continuous time of the held torque, its momentum and its angle."""
    h = np.concatenate(([0.0], dt * np.cumsum(u)))
    peaks: dict[str, float | None] = {
        "torque_peak": float(np.max(np.abs(u))),
        "momentum_peak": float(np.max(np.abs(h))),
        "angle_peak": None,
    }
    if inertia is not None:
        start, end = h[:-1], h[1:]
        theta = np.concatenate(([0.0], dt * np.cumsum(0.5 * (start + end))))
        # Within a period the angle is quadratic; it peaks where the momentum crosses zero.
        crossing = (start * end < 0.0) & (start != end)
        fraction = np.divide(start, start - end, out=np.zeros_like(start), where=crossing)
        interior = theta[:-1] + 0.5 * dt * fraction * start
        candidates = np.concatenate((np.abs(theta), np.abs(interior[crossing])))
        peaks["angle_peak"] = float(np.max(candidates)) / inertia
    return peaks


def taper_window(n: int, dt: float, taper_seconds: float, end_seconds: float | None = None
                 ) -> np.ndarray:
    """Raised-cosine ramps from 0 at the first and last sample to 1 after ``taper_seconds``.

    ``end_seconds`` (default ``taper_seconds``) is the length of the ramp at the end.

    Examples
    --------
    >>> taper_window(9, 0.5, 1.0).round(3).tolist()
    [0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.0]
    >>> taper_window(9, 0.5, 1.0, end_seconds=2.0).round(3).tolist()
    [0.0, 0.5, 1.0, 1.0, 1.0, 0.854, 0.5, 0.146, 0.0]
    """
    t = np.arange(n) * dt
    rising = 0.5 * (1.0 - np.cos(np.pi * np.minimum(t / taper_seconds, 1.0)))
    end = taper_seconds if end_seconds is None else end_seconds
    falling = 0.5 * (1.0 - np.cos(np.pi * np.minimum(t / end, 1.0)))
    return rising * falling[::-1]


def _check_design(
    band_hz: Any, duration: Any, dt: Any, taper_seconds: Any
) -> tuple[float, float, int, float]:
    """Validate the common arguments; return band edges, number of samples and taper length."""
    dt = positive("dt", dt)
    f_lo, f_hi = number_pair("band_hz", band_hz)
    nyquist = 0.5 / dt
    if not 0.0 < f_lo < f_hi < nyquist:
        raise ValueError(
            f"band_hz must satisfy 0 < f_lo < f_hi < Nyquist = {nyquist} Hz, got {band_hz!r}"
        )
    duration = positive("duration", duration)
    shortest = MIN_PERIODS / f_lo
    if duration < shortest:
        raise ValueError(
            f"duration must be >= {MIN_PERIODS:g} periods of f_lo = {f_lo} Hz "
            f"({shortest} s), got {duration!r}"
        )
    if taper_seconds is None:
        taper = min(max(SHORTEST_TAPER, _TAPER_PERIODS / f_lo), duration / 4.0)
    else:
        taper = positive("taper_seconds", taper_seconds)
        if taper > duration / 4.0:
            raise ValueError(
                f"taper_seconds must be <= duration / 4 = {duration / 4.0} s, got {taper_seconds!r}"
            )
    return f_lo, f_hi, round(duration / dt), taper
