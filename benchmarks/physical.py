"""Monte Carlo of the physical parameters: the default spacecraft and the dispersed populations.

``python benchmarks/physical.py [--seeds N] [--workers W] [--plant linear|exudyn-S]
[--populations default,A,B (NAME*R: R times the rate, NAME:x: no rigid axes, NAME@N: a
campaign that cannot stop on its data, N iterations)] [--axes x|xyz]
[--campaigns DIR [--only-stored]] [--noise-repeats R] [--departure] [--log FILE]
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
as many fits as campaigns at the cost of the grey-box stage and of the campaign model's
structure fitted again to each such copy (its start and adequacy yardstick; a campaign costs
some 15 s of CPU), printed in its own table.  Those fits share
each draw's spacecraft and inputs, so their coverage is conditional on the campaigns and its
binomial range holds only if the draws do not differ in calibration.

Scoring respects what the data identify.  Mirror-image wings (one known mass and geometry)
cannot be told apart by the roll rate, so their per-wing rows are ranks in clamped frequency,
scored against the truth ranked the same way (the label-invariant quantities: the lower- and
the higher-frequency wing); a tied fit's ``*`` rows are scored against the study's values
(its truth column, below); the per-wing rows of both ranks are also pooled
(``panels[i]``).  Printed per population (and pooled, ``A+B``) and parameter: the 1-sigma
relative error (RMS of value/truth - 1), the largest, and the coverage of ``value +- 1.96 sd``
with the central 95 % range of Binomial(N, 0.95)/N and the sd of the z-scores ``(value -
truth) / sd``; the damping ratio ``c / (2 sqrt(k I))``
(no sd); how often the per-wing model was chosen and fits were flagged; the grey-box / ARMAX
time ratios.  Every run is seeded, so the table is reproducible.

The plant: ``linear`` (default) is the truth model itself read exactly by the gyro, with the
gyro's noise; ``exudyn-S`` the Exudyn simulator with S integration steps per control period.
``--departure`` (Exudyn plant) also fits every campaign with the plant's departure from the
linear truth taken out of its records (:func:`without_departure`: the same inputs and gyro
noise, the linear truth's response) and prints how far that moves each value, in its sd.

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

Measured, wave 11 (the same 400 stored campaigns, the grey-box stage of d6250f5: the
per-wing fit made straight from the black box's wing zeros when it resolves one per wing,
kept on the Wald test at ten times the likelihood-ratio bound): the values are those of wave
10 below (every move under 0.006 sd) but in six draws, A 97 and B 69, 145, 157, 197, 198,
flagged in wave 10 and now unflagged per-wing fits, every value within 2.03 sd of the
truth.  Flagged x fits: A 3 (50, 109, 114), B 4 (97, 109, 119, 120), all on the tied path.
The direct fit stood in 91 of A's draws and 154 of B's.  Table, where it differs from wave
10's: A per-wing N = 148, stiffness [0] / [1] 98.0 / 98.6 % (z sd 0.88 / 0.89), damping
95.9 / 95.3 %, inertia_xx 94.4 % of 197 (z sd 1.01); B per-wing N = 186, stiffness 95.2 /
94.6 % (1.02 / 1.01), damping 94.1 / 94.6 %, inertia_xx 95.4 % of 196.  CPU time
grey-box / ARMAX(8), median / 90th percentile: A 1.00 / 2.29, B 0.67 / 2.07 (against the
campaign's orders A 0.70 / 2.57, B 0.20 / 1.80), within the 3x target; summed over the
population 2.04 (A) and 2.38 (B); above 3x in 4.0 % (A) and 5.5 % (B) of draws, at most 26x
and 43x: draws whose direct fit does not settle and that take the tied path with its
restarts (A 109, B 119, both flagged, are the slowest).  The default's 200 stored campaigns
give the wave-7 rows bit for bit, 0.86 / 1.27.

A's stiffness over-covers on the campaigns' own records; two checks of the fit's covariance
do not (both made with 7b81bbf's benchmark, the same grey-box code).  ``--noise-repeats`` on A (207
fits, one per draw and 7 second repeats, each with its own black box): per-wing stiffness
covers 95.6 / 93.7 % of 158 (z sd
1.04 / 1.01; pooled 94.6 % of 316, range 92.4-97.2 %), inertia_xx 94.1 % of 204, damping
93.7 / 94.3 % (z sd 1.43 / 1.40: a few lightly damped wings that these inputs, designed for
another noise realisation, leave poorly determined, up to 385 % off within their wide
intervals).  And A's campaigns made unable to stop on their data (``--populations A@4:x``:
``identification`` ``threshold_db = -100``, ``adaptive_duration = false``, ``confirm_modes =
false``, ``max_iterations = 4``): stiffness 93.1 / 91.1 % of 101 (range 90.1-99.0 %, z sd
0.95 / 1.10; pooled 92.1 % of 202, range 91.6-97.5 %), damping 96.0 / 95.0 %, inertia_xx
95.9 % of 196.  Paired on the 143 draws fitted per wing both on the campaign's records and
on their fresh-noise copy, the mean squared z-score of the stiffness is 0.77 against 1.07
(Wilcoxon p 0.016; McNemar on the stiffer wing's coverage, 141 against 133 of 143, p 0.04).
The one difference is that the campaign's decisions (designs, durations, stop) depended on
its own noise: what excess there is goes with that dependence, not with the covariance;
most likely with the stop, which waits for the fresh-data check (the previous model predicting the
new record within its error) and so favours records on which the estimate is already good.
B, whose wings are further apart, does not show it.  But A's seeds 200-324 (``--seeds 400
--populations A:x``, stopped at 325; their campaigns made on the same code) cover 93.7 /
96.8 % of 95 (z sd 1.01), and all 325 draws 96.3 / 97.9 % of 243 (range 92.2-97.5 %), pooled
97.1 % of 486 (range 93.0-96.9 %): the next 125 draws did not repeat the first 200's excess,
and what is left is a little conservative, the stiffer wing one draw above its range.

Measured, wave 10 (campaigns of the final campaign code, unchanged since 5c799c6: in-band
fresh check, 12 iterations; the grey-box stage of 60a36ea on all of them; x on the linear
plant, y and z on Exudyn at 2 substeps; ``--seeds 200 --populations A,B:x --axes xyz
--campaigns DIR``): N = 200 A, 200 B (B draw 178's grey-box stage on the commit after
60a36ea: its joint tied search met a point the model could not be sampled at, which lost
the draw on 60a36ea; the output-error stage is now the fallback).  Flagged x fits: A 4
(seeds 50, 97, 109, 114), B 9 (69, 97, 109, 119, 120, 145, 157, 197, 198): per-wing fits
with a damping driven to 0 or a hinge inertia at its bound, or tied fits the black box
beats; their rows (and A's inertia rows, ``P_xx`` held at the flagged ``inertia_xx``) are
left out.  Binomial 95 % ranges: N = 196 91.8-98.0 %, 191 91.6-97.9 %, 181 91.7-97.8 %,
147 91.2-98.0 %.

    population  parameter (1 sigma rel. error, largest)     coverage      N   z sd
    A           inertia_xx 0.248 % (1.65 %)                  94.9 %      196  1.00
                inertia_yy 0.108 %, inertia_zz 0.283 %       96.4 / 96.9 %  196  0.92 / 0.97
                products xy / xz / yz (rms, kg m^2)
                1.2e-3 / 3.6e-3 / 1.0e-3                     96.4 / 95.4 / 95.4 %
                per-wing stiffness [0] / [1] 0.41 / 0.39 %   98.0 / 98.6 %  147  0.88 / 0.89
                per-wing damping [0] / [1] 6.7 / 9.4 %       95.9 / 95.2 %  147
                damping ratio rms 8.2 %, 97.6 % within 25 % (largest 52 %)  294
                common hinge inertia 0.52 % (2.7 %)          95.9 %      196
    B           inertia_xx 0.201 % (1.03 %)                  95.8 %      191  0.98
                per-wing stiffness [0] / [1] 0.45 / 0.40 %   95.0 / 95.0 %  181  1.01 / 1.01
                per-wing damping [0] / [1] 4.2 / 5.5 %       93.9 / 94.5 %  181
                damping ratio rms 4.9 %, 98.6 % within 25 % (largest 29 %)  362
                common hinge inertia 0.44 % (2.1 %)          97.4 %      191

Every accuracy target holds.  Of the per-parameter rows one coverage is outside its binomial
range: A's ``panels[1].hinge_stiffness``, 145 of 147 (98.6 %), conservative, and its
``panels[0]`` is at the range's edge (98.0 %); A's pooled stiffness is 98.3 % of 294 (range
92.5-97.3 %).  The conservative sd is that of overlapping wings (separation under 1.5
half-power bandwidths: 83 draws, stiffness z sd 0.87, coverage 99.4 %; apart, 64 draws:
0.91, 96.9 %), where the per-wing likelihood is far from quadratic (it is flat to fourth
order at equal wings); B's overlapping wings miss the other way (40 draws: damping covers
83.8 % of 80, range 90.0-98.8 %; stiffness z sd 1.26, 90.0 %).  So the linearised covariance
of two overlapping wing modes is not calibrated, in either direction.  The rigid axes
stopped on the threshold in 393 of 400 campaigns (3.6 experiments per axis, at most 12).
CPU time grey-box / ARMAX, median / 90th percentile: against ARMAX(8) A 1.64 / 3.47, B 2.19
/ 8.06; against the campaign's orders A 0.96 / 3.00, B 0.84 / 3.60 (for an OE or BJ campaign
that is an "ARMAX" of na = 0, a cheap fit).  The tail is the per-wing fits of B's spread
wings: a tied fit that converges slowly (a wrong model there: 30 joint and 34 output-error
iterations on B draw 24), then a per-wing fit that ends flagged and its two restarts.  The
start of 60a36ea keeps both zeros of close wings (44 of the 285 campaigns stored before), so
those fits always try the per-wing model from them.  Of the 30 such draws that ran on both
starts, 28 kept their model choice (values within 2.2e-4 relative); A draw 109 went from an
unflagged per-wing fit to a flagged tied one (the per-wing search from the black box's zeros
ended far above the tied loss), and A draw 97 changed its choice too.  The default
spacecraft: its 200 stored wave-7 campaigns give, on 60a36ea, the wave-7 rows below bit for
bit.

Wave 9 (5c799c6, the start's former 3 % rule; stopped at B draw 52, which crashed the run):
N = 157 A, 52 B, the same accuracy, A's stiffer-wing stiffness 99.1 % of 112.

Measured, wave 7 (x on the linear plant, y and z on Exudyn at 2 substeps, one BLAS thread,
the machine shared; campaigns of fe20e6a's campaign code with the rigid axes' dwells pinned
at 60 s, c778fee; ``--seeds 200 --populations 'default*6,A,B:x' --axes xyz``, stopped at the
session's end): N = 200 default, 37 A, 37 B (B without rigid axes: its draws are A's but for
the hinges).  Binomial 95 % ranges: N = 200 92.0-98.0 %, N = 37 86.5-100 %, N = 74
89.2-98.6 %.  No fit flagged.

    population  parameter (1 sigma rel. error, largest)     coverage      N
    default     inertia_xx 0.040 % (0.13 %)                  95.0 %      200
                hinge stiffness* / damping* / inertia*
                0.066 / 0.069 / 0.094 %                      95.0 / 96.0 / 95.5 %
                damping ratio* 0.03 %                        -
                inertia_yy 0.032 %, inertia_zz 0.069 %       98.0 / 96.0 %  (z sd 0.90 / 0.97)
                products xy / xz / yz (rms, kg m^2)
                1.9e-4 / 3.8e-4 / 1.6e-4                     96.5 / 96.5 / 95.5 %
    A           inertia_xx 0.208 % (0.70 %)                  97.3 %       37
                inertia_yy 0.118 %, inertia_zz 0.328 %       94.6 / 91.9 %  (z sd 0.94 / 1.15)
                products 1.1e-3 / 3.2e-3 / 8.0e-4            94.6 / 94.6 / 100 %
    B           inertia_xx 0.164 % (0.66 %)                  94.6 %       37
    A+B         inertia_xx 0.187 % (0.70 %)                  95.9 %       74
                per-wing stiffness 0.43 % (2.46 %)           94.7 %      132
                per-wing damping 7.4 % (34 %)                95.5 %      132
                damping ratio rms 7.2 %, 97.1 % within 25 %  -           140
                common hinge inertia 0.46 % (2.1 %)          97.3 %       74

Per-wing model chosen in 30 of 37 A and 36 of 37 B draws; a per-wing damping miss in 3 of
66 draws.  A and B are paired draws (the same masses, gyro, seeds and noise streams, B's
stiffness scatter three times A's): their inertia_xx z-scores correlate 0.67 over the 37
seeds, so the A+B rows are not 74 independent draws and their binomial range is too narrow.
The rigid axes of 7 of A's 74 y/z campaigns ran to the iteration limit (the validated stop
failed; mean 4.0 experiments per axis, default 3.3, all 400 default ones stopped on the
threshold); their inertia rows are not flagged and are scored.  The targets of the issue are
met where measured (inertia_xx <= 0.3 %, yy / zz <= 0.5 %, stiffness <= 2 %, damping ratio
within 25 % in 97 %, coverage in its binomial range everywhere) but at N = 37 per dispersed
population, not 200.  CPU time grey-box / ARMAX of the campaign's orders: default median
0.94, 90th percentile 1.74; A 1.24, 3.06; B 0.52, 2.43; A+B 0.79, 2.71 (ARMAX order <= 8:
2.43, 4.17).

Grey-box speed on the same 113 stored campaigns of wave 6 (``--axes x --campaigns DIR
--only-stored``, before -> after the per-wing fit searched its dampings in their own units,
load 3-4): CPU time grey-box / ARMAX median / 90th percentile, default 0.97 / 1.57 -> 0.89 /
1.65, A+B 0.85 / 5.00 -> 0.73 / 2.90, dispersed campaigns of ARMAX order <= 8 (24) 2.99 /
7.82 -> 2.35 / 4.14; per-wing fit iterations on those 13-73 -> 4-9.  The same model choice
in all 113; the fits unflagged both ways move by at most 0.0041 sd (median 8e-5), sd within
3e-4; A draw 31, flagged in waves 5 and 6 (a damping stalled at 3e-14, inertia_xx 13 sd
off), now converges to a lower cost with every z-score under 0.5.

Wave 6 (b44d6cc's campaign code, N = 37-38 per population): default inertia_xx 0.042 %, 94.7
%; A 0.31 %, 94.6 %; B 0.22 %, 91.9 %; A+B per-wing stiffness 0.49 %, 94.6 %, damping 96.2 %,
damping ratio rms 8.2 %.
On the Exudyn plant at the default 2 substeps (``--plant exudyn-2 --populations default
--seeds 60 --axes x --departure``, wave 7, the campaigns stored): inertia_xx 0.046 %, z sd
1.19, coverage 91.7 % (seeds 0-19: 1.44 and 85 %, seeds 20-59: 1.04 and 95 %); hinge
stiffness, damping, inertia z sd 1.20, 1.08, 1.15, coverage 90.0 % each (range 88.3-100 %).
Taking the plant's departure from the linear truth out of the records moves inertia_xx by
at most 0.029 sd, stiffness 0.070, hinge inertia 0.036, damping 0.21 (rms 0.18: a small
common bias): the spread above 1 is not the Exudyn model's error.  Earlier (an earlier
stop's code, 40 seeds): inertia_xx 95.0 %, stiffness 94.7 %, damping 94.7 %, hinge inertia
92.5 %; raising the substeps to 5 or 10 moved no z-score of three seeds by more than 0.1.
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
from identification.excitation import Excitation
from identification.structures import fit_structure
from runs.axes import axis_plans, rigid_inertia_rows
from runs.campaign import simulated_experimenter
from runs.experimenters.simulated import SimulatedSpacecraft
from runs.experimenters.truth import sampled_output
from runs.inertia import RigidRecord
from runs.physical import (
    FIT_FAILURES,
    identify_physical,
    physical_rows,
    physical_truth,
    result_truth,
)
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
    same draw whatever the number of seeds), with ``run.seed = seed``; ``NAME@N``, that study
    with a campaign that cannot stop on its data (:func:`unstoppable`, N iterations).

    Examples
    --------
    >>> population_study("A@4", 3).identification.max_iterations
    4
    """
    name, _, iterations = population.partition("@")
    study = StudyConfig.from_dict({"run": {"seed": seed}})
    if name != "default":
        spec = load_spec(Path(__file__).parent / "populations" / POPULATIONS[name])
        spec = replace(spec, samples=seed + 1)
        point = spec.points()[seed]
        study = apply_values(replace(spec.study, run=replace(spec.study.run, seed=seed)),
                             point.values)
    return unstoppable(study, int(iterations)) if iterations else study


