"""Monte Carlo of the physical parameters: the default spacecraft and the dispersed populations.

``python benchmarks/physical.py [--seeds N] [--workers W] [--plant linear|exudyn-S]
[--populations default,A,B] [--campaigns DIR [--only-stored]] [--noise-repeats R] [--log FILE]
[--table FILE]``
runs, for every seed, the default study's campaign on the default spacecraft and on draw
``seed`` of populations A and B, the structure benchmark's (``benchmarks/populations/``: each
wing's hinge stiffness lognormal on its own, sigma 0.1 (A) or 0.3 (B); each wing's damping
ratio uniform in 0.3-5 %; panel mass 0.5-3 kg and span 0.4-0.8 m, one per spacecraft; bus mass
12-40 kg; gyro noise x1-x4; x-wheel torque limit 2-7 mN m), then the grey-box identification
(:func:`runs.physical.identify_physical`) and, on the same data in the same process, the
ARMAX fit of the campaign's own orders and of ARMAX(8), all timed in CPU seconds of one BLAS
thread.  ``--campaigns`` keeps the campaigns' records, so the grey-box stage can be rerun alone.
``--noise-repeats R`` (linear plant) also fits each campaign's inputs R times with a fresh
gyro noise (:func:`renoised`): the grey-box stage's calibration on the same inputs, R times
as many fits as campaigns at the cost of the grey-box stage alone (a campaign costs some
15 s of CPU, its grey-box stage 0.1-0.6 s), printed in its own table.  Those fits share
each draw's spacecraft and inputs, so their coverage is conditional on the campaigns and its
binomial range holds only if the draws do not differ in calibration.

Scoring respects what the data identify.  Mirror-image wings (one known mass and geometry)
cannot be told apart by the roll rate, so their per-wing rows are ranks in clamped frequency,
scored against the truth ranked the same way (the label-invariant quantities: the lower- and
the higher-frequency wing); a tied fit's ``*`` rows are scored against the study's values
(its truth column, below); the per-wing rows of both ranks are also pooled
(``panels[i]``).  Printed per population (and pooled, ``A+B``) and parameter: the 1-sigma
relative error (RMS of value/truth - 1), the largest, and the coverage of ``value +- 1.96 sd``
with the central 95 % range of Binomial(N, 0.95)/N; the damping ratio ``c / (2 sqrt(k I))``
(no sd); how often the per-wing model was chosen and fits were flagged; the grey-box / ARMAX
time ratios.  Every run is seeded, so the table is reproducible.

The plant: ``linear`` (default) is the truth model itself read exactly by the gyro, with the
gyro's noise; ``exudyn-S`` the Exudyn simulator with S integration steps per control period.

Scored are the rows of unflagged fits (a flagged fit's rows are not estimates: counted, left
out); a tied fit of unequal wings is scored against its effective values
(:func:`runs.physical.effective_tied_truth`, what that fit estimates), and against the mean
for comparison.  Also printed: per-wing damping coverage by the true wings' separation over
their mean half-power bandwidth (below about 1 the modes overlap and their two dampings are
about -0.98 correlated, so misses come in opposite-sign pairs and the binomial range of N
wing values is too narrow: the draws with a miss are shown too, 5 % expected if the pair is
fully correlated, 9.75 % if independent), how often the black box alone beat the grey-box
by more than the likelihood-ratio bound, and the time ratio by the campaign's ARMAX order.

Measured (linear plant, one worker). On the last stop's 404 campaigns (200 default seeds; draws
0-50, 70-85, 100-135 of A and 0-49, 70-84, 100-135 of B; generated before the confirmation
dwell, kept with ``--campaigns``, the grey-box stage rerun with ``--only-stored``; before = the
code of that stop on the same campaigns, reproduced bit for bit). Default, N = 200 (range
92.0-98.0%), tied in all, none flagged (5 before): inertia_xx 0.029% (1 sigma), coverage 93.0%;
hinge stiffness 0.050%, 93.5%; damping 0.060%, 97.0%; hinge inertia 0.067%, 95.0%; damping
ratio 0.043%. A and B pooled, 204 spacecraft, per wing in 153, 3 flagged (a damping the data do
not hold away from 0; 2 before): inertia_xx 0.18%, coverage 98.5% (N = 201, range 92.0-98.0%; A
alone 100% of 103, above its range 90.3-99.0%: slightly wide); per-wing hinge stiffness 0.47%
(largest 1.8%), coverage 96.3% (N = 300, range 92.3-97.3%; before 91.8% with the fits then
flagged, 93.0% scored as here); per-wing damping 93.7% (before 87.3%, 88.4% scored as here,
85.8% where the wings are apart), 93.9% where the wings overlap (49 draws), 93.6% where apart
(101), a miss in 11 of 150 draws (7.3%; before 19 of 151, 8 of them a damping driven to 0 with
sd 0, unflagged); damping ratio median |error| 2.3%, RMS 9.3% (before 35%, 19% scored as here),
4.7% of wings beyond 25% (before 8.3%), 0.3% beyond 50% (3.3%); common hinge inertia 0.39%,
96.0%; tied fits of unequal wings (51, range 88.2-100%): damping covers the effective value in
94.1%, the mean in 72.5%, stiffness 96.1% either way. On 63 campaigns of the present code (A
and B draws 0-31): per-wing stiffness and damping coverage 97.3% each (N = 112, range
91.1-98.2%), inertia_xx 96.8% (N = 63), damping ratio RMS 6.6%. CPU time grey-box / ARMAX of
the campaign's orders, last stop's campaigns: median 1.97 (default), 1.42 (dispersed); 90th
percentiles 3.54 and 4.95, all of it from campaigns whose ARMAX is of order <= 8 (fitted in
about 0.05-0.09 s; the grey-box costs 0.27 s median, 0.59 s 90th percentile, whatever the
order): there 90th percentiles 3.69 (default) and 7.17 (dispersed), above order 8 1.44 and
2.06. On the Exudyn plant at the default 2 substeps (``--plant exudyn-2 --populations default
--seeds 40``, an earlier stop's code): inertia_xx 95.0%, stiffness 94.7%, damping 94.7%, hinge
inertia 92.5% (range 87.5-100%); raising the substeps to 5 or 10 moved no z-score of three
seeds by more than 0.1.
"""

