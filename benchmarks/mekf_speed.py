"""What the on-board loop costs: the MEKF, gyro and controller step against one plant period,
and a closed-loop campaign with the MEKF against the same campaign on the true attitude.

Part 1 (per control period, all measured here, in this process): the plant's cost per 0.05 s
period (Exudyn, 2 substeps, the hold as feedback), the MEKF propagation, the MEKF update
(one per 4 periods at 5 Hz, with the delayed-state reprocessing of a 0.1 s latency), the
streamed gyro step, and the controller; printed in microseconds and as a share of the plant.

Part 2: the closed-loop default study (``studies/closed_loop.toml``) run with
``attitude_determination = "truth"`` and ``"mekf"``: wall time, ratio (target <= 1.5), whether
the threshold was reached and the mode errors (target within 0.5 %).

Run: ``.venv/bin/python benchmarks/mekf_speed.py [SEED]``
"""

from __future__ import annotations

import sys
import tempfile
import time

import numpy as np

from acs import AttitudeHold, Mekf, StarTracker, StarTrackerConfig
from gyro import GyroConfig
from gyro.stream import GyroStream
from runs.campaign import run_study
from runs.study import StudyConfig
from spacecraft import Spacecraft


def per_period_costs(periods: int = 2000) -> dict[str, float]:
    """Microseconds per control period of each piece of the loop."""
    plant = Spacecraft()
    hold = AttitudeHold(0.57, 0.03)
    plant.simulate(np.zeros((20, 3)), 0.05, feedback=hold)
    started = time.perf_counter()
    plant.simulate(np.zeros((periods, 3)), 0.05, feedback=hold)
    costs = {"plant period (Exudyn + hold)": (time.perf_counter() - started) / periods}
    rng = np.random.default_rng(0)
    mekf = Mekf(np.eye(3), 2.6e-5, 3.9e-6, max_latency_s=0.2)
    delta = (rng.normal(scale=1e-5, size=(periods, 3))).tolist()
    started = time.perf_counter()
    for row in delta:
        mekf.propagate(row, 0.05)
    costs["MEKF propagate"] = (time.perf_counter() - started) / periods
    tracker = StarTracker(StarTrackerConfig(), rng)
    fixes = tracker.measure(np.arange(periods) * 0.05, np.repeat(np.eye(3)[None], periods, 0))
    filt = Mekf(np.eye(3), 2.6e-5, 3.9e-6, max_latency_s=0.2)
    for _ in range(3):
        filt.propagate(delta[0], 0.05)
    started = time.perf_counter()
    for j in range(len(fixes) - 1):  # each fix 0.1 s late: reprocess 2 propagations
        filt.update(fixes.attitude[j], fixes.covariance[j], filt.t - 0.1)
        for _ in range(4):
            filt.propagate(delta[0], 0.05)
    spent = time.perf_counter() - started - 4 * (len(fixes) - 1) * costs["MEKF propagate"]
    costs["MEKF update, per period (1 in 4)"] = spent / (4 * (len(fixes) - 1))
    stream = GyroStream(GyroConfig(), rng, 0.025, periods)
    stream.measure(np.zeros((3, 3)))
    rates = np.zeros((2, 3))
    started = time.perf_counter()
    for _ in range(periods - 1):
        stream.measure(rates)
    costs["gyro step (streamed)"] = (time.perf_counter() - started) / (periods - 1)
    attitude = np.eye(3)
    started = time.perf_counter()
    for k in range(periods):
        hold(k, attitude, rates[0])
    costs["controller"] = (time.perf_counter() - started) / periods
    return costs


def campaign(determination: str, seed: int) -> tuple[float, dict]:
    study = StudyConfig.from_toml("studies/closed_loop.toml").with_value(
        "run.attitude_determination", determination).with_value("run.seed", seed)
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        _, summary = run_study(study, folder, report=False)
        return time.perf_counter() - started, summary


def main(seed: int) -> int:
    costs = per_period_costs()
    plant = costs["plant period (Exudyn + hold)"]
    print(f"{'per control period':36} {'us':>8} {'x plant':>8}")
    for name, value in costs.items():
        print(f"{name:36} {value * 1e6:8.1f} {value / plant:8.3f}")
    loop = sum(v for k, v in costs.items() if not k.startswith("plant"))
    print(f"{'loop total (gyro + MEKF + control)':36} {loop * 1e6:8.1f} {loop / plant:8.3f}")
    print()
    walls = {}
    print(f"{'attitude':8} {'wall s':>7} {'iter':>4} {'max dB':>7} {'reached':>7} "
          f"{'pole err %':>10} {'zero err %':>10}")
    failures = 0
    for determination in ("truth", "mekf"):
        wall, summary = campaign(determination, seed)
        walls[determination] = wall
        errors = {r["kind"]: r["error_percent"] for r in summary["mode_errors"]}
        print(f"{determination:8} {wall:7.1f} {summary['iterations']:4d} "
              f"{summary['max_weighted_uncertainty_db']:7.1f} "
              f"{'yes' if summary['reached_threshold'] else 'no':>7} "
              f"{errors['pole']:10.3f} {errors['zero']:10.3f}")
        if not summary["reached_threshold"] or max(abs(e) for e in errors.values()) > 0.5:
            failures += 1
    ratio = walls["mekf"] / walls["truth"]
    print(f"wall time ratio mekf / truth: {ratio:.2f} (target <= 1.5)")
    return int(failures > 0 or ratio > 1.5)


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 0))
