"""Monte Carlo of the rigid-axis inertia (``[run] axes = ["y", "z"]``, or ``["x", "y", "z"]``):
error and interval calibration of ``inertia_yy``, ``inertia_zz`` and the three products over
seeds.

Each seed runs the y and z campaigns of the default study on the Exudyn plant (G364 gyro;
each rigid axis stops on its validated model, on seed 0 after 3 experiments of 60 s: white
noise, a log chirp and a dwell) and its inertia fit (:mod:`runs.inertia`); with ``xyz`` the
x campaign first, whose grey-box ``inertia_xx`` the fit then holds ``P_xx`` at (with its sd)
instead of the truth's.  The table gives per entry the rms error (% of the truth for the
diagonal, kg m^2 for the products), the sd of the z-scores ``(value - truth) / sd`` and the
share of 95 % intervals that cover the truth, with the binomial 95 % acceptance band for N
seeds, and how many seeds' rigid axes stopped on a valid model and after how many
experiments.

Usage: ``python benchmarks/inertia.py [seeds] [yz|xyz]`` (default 200, yz; about 8 s CPU
per seed for yz on a shared core, one BLAS thread).

Wave 6, seeds 0-59 (yz), the rigid axes searching their structure: every one of the 120
rigid-axis campaigns stopped on the threshold with the gate passed, after 2 (9), 3 (73),
4 (27), 5 (9) or 6 (2) experiments of 60 s (mean 3.35; before: all ran to the 8-iteration
limit and ended CHECK).  Binomial 95 % band for N = 60: 88.3 - 100 %.

    entry        rms error   z mean  z sd  coverage
    inertia_yy     0.033 %    -0.21  0.97    98.3 %
    inertia_zz     0.071 %     0.09  1.02    95.0 %
    inertia_xy    1.86e-04     0.02  1.03    96.7 %
    inertia_xz    3.59e-04    -0.19  0.92    96.7 %
    inertia_yz    1.50e-04    -0.02  0.95    95.0 %

The errors are 3x (yy) and 1.4x (zz) wave 5's, from 3 short records per axis instead of 8,
and stay 15x and 7x inside the issue's 0.5 % target; the intervals stay calibrated.

``xyz``, seeds 0-19 (band 85.0 - 100 %): inertia_yy 0.032 % (z mean -0.22, sd 0.92,
coverage 95.0 %), inertia_zz 0.062 % (0.23, 0.95, 95.0 %), xy 100 %, xz 95.0 %, yz 85.0 %
(z sd 1.21); the grey-box inertia_xx 0.054 % (0.07, sd 1.45, 85.0 %).  Against the yz runs
of the same seeds (the same rigid records, P_xx held at the truth) the grey-box P_xx moves
inertia_yy / zz by at most 0.08 / 0.15 sd and leaves their sd unchanged to 1e-4.  About 11 s
CPU per seed.  That inertia_xx spread is the draw of seeds 0-19, not the Exudyn plant (wave 7,
``benchmarks/physical.py --plant exudyn-2 --populations default --seeds 60 --axes x
--departure``, the same x campaigns): taking the plant's departure from the linear truth out
of the records (same inputs, same gyro noise) moves each z-score by at most 0.03; seeds 0-19
give z sd 1.44 (coverage 85 %), seeds 20-59 1.04 (95 %), all 60 1.19 (91.7 %, band 88.3 -
100 %; sum of z^2 84.7, chi-square upper p 0.02).

``benchmarks/physical.py --axes xyz`` makes the same y and z campaigns and inertia fit on
the dispersed populations too, with ``P_xx`` at the linear-plant x campaign's grey-box
``inertia_xx`` (figures there).

Wave 5, on the same 23 seeds (0-22, Exudyn plant, band 82.6-100 %), before and after the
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
the cause.  Those campaigns never stopped (8 experiments per axis, whiteness failing).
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

NAMES = ("inertia_xx", "inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz")


def draw(seed: int, axes: str = "yz") -> tuple[dict[str, tuple[float, float, float]],
                                               list[tuple[str, int]]]:
    """``name -> (value, sd, truth)`` of one seed's campaigns, and each rigid axis's stop
    reason and experiment count."""
    study = StudyConfig.from_dict({"run": {"axes": list(axes), "seed": seed}})
    with tempfile.TemporaryDirectory() as folder:
        _, summary = run_study(study, Path(folder) / "run", report=False)
    per_axis = summary["axes"]
    stops = [(per_axis[a]["stop_reason"], per_axis[a]["iterations"]) for a in "yz"]
    return ({row["name"]: (row["value"], row["sd"], row["truth"])
             for row in summary["physical"] if row["name"] in NAMES}, stops)


def table(draws: list[dict[str, tuple[float, float, float]]]) -> list[str]:
    """The printed lines: rms error, z-score mean and sd, coverage and its binomial band."""
    count = len(draws)
    low, high = (stats.binom.ppf(q, count, 0.95) / count for q in (0.025, 0.975))
    lines = [f"N = {count} seeds; coverage acceptance band (binomial 95 %, p = 0.95): "
             f"{100 * low:.1f} - {100 * high:.1f} %",
             f"{'entry':12s} {'rms error':>14s} {'z mean':>7s} {'z sd':>6s} {'coverage':>9s}"
             "  in band"]
    for name in (n for n in NAMES if n in draws[0]):
        value, sd, truth = (np.array([d[name][i] for d in draws]) for i in range(3))
        error = value - truth
        z = error / sd
        covered = float(np.mean(np.abs(z) < stats.norm.ppf(0.975)))
        rms = (f"{100 * np.sqrt(np.mean((error / truth) ** 2)):.3f} %" if name[-1] == name[-2]
               else f"{np.sqrt(np.mean(error**2)):.2e}")
        lines.append(f"{name:12s} {rms:>14s} {np.mean(z):7.2f} {np.std(z, ddof=1):6.2f} "
                     f"{100 * covered:8.1f} %"
                     f"  {'yes' if low <= covered <= high else 'NO'}")
    return lines


def main() -> None:
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    axes = sys.argv[2] if len(sys.argv) > 2 else "yz"
    started = time.process_time()
    results = [draw(seed, axes) for seed in range(seeds)]
    print("\n".join(table([found for found, _ in results])))
    stops = [stop for _, pair in results for stop in pair]
    counts = np.array([count for _, count in stops])
    print(f"rigid axes stopped on the threshold: {sum(r == 'threshold' for r, _ in stops)} of "
          f"{len(stops)}; experiments per axis: mean {counts.mean():.2f}, max {counts.max()} "
          f"({', '.join(f'{k}: {int(np.sum(counts == k))}' for k in sorted(set(counts)))})")
    print(f"{(time.process_time() - started) / seeds:.1f} s CPU per seed")


if __name__ == "__main__":
    main()
