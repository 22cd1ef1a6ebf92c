"""The gyro stepped one output at a time, for a loop that reads it every control period.

:class:`Gyro` is built for records: each call has a fixed cost of some eighty array operations,
which is many times the plant's own cost per period when a flight loop feeds it one period at a
time.  Below its range the gyro is linear up to the final quantization:

    output m = Q( sum_s c_s E x[(m + 1) K - s]  +  n_m ),

with ``x`` the true-rate input samples (``K`` per output, constant ``x[0]`` before the first),
``c`` the response of one output to one input sample (interpolation to 2 kHz, filter and
delta-angle sum: :func:`gyro.interpolation.input_weights`, as :class:`Gyro` uses them), ``E`` the
scale-factor and misalignment matrix, ``n_m`` the filtered bias and noise (the same
:class:`Gyro`, with the same generator, on a still input: the noise does not depend on the
rate), and ``Q`` the gyro's own :class:`~gyro.quantizer.DeltaAngleQuantizer`.  So a
:class:`GyroStream` draws exactly the gyro's noise and gives the gyro's output up to float
rounding of the sum (the sums are associated differently); after quantization the two agree to
the LSB (``tests/test_gyro_stream.py``).  Each output's arithmetic is a
:class:`gyro.stream_output.DeltaAngleOutput` (compiled where it was built, :mod:`gyro.kernels`).
The saturation at the rate range is not linear: a rate within 1 deg/s of the range is refused.

Examples
--------
>>> stream = GyroStream(GyroConfig(preset="ideal"), np.random.default_rng(0), 0.025, 10)
>>> stream.measure(np.full((3, 3), 0.1)).round(12).tolist()      # output 0 needs K + 1 samples
[[0.005, 0.005, 0.005]]
>>> stream.measure(np.full((2, 3), 0.1)).shape
(1, 3)
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import numpy as np

from gyro.config import GyroConfig
from gyro.interpolation import input_weights
from gyro.kernels import DeltaAngleOutput
from gyro.noise import DEG
from gyro.response import delta_angle_weights
from gyro.sensor import Gyro, error_matrix

__all__ = ["GyroStream", "drift_angles", "impulse_response"]

_RANGE_MARGIN = 1.0 * DEG  # rad/s kept below the range for the bias and noise


@functools.lru_cache(maxsize=16)
def impulse_response(config: GyroConfig, per_output: int) -> np.ndarray:
    """Weights ``c_s`` of input sample ``(m + 1) K - s`` in output ``m`` (no noise, no errors).

    Parameters
    ----------
    config : GyroConfig
    per_output : int
        Input samples per output period ``K``.

    Returns
    -------
    ndarray, shape (S,)
        ``c_0 .. c_(S-1)`` [rad per rad/s]; they sum to the output period.

    Examples
    --------
    >>> c = impulse_response(GyroConfig(), 2)
    >>> len(c), round(float(c.sum()), 12)
    (7, 0.05)
    """
    full = config.resolved()
    weights = input_weights(delta_angle_weights(full), per_output, full.decimation)
    last = int(np.max(np.nonzero(weights)[0]))
    weights = weights[:last + 1]
    weights.flags.writeable = False  # cached: shared by every caller
    return weights


def drift_angles(config: GyroConfig, rng: np.random.Generator, outputs: int) -> np.ndarray:
    """The slowly varying part of a gyro's delta angles, as a :class:`Gyro` built from ``rng``
    would add it: constant bias, bias instability and rate random walk (no angle random walk,
    no quantization) over each of the first ``outputs`` output periods [rad], (outputs, 3).

    A still input at one sample per output: the noise is drawn per output, so any input rate
    gives the same bits, and the interpolation of zeros is exact.

    Examples
    --------
    >>> config = GyroConfig(bias=(0.1, 0.0, 0.0), bias_instability=0.0)
    >>> (drift_angles(config, np.random.default_rng(0), 2)[:, 0] * 20 * 180 / np.pi).round(12)
    array([0.1, 0.1])
    """
    gyro = Gyro(dataclasses.replace(config.resolved(), arw=0.0, quantize=False), rng)
    return gyro.measure(np.zeros((outputs + 1, 3)), gyro.dt).delta_angle[:outputs]


class GyroStream:
    """A :class:`Gyro` for a known number of outputs, stepped as its input arrives.

    Parameters
    ----------
    config : GyroConfig
    rng : numpy.random.Generator
        The generator a :class:`Gyro` measuring the same record would get (same noise).
    dt_in : float
        Input sample period [s]; the output period must be a whole multiple of it.
    outputs : int
        Number of outputs the record will have (their noise is drawn at construction).

    Attributes
    ----------
    bias_record : ndarray, shape (outputs, 3)
        The slowly varying part of each output's error [rad/s]: constant bias, bias
        instability and rate random walk, averaged over the output period (what
        ``runs.experimenters.closed_loop.true_bias`` computes for the same seed).

    Examples
    --------
    >>> stream = GyroStream(GyroConfig(), np.random.default_rng(1), 0.025, 4)
    >>> stream.measure(np.zeros((9, 3))).shape
    (4, 3)
    """

    def __init__(self, config: GyroConfig, rng: np.random.Generator, dt_in: float,
                 outputs: int):
        if not (isinstance(outputs, int) and outputs >= 1):
            raise ValueError(f"outputs must be a whole number >= 1, got {outputs!r}")
        full = config.resolved()
        still = dataclasses.replace(full, quantize=False)
        # the noise in two parts drawn from the same child streams as one gyro's: the slowly
        # varying error (constant bias, bias instability, rate random walk) from a copy of the
        # generator, the angle random walk from the generator itself
        drift = drift_angles(full, copy.deepcopy(rng), outputs)
        gyro = Gyro(dataclasses.replace(still, bias=(0.0, 0.0, 0.0), bias_instability=0.0,
                                        rate_random_walk=0.0), rng)
        ratio = gyro.dt / dt_in
        self.per_output = round(ratio)
        if self.per_output < 1 or abs(ratio - self.per_output) > 1e-9 * ratio:
            raise ValueError(f"dt_in must divide the output period {gyro.dt:g} s a whole number "
                             f"of times, got {dt_in!r}")
        self.dt = gyro.dt
        self.outputs = outputs
        # the noise is drawn per output, whatever the input rate: one still sample per output
        self.bias_record = drift / gyro.dt
        noise = gyro.measure(np.zeros((outputs + 1, 3)), gyro.dt).delta_angle + drift
        self._kernel = impulse_response(full, self.per_output)[::-1].copy()  # oldest first
        errors = error_matrix(full)
        self._limit = float((full.rate_range * DEG - _RANGE_MARGIN) / np.max(
            np.sum(np.abs(errors), axis=1)))
        self._window = len(self._kernel)
        self._output_step = DeltaAngleOutput(
            self._kernel.tolist(), None if np.array_equal(errors, np.eye(3))
            else errors.ravel().tolist(), noise[:outputs].tolist(),
            full.rate_lsb * DEG / 2000.0, full.quantize)
        self._capacity = outputs * self.per_output + 1
        self._recent: list[list[float]] = []  # the input samples the next output still needs
        self._first = 0  # index of self._recent[0] in the record (negative: before the start)
        self._received = 0
        self._next = 0

    @property
    def delay(self) -> float:
        """How much later than the ideal delta angle the output is [s] (filter group delay).

        The centroid of the impulse response behind an output's time stamp, less the half
        period an ideal delta angle over the output period would have (0 for no filter).

        Examples
        --------
        >>> round(GyroStream(GyroConfig(), np.random.default_rng(0), 0.025, 1).delay, 4)
        0.0315
        """
        lags = np.arange(len(self._kernel))[::-1]  # the kernel is stored oldest first
        centroid = float(lags @ self._kernel / self._kernel.sum()) * self.dt / self.per_output
        return centroid - self.dt / 2.0

    def measure(self, rate: np.ndarray) -> np.ndarray:
        """Take the next input samples (n, 3) [rad/s]; return the outputs completed (m, 3) [rad].

        Raises
        ------
        ValueError
            For non-finite samples or samples of the wrong shape, more samples than the
            ``outputs`` need, or a rate within 1 deg/s of the gyro's range.
        """
        out = self.step(rate)
        return np.array(out).reshape(len(out), 3)

    def step(self, rate: np.ndarray | list[list[float]]) -> list[list[float]]:
        """:meth:`measure` returning the outputs as lists of 3 plain floats (a loop's step);
        ``rate`` may also be a list of rows of 3 floats (what a loop gathers per sample).

        Examples
        --------
        >>> stream = GyroStream(GyroConfig(preset="ideal"), np.random.default_rng(0), 0.025, 2)
        >>> stream.step(np.zeros((3, 3)))
        [[0.0, 0.0, 0.0]]
        >>> stream.step([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        [[0.0, 0.0, 0.0]]
        """
        rows = rate if type(rate) is list else _array_rows(rate)
        received = self._received + len(rows)
        if received > self._capacity:
            raise ValueError(f"the stream was built for {self.outputs} outputs "
                             f"({self._capacity} input samples)")
        limit = self._limit
        inside = True
        try:
            for x, y, z in rows:
                if not (abs(x) <= limit and abs(y) <= limit and abs(z) <= limit):  # NaN too
                    inside = False
                    break
        except (TypeError, ValueError):  # a row that is not 3 numbers
            raise ValueError("rate must be a finite (n, 3) array [rad/s] or rows of 3 floats"
                             ) from None
        if not inside:
            raise ValueError(f"rate must be finite and stay below {limit:g} rad/s (the "
                             "range less 1 deg/s) for the streamed gyro")
        recent = self._recent
        if not self._received and rows:  # the sensor was running at rate[0] before
            recent.extend([rows[0]] * self._window)
            self._first = -self._window
        recent.extend(rows)
        self._received = received
        K, first, done = self.per_output, self._first, self._next
        available = (received - 1) // K
        if available > self.outputs:
            available = self.outputs
        output = self._output_step.output
        out = [output(recent, (m + 1) * K + 1 - first, m)  # the inputs output m spans
               for m in range(done, available)]
        if available > done:
            self._next = available
        spent = (available + 1) * K + 1 - self._window - first
        if spent > 0:
            del recent[:spent]
            self._first = first + spent
        return out


def _array_rows(rate: np.ndarray) -> list[list[float]]:
    """An (n, 3) array's rows as lists of plain floats, or ValueError for any other shape."""
    samples = np.asarray(rate, dtype=float)
    if samples.ndim != 2 or samples.shape[1] != 3:
        raise ValueError(f"rate must be a finite (n, 3) array [rad/s], got shape "
                         f"{samples.shape}")
    return samples.tolist()