from __future__ import annotations

import argparse
import json
import math
import pickle
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats
from threadpoolctl import threadpool_limits

from gyro import Gyro
from identification import Experiment, fit_armax, run_campaign
from runs.campaign import simulated_experimenter
from runs.experimenters.truth import sampled_output
from runs.physical import identify_physical, physical_rows, physical_truth, result_truth
from runs.study import StudyConfig
from runs.trade.paths import apply_values
from runs.trade.spec import load_spec
from spacecraft import linear_model

POPULATIONS = {"A": "stiffness_sigma_0.1.toml", "B": "stiffness_sigma_0.3.toml"}
"""Dispersed population name -> its trade spec in benchmarks/populations/ (the structure
benchmark's: each wing's stiffness lognormal on its own, damping ratio 0.3-5 %, panel mass,
span, bus mass, gyro noise and wheel torque limit drawn)."""


def population_study(population: str, seed: int) -> StudyConfig:
    """The study of one run: the default spacecraft, or draw ``seed`` of a population (the
    same draw whatever the number of seeds), with ``run.seed = seed``."""
    study = StudyConfig.from_dict({"run": {"seed": seed}})
    if population == "default":
        return study
    spec = load_spec(Path(__file__).parent / "populations" / POPULATIONS[population])
    spec = replace(spec, samples=seed + 1)
    point = spec.points()[seed]
    return apply_values(replace(spec.study, run=replace(spec.study.run, seed=seed)),
                        point.values)


