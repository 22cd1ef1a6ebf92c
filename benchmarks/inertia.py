"""Monte Carlo of the rigid-axis inertia (``[run] axes = ["y", "z"]``): error and interval
calibration of ``inertia_yy``, ``inertia_zz`` and the three products over seeds.

Each seed runs the y and z campaigns of the default study on the Exudyn plant (one 60 s
white-noise experiment per axis, G364 gyro) and its inertia fit (:mod:`runs.inertia`); the
table gives per entry the rms error (% of the truth for the diagonal, kg m^2 for the
products), the sd of the z-scores ``(value - truth) / sd`` and the share of 95 % intervals
that cover the truth, with the binomial 95 % acceptance band for N seeds.

Usage: ``python benchmarks/inertia.py [seeds]`` (default 200; about 6 s per seed on an idle
core).

Measured (40 seeds, 16 s per seed on a shared core, after the truth inertia became the body's
less each rotor's spin inertia and P_xx came from the study): NOT calibrated. rms error
inertia_yy 0.079 %, inertia_zz 0.444 %, z sd 1.09 and 1.11, but coverage 0 % for both (band
87.5-100 %): a bias of several sd between the fit and the truth column (seed 0: yy +0.065 %,
z 6.8; zz +0.45 %, z 11.4; xz z -2.5), far above the rotors' 8e-5 kg m^2; products: xy 92.5
%, xz 15 %, yz 65 %. The cause is open (the truth column's definition against what the fit's
rigid model estimates is the first suspect).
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
