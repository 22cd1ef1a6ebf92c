"""Monte Carlo of the physical parameters: the default spacecraft and the dispersed populations.

``python benchmarks/physical.py [--seeds N] [--workers W] [--plant linear|exudyn-S]
[--populations default,A,B (NAME*R: R times the rate, NAME:x: no rigid axes)] [--axes x|xyz]
[--campaigns DIR [--only-stored]]
[--noise-repeats R] [--log FILE] [--table FILE]``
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

``--axes xyz`` (the default) also runs, on the same draw, the y and z campaigns of ``[run]
axes = ["y", "z"]`` and the inertia fit of their three-axis records with ``P_xx`` held at this
seed's grey-box ``inertia_xx`` and its sd (:func:`runs.axes.rigid_inertia_rows`, what a
three-axis run does), and prints ``inertia_yy``, ``inertia_zz`` and the products in
``benchmarks/inertia.py``'s table (rms error, z-score mean and sd, coverage with its binomial
band; flagged fits left out).  The rigid axes always fly on the Exudyn plant (``--plant
exudyn-S``'s substeps, else the study's 2): the linear truth model is linearised about rest,
so it has neither the x wheel's bias momentum (which makes y and z a gyroscopic pair at
0.0087 Hz) nor the off-axis gyro responses the products need; its y model is one state.  The
records are those ``run_study`` stores (bit for bit).  ``--axes x`` leaves them out.

Scored are the rows of unflagged fits (a flagged fit's rows are not estimates: counted, left
out); a tied fit of unequal wings is scored against its effective values
(:func:`runs.physical.effective_tied_truth`, what that fit estimates), and against the mean
for comparison.  Also printed: per-wing damping coverage by the true wings' separation over
their mean half-power bandwidth (below about 1 the modes overlap and their two dampings are
about -0.98 correlated, so misses come in opposite-sign pairs and the binomial range of N
wing values is too narrow: the draws with a miss are shown too, 5 % expected if the pair is
fully correlated, 9.75 % if independent), how often the black box alone beat the grey-box
by more than the likelihood-ratio bound, and the time ratio by the campaign's ARMAX order.

Measured (linear plant, one worker), wave 6: 113 campaigns of b44d6cc's campaign code (default
seeds 0-37, A 0-37, B 0-36; kept with ``--campaigns``, the grey-box stage rerun with
``--only-stored``; before = b44d6cc's grey-box stage, logged as the campaigns were made beside
other work, load about 3 per core; after = the present code on the same records, load about
2). The same model choice in all 112 logged both ways; the 111 fits unflagged before move by
at most 0.021 sd (median 1e-4 sd); A draw 31 is flagged both ways. CPU time grey-box / ARMAX
of the campaign's orders, before -> after: default (N = 38) median 1.91 -> 1.06, 90th
percentile 3.26 -> 1.73; A (37) 3.39 -> 1.88, 9.42 -> 5.63; B (37) 0.81 -> 0.61, 4.29 -> 3.38;
A+B 1.55 -> 1.05, 7.52 -> 4.75. The dispersed excess is the campaigns whose ARMAX is of order
<= 8 (24 of 74, fitted in 0.04-0.09 s, where the grey-box stage makes a tied fit, the score
and a per-wing fit): median 6.42 -> 3.71, 90th 12.85 -> 8.47; above order 8 the 90th is 1.68.
Back to back on the first 20 of them (same load, without the predictor's basis memo): median
1.58 -> 0.96, 90th percentile 2.85 -> 1.92. After, N = 38 default (range 86.8-100%), tied
in all, none flagged: inertia_xx 0.042% (1 sigma), coverage 94.7%; hinge stiffness 0.069%,
94.7%; damping 0.068%, 97.4%; hinge inertia 0.097%, 94.7%; damping ratio 0.032%. A: inertia_xx
0.31%, 94.6% (N = 37, 86.5-100%); per-wing stiffness 0.56%, 95.0%, damping 100% (N = 60,
88.3-100%), damping ratio RMS 10.2%. B: inertia_xx 0.22%, 91.9% (N = 37); per-wing stiffness
0.43%, 94.3%, damping 92.9% (N = 70, 90.0-100%), damping ratio RMS 6.1%. A+B: inertia_xx
0.27%, 93.2% (N = 74, 89.2-98.6%; z RMS 1.01, A 0.92, B 1.09); per-wing stiffness 0.49%
(largest 2.0%), 94.6%, damping 96.2% (N = 130, 90.8-98.5%), damping ratio RMS 8.2%, a damping
miss in 3 of 65 draws; common hinge inertia 0.64%, 94.6%; 1 flagged fit; tied fits of unequal
wings 9 (damping covers the effective value in 88.9%). Last stop's inertia_xx over-coverage
(98.5%, A 100% of 103, on campaigns made before the confirmation dwell) is not seen on these.
Earlier, on the last stop's 404 campaigns (the code of that stop): default inertia_xx 0.029%,
93.0%; A+B inertia_xx 0.18%, 98.5%, per-wing stiffness 0.47%, 96.3% (N = 300), damping 93.7%,
damping ratio RMS 9.3%.
On the Exudyn plant at the default 2 substeps (``--plant exudyn-2 --populations default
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
from inertia import table as inertia_table  # benchmarks/inertia.py (run as a script)
from scipy import stats
from threadpoolctl import threadpool_limits

from gyro import Gyro
from identification import Experiment, fit_armax, run_campaign
from runs.axes import axis_plans, rigid_inertia_rows
from runs.campaign import simulated_experimenter
from runs.experimenters.truth import sampled_output
from runs.inertia import RigidRecord
from runs.physical import identify_physical, physical_rows, physical_truth, result_truth
from runs.study import StudyConfig
from runs.trade.paths import apply_values
from runs.trade.spec import load_spec
from spacecraft import linear_model

POPULATIONS = {"A": "stiffness_sigma_0.1.toml", "B": "stiffness_sigma_0.3.toml"}
"""Dispersed population name -> its trade spec in benchmarks/populations/ (the structure
benchmark's: each wing's stiffness lognormal on its own, damping ratio 0.3-5 %, panel mass,
span, bus mass, gyro noise and wheel torque limit drawn)."""


def job_order(populations: str, seeds: int, axes: str = "xyz") -> list[tuple[str, int, bool]]:
    """The (population, seed, rigid) runs in the order they are made: seeds ``0 .. seeds-1``
    of every population interleaved, a population written ``NAME*R`` at R times the others'
    rate (a run stopped at any point holds about R times as many of its seeds), ``NAME:x``
    without the rigid axes whatever ``axes`` says.

    Examples
    --------
    >>> job_order("default*2,A:x", 3)  # doctest: +NORMALIZE_WHITESPACE
    [('default', 0, True), ('A', 0, False), ('default', 1, True), ('default', 2, True),
     ('A', 1, False), ('A', 2, False)]
    """
    runs = []
    for position, entry in enumerate(populations.split(",")):
        entry, _, only = entry.partition(":")
        name, _, rate = entry.partition("*")
        rigid = axes == "xyz" and only != "x"
        runs += [(seed / float(rate or 1), position, name, seed, rigid) for seed in range(seeds)]
    return [(name, seed, rigid) for *_, name, seed, rigid in sorted(runs)]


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


def rigid_campaigns(plant: str, population: str, seed: int, store: Path | None
                    ) -> dict[str, Any]:
    """The y and z campaigns of one run on the Exudyn plant (``plant``'s substeps, or the
    study's for the linear one, whose truth is linearised about rest and has neither the x
    wheel's gyroscopic pair nor three gyro axes): each rigid axis's three-axis records
    (:class:`runs.inertia.RigidRecord`) and its stop reason and experiment count, as
    ``run_study`` runs them for ``[run] axes = ["y", "z"]``; stored as
    ``<plant>-<population>-<seed>-yz.pkl`` beside the x campaign's."""
    study = population_study(population, seed).with_value("run.axes", ["y", "z"])
    if plant.startswith("exudyn-"):
        study = study.with_value("spacecraft.substeps", int(plant.split("-")[1]))
    path = None if store is None else store / f"{plant}-{population}-{seed}-yz.pkl"
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    found: dict[str, Any] = {"records": [], "stops": []}
    for plan in axis_plans(study, "unused"):
        experimenter = simulated_experimenter(study, plan.name)
        result = run_campaign(experimenter, plan.settings,
                              on_experiment=_keeper(experimenter, found["records"]))
        found["stops"].append((result.stop_reason, len(result.iterations)))
    if path is not None:
        partial = path.with_suffix(".part")
        partial.write_bytes(pickle.dumps(found))
        partial.replace(path)
    return found


def _keeper(experimenter: Any, records: list[RigidRecord]):
    """The campaign's ``on_experiment``: keep each new experiment's three-axis record."""
    def keep(*_: Any) -> None:
        axes = experimenter.last_axes
        records.append(RigidRecord(axes["delta_angle"], axes["applied_torque"],
                                   axes["wheel_momentum"]))
    return keep


def one_run(arguments: tuple[str, str, int, Path | None, bool, int]) -> dict[str, Any]:
    """Campaign, grey-box identification and timed ARMAX fits for one plant, population and
    seed (CPU seconds of this process, one BLAS thread); with ``rigid`` the y and z campaigns
    (:func:`rigid_campaigns`) and the inertia fit with ``P_xx`` held at the grey-box
    ``inertia_xx`` (:func:`runs.axes.rigid_inertia_rows`); with ``repeat`` > 0 the grey-box
    stage alone on the campaign's inputs with a fresh gyro noise (:func:`renoised`)."""
    plant, population, seed, store, rigid, repeat = arguments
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
        rigid_part = {}
        if rigid and not repeat:
            found = rigid_campaigns(plant, population, seed, store)
            inertia, notes = rigid_inertia_rows(study, found["records"], {1, 2}, True, rows)
            rigid_part = {"inertia_rows": inertia, "inertia_warnings": notes,
                          "rigid_stops": found["stops"]}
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
                "warnings": warnings, **times, **rigid_part,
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
        lines += _rigid_lines(chosen)
    return lines


def _rigid_lines(chosen: list[dict[str, Any]]) -> list[str]:
    """The rigid axes' inertia (``--axes xyz``) of the runs whose fit is unflagged, in
    :func:`inertia.table`'s columns, and how their campaigns stopped."""
    rigid = [r for r in chosen if "inertia_rows" in r]
    paired = {"A", "B"} <= {r["population"] for r in rigid}
    if paired:  # B draws A's spacecraft but for the hinges, which y and z do not see
        rigid = [r for r in rigid if r["population"] != "B"]
    if not rigid:
        return []
    kept = [r for r in rigid if all(row["flag"] == "ok" for row in r["inertia_rows"])]
    stops = [stop for r in rigid for stop in r["rigid_stops"]]
    counts = np.array([count for _, count in stops])
    which = "; A's only: B's draws are A's but for the hinges" if paired else ""
    lines = [f"  rigid axes y, z (Exudyn plant{which}): {len(rigid)} seeds, inertia fit flagged in "
             f"{len(rigid) - len(kept)} (left out); campaigns stopped on the threshold "
             f"{sum(reason == 'threshold' for reason, _ in stops)} of {len(stops)}, "
             f"experiments per axis mean {counts.mean():.2f}, max {counts.max()}"]
    if kept:
        draws = [{row["name"]: (row["value"], row["sd"], row["truth"])
                  for row in r["inertia_rows"]} for r in kept]
        lines += [f"  {line}" for line in inertia_table(draws)]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--populations", default="default,A,B", help="comma-separated; "
                        "'NAME*R' runs that population's seeds R times as fast as the others "
                        "(the jobs interleaved, so a run stopped early is balanced); 'NAME:x' "
                        "leaves its rigid axes out")
    parser.add_argument("--plant", default="linear", help="linear (the truth model read "
                        "exactly by the gyro, plus gyro noise) or exudyn-S (the simulator, S "
                        "integration steps per control period; the default study has 2)")
    parser.add_argument("--log", type=Path, help="also append each run as a JSON line here "
                        "(a partial table can then be printed with --table); the runs it "
                        "already holds are not made again (a stopped run resumes)")
    parser.add_argument("--table", type=Path, help="print the table of a --log file and exit")
    parser.add_argument("--campaigns", type=Path, help="folder of the campaigns' records: "
                        "read where present, written where not (rerun the grey-box stage "
                        "alone; clear it after a change of the campaign or plant code)")
    parser.add_argument("--only-stored", action="store_true", help="with --campaigns: only "
                        "the seeds whose campaign records are stored there")
    parser.add_argument("--axes", choices=("x", "xyz"), default="xyz", help="xyz: also the "
                        "rigid y and z campaigns (Exudyn plant) and the inertia fit, per seed")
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
    jobs = [(args.plant, population, seed, args.campaigns, rigid)
            for population, seed, rigid in job_order(args.populations, args.seeds, args.axes)]
    if args.only_stored:
        jobs = [job for job in jobs if args.campaigns is not None and all(
            (args.campaigns / f"{job[0]}-{job[1]}-{job[2]}{tail}.pkl").exists()
            for tail in ("", "-yz")[:1 + job[4]])]
    jobs = [(*job, repeat) for job in jobs for repeat in range(args.noise_repeats + 1)]
    runs = []
    if args.log is not None and args.log.exists():  # resume: what the log holds stands
        runs = [json.loads(line) for line in args.log.read_text().splitlines() if line]
        done = {(r["plant"], r["population"], r["seed"], r["repeat"]) for r in runs}
        jobs = [job for job in jobs if (*job[:3], job[5]) not in done]
    started = time.perf_counter()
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