class LinearSpacecraft:
    """The truth model as experimenter: the linearised plant read exactly through the gyro's
    filter and accumulation (:func:`runs.experimenters.truth.sampled_output`) plus the gyro's
    noise (its noise, bias instability and quantisation of a still sensor), seeded per
    iteration like the simulated spacecraft.  It isolates the estimator's calibration from
    the simulator's own integration error."""

    def __init__(self, study: StudyConfig):
        self.study = study
        self.plant = linear_model(study.spacecraft)

    def run(self, excitation: Any) -> Experiment:
        iteration = int(excitation.metadata.get("iteration", 0))
        return Experiment(excitation.u, self.output(excitation.u, [iteration]),
                          self.study.spacecraft.control_period,
                          name=f"{iteration:02d} {excitation.kind}")

    def output(self, u: np.ndarray, stream: list[int]) -> np.ndarray:
        """The gyro's delta angles for the torques ``u``, the noise seeded on ``[run.seed, 7,
        *stream]`` (an experiment's own noise: ``stream = [iteration]``)."""
        config, period = self.study.spacecraft, self.study.spacecraft.control_period
        gyro = Gyro(self.study.gyro, np.random.default_rng([self.study.run.seed, 7, *stream]))
        still = np.zeros(((len(u) + 1) * config.substeps, 3))
        noise = gyro.measure(still, period / config.substeps).delta_angle[: len(u), 0]
        return sampled_output(self.plant, self.study.gyro, period, u) + noise


def campaign(plant: str, population: str, seed: int, store: Path | None
             ) -> tuple[StudyConfig, list[Experiment], Any]:
    """The study, the campaign's experiments and its black-box model for one run; with
    ``store`` a folder, read from (or written to) ``<plant>-<population>-<seed>.pkl`` there,
    so the grey-box stage can be rerun without the campaigns (clear it after a change of the
    campaign or plant code)."""
    study = population_study(population, seed)
    if plant.startswith("exudyn-"):
        study = study.with_value("spacecraft.substeps", int(plant.split("-")[1]))
    path = None if store is None else store / f"{plant}-{population}-{seed}.pkl"
    if path is not None and path.exists():
        record = pickle.loads(path.read_bytes())
        return study, record["experiments"], record["model"]
    experimenter = (LinearSpacecraft(study) if plant == "linear"
                    else simulated_experimenter(study))
    result = run_campaign(experimenter, study.campaign_settings())
    if path is not None:
        partial = path.with_suffix(".part")
        partial.write_bytes(pickle.dumps({"experiments": list(result.experiments),
                                          "model": result.model}))
        partial.replace(path)
    return study, list(result.experiments), result.model


def one_run(arguments: tuple[str, str, int, Path | None, int]) -> dict[str, Any]:
    """Campaign, grey-box identification and timed ARMAX fits for one plant, population and
    seed (CPU seconds of this process, one BLAS thread); with ``repeat`` > 0 the grey-box
    stage alone on the campaign's inputs with a fresh gyro noise (:func:`renoised`)."""
    plant, population, seed, store, repeat = arguments
    with threadpool_limits(limits=1):
        study, data, black_box = campaign(plant, population, seed, store)
        if repeat:
            data = renoised(study, data, repeat)
        started = time.process_time()
        physical = identify_physical(data, black_box, study.spacecraft, study.gyro,
                                     study.identification.band_hz)
        grey_seconds = time.process_time() - started
        times = {"grey_seconds": grey_seconds}
        if not repeat:
            started = time.process_time()
            fit_armax(data, black_box.na, black_box.nb, black_box.nc, black_box.nk)
            times["armax_seconds"] = time.process_time() - started
            started = time.process_time()
            fit_armax(data, 8, 8, 8, 1)
            times["armax8_seconds"] = time.process_time() - started
        truth = result_truth(physical, data, study.spacecraft, study.gyro)
        rows, warnings = physical_rows(physical, truth)
        rows += [_damping_ratio(row["name"].rsplit(".", 1)[0], rows, truth)  # of each wing
                 for row in rows if row["name"].endswith("hinge_damping")]
        fit = physical.model
        return {"plant": plant, "population": population, "seed": seed, "repeat": repeat,
                "rows": rows, "panel_truth": physical_truth(study.spacecraft, "panels"),
                "adequacy": [fit.discrete.n_samples * math.log(fit.discrete.loss
                                                               / black_box.loss),
                             black_box.parameter_covariance.shape[0],
                             len(fit.names) - len(fit.fixed)],
                "tied": physical.tied, "order": physical.order, "score": physical.score,
                "split_statistic": physical.split_statistic,
                "warnings": warnings, **times,
                "armax_orders": [black_box.na, black_box.nb, black_box.nc, black_box.nk]}


