"""BJ(8) against ARMAX(8) on the same N = 50 000 samples (target: BJ within 3x ARMAX).

Prints both fit times, their ratio and the iterations of each; the data are an 8th-order
lightly damped plant with a coloured disturbance of its own poles (a BJ system).
"""

from __future__ import annotations

import time

import numpy as np
from scipy import signal

from identification import Experiment, fit_armax, fit_bj


def _data(n: int = 50_000) -> Experiment:
    rng = np.random.default_rng(0)
    poles = [r * np.exp(1j * w) for r, w in ((0.99, 0.1), (0.97, 0.5), (0.95, 1.1), (0.9, 2.0))]
    f = np.real(np.poly(poles + [np.conj(p) for p in poles]))
    b = np.concatenate(([0.0], np.real(np.poly([0.5, -0.3, 0.8 * np.exp(0.7j),
                                               0.8 * np.exp(-0.7j), 0.2, -0.6, 0.4]))))
    u, e = rng.standard_normal(n), 0.05 * rng.standard_normal(n)
    y = signal.lfilter(b * 1e-2, f, u) + signal.lfilter([1.0, 0.5], [1.0, -0.95], e)
    return Experiment(u, y, 0.05)


def main() -> None:
    data = _data()
    started = time.perf_counter()
    armax = fit_armax(data, 8, 8, 8)
    armax_s = time.perf_counter() - started
    started = time.perf_counter()
    bj = fit_bj(data, 8, 8, 8, 8)
    bj_s = time.perf_counter() - started
    print(f"ARMAX(8,8,8): {armax_s:.2f} s, {armax.iterations} iterations, {armax.termination}")
    print(f"BJ(8,8,8,8):  {bj_s:.2f} s, {bj.iterations} iterations, {bj.termination}")
    print(f"BJ / ARMAX time ratio: {bj_s / armax_s:.2f} (target <= 3)")
    print(f"loss ARMAX {armax.loss:.6g}, BJ {bj.loss:.6g}; fit ARMAX {armax.fit_percent:.2f} %, "
          f"BJ {bj.fit_percent:.2f} %")


if __name__ == "__main__":
    main()
