"""What the on-board loop costs: the MEKF, gyro and controller step against one plant period,
and a closed-loop campaign with the MEKF against the same campaign on the true attitude.

Part 1 (per control period, all measured here, in this process, as CPU time): the plant's
cost per 0.05 s period (Exudyn, 2 substeps, the hold as feedback), the MEKF propagation (the
quaternion; its covariance step is deferred to the next fix), the MEKF update (one per 4
periods at 5 Hz, each fix 0.1 s late: the four deferred covariance steps and the delayed-state
update), the streamed gyro step, the star tracker fix, and the controller; in microseconds and
as a share of the plant.  It says which forms ran: compiled (``acs/_mekf.c``: the filter,
``gyro/_stream.c``: a gyro output) where they were built, else (or with ``SATID_PURE_PYTHON=1``)
the readable numpy forms, whose cost this shows.

Part 2: the closed-loop default study (``studies/closed_loop.toml``) run with
``attitude_determination = "truth"`` and ``"mekf"``, interleaved, ``REPEATS`` times each (the
machine may be shared: the best of the repeats is the figure), twice over:

- *natural*: each campaign stops where the validation gate lets it (wall and CPU time, the
  iterations, the threshold reached and the mode errors, target within 0.5 %);
- *equal count*: both run the same number of experiments (the larger natural count, the stop
  threshold out of reach), so the ratio is the cost of the filter alone.

Each campaign's wall time is split into its fits (the iterations' own ``wall_seconds``), its
flights (the time inside the experimenter's ``run``: plant, gyro, star tracker, filter and
controller, measured around each call) and the rest (the physical-parameter fit, files); the
fits and the flights are also timed in CPU seconds of this process (around each iteration's
evaluation and each ``run``), which a loaded machine disturbs less than wall time.
Three ratios mekf / truth are printed against the 1.5 target: the natural campaigns' (the
issue's wording: it adds the gate's decision to run another experiment), the equal-count
campaigns' (even then the fits differ, since the structure search meets other data: on seed 0
it tries larger orders on the MEKF campaign's records, and the physical fit starts from that
model), and the flights' at equal count, which is what the flight software costs and the only
one of the three the filter's speed decides.  Each is said met or missed; the exit status is
the flights' verdict.  Beside them, "flights equal": the whole campaign's wall ratio with the
MEKF flights' time replaced by the truth flights' (what the fits and the rest leave of it, so
the share of the ratio no flight-loop speed-up can remove).

Part 3: the natural campaigns of the ``--seeds`` K seeds from SEED (default 10: seeds 0 to
9), once each, every seed's ratios and the ratios of the sums.  Which candidates the
structure search fits depends on the data: on seed 0 the MEKF campaign's first armax(8) has
a spurious root outside the circle, so its search climbs to armax(12) and starts iteration 2
from armax(10), where the truth campaign stays at armax(8); one seed's fit ratio says which
path that seed took (0.6 to 2.1 over seeds 0 to 9), the pooled one what the campaigns cost.
With ``--seeds`` K > 0 the pooled ratios decide (the exit status: the whole natural
campaigns' wall ratio and the flights' CPU ratio, both <= 1.5): one seed's campaign lasts
about a second, and on a quiet machine (load 0.3-1.1) three consecutive runs of this script
gave seed 0's natural wall ratio 1.13, 2.02 and 1.47 and its flights 0.95, 1.93 and 1.32 for
the same work, while the sums over seeds 0 to 9 gave 1.25, 1.16 and 1.28.  ``--seeds 0``
leaves part 3 out and the seed's own flights at equal count decide, as before.

Run: ``.venv/bin/python benchmarks/mekf_speed.py [SEED [REPEATS]] [--seeds K]``
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from unittest import mock

import numpy as np

from acs import AttitudeHold, Mekf, StarTracker, StarTrackerConfig
from acs import kernels as acs_kernels
from gyro import GyroConfig
from gyro import kernels as gyro_kernels
from gyro.stream import GyroStream
from identification import Excitation, Experiment, Experimenter
from identification import loop as campaign_loop
from runs.campaign import run_study, simulated_experimenter
from runs.study import StudyConfig
from spacecraft import Spacecraft

UNREACHABLE_DB = -300.0
"""A stop threshold no campaign reaches: the equal-count campaigns run to their limit."""


def _cpu_per_call(call, count: int) -> float:
    started = time.process_time()
    for _ in range(count):
        call()
    return (time.process_time() - started) / count


def per_period_costs(periods: int = 2000) -> dict[str, float]:
    """CPU seconds per control period of each piece of the loop."""
    plant = Spacecraft()
    hold = AttitudeHold(0.57, 0.03)
    plant.simulate(np.zeros((20, 3)), 0.05, feedback=hold)
    started = time.process_time()
    plant.simulate(np.zeros((periods, 3)), 0.05, feedback=hold)
    costs = {"plant period (Exudyn + hold)": (time.process_time() - started) / periods}
    rng = np.random.default_rng(0)
    delta = rng.normal(scale=1e-5, size=3)
    mekf = Mekf(np.eye(3), 2.6e-5, 3.9e-6, max_latency_s=0.2)
    costs["MEKF propagate"] = _cpu_per_call(lambda: mekf.propagate(delta, 0.05), periods)
    tracker = StarTracker(StarTrackerConfig(), rng)
    clock = iter(range(1, 10 * periods))
    costs["star tracker fix, per period (1 in 4)"] = _cpu_per_call(
        lambda: tracker.take(0.2 * next(clock), np.eye(3)), periods) / 4
    fix = tracker.take(1e6, np.eye(3))

    def four_periods_and_a_late_fix() -> None:  # tag 0.1 s and a bit before now
        for _ in range(4):
            mekf.propagate(delta, 0.05)
        mekf.update(fix.attitude, fix.covariance, mekf.t - 0.1 - 0.0315)
    fixes = _cpu_per_call(four_periods_and_a_late_fix, periods // 4)
    costs["MEKF update, per period (1 in 4)"] = fixes / 4 - costs["MEKF propagate"]
    stream = GyroStream(GyroConfig(), rng, 0.025, periods + 1)
    stream.step([[0.0, 0.0, 0.0]] * 3)
    rates = [[0.0, 0.0, 0.0]] * 2  # what the loop gathers: two fine-rate rows per period
    costs["gyro step (streamed)"] = _cpu_per_call(lambda: stream.step(rates), periods - 1)
    attitude = np.eye(3)
    costs["controller"] = _cpu_per_call(lambda: hold(0, attitude, np.zeros(3)), periods)
    return costs


def campaign(determination: str, seed: int, experiments: int | None = None
             ) -> tuple[dict[str, float], dict, int]:
    """Seconds of the closed-loop default study (wall, CPU, the iterations' fits and the time
    inside the experimenter's runs: the flights), its summary and its fitted candidates.

    ``experiments``: run exactly that many (the stop threshold out of reach) instead of
    stopping where the gate lets the campaign stop.
    """
    study = StudyConfig.from_toml("studies/closed_loop.toml").with_value(
        "run.attitude_determination", determination).with_value("run.seed", seed)
    if experiments is not None:
        study = study.with_value("identification.max_iterations", experiments).with_value(
            "identification.threshold_db", UNREACHABLE_DB)
    timed = TimedExperimenter(simulated_experimenter(study))
    fits_cpu = [0.0]
    evaluate = campaign_loop.evaluate_iteration

    def timed_evaluation(*args, **kwargs):
        started = time.process_time()
        try:
            return evaluate(*args, **kwargs)
        finally:
            fits_cpu[0] += time.process_time() - started

    with tempfile.TemporaryDirectory() as folder, mock.patch.object(
            campaign_loop, "evaluate_iteration", timed_evaluation):
        wall, cpu = time.perf_counter(), time.process_time()
        result, summary = run_study(study, folder, experimenter=timed, report=False)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    fits = sum(record.wall_seconds for record in result.iterations)
    candidates = sum(len(r.structure.candidates) for r in result.iterations if r.structure)
    return {"wall": wall, "cpu": cpu, "fits": fits, "fits cpu": fits_cpu[0],
            "flight": timed.wall, "flight cpu": timed.cpu}, summary, candidates


class TimedExperimenter:
    """The study's experimenter with the wall and CPU time spent inside its ``run`` summed."""

    def __init__(self, inner: Experimenter) -> None:
        self.inner, self.wall, self.cpu = inner, 0.0, 0.0

    def run(self, excitation: Excitation) -> Experiment:
        started, cpu = time.perf_counter(), time.process_time()
        try:
            return self.inner.run(excitation)
        finally:
            self.wall += time.perf_counter() - started
            self.cpu += time.process_time() - cpu

    def __getattr__(self, name: str):  # last_axes, last_flight, ... of the inner experimenter
        return getattr(self.inner, name)


def main(seed: int, repeats: int, seeds: int = 10) -> int:
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"forms: MEKF {'compiled' if acs_kernels.COMPILED else 'numpy (readable)'}, gyro "
          f"output {'compiled' if gyro_kernels.COMPILED else 'numpy (readable)'}")
    costs = per_period_costs()
    plant = costs["plant period (Exudyn + hold)"]
    print(f"{'per control period (CPU)':40} {'us':>8} {'x plant':>8}")
    for name, value in costs.items():
        print(f"{name:40} {value * 1e6:8.1f} {value / plant:8.3f}")
    loop = sum(v for k, v in costs.items() if not k.startswith("plant"))
    print(f"{'loop total (gyro, tracker, MEKF, control)':40} {loop * 1e6:8.1f} "
          f"{loop / plant:8.3f}")
    print()
    natural, summaries = compare(seed, repeats, None)
    count = max(summary["iterations"] for summary in summaries.values())
    print()
    equal, _ = compare(seed, repeats, count)
    print()
    print("ratios mekf / truth      wall    CPU   fits (CPU)  flights (CPU; inside "
          "experimenter.run)  wall, flights equal")
    for name, ratios in (("natural campaigns", natural), (f"{count} experiments each", equal)):
        print(f"{name:22} {ratios['wall']:6.2f} {ratios['cpu']:6.2f} {ratios['fits']:6.2f} "
              f"({ratios['fits cpu']:4.2f}) {ratios['flight']:8.2f} ({ratios['flight cpu']:4.2f})"
              f" {ratios['flights equal']:34.2f}")
    forms = "" if acs_kernels.COMPILED and gyro_kernels.COMPILED else " (NOT the fast form)"
    for name, ratio in (("whole natural campaigns (wall)", natural["wall"]),
                        (f"whole campaigns, {count} experiments each (wall)", equal["wall"]),
                        (f"flights, {count} experiments each: the filter's cost", equal["flight"])):
        print(f"target {name} <= 1.5{forms}: {ratio:.2f} {'met' if ratio <= 1.5 else 'missed'}")
    natural_ok = all(_identified(summary) for summary in summaries.values())
    if not seeds:
        print(f"load average {os.getloadavg()[0]:.1f}")
        return int(not natural_ok or equal["flight"] > 1.5)
    print()
    total = pooled(seed, seeds)
    for name, ratio in ((f"whole natural campaigns, {seeds} seeds pooled (wall)", total["wall"]),
                        (f"flights, {seeds} seeds pooled (CPU)", total["flight cpu"])):
        print(f"target {name} <= 1.5{forms}: {ratio:.2f} {'met' if ratio <= 1.5 else 'missed'}")
    print(f"load average {os.getloadavg()[0]:.1f}")
    return int(not natural_ok or total["wall"] > 1.5 or total["flight cpu"] > 1.5)


