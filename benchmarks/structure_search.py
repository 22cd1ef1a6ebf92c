"""Cost of the structure search: the default campaign with ``order_selection = "auto"``
against the paper's fixed ARMAX(8, 8, 8), in the same process, seed by seed.

Prints, for each seed and each mode, wall time, experiment time, iterations, the final
weighted uncertainty, the chosen structure and the mode errors against truth, then the ratio
of the auto campaign's wall time to the fixed one's (both include the Exudyn simulation, the
gyro and the validation gate).

Targets: the auto campaign costs at most 2x the fixed one, its experiment time is at most
360 s and its modes are within 0.05 % of truth.

Run: ``.venv/bin/python benchmarks/structure_search.py [SEEDS]``
"""

from __future__ import annotations

import sys
import tempfile
import time

from runs.campaign import run_study
from runs.study import StudyConfig


def campaign(seed: int, mode: str) -> tuple[float, dict, str]:
    """Wall time [s], summary and chosen structure of one default campaign."""
    study = (StudyConfig().with_value("run.seed", seed)
             .with_value("identification.order_selection", mode))
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        result, summary = run_study(study, folder, report=False)
        wall = time.perf_counter() - started
    return wall, summary, result.model.label


def main(seeds: int) -> int:
    campaign(0, "fixed")  # warm caches and imports
    print(f"{'seed':>4} {'mode':>5} {'wall s':>7} {'exp. s':>6} {'iter':>4} {'max dB':>7} "
          f"{'reached':>7} {'worst mode %':>12}  model")
    failures = 0
    ratios = []
    for seed in range(seeds):
        walls = {}
        for mode in ("fixed", "auto"):
            wall, summary, label = campaign(seed, mode)
            walls[mode] = wall
            worst = max(abs(row["error_percent"]) for row in summary["mode_errors"])
            print(f"{seed:4d} {mode:>5} {wall:7.2f} {summary['experiment_seconds']:6.0f} "
                  f"{summary['iterations']:4d} {summary['max_weighted_uncertainty_db']:7.2f} "
                  f"{summary['reached_threshold']!s:>7} {worst:12.4f}  {label}")
            if mode == "auto":
                failures += not (summary["experiment_seconds"] <= 360 and worst < 0.05
                                 and summary["reached_threshold"])
        ratios.append(walls["auto"] / walls["fixed"])
    mean = sum(ratios) / len(ratios)
    print(f"auto / fixed wall time: {', '.join(f'{r:.2f}' for r in ratios)} (mean {mean:.2f}, "
          "target <= 2)")
    failures += mean > 2.0
    print(f"targets met: {'yes' if not failures else 'NO'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 3))
