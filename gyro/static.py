"""Static records simulated directly at the output rate (the model and noise of Gyro.measure).

For a constant true rate that keeps the sensed rate inside the rate range, the sensor is
linear up to the quantizer, so each output is ``T (C w + bias)`` plus the sum over the noise
terms of ``sum_j w[j] x[(m+1) D - j]`` (:mod:`gyro.response`), which
:class:`gyro.noise.OutputNoise` draws exactly in law at the output rate.  The noise comes from
the same children of ``rng`` as :meth:`gyro.Gyro.measure`'s, so a static record equals the
gyro's measurement of the constant rate with the same generator, up to float rounding of the
signal part (``tests/test_gyro_noise.py``); without the input record and its checks.
"""

from __future__ import annotations

import math

import numpy as np

from gyro.config import INTERNAL_RATE, GyroConfig
from gyro.noise import DEG, OutputNoise
from gyro.quantizer import DeltaAngleQuantizer
from gyro.response import delta_angle_weights
from gyro.sensor import DeltaAngles, error_matrix

__all__ = ["simulate_static"]


def simulate_static(config: GyroConfig, duration: float, rng: np.random.Generator,
                    rate: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> DeltaAngles:
    """Simulate the gyro output for a constant true rate, directly at the output rate.

    Parameters
    ----------
    config : GyroConfig
    duration : float
        Record length [s]; ``floor(duration * output_rate)`` outputs, stamped
        ``(m + 1) / output_rate``.
    rng : numpy.random.Generator
    rate : sequence of 3 float
        Constant true body rate [rad/s].

    Returns
    -------
    DeltaAngles

    Raises
    ------
    ValueError
        If ``duration`` is not positive, or the sensed rate reaches the rate range (where
        only :meth:`gyro.Gyro.measure` models saturation).

    Examples
    --------
    >>> out = simulate_static(GyroConfig(), 60.0, np.random.default_rng(0))
    >>> out.delta_angle.shape, out.dt
    ((1200, 3), 0.05)
    """
    full = config.resolved()
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    count = math.floor(duration * full.output_rate + 1e-9)
    sensed = error_matrix(full) @ np.asarray(rate, dtype=float) + np.asarray(full.bias) * DEG
    if np.any(np.abs(sensed) >= full.rate_range * DEG):
        raise ValueError("rate plus bias reaches the rate range; use Gyro.measure, which "
                         "models saturation")
    period = float(delta_angle_weights(full).sum())
    angles = np.tile(period * sensed, (count, 1)) + OutputNoise(full, rng).draw(count)
    if full.quantize:
        angles = DeltaAngleQuantizer(full.rate_lsb * DEG / INTERNAL_RATE)(angles)
    t = np.arange(1, count + 1) / full.output_rate
    return DeltaAngles(t=t, delta_angle=angles, dt=1.0 / full.output_rate)