def pooled(first: int, count: int) -> dict[str, float]:
    """The natural campaigns of ``count`` seeds from ``first``, once each (truth, then MEKF):
    each seed's ratios and those of the sums over the seeds (returned)."""
    keys = ("wall", "cpu", "fits cpu", "flight cpu")
    sums = {d: dict.fromkeys(keys, 0.0) for d in ("truth", "mekf")}
    print(f"natural campaigns, seeds {first} to {first + count - 1}, mekf / truth (iterations, "
          "fitted candidates)")
    print(f"{'seed':>4} {'wall':>6} {'CPU':>6} {'fits CPU':>9} {'flights CPU':>12}   iterations"
          "  candidates")
    for seed in range(first, first + count):
        seconds, counts = {}, {}
        for determination in sums:
            seconds[determination], summary, candidates = campaign(determination, seed)
            counts[determination] = (summary["iterations"], candidates)
            for key in keys:
                sums[determination][key] += seconds[determination][key]
        ratio = {key: seconds["mekf"][key] / seconds["truth"][key] for key in keys}
        print(f"{seed:4d} {ratio['wall']:6.2f} {ratio['cpu']:6.2f} {ratio['fits cpu']:9.2f} "
              f"{ratio['flight cpu']:12.2f}   {counts['truth'][0]} / {counts['mekf'][0]}"
              f"{counts['truth'][1]:9d} / {counts['mekf'][1]}")
    total = {key: sums["mekf"][key] / sums["truth"][key] for key in keys}
    print(f"{'sum':>4} {total['wall']:6.2f} {total['cpu']:6.2f} {total['fits cpu']:9.2f} "
          f"{total['flight cpu']:12.2f}   (ratio of the sums over {count} seeds)")
    return total


