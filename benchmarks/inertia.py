"""Monte Carlo of the rigid-axis inertia (``[run] axes = ["y", "z"]``): error and interval
calibration of ``inertia_yy``, ``inertia_zz`` and the three products over seeds.

Each seed runs the y and z campaigns of the default study on the Exudyn plant (G364 gyro;
on seed 0 eight experiments per axis: white noise, a log chirp and dwells) and its inertia
fit (:mod:`runs.inertia`); the table gives per entry the rms error (% of the truth for the
diagonal, kg m^2 for the products), the sd of the z-scores ``(value - truth) / sd`` and the
share of 95 % intervals that cover the truth, with the binomial 95 % acceptance band for N
seeds.

Usage: ``python benchmarks/inertia.py [seeds]`` (default 200; about 55 s per seed on a shared
core, most of it the fit's repeated searches).

Measured on the same 23 seeds (0-22, Exudyn plant, band 82.6-100 %), before and after the
fit took the gyroscopic torque of the wheels' varying momentum from its own model rate
(searches repeated) instead of once from the measured rate.  A campaign's slow dwell at the
band's lower edge swings a wheel by 0.016 N m s at 0.1 rad/s; that record alone had residual
variance 1.26 times the gyro's noise and carried the bias.  Coverage before -> after:
inertia_yy 0 -> 95.7 % (z mean 8.16 -> -0.22, z sd 1.11 -> 1.11), inertia_zz 0 -> 87.0 %
(11.00 -> 0.13, sd 1.19 -> 1.26), xy 95.7 -> 100 %, xz 8.7 -> 91.3 % (z mean -3.30 ->
-0.44), yz 69.6 -> 91.3 % (0.97 -> -0.42, sd 1.21 -> 1.21); rms error after: inertia_yy
0.011 %, inertia_zz 0.049 %.  The earlier 40-seed run (before) gave coverage 0 % for both
diagonal entries.  Neither P_xx (held at the truth's ``(J^-1)_xx`` here; a wide prior moves
inertia_zz by 0.01 %) nor the truth column (unchanged for the default's aligned wheels) was
the cause.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import stats

from runs.campaign import run_study
from runs.study import StudyConfig

NAMES = ("inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz")


def draw(seed: int) -> dict[str, tuple[float, float, float]]:
    """``name -> (value, sd, truth)`` of one seed's y and z campaigns."""
    study = StudyConfig.from_dict({"run": {"axes": ["y", "z"], "seed": seed}})
    with tempfile.TemporaryDirectory() as folder:
        _, summary = run_study(study, Path(folder) / "run", report=False)
    return {row["name"]: (row["value"], row["sd"], row["truth"]) for row in summary["physical"]}


def table(draws: list[dict[str, tuple[float, float, float]]]) -> list[str]:
    """The printed lines: rms error, z-score sd, coverage and its binomial band."""
    count = len(draws)
    low, high = (stats.binom.ppf(q, count, 0.95) / count for q in (0.025, 0.975))
    lines = [f"N = {count} seeds; coverage acceptance band (binomial 95 %, p = 0.95): "
             f"{100 * low:.1f} - {100 * high:.1f} %",
             f"{'entry':12s} {'rms error':>14s} {'z sd':>6s} {'coverage':>9s}  in band"]
    for name in NAMES:
        value, sd, truth = (np.array([d[name][i] for d in draws]) for i in range(3))
        error = value - truth
        z = error / sd
        covered = float(np.mean(np.abs(z) < stats.norm.ppf(0.975)))
        rms = (f"{100 * np.sqrt(np.mean((error / truth) ** 2)):.3f} %" if name[-1] == name[-2]
               else f"{np.sqrt(np.mean(error**2)):.2e}")
        lines.append(f"{name:12s} {rms:>14s} {np.std(z, ddof=1):6.2f} {100 * covered:8.1f} %"
                     f"  {'yes' if low <= covered <= high else 'NO'}")
    return lines


def main() -> None:
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    started = time.perf_counter()
    draws = [draw(seed) for seed in range(seeds)]
    print("\n".join(table(draws)))
    print(f"{(time.perf_counter() - started) / seeds:.1f} s per seed")


if __name__ == "__main__":
    main()
