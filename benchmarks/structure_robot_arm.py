"""Every structure on the DaISy robot-arm record (tests/data/): validation third fits.

Estimation on the first two thirds, validation on the last third (conditioned on its own
first samples): simulation fit and one-step fit ``100 (1 - |y - y_hat| / |y - mean y|)``,
Ljung-Box p of the validation residuals, stability and fit time. Reference figures:
SIPPY ILLS 95.6 %, satid ARMAX(8,8,8,1) 89.1 % in simulation.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from identification import read_csv, residual_tests
from identification.structures import fit_structure

PATH = Path(__file__).resolve().parents[1] / "tests" / "data" / "daisy-robot-arm.csv"
CASES = [
    ("armax", {"na": 8, "nb": 8, "nc": 8, "nk": 1}),
    ("arx", {"na": 8, "nb": 8, "nk": 1}),
    ("oe", {"nb": 8, "nf": 8, "nk": 1}),
    ("bj", {"nb": 8, "nc": 8, "nd": 8, "nf": 8, "nk": 1}),
    ("bj", {"nb": 4, "nc": 2, "nd": 2, "nf": 4, "nk": 1}),
    ("oe", {"nb": 4, "nf": 4, "nk": 1}),
]


def _fit_percent(y: np.ndarray, predicted: np.ndarray, start: int) -> float:
    miss = np.linalg.norm(y[start:] - predicted[start:])
    return 100.0 * (1.0 - miss / np.linalg.norm(y[start:] - y[start:].mean()))


def main() -> None:
    data = read_csv(PATH, dt=1.0).detrend("constant")
    cut = len(data) - len(data) // 3
    estimation, validation = data.segment(0, cut), data.segment(cut, len(data))
    print(f"robot arm: {len(estimation)} estimation, {len(validation)} validation samples")
    for structure, orders in CASES:
        started = time.perf_counter()
        model = fit_structure(estimation, structure, orders)
        seconds = time.perf_counter() - started
        start = model.polynomials.start
        simulated = _fit_percent(validation.y, model.predict(validation, math.inf), start)
        one_step = _fit_percent(validation.y, model.predict(validation, 1), start)
        tests = residual_tests(model, validation)
        print(f"{model.label:40} sim {simulated:6.2f} %  1-step {one_step:6.2f} %  "
              f"Ljung-Box p {tests.ljung_box_p_value:.3g}  stable {model.is_stable}  "
              f"converged {model.converged}  {seconds:.2f} s")


if __name__ == "__main__":
    main()
