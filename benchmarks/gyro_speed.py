"""Gyro model and Allan deviation speed.

Prints (best of ``REPEATS``):
- ``Gyro.measure`` of one hour of three-axis rate given at 100 Hz (the default G364PDC0 at
  20 Sps, every noise term and the quantizer on: a model of 7.2 million internal 2 kHz
  samples per axis, evaluated at the output rate since issue 16):
  wall time, real-time factor, and the ratio to drawing the 2 kHz white noise alone
  (``Generator.standard_normal`` of 7.2e6 x 3 samples) in the same run; the same hour fed in
  one-minute pieces; and the output-rate fast path (``simulate_static``) for a static hour.
- ``allan_deviation`` of 1e7 samples on its default log-spaced taus: wall time and the ratio to
  one ``numpy.cumsum`` of the same array.

Run: ``.venv/bin/python benchmarks/gyro_speed.py``.
"""

from __future__ import annotations

import time

import numpy as np

from gyro import Gyro, GyroConfig, allan_deviation, simulate_static

REPEATS = 3
HOUR = 3600.0
DT_IN = 0.01


def best_time(work) -> float:
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    config = GyroConfig()
    n_in = round(HOUR / DT_IN) + 1
    t = np.arange(n_in) * DT_IN
    rate = 0.01 * np.sin(2 * np.pi * np.outer(t, [0.3, 0.8, 1.7]))

    def one_call():
        Gyro(config, np.random.default_rng(1)).measure(rate, DT_IN)

    def minute_pieces():
        gyro = Gyro(config, np.random.default_rng(1))
        for start in range(0, n_in, 6000):
            gyro.measure(rate[start:start + 6000], DT_IN)

    def white_noise_only():
        np.random.default_rng(1).standard_normal((round(HOUR * 2000), 3))

    def fast_path():
        simulate_static(config, HOUR, np.random.default_rng(1))

    reference = best_time(white_noise_only)
    whole = best_time(one_call)
    pieces = best_time(minute_pieces)
    fast = best_time(fast_path)
    print("gyro 1 h, 3 axes, 2 kHz internal, G364PDC0 at 20 Sps:")
    print(f"  measure, one call      {whole:7.2f} s  real-time x{HOUR / whole:7.0f}  "
          f"ratio to 2 kHz white-noise draw {whole / reference:5.1f}")
    print(f"  measure, 1-min pieces  {pieces:7.2f} s  real-time x{HOUR / pieces:7.0f}  "
          f"ratio to one call {pieces / whole:5.2f}")
    print(f"  simulate_static        {fast:7.2f} s  real-time x{HOUR / fast:7.0f}  "
          f"ratio to measure {fast / whole:5.2f}")

    samples = np.random.default_rng(2).standard_normal(10_000_000)
    cumsum = best_time(lambda: np.cumsum(samples))
    taus, _ = allan_deviation(samples, 0.01)
    adev = best_time(lambda: allan_deviation(samples, 0.01))
    print(f"allan_deviation 1e7 samples, {len(taus)} taus: {adev:6.2f} s, "
          f"ratio to numpy.cumsum {adev / cumsum:6.0f} ({adev / cumsum / len(taus):.1f} per tau)")


if __name__ == "__main__":
    main()