def _identified(summary: dict) -> bool:
    """Threshold reached and both modes within 0.5 %."""
    errors = [r["error_percent"] for r in summary["mode_errors"]]
    return bool(summary["reached_threshold"]) and max(abs(e) for e in errors) <= 0.5


def compare(seed: int, repeats: int, experiments: int | None
            ) -> tuple[dict[str, float], dict[str, dict]]:
    """Best-of-``repeats`` ratios mekf / truth (wall, CPU, fits, flight) and each summary."""
    best = {d: dict.fromkeys(("wall", "cpu", "fits", "fits cpu", "flight", "flight cpu"),
                             math.inf) for d in ("truth", "mekf")}
    summaries = {}
    for _ in range(repeats):
        for determination, kept in best.items():
            seconds, summaries[determination], _ = campaign(determination, seed, experiments)
            for key, value in seconds.items():
                kept[key] = min(kept[key], value)
    title = "natural stop" if experiments is None else f"{experiments} experiments each"
    print(f"{title}: {'attitude':8} {'wall s':>7} {'CPU s':>7} {'fits':>6} {'flight':>7} "
          f"{'iter':>4} {'exp s':>6} {'max dB':>7} {'reached':>7} {'pole err %':>10} "
          f"{'zero err %':>10}   (best of {repeats})")
    for determination, summary in summaries.items():
        errors = {r["kind"]: r["error_percent"] for r in summary["mode_errors"]}
        kept = best[determination]
        print(f"{'':{len(title) + 2}}{determination:8} {kept['wall']:7.2f} {kept['cpu']:7.2f} "
              f"{kept['fits']:6.2f} {kept['flight']:7.2f} {summary['iterations']:4d} "
              f"{summary['experiment_seconds']:6.0f} {summary['max_weighted_uncertainty_db']:7.1f} "
              f"{'yes' if summary['reached_threshold'] else 'no':>7} "
              f"{errors['pole']:10.3f} {errors['zero']:10.3f}")
    ratios = {key: best["mekf"][key] / best["truth"][key] for key in best["mekf"]}
    # what is left of the wall ratio were the MEKF flights as cheap as the truth flights
    ratios["flights equal"] = (best["mekf"]["wall"] - best["mekf"]["flight"]
                               + best["truth"]["flight"]) / best["truth"]["wall"]
    return ratios, summaries


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seed", nargs="?", type=int, default=0)
    parser.add_argument("repeats", nargs="?", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=10,
                        help="also the natural campaigns of this many seeds, pooled (0: none)")
    args = parser.parse_args()
    raise SystemExit(main(args.seed, args.repeats, args.seeds))