def renoised(study: StudyConfig, data: list[Experiment], repeat: int) -> list[Experiment]:
    """The campaign's experiments with the same torques and a fresh gyro noise (seeded on
    ``[run.seed, 7, index, repeat]``, the plant read exactly as :class:`LinearSpacecraft`
    reads it): the calibration of the grey-box stage on the same inputs, ``repeat`` times
    as many fits as campaigns."""
    spacecraft = LinearSpacecraft(study)
    return [Experiment(e.u, spacecraft.output(e.u, [index, repeat]), e.dt, name=e.name)
            for index, e in enumerate(data)]


def _damping_ratio(prefix: str, rows: list[dict[str, Any]], truth: dict[str, float]
                   ) -> dict[str, Any]:
    """The damping ratio ``c / (2 sqrt(k I))`` of one wing (or ``*``), estimated and true."""
    by_name = {r["name"]: r["value"] for r in rows}

    def part(values: dict[str, float], name: str) -> float | None:
        own = f"{prefix}.hinge_{name}"
        return values.get(own, values.get(f"spacecraft.panels[*].hinge_{name}"))

    def ratio(values: dict[str, float]) -> float | None:
        found = [part(values, name) for name in ("damping", "stiffness", "inertia")]
        return None if None in found else found[0] / (2.0 * math.sqrt(found[1] * found[2]))

    return {"name": f"{prefix}.damping_ratio", "value": ratio(by_name), "sd": None, "unit": "-",
            "truth": ratio(truth)}


def _pooled_name(name: str) -> str | None:
    """The per-wing name with its index replaced by ``i`` (``panels[0]`` and ``[1]`` pooled)."""
    if "panels[" not in name or "panels[*]" in name:
        return None
    head, tail = name.split("panels[", 1)
    return f"{head}panels[i]{tail.split(']', 1)[1]}"


def _line(name: str, scored: list[dict[str, Any]]) -> str:
    errors = np.array([row["value"] / row["truth"] - 1.0 for row in scored])
    n = len(scored)
    line = (f"{name:<42} {n:>4} {100 * np.sqrt(np.mean(errors**2)):>16.3f}% "
            f"{100 * np.max(np.abs(errors)):>9.2f}%")
    if scored[0]["sd"] is not None:
        covered = sum(abs(row["value"] - row["truth"]) <= 1.959964 * row["sd"]
                      for row in scored)
        low = stats.binom.ppf(0.025, n, 0.95) / n
        high = stats.binom.isf(0.025, n, 0.95) / n
        line += f" {100 * covered / n:>12.1f}% {100 * low:>9.1f}-{100 * high:.1f}%"
    return line


def _wing(run: dict[str, Any], index: int) -> dict[str, dict[str, Any]]:
    """One per-wing row set of a run: part -> row (``inertia`` the common one if shared)."""
    rows = {row["name"]: row for row in run["rows"]}
    return {part: rows.get(f"spacecraft.panels[{index}].hinge_{part}",
                           rows.get(f"spacecraft.panels[*].hinge_{part}"))
            for part in ("inertia", "stiffness", "damping")}


def _separation(run: dict[str, Any]) -> float:
    """The true wings' clamped-frequency separation over their mean half-power bandwidth,
    ``|w_1 - w_0| / (z_0 w_0 + z_1 w_1)`` (below about 1 the two wing modes overlap)."""
    modes = []
    for index in range(2):
        wing = {part: row["truth"] for part, row in _wing(run, index).items()}
        omega = math.sqrt(wing["stiffness"] / wing["inertia"])
        modes.append((omega, wing["damping"] / (2.0 * wing["inertia"] * omega)))
    return abs(modes[1][0] - modes[0][0]) / (modes[0][0] * modes[0][1] + modes[1][0] * modes[1][1])


def _covered(row: dict[str, Any], truth: float | None = None) -> bool:
    truth = row["truth"] if truth is None else truth
    return abs(row["value"] - truth) <= 1.959964 * row["sd"]


def _band(n: int) -> str:
    low, high = (stats.binom.ppf(q, n, 0.95) / n for q in (0.025, 0.975))
    return f"{100 * low:.1f}-{100 * high:.1f} %"