def unstoppable(study: StudyConfig, iterations: int) -> StudyConfig:
    """The study with a campaign that cannot stop on its data: a threshold of -100 dB no
    model reaches, fixed experiment durations, no confirmation dwell, so it runs exactly
    ``iterations`` iterations.  Its dwells are still designed from the data; it leaves out
    the stop's choice of when (which waits for the fresh-data check), the durations' and the
    confirmation dwell's dependence on the data, and the data length's (all its campaigns
    have the same number of experiments)."""
    for key, value in (("identification.threshold_db", -100.0),
                       ("identification.adaptive_duration", False),
                       ("identification.confirm_modes", False),
                       ("identification.max_iterations", iterations)):
        study = study.with_value(key, value)
    return study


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
                          name=f"{iteration:02d} {excitation.kind}",
                          metadata={"open_loop": True})  # as the simulated spacecraft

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


def one_run(arguments: tuple[str, str, int, Path | None, bool, int, bool]) -> dict[str, Any]:
    """Campaign, grey-box identification and timed ARMAX fits for one plant, population and
    seed (CPU seconds of this process, one BLAS thread); with ``rigid`` the y and z campaigns
    (:func:`rigid_campaigns`) and the inertia fit with ``P_xx`` held at the grey-box
    ``inertia_xx`` (:func:`runs.axes.rigid_inertia_rows`); with ``repeat`` > 0 the grey-box
    stage alone on the campaign's inputs with a fresh gyro noise (:func:`renoised`), from the
    campaign model's structure and orders fitted again to those records; with
    ``departure`` (an Exudyn plant) also the grey-box stage on the records with the plant's
    departure from the linear truth taken out (:func:`without_departure`), each value's move
    in its sd kept as ``departure``."""
    plant, population, seed, store, rigid, repeat, departure = arguments
    run = {"plant": plant, "population": population, "seed": seed, "repeat": repeat}
    with threadpool_limits(limits=1):
        study, data, black_box = campaign(plant, population, seed, store)
        if repeat:
            data = renoised(study, data, repeat)
        try:
            if repeat:  # its own black box: the start and the adequacy check read these data
                black_box = fit_structure(data, black_box.STRUCTURE, black_box.orders,
                                          black_box.integrator)
            started = time.process_time()
            physical = identify_physical(data, black_box, study.spacecraft, study.gyro,
                                         study.identification.band_hz)
        except FIT_FAILURES as err:  # counted by the table, not a crash of the Monte Carlo
            return {**run, "failed": str(err)}
        grey_seconds = time.process_time() - started
        times = {"grey_seconds": grey_seconds}
        if not repeat:
            started = time.process_time()
            fit_armax(data, black_box.na, black_box.nb, black_box.nc, black_box.nk)
            times["armax_seconds"] = time.process_time() - started
            started = time.process_time()
            fit_armax(data, 8, 8, 8, 1)
            times["armax8_seconds"] = time.process_time() - started
        try:
            truth = result_truth(physical, data, study.spacecraft, study.gyro)
        except FIT_FAILURES as err:  # the effective values of a tied fit: not scored without
            return {**run, "failed": f"truth: {err}"}
        rows, warnings = physical_rows(physical, truth)
        extra = {}
        if rigid and not repeat:
            found = rigid_campaigns(plant, population, seed, store)
            inertia, notes = rigid_inertia_rows(study, found["records"], {1, 2}, True, rows)
            extra = {"inertia_rows": inertia, "inertia_warnings": notes,
                          "rigid_stops": found["stops"]}
        if departure:
            clean = without_departure(study, data)
            again = identify_physical(clean, black_box, study.spacecraft, study.gyro,
                                      study.identification.band_hz)
            moved = {name: value - again.model.parameters.get(name, math.nan)
                     for name, value in physical.model.parameters.items()}
            extra["departure"] = {name: moved[name] / physical.model.sd[name]
                                       for name in moved if physical.model.sd[name] > 0}
        rows += [_damping_ratio(row["name"].rsplit(".", 1)[0], rows, truth)  # of each wing
                 for row in rows if row["name"].endswith("hinge_damping")]
        fit = physical.model
        return {**run, "rows": rows, "panel_truth": physical_truth(study.spacecraft, "panels"),
                "adequacy": [fit.discrete.n_samples * math.log(fit.discrete.loss
                                                               / black_box.loss),
                             black_box.parameter_covariance.shape[0],
                             len(fit.names) - len(fit.fixed)],
                "tied": physical.tied, "order": physical.order, "score": physical.score,
                "split_statistic": physical.split_statistic, "split_test": physical.split_test,
                "warnings": warnings, **times, **extra,
                "armax_orders": [black_box.na, black_box.nb, black_box.nc, black_box.nk]}


