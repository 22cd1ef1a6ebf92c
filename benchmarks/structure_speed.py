"""BJ(8) against ARMAX(8) on the same N = 50 000 samples (target: BJ within 3x ARMAX).

Prints both fit times (CPU and wall, the two fits interleaved and repeated; the medians
give the ratio), the iterations and termination of each; the data are an 8th-order lightly
damped plant with a first-order coloured disturbance (a BJ system, over-parameterised in
C and D by BJ(8,8,8,8)). ``python benchmarks/structure_speed.py [REPEATS]`` (default 3).
"""

from __future__ import annotations

import os
import statistics
import sys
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


def _timed(fit, *args):
    cpu, wall = time.process_time(), time.perf_counter()
    model = fit(*args)
    return model, time.process_time() - cpu, time.perf_counter() - wall


def main(repeats: int = 3) -> None:
    data = _data()
    times: dict[str, list[tuple[float, float]]] = {"armax": [], "bj": []}
    for _ in range(repeats):  # interleaved, so a change of load hits both alike
        armax, *armax_t = _timed(fit_armax, data, 8, 8, 8)
        bj, *bj_t = _timed(fit_bj, data, 8, 8, 8, 8)
        times["armax"].append(tuple(armax_t))
        times["bj"].append(tuple(bj_t))
    cpu = {k: statistics.median(t[0] for t in v) for k, v in times.items()}
    wall = {k: statistics.median(t[1] for t in v) for k, v in times.items()}
    print(f"load average {os.getloadavg()[0]:.2f}; {repeats} interleaved repeats, medians")
    print(f"ARMAX(8,8,8):  CPU {cpu['armax']:.2f} s, wall {wall['armax']:.2f} s, "
          f"{armax.iterations} iterations, {armax.termination}")
    print(f"BJ(8,8,8,8):   CPU {cpu['bj']:.2f} s, wall {wall['bj']:.2f} s, "
          f"{bj.iterations} iterations, {bj.termination}")
    print(f"BJ / ARMAX time ratio: CPU {cpu['bj'] / cpu['armax']:.2f}, "
          f"wall {wall['bj'] / wall['armax']:.2f} (target <= 3)")
    print(f"loss ARMAX {armax.loss:.6g}, BJ {bj.loss:.6g}; fit ARMAX {armax.fit_percent:.2f} %, "
          f"BJ {bj.fit_percent:.2f} %")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
