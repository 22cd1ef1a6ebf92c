"""The delta-angle gyro: true body rate in, quantized delta angles out, as a stream.

Timing conventions (``T`` output period, ``Ts = 1/2000 s`` internal period, ``D = T / Ts``):

- Input: rate sample ``i`` is the true rate at ``t = i * dt_in`` (``i = 0 .. N-1``); ``T`` must
  be a whole number ``K >= 1`` of ``dt_in``.  Before ``t = 0`` the rate is taken as constant at
  ``rate[0]`` (the sensor was already running, its filter full of samples of that rate with
  their noise: the first output's filter window reaches back ``len(w) - D`` internal samples).
- To 2 kHz, period by period (:mod:`gyro.interpolation`): internal sample ``n`` (at ``t = n
  Ts``) lies in output period ``p = (n - 1) // D`` (``n`` in ``(p D, (p+1) D]``); it is the
  Lagrange interpolant of degree ``min(3, K)`` through input samples of that period only
  (indices ``p K .. (p+1) K``; the four nearest ones when ``K >= 3``, centred where
  possible).  A kink in the rate at an output-period boundary, such as every torque step of a
  zero-order hold at the output rate, is therefore not smeared into the neighbouring periods.
  Against the plant run at 2 kHz (``tests/test_gyro_plant.py``, 40 Hz plant rate,
  square-wave torque) this is within 2e-4 of the peak delta angle, twice the plant's own step
  error; a cubic spline through all samples is off by 1.3e-2, and a centred 4-point cubic by
  1.2e-2.  The interpolant equals the input sample where the two grids meet; positions are
  computed in exact integer arithmetic.
- Sensed rate: ``(1 + s_a) w_a + sum_b m_ab w_b + bias_a``, clipped at the rate range, plus
  the noise of :mod:`gyro.noise` (the noise is added after the clip: its 2 kHz standard
  deviation, about 1e-3 rad/s by default, is far below any range).
- Output ``m`` (time stamp ``t_m = (m + 1) T``) is the delta angle of
  :func:`gyro.response.delta_angle_weights` over the internal samples up to ``t_m``, then
  quantized (:class:`gyro.quantizer.DeltaAngleQuantizer`).
- Computed at the output rate: interpolation, filter and delta-angle sum are linear, so the
  signal part of output ``m`` is ``E sum_s c_s x[(m + 1) K - s] + T bias``
  (:func:`gyro.interpolation.input_weights`, a handful of input samples), and the noise part is
  drawn per output by :class:`gyro.noise.OutputNoise`.  Only an output whose interpolated rate
  could reach the range (its input samples times the interpolation's Lebesgue constant, through
  ``E``, plus the bias) is computed from its 2 kHz samples, clipped.  Nothing is materialised
  at 2 kHz otherwise.
- Output ``m`` needs input samples up to index ``(m + 1) K`` (its own time stamp), so ``N``
  samples in total give ``M = max(0, (N - 1) // K)`` outputs.

Streaming: :meth:`Gyro.measure` continues from the previous call.  Feeding a record in pieces
returns, concatenated, exactly the same ``t`` and ``delta_angle`` (bit for bit) as feeding it
in one call; an output whose last input sample has not arrived yet comes with the next call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gyro.config import INTERNAL_RATE, GyroConfig
from gyro.interpolation import input_weights, interpolation_stencil, lebesgue_constant
from gyro.noise import DEG, OutputNoise
from gyro.quantizer import DeltaAngleQuantizer
from gyro.response import delta_angle_weights

__all__ = ["DeltaAngles", "Gyro", "error_matrix"]

_OUTPUT_BLOCK = 4096  # outputs per processing step (bounds memory)


@dataclass(frozen=True)
class DeltaAngles:
    """Gyro output: one delta angle per axis and output period.

    Attributes
    ----------
    t : numpy.ndarray
        (M,) end of each output period [s].
    delta_angle : numpy.ndarray
        (M, 3) angle turned over the period ending at ``t`` [rad].
    dt : float
        Output period [s].

    Examples
    --------
    >>> out = DeltaAngles(np.array([0.05]), np.array([[0.025, 0.0, 0.0]]), 0.05)
    >>> out.rate().tolist()
    [[0.5, 0.0, 0.0]]
    """

    t: np.ndarray
    delta_angle: np.ndarray
    dt: float

    def rate(self) -> np.ndarray:
        """Mean rate over each output period [rad/s], ``delta_angle / dt``."""
        return self.delta_angle / self.dt


def error_matrix(config: GyroConfig) -> np.ndarray:
    """Matrix from true to sensed rate: scale-factor errors and misalignment.

    Parameters
    ----------
    config : GyroConfig

    Returns
    -------
    numpy.ndarray
        (3, 3): diagonal ``1 + scale_factor_error * 1e-6``, off-diagonal the misalignment
        entries in the order xy, xz, yx, yz, zx, zy.

    Examples
    --------
    >>> error_matrix(GyroConfig(scale_factor_error=(100.0, 0.0, 0.0),
    ...                         misalignment=(1e-3, 0, 0, 0, 0, 0)))[0].tolist()
    [1.0001, 0.001, 0.0]
    """
    matrix = np.diag(1.0 + 1e-6 * np.asarray(config.scale_factor_error))
    rows, cols = np.nonzero(~np.eye(3, dtype=bool))
    matrix[rows, cols] = config.misalignment
    return matrix


class Gyro:
    """A three-axis delta-angle gyro that measures a true body rate, continuing between calls.

    Parameters
    ----------
    config : GyroConfig
    rng : numpy.random.Generator
        Source of the noise; the same seed gives the same output.

    Examples
    --------
    >>> gyro = Gyro(GyroConfig(preset="ideal"), np.random.default_rng(0))
    >>> out = gyro.measure(np.full((101, 3), 0.1), dt_in=0.01)   # 0 .. 1 s at 100 Hz
    >>> out.t[:2].tolist(), out.dt, out.delta_angle.shape
    ([0.05, 0.1], 0.05, (20, 3))
    >>> round(float(out.delta_angle[:, 0].sum()), 12)               # 0.1 rad/s for 1 s
    0.1
    """

    def __init__(self, config: GyroConfig, rng: np.random.Generator):
        if not isinstance(config, GyroConfig):
            raise TypeError(f"config must be a GyroConfig, got {type(config).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.config = config.resolved()
        self._weights = delta_angle_weights(self.config)
        self._errors = error_matrix(self.config)
        self._bias = np.asarray(self.config.bias) * DEG
        self._range = self.config.rate_range * DEG
        self._decimation = self.config.decimation
        self.dt = 1.0 / self.config.output_rate
        self._noise = OutputNoise(self.config, rng)
        self._period = float(self._weights.sum())
        lsb = self.config.rate_lsb * DEG / INTERNAL_RATE
        self._quantizer = DeltaAngleQuantizer(lsb) if self.config.quantize else None
        self.reset()

    def reset(self) -> None:
        """Start again: forget the record so far; the noise repeats from its beginning."""
        self._noise.reset()
        if self._quantizer is not None:
            self._quantizer.reset()
        self._per_output: int | None = None
        self._dt_in = math.nan
        self._inputs = np.zeros((0, 3))
        self._input_start = 0
        self._received = 0
        self._next_output = 0

    def measure(self, rate: np.ndarray, dt_in: float) -> DeltaAngles:
        """Measure the next piece of a true body-rate record.

        Parameters
        ----------
        rate : array_like
            (N, 3) true body rate [rad/s], sample ``i`` at ``t = i * dt_in`` counted from the
            first sample of the first call since construction or :meth:`reset`.
        dt_in : float
            Input sample period [s]; the output period must be a whole multiple of it, and it
            must stay the same from call to call.

        Returns
        -------
        DeltaAngles
            The outputs that became complete with this piece (see the module text for ``M``).

        Raises
        ------
        ValueError
            If ``rate`` is not a finite (N, 3) array or ``dt_in`` does not fit the output rate.
        """
        samples = _checked_rate(rate)
        self._accept_period(dt_in)
        self._inputs = np.concatenate([self._inputs, samples])
        self._received += len(samples)
        available = max(0, (self._received - 1) // self._per_output)
        first = self._next_output
        pieces = [self._advance(min(stop, available))
                  for stop in range(first + _OUTPUT_BLOCK, available + _OUTPUT_BLOCK,
                                    _OUTPUT_BLOCK)]
        angles = np.concatenate([np.zeros((0, 3)), *pieces])
        t = np.arange(first + 1, available + 1) * self.dt
        return DeltaAngles(t=t, delta_angle=angles, dt=self.dt)

    def _accept_period(self, dt_in: float) -> None:
        if not isinstance(dt_in, int | float) or not math.isfinite(dt_in) or dt_in <= 0:
            raise ValueError(f"dt_in must be a positive number of seconds, got {dt_in!r}")
        if self._per_output is not None:
            if dt_in != self._dt_in:
                raise ValueError(f"dt_in must stay {self._dt_in!r} s between calls "
                                 f"(got {dt_in!r}); call reset() to start a new record")
            return
        ratio = self.dt / dt_in
        whole = round(ratio)
        if whole < 1 or abs(ratio - whole) > 1e-9 * ratio:
            raise ValueError(f"dt_in must divide the output period {self.dt:g} s a whole number "
                             f"of times (output_rate {self.config.output_rate:g} Sps), "
                             f"got {dt_in!r}")
        self._per_output = whole
        self._dt_in = dt_in
        self._input_weights = input_weights(self._weights, whole, self._decimation)
        self._reach = lebesgue_constant(whole, self._decimation) * np.abs(self._errors)

    def _advance(self, stop: int) -> np.ndarray:
        """Produce outputs ``next_output .. stop - 1``; return their delta angles."""
        K = self._per_output
        outputs = np.arange(self._next_output, stop)
        newest = (outputs + 1) * K - self._input_start
        lags = len(self._input_weights)
        linear = np.zeros((len(outputs), 3))
        peak = np.zeros((len(outputs), 3))
        for lag, weight in enumerate(self._input_weights):
            # before t = 0 the rate is rate[0]
            sample = self._inputs[np.maximum(newest - lag, -self._input_start)]
            linear += weight * sample
            np.maximum(peak, np.abs(sample), out=peak)
        e = self._errors
        angles = (linear[:, 0:1] * e[:, 0] + linear[:, 1:2] * e[:, 1] + linear[:, 2:3] * e[:, 2]
                  + self._period * self._bias)
        r = self._reach
        reach = peak[:, 0:1] * r[:, 0] + peak[:, 1:2] * r[:, 1] + peak[:, 2:3] * r[:, 2]
        clipped = np.nonzero(np.any(reach + np.abs(self._bias) >= self._range, axis=1))[0]
        if len(clipped):
            angles[clipped] = self._saturated(outputs[clipped])
        angles += self._noise.draw(len(outputs))
        self._next_output = stop
        first_needed = max(0, stop * K - (lags - 1))
        if first_needed > self._input_start:
            self._inputs = self._inputs[first_needed - self._input_start:]
            self._input_start = first_needed
        return self._quantizer(angles) if self._quantizer is not None else angles

    def _saturated(self, outputs: np.ndarray) -> np.ndarray:
        """Noise-free delta angles of these outputs from their 2 kHz samples, clipped."""
        D, K = self._decimation, self._per_output
        n = ((outputs + 1) * D)[:, None] - np.arange(len(self._weights))  # (F, L)
        start, stencil = interpolation_stencil(n.ravel(), K, D)
        true_rate = np.zeros((n.size, 3))
        for node in range(stencil.shape[1]):
            index = np.clip(start + node, 0, self._received - 1) - self._input_start
            true_rate += stencil[:, node, None] * self._inputs[index]
        e = self._errors
        sensed = (true_rate[:, 0:1] * e[:, 0] + true_rate[:, 1:2] * e[:, 1]
                  + true_rate[:, 2:3] * e[:, 2]) + self._bias
        sensed = np.clip(sensed, -self._range, self._range).reshape(*n.shape, 3)
        angles = np.zeros((len(outputs), 3))
        for lag, weight in enumerate(self._weights):
            angles += weight * sensed[:, lag]
        return angles


def _checked_rate(rate: np.ndarray) -> np.ndarray:
    samples = np.asarray(rate, dtype=float)
    if samples.ndim != 2 or samples.shape[1] != 3:
        raise ValueError(f"rate must be an (N, 3) array of body rates [rad/s], "
                         f"got shape {samples.shape}")
    if not np.all(np.isfinite(samples)):
        raise ValueError("rate must hold finite numbers only")
    return samples
