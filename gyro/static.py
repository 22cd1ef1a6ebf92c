"""Static records simulated directly at the output rate (same model, faster).

For a constant true rate that keeps the sensed rate inside the rate range, the sensor is
linear up to the quantizer, so each output is ``T (C w + bias)`` plus the sum over the noise
terms of ``sum_j w[j] x[(m+1) D - j]`` (:mod:`gyro.response`), drawn exactly in law by the
block method of :mod:`gyro.noise` (:func:`gyro.noise.block_innovations`), one term after the
other from ``rng`` itself.  :meth:`gyro.Gyro.measure` draws the same law from children of its
generator block by block, so the two records agree in law, not in value.  The quantizer is
the same.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from gyro.config import INTERNAL_RATE, GyroConfig
from gyro.noise import DEG, MarkovTerm, block_innovations, noise_processes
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
    weights = delta_angle_weights(full)
    angles = np.tile(weights.sum() * sensed, (count, 1))
    for term in noise_processes(full):
        if term.drive > 0 or term.start_sd > 0:
            angles += _term_output(term, weights, full.decimation, count, rng)
    if full.quantize:
        angles = DeltaAngleQuantizer(full.rate_lsb * DEG / INTERNAL_RATE)(angles)
    t = np.arange(1, count + 1) / full.output_rate
    return DeltaAngles(t=t, delta_angle=angles, dt=1.0 / full.output_rate)


def _term_output(term: MarkovTerm, weights: np.ndarray, D: int, count: int,
                 rng: np.random.Generator) -> np.ndarray:
    """Exact output-rate contribution (count, 3) of one first-order noise term."""
    block = block_innovations(term, weights, D)
    phases = len(block.state_gain)
    root, state_gain = block.root, block.state_gain
    blocks = count + phases - 1
    shocks = rng.standard_normal((blocks, 3, root.shape[0]))
    eta = np.zeros((blocks, 3, phases + 1))
    for k, row in enumerate(root):  # elementwise, not BLAS: tiny inner dimension
        eta += shocks[:, :, k, None] * row
    start = term.start_sd * rng.standard_normal(3)
    decay = block.decay
    states = np.empty((blocks, 3))
    states[0] = start
    states[1:] = signal.lfilter([1.0], [1.0, -decay], eta[:-1, :, phases], axis=0,
                                zi=(decay * start)[None, :])[0]
    parts = states[:, :, None] * state_gain + eta[:, :, :phases]
    total = np.zeros((count, 3))
    for p in range(phases):
        total += parts[phases - 1 - p:phases - 1 - p + count, :, p]
    return total