def _flagged(run: dict[str, Any]) -> bool:
    """Whether a run's fit is flagged (its rows are then not estimates)."""
    return any(row.get("flag") == "check" for row in run["rows"])


def _unequal(truth: dict[str, float]) -> bool:
    """Whether the panels' true hinges differ (``truth`` in panel order)."""
    return len({tuple(truth[f"spacecraft.panels[{i}].hinge_{part}"]
                      for part in ("stiffness", "damping")) for i in range(2)}) > 1


def _diagnostics(chosen: list[dict[str, Any]]) -> list[str]:
    """Per-wing damping by the wings' separation, draws with a miss, tied fits of unequal
    wings against their effective value and the wings' mean, the adequacy check, and the
    time ratio by the ARMAX order."""
    lines = []
    estimates = [r for r in chosen if not _flagged(r)]
    split = [r for r in estimates if not r["tied"] and len(r["rows"]) > 4]
    for name, keep in (("overlapping (separation / bandwidth < 1.5)", lambda x: x < 1.5),
                       ("apart (>= 1.5)", lambda x: x >= 1.5)):
        group = [r for r in split if keep(_separation(r))]
        hits = [_covered(_wing(r, i)["damping"]) for r in group for i in range(2)]
        if hits:
            lines.append(f"  per-wing damping, wings {name}: {len(group)} draws, coverage "
                         f"{100 * np.mean(hits):.1f} % (band for N = {len(hits)}: "
                         f"{_band(len(hits))})")
    missed = sum(not all(_covered(_wing(r, i)["damping"]) for i in range(2)) for r in split)
    if split:
        lines.append(f"  draws with a wing's damping outside its interval: {missed} of "
                     f"{len(split)} ({100 * missed / len(split):.1f} %; 5 % if the two "
                     "errors are fully correlated, 9.75 % if independent)")
    unequal = [r for r in estimates if r["tied"] and "panel_truth" in r
               and _unequal(r["panel_truth"])]
    if unequal:
        parts = []
        for part in ("stiffness", "damping"):
            name = f"spacecraft.panels[*].hinge_{part}"
            rows = [next(row for row in r["rows"] if row["name"] == name) for r in unequal]
            means = [r["panel_truth"][name] for r in unequal]
            effective = np.mean([_covered(row) for row in rows])
            mean = np.mean([_covered(row, m) for row, m in zip(rows, means, strict=True)])
            parts.append(f"{part} covers the effective value in {100 * effective:.1f} %, the "
                         f"mean in {100 * mean:.1f} %")
        lines.append(f"  tied fits of unequal wings ({len(unequal)}; band "
                     f"{_band(len(unequal))}): {'; '.join(parts)}")
    checked = [r["adequacy"] for r in chosen if "adequacy" in r]
    old = sum(stat > stats.chi2.isf(1e-3, max(black - grey, 1)) for stat, black, grey in checked)
    if checked:
        lines.append(f"  adequacy: black box better beyond the LR bound alone (the wave-4 rule) "
                     f"in {old} of {len(checked)}")
    for name, keep in (("<= 8", lambda n: n <= 8), ("> 8", lambda n: n > 8)):
        ratios = [r["grey_seconds"] / r["armax_seconds"] for r in chosen
                  if "armax_seconds" in r and keep(r["armax_orders"][0])]
        if ratios:
            lines.append(f"  time ratio, campaigns of ARMAX order {name}: {len(ratios)}, median "
                         f"{np.median(ratios):.2f}, 90th percentile "
                         f"{np.percentile(ratios, 90):.2f}")
    return lines


