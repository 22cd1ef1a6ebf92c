"""50-seed Monte Carlo calibration of sigma_G for every structure (target 0.8-1.25).

Each structure is fitted, with its true orders, to data its own structure generates (a
lightly damped second-order plant, N = 8000 per seed), and OE also to a plant with the
coloured noise C/D (its covariance is Ljung's fixed-noise-model sandwich); the empirical
standard deviation of G over the seeds is divided by the mean predicted sigma_G at five
frequencies.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from scipy import signal

from identification import Experiment, fit_armax, fit_arx, fit_bj, fit_oe

R = 0.95 * np.exp(0.4j)
F = np.real(np.poly([R, np.conj(R)]))
B = np.array([0.0, 0.4, 0.2])
C, D = np.array([1.0, 0.3]), np.array([1.0, -0.8])
FREQUENCIES = np.array([0.05, 0.3, 0.64, 1.5, 3.0])
CASES = {
    "armax": (lambda d: fit_armax(d, 2, 2, 1), (C, F), False),
    "armax+integrator": (lambda d: fit_armax(d, 2, 2, 1, integrator=True), (C, F), True),
    "arx": (lambda d: fit_arx(d, 2, 2), (np.ones(1), F), False),
    "oe": (lambda d: fit_oe(d, 2, 2), (np.ones(1), np.ones(1)), False),
    "oe, coloured noise": (lambda d: fit_oe(d, 2, 2), (C, D), False),
    "bj": (lambda d: fit_bj(d, 2, 1, 1, 2), (C, D), False),
    "bj+integrator": (lambda d: fit_bj(d, 2, 1, 1, 2, integrator=True), (C, D), True),
}


def _data(seed: int, n: int, noise: tuple[np.ndarray, np.ndarray], integrator: bool
          ) -> Experiment:
    rng = np.random.default_rng(seed)
    u, e = rng.standard_normal(n), 0.2 * rng.standard_normal(n)
    num, den = noise
    if integrator:
        den = np.convolve(den, [1.0, -1.0])
    return Experiment(u, signal.lfilter(B, F, u) + signal.lfilter(num, den, e), 0.1)


def main(seeds: int = 50, n: int = 8000) -> None:
    print(f"{seeds} seeds, N = {n}; empirical / predicted sigma_G at f = {FREQUENCIES} Hz")
    for name, (fit, noise, integrator) in CASES.items():
        started = time.perf_counter()
        responses, sigmas = [], []
        for seed in range(seeds):
            G, sigma = fit(_data(seed, n, noise, integrator)).frequency_response_uncertainty(
                FREQUENCIES)
            responses.append(G)
            sigmas.append(sigma)
        responses = np.array(responses)
        spread = np.abs(responses - responses.mean(axis=0)) ** 2
        ratio = np.sqrt(spread.sum(axis=0) / (seeds - 1)) / np.mean(sigmas, axis=0)
        inside = "yes" if np.all((ratio >= 0.8) & (ratio <= 1.25)) else "NO"
        print(f"{name:18} {np.array2string(ratio, precision=2)}  within 0.8-1.25: {inside}  "
              f"({time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