def without_departure(study: StudyConfig, data: list[Experiment]) -> list[Experiment]:
    """The Exudyn campaign's experiments with the plant's departure from the linear truth
    taken out of ``y``: ``d = Exudyn(u) - linear(u)``, both read by the study's gyro with its
    noise off (the same filter and accumulation), so what is left is the linear truth under
    the very same inputs and gyro noise (the Exudyn model error's own effect on the fit)."""
    quiet = replace(study.gyro, arw=0.0, bias_instability=0.0, rate_random_walk=0.0,
                    quantize=False)
    plant = SimulatedSpacecraft(study.spacecraft, quiet, study.run.seed)
    truth = linear_model(study.spacecraft)
    band = study.identification.band_hz
    out = []
    for index, e in enumerate(data):
        ideal = plant.run(Excitation(e.u, e.dt, "white", band, {"iteration": index + 1})).y
        gap = ideal - sampled_output(truth, study.gyro, e.dt, e.u)
        out.append(Experiment(e.u, e.y - gap, e.dt, name=e.name))
    return out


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
        z = [(row["value"] - row["truth"]) / row["sd"] for row in scored if row["sd"] > 0]
        spread = f"{np.std(z, ddof=1):>6.2f}" if len(z) > 1 else f"{'-':>6}"
        line += f" {100 * covered / n:>12.1f}% {100 * low:>9.1f}-{100 * high:.1f}% {spread}"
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
                            and p in POPULATIONS})
        if len(dispersed) > 1:
            groups.append((plant, repeated, "+".join(dispersed)))
    for plant, repeated, population in groups:
        chosen = [r for r in runs if r["plant"] == plant and bool(r.get("repeat")) == repeated
                  and r["population"] in population.split("+")]
        failed = [r for r in chosen if "failed" in r]
        chosen = [r for r in chosen if "failed" not in r]
        per_wing = sum(not r["tied"] for r in chosen)
        direct = sum(r.get("split_test") == "Wald" for r in chosen)
        flagged = sum(_flagged(r) for r in chosen)
        what = ("fits on the campaigns' inputs with fresh gyro noise" if repeated
                else "seeds")
        lines += ["", f"{plant} plant, {population}: {len(chosen) + len(failed)} {what}; "
                      f"not identified {len(failed)} (left out); per-wing model in "
                      f"{per_wing} ({direct} straight from the black box's wing zeros, by the "
                      f"Wald test); flagged fits {flagged} (their rows are not estimates and "
                      "are left out of the scores)"]
        lines += [f"  not identified, {r['population']} seed {r['seed']}: {r['failed']}"
                  for r in failed]
        if not repeated and chosen:
            ratios = [r["grey_seconds"] / r["armax_seconds"] for r in chosen]
            ratios8 = [r["grey_seconds"] / r["armax8_seconds"] for r in chosen]
            lines.append(f"  CPU time grey-box / ARMAX of the campaign's orders: median "
                         f"{np.median(ratios):.2f}, 90th percentile "
                         f"{np.percentile(ratios, 90):.2f}; / ARMAX(8): median "
                         f"{np.median(ratios8):.2f}, 90th percentile "
                         f"{np.percentile(ratios8, 90):.2f}")
        lines.append(f"{'parameter':<42} {'N':>4} {'rel. err 1 sigma':>17} {'max |err|':>10} "
                     f"{'95% coverage':>13} {'binomial 95% range':>19} {'z sd':>6}")
        rows = [row for r in chosen if not _flagged(r) for row in r["rows"]
                if row["truth"] is not None and row["value"] is not None]
        names = sorted({row["name"] for row in rows})
        pooled = sorted({_pooled_name(name) for name in names} - {None})
        for name in names:
            lines.append(_line(name, [row for row in rows if row["name"] == name]))
        for name in pooled:
            lines.append(_line(name, [row for row in rows if _pooled_name(row["name"]) == name]))
        lines += _diagnostics(chosen)
        lines += _departure_lines(chosen)
        lines += _rigid_lines(chosen)
    return lines


