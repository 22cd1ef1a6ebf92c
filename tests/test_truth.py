"""The sampled truth (plant x gyro) against a time-domain run of the same chain.

Reference: the continuous linear plant discretised exactly on the gyro's 2 kHz grid (a held
torque is constant between grid points) and run as a transfer function with lfilter, fed
through the real `gyro.Gyro` (ideal preset: no noise, no quantization), paired with the input
as the simulated experimenter pairs them; the steady-state sinusoid is fitted by least squares
and compared with `runs.experimenters.truth.sampled_response`.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import signal

from gyro import Gyro, GyroConfig
from runs.experimenters.truth import sampled_response
from spacecraft import linear_model

PERIOD = 0.05
FINE = 1 / 2000


def _measured_response(f_hz: float, gyro_config: GyroConfig) -> complex:
    n = 3000
    k = np.arange(n)
    u = np.cos(2 * np.pi * f_hz * k * PERIOD)
    fine_u = np.repeat(u, round(PERIOD / FINE))
    plant = control.c2d(control.ss2tf(linear_model()), FINE, method="zoh")
    numerator, denominator = (np.ravel(p) for p in control.tfdata(plant))
    numerator = np.concatenate([np.zeros(denominator.size - numerator.size), numerator])
    # lfilter's output j is the rate at t = j FINE for the hold starting at t = 0 (delay 1).
    rate = signal.lfilter(numerator, denominator, np.append(fine_u, 0.0))
    rates = np.zeros((rate.size, 3))
    rates[:, 0] = rate
    # One control period of rest before t = 0 gives y[0], read at t = 0.
    rest = np.zeros((round(PERIOD / FINE), 3))
    out = Gyro(gyro_config, np.random.default_rng(0)).measure(np.vstack([rest, rates]), FINE)
    y = out.delta_angle[:n, 0]
    tail = slice(n // 2, n)
    t = k[tail] * PERIOD
    basis = np.column_stack([np.cos(2 * np.pi * f_hz * t), -np.sin(2 * np.pi * f_hz * t),
                             np.ones_like(t), t])
    coefficients, *_ = np.linalg.lstsq(basis, y[tail], rcond=None)
    return complex(coefficients[0], coefficients[1])


@pytest.mark.parametrize("f_hz", [0.3, 0.8, 1.44, 4.0])
@pytest.mark.parametrize("taps", [0, 128])
def test_sampled_truth_matches_time_domain_chain(f_hz, taps):
    gyro = GyroConfig(preset="ideal", filter="moving_average", filter_taps=taps)
    expected = sampled_response(linear_model(), gyro, PERIOD, [f_hz])[0]
    measured = _measured_response(f_hz, gyro)
    assert abs(measured - expected) <= 1e-6 * abs(expected)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="whole number"):
        sampled_response(linear_model(), GyroConfig(), 0.0503, [1.0])
    with pytest.raises(ValueError, match="f_hz must lie"):
        sampled_response(linear_model(), GyroConfig(), PERIOD, [10.0])