def table(runs: list[dict[str, Any]]) -> list[str]:
    """The printed table (module docstring): per population, and pooled over the dispersed
    ones (``A+B``); the campaigns' own data, then their re-noised copies (``--noise-repeats``)
    apart."""
    lines = []
    groups = sorted({(r["plant"], bool(r.get("repeat")), r["population"]) for r in runs})
    for plant, repeated in sorted({(plant, repeated) for plant, repeated, _ in groups}):
        dispersed = sorted({p for g, r, p in groups if (g, r) == (plant, repeated)
                            and p != "default"})
        if len(dispersed) > 1:
            groups.append((plant, repeated, "+".join(dispersed)))
    for plant, repeated, population in groups:
        chosen = [r for r in runs if r["plant"] == plant and bool(r.get("repeat")) == repeated
                  and r["population"] in population.split("+")]
        per_wing = sum(not r["tied"] for r in chosen)
        flagged = sum(_flagged(r) for r in chosen)
        what = ("fits on the campaigns' inputs with fresh gyro noise" if repeated
                else "seeds")
        lines += ["", f"{plant} plant, {population}: {len(chosen)} {what}; per-wing model in "
                      f"{per_wing}; flagged fits {flagged} (their rows are not estimates and "
                      "are left out of the scores)"]
        if not repeated:
            ratios = [r["grey_seconds"] / r["armax_seconds"] for r in chosen]
            ratios8 = [r["grey_seconds"] / r["armax8_seconds"] for r in chosen]
            lines.append(f"  CPU time grey-box / ARMAX of the campaign's orders: median "
                         f"{np.median(ratios):.2f}, 90th percentile "
                         f"{np.percentile(ratios, 90):.2f}; / ARMAX(8): median "
                         f"{np.median(ratios8):.2f}, 90th percentile "
                         f"{np.percentile(ratios8, 90):.2f}")
        lines.append(f"{'parameter':<42} {'N':>4} {'rel. err 1 sigma':>17} {'max |err|':>10} "
                     f"{'95% coverage':>13} {'binomial 95% range':>19}")
        rows = [row for r in chosen if not _flagged(r) for row in r["rows"]
                if row["truth"] is not None and row["value"] is not None]
        names = sorted({row["name"] for row in rows})
        pooled = sorted({_pooled_name(name) for name in names} - {None})
        for name in names:
            lines.append(_line(name, [row for row in rows if row["name"] == name]))
        for name in pooled:
            lines.append(_line(name, [row for row in rows if _pooled_name(row["name"]) == name]))
        lines += _diagnostics(chosen)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--populations", default="default,A,B")
    parser.add_argument("--plant", default="linear", help="linear (the truth model read "
                        "exactly by the gyro, plus gyro noise) or exudyn-S (the simulator, S "
                        "integration steps per control period; the default study has 2)")
    parser.add_argument("--log", type=Path, help="also append each run as a JSON line here "
                        "(a partial table can then be printed with --table)")
    parser.add_argument("--table", type=Path, help="print the table of a --log file and exit")
    parser.add_argument("--campaigns", type=Path, help="folder of the campaigns' records: "
                        "read where present, written where not (rerun the grey-box stage "
                        "alone; clear it after a change of the campaign or plant code)")
    parser.add_argument("--only-stored", action="store_true", help="with --campaigns: only "
                        "the seeds whose campaign records are stored there")
    parser.add_argument("--noise-repeats", type=int, default=0, help="linear plant: also fit "
                        "each campaign's inputs this many times with a fresh gyro noise "
                        "(the grey-box stage's calibration on the same inputs, its own table)")
    args = parser.parse_args()
    if args.noise_repeats < 0 or (args.noise_repeats and args.plant != "linear"):
        parser.exit(2, "physical.py: error: --noise-repeats must be >= 0, and needs "
                       "--plant linear\n")
    if args.table is not None:
        runs = [json.loads(line) for line in args.table.read_text().splitlines() if line]
        print("\n".join(table(runs)))
        return
    if args.campaigns is not None:
        args.campaigns.mkdir(parents=True, exist_ok=True)
    jobs = [(args.plant, population, seed, args.campaigns) for seed in range(args.seeds)
            for population in args.populations.split(",")]
    if args.only_stored:
        jobs = [job for job in jobs if args.campaigns is not None
                and (args.campaigns / f"{job[0]}-{job[1]}-{job[2]}.pkl").exists()]
    jobs = [(*job, repeat) for job in jobs for repeat in range(args.noise_repeats + 1)]
    started = time.perf_counter()
    runs = []
    with ProcessPoolExecutor(max(args.workers, 1)) as pool:
        for run in pool.map(one_run, jobs):
            runs.append(run)
            if args.log is not None:
                with args.log.open("a") as log:
                    log.write(json.dumps(run) + "\n")
    print("\n".join(table(runs)))
    print(f"\n{len(jobs)} campaigns in {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