def _departure_lines(chosen: list[dict[str, Any]]) -> list[str]:
    """How far the Exudyn plant's departure from the linear truth moves each value
    (``--departure``), in its sd: the largest and the rms over the runs."""
    moves: dict[str, list[float]] = {}
    for run in chosen:
        for name, move in run.get("departure", {}).items():
            moves.setdefault(name, []).append(move)
    return [f"  plant departure moves {name}: at most {np.nanmax(np.abs(found)):.3f} sd, rms "
            f"{np.sqrt(np.nanmean(np.square(found))):.3f} sd ({len(found)} runs)"
            for name, found in sorted(moves.items())]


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
                        "leaves its rigid axes out; 'NAME@N' gives it campaigns that cannot "
                        "stop on their data, of N iterations (written NAME@N*R:x)")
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
    parser.add_argument("--departure", action="store_true", help="exudyn-S plant: also fit "
                        "each campaign with the Exudyn plant's departure from the linear truth "
                        "taken out (same inputs and gyro noise): how far that moves the values")
    parser.add_argument("--noise-repeats", type=int, default=0, help="linear plant: also fit "
                        "each campaign's inputs this many times with a fresh gyro noise "
                        "(the grey-box stage's calibration on the same inputs, its own table)")
    args = parser.parse_args()
    if args.departure and not args.plant.startswith("exudyn-"):
        parser.exit(2, "physical.py: error: --departure needs --plant exudyn-S\n")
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
    jobs = [(*job, repeat, args.departure) for job in jobs
            for repeat in range(args.noise_repeats + 1)]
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
